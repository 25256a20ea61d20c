"""The frame model's compiled kernel: residual and tangent, the bordered block-tridiagonal
Newton and the displacement continuation, one design row at a time (numba, cache=True).

Everything is dimensionless (lengths / b, stresses / E) and per row; `frame.py`
builds the mesh, orders the requested heights into paths and calls `trace`.
The physics (strains, stretching law, follower pressure, corner overhangs,
housing and pocket contacts) is documented in `frame.py`'s docstring; this
module is its only implementation. Row by row, so a row's result does not
depend on the rows it is batched with.

error_model="numpy": a singular pivot or a wild iterate gives inf/NaN (caught by
Newton's step test) instead of raising, and numba emits no warnings for it.

Speed without changing a number (each change checked bit for bit on the rows of 12 chunks of the
bench grid, 6,000 designs, the 120 pinned random designs, 40 of them clamped, both stretching laws
and the shipped designs): `trace` allocates the scratch and hands it to `_trace_rows`, which runs
without numba's reference counting (NRT: every array it touches is owned by `trace` or its caller,
so the atomic increfs and decrefs of each array unpacked from the tuples it passes down were pure
cost; functions called from it are compiled with its flags, so they must not allocate: copies are
loops, `_put`); `assemble` adds each element's terms straight into the blocks in the same
operations as its 6 x 6 K_e would (the same sums in the same order), and node a's sin and cos of
(alpha + theta) are node b's of the element before where the two share alpha; consecutive step
halvings from one state assemble its node-0 residual once.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# the model's numerical constants are frame.py's, passed in as the array `prm` (not
# module globals, which numba would freeze into its on-disk cache)
K_HOUSE, K_CONTACT, NEWTON_MAX, DIVERGED, NEWTON_TOL, RETRIES, BRANCH_JUMP, MAX_STEP = range(8)
N_PARAMS = 8

# columns of the per-design scalar table `sc`
TAU, HW, HW_RIGID, MAG_TOP, ETA_FLOOR, WIDTH, Y_HOUSE, W_HOUSE = range(8)
N_SCALARS = 8

_JIT = dict(cache=True, nogil=True, error_model="numpy")
_NOREF = dict(_JIT, _nrt=False)


@njit(**_JIT)
def _put(dst, src):
    """dst[:] = src for (N, 3) arrays, as a loop (a slice copy would allocate a temporary)."""
    for i in range(dst.shape[0]):
        for r in range(3):
            dst[i, r] = src[i, r]


#: 2^-54: below it libm's log1p returns its argument (fdlibm's s_log1p.c, glibc's included)
_LOG1P_SELF = 2.0 ** -54
#: from |x| = 22 on libm's tanh returns +-1 (fdlibm's s_tanh.c, glibc's included)
_TANH_ONE = 22.0


@njit(**_JIT)
def _softplus(x):
    """max(x, 0) + log1p(exp(-|x|)); log1p's call skipped where it would return its argument
    (a contact far open: the same number without the call)."""
    e = math.exp(-abs(x))
    return max(x, 0.0) + (e if e < _LOG1P_SELF else math.log1p(e))


@njit(**_JIT)
def _tanh(x):
    """math.tanh, its call skipped where it returns +-1 (the same number)."""
    if x <= -_TANH_ONE:
        return -1.0
    if x >= _TANH_ONE:
        return 1.0
    return math.tanh(x)


@njit(**_JIT)
def assemble(m, ws, u, p, pl, f):
    """Residual res (N, 3), dR/dp rp (N, 3) and the tangent's blocks aa, bb, cc (N, 3, 3)
    (K[i, i-1], K[i, i], K[i, i+1]), written into the workspace ws, of one design m (see
    `trace`) at u (N, 3) = (uy, uz, theta), chamber pressure p, lumen pressure pl and
    magnet force f. Returns the pocket contact force."""
    x, alpha, l0, ea, ga, ei, ecc, sc, trib, corner, neo, contact, prm, _ = m
    res, rp, aa, bb, cc = ws[0], ws[1], ws[2], ws[3], ws[4]
    nn = u.shape[0]
    tau = sc[TAU]
    res[:] = 0.0
    rp[:] = 0.0
    bb[:] = 0.0
    # every element assigns its own blocks of aa and cc (K[e+1, e], K[e, e+1]): only the two the
    # elements leave are cleared
    for i in range(3):
        for j in range(3):
            aa[0, i, j] = 0.0
            cc[nn - 1, i, j] = 0.0
    pp, ps = p - pl, p + pl
    # sin and cos of (alpha + theta) at node b of the previous element: node a of this one has the
    # same angle where the two elements' alpha are the same (the straight walls), so the same values
    al_prev, sb_prev, cb_prev = math.nan, 0.0, 0.0
    for e in range(nn - 1):
        tha, thb = u[e, 2], u[e + 1, 2]
        dry = (x[e + 1, 0] + u[e + 1, 0]) - (x[e, 0] + u[e, 0])
        drz = (x[e + 1, 1] + u[e + 1, 1]) - (x[e, 1] + u[e, 1])
        al, le, ec = alpha[e], l0[e], ecc[e]
        # an eccentric element (the pocket floor) joins its nodes by rigid links of
        # length ecc along the director d = (-sin, cos): its chord gains ecc (d_b - d_a)
        if al == al_prev and math.copysign(1.0, al) == math.copysign(1.0, al_prev):
            sa, ca = sb_prev, cb_prev
        else:
            sa, ca = math.sin(al + tha), math.cos(al + tha)
        sb, cb = math.sin(al + thb), math.cos(al + thb)
        al_prev, sb_prev, cb_prev = al, sb, cb
        inv = 1.0 / le
        dx = (dry - ec * (sb - sa)) * inv
        dz = (drz + ec * (cb - ca)) * inv
        phi = al + 0.5 * (tha + thb)
        kap = (thb - tha) * inv
        c, s = math.cos(phi), math.sin(phi)
        eps = c * dx + s * dz - 1.0
        gam = -s * dx + c * dz
        gae, eie = ga[e], ei[e]
        if neo:
            # plane-strain incompressible neo-Hookean stretching: W = EA/8 (lam^2 + lam^-2 - 2),
            # N = EA/4 (lam - lam^-3); the floor on lam only guards a wild Newton iterate
            lam = max(1.0 + eps, 0.1)
            inv4 = 1.0 / (lam * lam) ** 2
            he = 0.25 * ea[e] * (lam - lam * inv4)
            eat = 0.25 * ea[e] * (1.0 + 3.0 * inv4)
        else:
            eat = ea[e]
            he = eat * eps
        hg = gae * gam
        g0, g1 = he * c - hg * s, he * s + hg * c
        g2, g3 = he * gam - hg * (1.0 + eps), eie * kap
        # Hessian of W in (dx, dz, phi); kap is uncoupled (d2W/dkap2 = ei)
        ope = 1.0 + eps
        h00 = eat * c * c + gae * s * s
        h01 = (eat - gae) * c * s
        h11 = eat * s * s + gae * c * c
        h02 = eat * c * gam + gae * s * ope - he * s - hg * c
        h12 = eat * s * gam - gae * c * ope + he * c - hg * s
        h22 = eat * gam * gam + gae * ope * ope - he * ope - hg * gam
        # K_e = l0 B^T H B + (the links' second derivatives), B mapping
        # q = (uy_a, uz_a, th_a, uy_b, uz_b, th_b) to (dx, dz, phi, kap): the translations
        # map to -+ e_k / l0, the rotations to the columns c_a, c_b
        el = ec * inv
        ca0, ca1, cb0, cb1 = el * ca, el * sa, -el * cb, -el * sb
        ha0 = h00 * ca0 + h01 * ca1 + 0.5 * h02
        ha1 = h01 * ca0 + h11 * ca1 + 0.5 * h12
        ha2 = h02 * ca0 + h12 * ca1 + 0.5 * h22
        hb0 = h00 * cb0 + h01 * cb1 + 0.5 * h02
        hb1 = h01 * cb0 + h11 * cb1 + 0.5 * h12
        hb2 = h02 * cb0 + h12 * cb1 + 0.5 * h22
        eil = eie * inv * inv
        v00, v01, v11 = h00 * inv, h01 * inv, h11 * inv
        k25 = le * (ca0 * hb0 + ca1 * hb1 + 0.5 * hb2 - eil)
        # the links' curvature: second derivatives of dx, dz in the rotations
        k22 = le * (ca0 * ha0 + ca1 * ha1 + 0.5 * ha2 + eil + el * (-g0 * sa + g1 * ca))
        k55 = le * (cb0 * hb0 + cb1 * hb1 + 0.5 * hb2 + eil + el * (g0 * sb - g1 * cb))
        f2 = le * (ca0 * g0 + ca1 * g1 + 0.5 * g2) - g3
        f5 = le * (cb0 * g0 + cb1 * g1 + 0.5 * g2) + g3
        # follower pressure on the element's outer (+tau) and inner (-tau) face chords:
        # each node carries half of p Rm (chord + tau (t_b - t_a)), t = (cos, sin)(alpha + theta)
        rmy, rmz = drz, -dry                                       # Rm (chord)
        dty, dtz = cb - ca, sb - sa
        gy, gz = 0.5 * (rmy + tau * dty), 0.5 * (rmz + tau * dtz)  # per unit p, at each node
        fly = 0.5 * (pp * rmy + ps * tau * dty)
        flz = 0.5 * (pp * rmz + ps * tau * dtz)
        hp = 0.5 * pp
        half = 0.5 * ps * tau
        hsa, hca, hsb, hcb = half * sa, half * ca, half * sb, half * cb
        # the element's 6 x 6 K_e (q as above) and force, with the same force on node a's and
        # node b's translations, added into the blocks: K_e[a, a] to bb[e], K_e[b, b] to bb[e + 1],
        # K_e[a, b] is cc[e] and K_e[b, a] is aa[e + 1]
        res[e, 0] += -g0 - fly
        res[e, 1] += -g1 - flz
        res[e, 2] += f2
        res[e + 1, 0] += g0 - fly
        res[e + 1, 1] += g1 - flz
        res[e + 1, 2] += f5
        nb = bb[e]
        nb[0, 0] += v00
        nb[0, 1] += v01 + hp
        nb[0, 2] += -ha0 - hsa
        nb[1, 0] += v01 - hp
        nb[1, 1] += v11
        nb[1, 2] += -ha1 + hca
        nb[2, 0] += -ha0
        nb[2, 1] += -ha1
        nb[2, 2] += k22
        nb = bb[e + 1]
        nb[0, 0] += v00
        nb[0, 1] += v01 - hp
        nb[0, 2] += hb0 + hsb
        nb[1, 0] += v01 + hp
        nb[1, 1] += v11
        nb[1, 2] += hb1 - hcb
        nb[2, 0] += hb0
        nb[2, 1] += hb1
        nb[2, 2] += k55
        nb = cc[e]
        nb[0, 0] = -v00
        nb[0, 1] = -v01 - hp
        nb[0, 2] = -hb0 + hsb
        nb[1, 0] = -v01 + hp
        nb[1, 1] = -v11
        nb[1, 2] = -hb1 - hcb
        nb[2, 0] = ha0
        nb[2, 1] = ha1
        nb[2, 2] = k25
        nb = aa[e + 1]
        nb[0, 0] = -v00
        nb[0, 1] = -v01 + hp
        nb[0, 2] = ha0 - hsa
        nb[1, 0] = -v01 - hp
        nb[1, 1] = -v11
        nb[1, 2] = ha1 + hca
        nb[2, 0] = -hb0
        nb[2, 1] = -hb1
        nb[2, 2] = k25
        rp[e, 0] -= gy
        rp[e + 1, 0] -= gy
        rp[e, 1] -= gz
        rp[e + 1, 1] -= gz

    if corner >= 0:
        # the corner's outer and inner overhangs, t/2 each way
        k = corner
        ct, sn = math.cos(u[k, 2]), math.sin(u[k, 2])
        pq = ps * tau
        res[k, 0] -= pq * (sn - ct)                         # Rm (d_side - d_up)
        res[k, 1] -= pq * (-ct - sn)
        rp[k, 0] -= tau * (sn - ct)
        rp[k, 1] -= tau * (-ct - sn)
        bb[k, 0, 2] -= pq * (ct + sn)
        bb[k, 1, 2] -= pq * (sn - ct)
        # the side wall's outer face (r + tau d_side) against the housing's side face
        w = sc[W_HOUSE]
        for n in range(k, nn):
            if n > k:                                            # the corner's: computed above
                ct, sn = math.cos(u[n, 2]), math.sin(u[n, 2])
            gap = sc[Y_HOUSE] - (x[n, 0] + u[n, 0] + tau * ct)
            xx = -gap / w
            kl = prm[K_HOUSE] * trib[n]
            lam = kl * w * _softplus(xx)
            sig = kl * 0.5 * (1.0 + _tanh(0.5 * xx))
            dgy, dgt = -1.0, tau * sn                            # dg/d(uy, theta)
            res[n, 0] -= lam * dgy
            res[n, 2] -= lam * dgt
            bb[n, 0, 0] += sig
            bb[n, 0, 2] += sig * dgy * dgt
            bb[n, 2, 0] += sig * dgy * dgt
            bb[n, 2, 2] += sig * dgt * dgt - lam * tau * ct
    # the rigid segment: pressure on its half width and the dead magnet force
    res[0, 1] += pp * sc[HW_RIGID] - 0.5 * f
    rp[0, 1] += sc[HW_RIGID]
    if contact:
        return _contact(x, sc, prm, u, res, bb, cc, ws[7], ws[8])
    return 0.0


@njit(**_JIT)
def _contact(x, sc, prm, u, res, bb, cc, dg, h2):
    """Pocket wall (node 1) against the magnet's side (moves with node 0), penalty;
    dofs q = (uy1, uz1, th1, uz0). Returns the total contact force."""
    w = sc[WIDTH]
    th = u[1, 2]
    ct, sn = math.cos(th), math.sin(th)
    ry, rz = x[1, 0] + u[1, 0], x[1, 1] + u[1, 1]
    my, mz = sc[HW], sc[MAG_TOP] + u[0, 1]
    lam_tot = 0.0
    for which in range(2):
        h2[:] = 0.0
        if which == 0:
            # (1) the magnet's top edge M against the pocket wall's face: g = (r1 - M) . t1
            dy, dz = ry - my, rz - mz
            g = dy * ct + dz * sn
            dg[0], dg[1], dg[2], dg[3] = ct, sn, -dy * sn + dz * ct, -sn
            h2[0, 2] = h2[2, 0] = -sn
            h2[1, 2] = h2[2, 1] = ct
            h2[2, 2] = -g
            h2[3, 2] = h2[2, 3] = -ct
        else:
            # (3) the face's floor corner Q = r1 + eta d1 against the magnet's side: g = Q_y - hw
            eta = sc[ETA_FLOOR]
            g = ry - eta * sn - my
            dg[0], dg[1], dg[2], dg[3] = 1.0, 0.0, -eta * ct, 0.0
            h2[2, 2] = eta * sn
        xx = -g / w
        lam = prm[K_CONTACT] * w * _softplus(xx)
        sig = prm[K_CONTACT] * 0.5 * (1.0 + _tanh(0.5 * xx))   # d lam / d(-g)
        lam_tot += lam
        # residual += dPi/dq = -lam dg/dq
        for i in range(3):
            res[1, i] -= lam * dg[i]
        res[0, 1] -= lam * dg[3]
        for i in range(3):
            for j in range(3):
                bb[1, i, j] += sig * dg[i] * dg[j] - lam * h2[i, j]
            # the z0 row: only its coupling to node 1 matters (node 0 is prescribed)
            cc[0, 1, i] += sig * dg[3] * dg[i] - lam * h2[3, i]
    return lam_tot


@njit(**_JIT)
def block_solve(aa, bb, cc, rhs, gs, ys):
    """Block-tridiagonal solve (block Thomas) of blocks aa, bb, cc (n, 3, 3) against
    rhs (n, 3, 2) (aa[0] is not used); the solution overwrites rhs. gs (n, 3, 3),
    ys (n, 3, 2): work arrays.

    Each block's 3x3 system (the pivot block against cc's columns and the two right-hand
    sides) by Gaussian elimination with partial pivoting, in local variables rather than
    loops over small arrays (the same operations in the same order as the loop version this
    replaced, so the same numbers bit for bit: a whole trace 28 % faster). A zero pivot gives
    inf/NaN (caught by the caller)."""
    n = bb.shape[0]
    for i in range(n):
        # rows r of [S | C | Y]: S = bb - aa gs[i-1], C = cc, Y = rhs - aa ys[i-1]
        s00, s01, s02 = bb[i, 0, 0], bb[i, 0, 1], bb[i, 0, 2]
        s10, s11, s12 = bb[i, 1, 0], bb[i, 1, 1], bb[i, 1, 2]
        s20, s21, s22 = bb[i, 2, 0], bb[i, 2, 1], bb[i, 2, 2]
        y00, y01 = rhs[i, 0, 0], rhs[i, 0, 1]
        y10, y11 = rhs[i, 1, 0], rhs[i, 1, 1]
        y20, y21 = rhs[i, 2, 0], rhs[i, 2, 1]
        if i > 0:
            a00, a01, a02 = aa[i, 0, 0], aa[i, 0, 1], aa[i, 0, 2]
            a10, a11, a12 = aa[i, 1, 0], aa[i, 1, 1], aa[i, 1, 2]
            a20, a21, a22 = aa[i, 2, 0], aa[i, 2, 1], aa[i, 2, 2]
            g = gs[i - 1]
            yp = ys[i - 1]
            s00 = s00 - a00 * g[0, 0] - a01 * g[1, 0] - a02 * g[2, 0]
            s01 = s01 - a00 * g[0, 1] - a01 * g[1, 1] - a02 * g[2, 1]
            s02 = s02 - a00 * g[0, 2] - a01 * g[1, 2] - a02 * g[2, 2]
            s10 = s10 - a10 * g[0, 0] - a11 * g[1, 0] - a12 * g[2, 0]
            s11 = s11 - a10 * g[0, 1] - a11 * g[1, 1] - a12 * g[2, 1]
            s12 = s12 - a10 * g[0, 2] - a11 * g[1, 2] - a12 * g[2, 2]
            s20 = s20 - a20 * g[0, 0] - a21 * g[1, 0] - a22 * g[2, 0]
            s21 = s21 - a20 * g[0, 1] - a21 * g[1, 1] - a22 * g[2, 1]
            s22 = s22 - a20 * g[0, 2] - a21 * g[1, 2] - a22 * g[2, 2]
            y00 = y00 - a00 * yp[0, 0] - a01 * yp[1, 0] - a02 * yp[2, 0]
            y01 = y01 - a00 * yp[0, 1] - a01 * yp[1, 1] - a02 * yp[2, 1]
            y10 = y10 - a10 * yp[0, 0] - a11 * yp[1, 0] - a12 * yp[2, 0]
            y11 = y11 - a10 * yp[0, 1] - a11 * yp[1, 1] - a12 * yp[2, 1]
            y20 = y20 - a20 * yp[0, 0] - a21 * yp[1, 0] - a22 * yp[2, 0]
            y21 = y21 - a20 * yp[0, 1] - a21 * yp[1, 1] - a22 * yp[2, 1]
        c00, c01, c02 = cc[i, 0, 0], cc[i, 0, 1], cc[i, 0, 2]
        c10, c11, c12 = cc[i, 1, 0], cc[i, 1, 1], cc[i, 1, 2]
        c20, c21, c22 = cc[i, 2, 0], cc[i, 2, 1], cc[i, 2, 2]
        # column 0: pivot among rows 0, 1, 2 (the first largest |s|)
        piv = 0
        big = abs(s00)
        if abs(s10) > big:
            big, piv = abs(s10), 1
        if abs(s20) > big:
            big, piv = abs(s20), 2
        if piv == 1:
            s00, s01, s02, s10, s11, s12 = s10, s11, s12, s00, s01, s02
            c00, c01, c02, c10, c11, c12 = c10, c11, c12, c00, c01, c02
            y00, y01, y10, y11 = y10, y11, y00, y01
        elif piv == 2:
            s00, s01, s02, s20, s21, s22 = s20, s21, s22, s00, s01, s02
            c00, c01, c02, c20, c21, c22 = c20, c21, c22, c00, c01, c02
            y00, y01, y20, y21 = y20, y21, y00, y01
        inv = 1.0 / s00
        mm = s10 * inv
        if mm != 0.0:
            s11 -= mm * s01
            s12 -= mm * s02
            c10 -= mm * c00
            c11 -= mm * c01
            c12 -= mm * c02
            y10 -= mm * y00
            y11 -= mm * y01
        mm = s20 * inv
        if mm != 0.0:
            s21 -= mm * s01
            s22 -= mm * s02
            c20 -= mm * c00
            c21 -= mm * c01
            c22 -= mm * c02
            y20 -= mm * y00
            y21 -= mm * y01
        # column 1: pivot among rows 1, 2
        if abs(s21) > abs(s11):
            s11, s12, s21, s22 = s21, s22, s11, s12
            c10, c11, c12, c20, c21, c22 = c20, c21, c22, c10, c11, c12
            y10, y11, y20, y21 = y20, y21, y10, y11
        inv = 1.0 / s11
        mm = s21 * inv
        if mm != 0.0:
            s22 -= mm * s12
            c20 -= mm * c10
            c21 -= mm * c11
            c22 -= mm * c12
            y20 -= mm * y10
            y21 -= mm * y11
        # back substitution
        inv = 1.0 / s22
        c20 *= inv
        c21 *= inv
        c22 *= inv
        y20 *= inv
        y21 *= inv
        inv = 1.0 / s11
        c10 = (c10 - s12 * c20) * inv
        c11 = (c11 - s12 * c21) * inv
        c12 = (c12 - s12 * c22) * inv
        y10 = (y10 - s12 * y20) * inv
        y11 = (y11 - s12 * y21) * inv
        inv = 1.0 / s00
        c00 = (c00 - s01 * c10 - s02 * c20) * inv
        c01 = (c01 - s01 * c11 - s02 * c21) * inv
        c02 = (c02 - s01 * c12 - s02 * c22) * inv
        y00 = (y00 - s01 * y10 - s02 * y20) * inv
        y01 = (y01 - s01 * y11 - s02 * y21) * inv
        gs[i, 0, 0], gs[i, 0, 1], gs[i, 0, 2] = c00, c01, c02
        gs[i, 1, 0], gs[i, 1, 1], gs[i, 1, 2] = c10, c11, c12
        gs[i, 2, 0], gs[i, 2, 1], gs[i, 2, 2] = c20, c21, c22
        ys[i, 0, 0], ys[i, 0, 1] = y00, y01
        ys[i, 1, 0], ys[i, 1, 1] = y10, y11
        ys[i, 2, 0], ys[i, 2, 1] = y20, y21
    rhs[n - 1, 0, 0], rhs[n - 1, 0, 1] = ys[n - 1, 0, 0], ys[n - 1, 0, 1]
    rhs[n - 1, 1, 0], rhs[n - 1, 1, 1] = ys[n - 1, 1, 0], ys[n - 1, 1, 1]
    rhs[n - 1, 2, 0], rhs[n - 1, 2, 1] = ys[n - 1, 2, 0], ys[n - 1, 2, 1]
    for i in range(n - 2, -1, -1):
        for r in range(3):
            g0, g1, g2 = gs[i, r, 0], gs[i, r, 1], gs[i, r, 2]
            for j in range(2):
                rhs[i, r, j] = ys[i, r, j] - g0 * rhs[i + 1, 0, j] - g1 * rhs[i + 1, 1, j] - g2 * rhs[i + 1, 2, j]


@njit(**_JIT)
def workspace(nn, depth_max):
    """Scratch arrays for a mesh of nn nodes (allocated once per trace, not per iteration)."""
    n = nn - 1
    return (np.empty((nn, 3)), np.empty((nn, 3)), np.empty((nn, 3, 3)), np.empty((nn, 3, 3)),
            np.empty((nn, 3, 3)), np.empty(0), np.empty(0), np.empty(4), np.empty((4, 4)),
            np.empty((n, 3, 2)), np.empty((n, 3, 3)), np.empty((n, 3, 2)), np.empty((3, depth_max + 1)),
            np.empty(0), np.empty((nn, 3)), np.empty((nn, 3)),
            np.empty((depth_max + 1, nn, 3)), np.empty((depth_max + 1, nn, 3)),
            np.empty((nn, 3)), np.empty((nn, 3)), np.zeros(4))
    # 0-4 res rp aa bb cc, 5-6 unused, 7-8 contact dg h2, 9-11 rhs gs ys (the solve), 12 each
    # halving level's target offset, force and whether its second half runs (`advance`), 13 unused,
    # 14-15 guess un (a step), 16-19 su sdl cu dl (the halving stack), 20 counters
    # (Newton iterations, Newton solves, halvings, iterations of failed solves)


@njit(**_JIT)
def newton(m, ws, u, p, pl, f, pscale):
    """Solve for (u, p) at the prescribed u[0, 1], in place; returns (p, converged).

    Node 0 is prescribed, so the unknowns are nodes 1.. and p: the bordered system
    K du + R_p dp = -R (rows of nodes 1..) and the node-0 vertical row, which couples
    only to node 1, by one block-tridiagonal solve with two right-hand sides. The
    last node's supported dofs (clamped: all; free tube's foot: uz, theta) are
    identity rows. An update that is not finite or above DIVERGED (units of b, and
    of pscale for p) leaves the branch: the row stops (not updated) and fails.
    """
    prm, clamped = m[12], m[13]
    res, rp, aa, bb, cc = ws[0], ws[1], ws[2], ws[3], ws[4]
    rhs, gs, ys = ws[9], ws[10], ws[11]
    nn = u.shape[0]
    n = nn - 1
    last = nn - 1
    first_fixed = 0 if clamped else 1          # the last node's supported dofs: first_fixed..2
    counts = ws[20]
    counts[1] += 1.0
    prev = np.inf
    for it in range(int(prm[NEWTON_MAX])):
        counts[0] += 1.0
        assemble(m, ws, u, p, pl, f)
        # the reduced system of nodes 1..: the last node's supported dofs become identity rows
        for r in range(first_fixed, 3):
            for j in range(3):
                aa[last, r, j] = 0.0
                bb[last, r, j] = 0.0
                bb[last, j, r] = 0.0
                cc[last - 1, j, r] = 0.0
            bb[last, r, r] = 1.0
        for i in range(n):
            for r in range(3):
                rhs[i, r, 0] = -res[i + 1, r]
                rhs[i, r, 1] = -rp[i + 1, r]
        for r in range(first_fixed, 3):
            rhs[n - 1, r, 0] = 0.0
            rhs[n - 1, r, 1] = 0.0
        block_solve(aa[1:], bb[1:], cc[1:], rhs, gs, ys)
        # the z0 row's coupling to node 1 closes the border: the pressure update
        num = -res[0, 1]
        den = rp[0, 1]
        for j in range(3):
            num -= cc[0, 1, j] * rhs[0, j, 0]
            den += cc[0, 1, j] * rhs[0, j, 1]
        dp = num / den
        step = abs(dp) / pscale
        finite = step <= prm[DIVERGED]                # False for NaN and inf too
        for i in range(n):
            for r in range(3):
                d = rhs[i, r, 0] + dp * rhs[i, r, 1]
                rhs[i, r, 0] = d
                finite = finite and abs(d) <= prm[DIVERGED]
                step = max(step, abs(d))
        if not finite:                           # NaN, inf or too far: this branch is left
            counts[3] += it + 1
            return p, False
        for i in range(n):
            for r in range(3):
                u[i + 1, r] += rhs[i, r, 0]
        p += dp
        # converged: this update is below the tolerance, or the next one, predicted from
        # the quadratic rate (d_next = C d^2, C = d / d_prev^2) with a 1000x margin, is,
        # once the updates contract 1000x (deep in the quadratic regime): saves most
        # solves' last, confirming iteration (22 % of all; the curves move by 3e-10 of
        # the left section's closing pressure on the shipped and 20 random designs;
        # without the margin 30 % and 2e-6)
        if step < prm[NEWTON_TOL] or (it > 0 and step < 1e-3 * prev
                                      and step * step * step < 1e-3 * prm[NEWTON_TOL] * prev * prev):
            return p, True
        prev = step
    counts[3] += prm[NEWTON_MAX]
    return p, False


@njit(**_JIT)
def _step(m, ws, u, p, du_last, zt, ft, pl, pscale):
    """One Newton solve from (u, p) to tracked offset zt with force ft, predicted by the
    secant du_last; on success u and du_last are updated in place. Returns (p, ok)."""
    prm = m[12]
    guess, un = ws[14], ws[15]
    nn = u.shape[0]
    dz = zt - u[0, 1]
    for i in range(nn):
        for r in range(3):
            guess[i, r] = u[i, r] + dz * du_last[i, r]
    guess[0, 1] = zt
    _put(un, guess)
    pn, ok = newton(m, ws, un, p, pl, ft, pscale)
    if not ok:
        return p, False
    # a converged state far from the predictor is another branch (e.g. the side wall
    # snapped through), not this one's continuation: refuse it, so the step is halved
    # (only where a previous step informs the predictor)
    informed = False
    moved_by = abs(dz)
    jump = 0.0
    for i in range(nn):
        for r in range(3):
            if du_last[i, r] != 0.0:
                informed = True
            moved_by = max(moved_by, abs(guess[i, r] - u[i, r]))
            jump = max(jump, abs(un[i, r] - guess[i, r]))
    if informed and jump > prm[BRANCH_JUMP] * moved_by + prm[NEWTON_TOL]:
        return p, False
    if abs(dz) > 1e-14:
        for i in range(nn):
            for r in range(3):
                du_last[i, r] = (un[i, r] - u[i, r]) / dz
    _put(u, un)
    return pn, True


@njit(**_JIT)
def advance(m, ws, u, p, du_last, zt, ft, pl, pscale):
    """One continuation step to tracked offset zt with force ft, halved on failure.

    u (N, 3) and du_last (the previous step's du per unit change of the tracked
    offset: the secant predictor) are updated in place where the step holds;
    returns (p, ok). A failed step is split in two at the mid height, with the mid
    force between the start's equilibrium force (its node-0 residual at f = 0) and
    ft, down to RETRIES levels; a completed step's predictor is its own secant.
    ok False: some half at the last level failed (the branch folds or ends there);
    u, p and du_last are then the state before the step. An explicit stack, not
    recursion (numba cannot reload a cached recursive function).
    """
    prm = m[12]
    su, sdl, cu, dl = ws[16], ws[17], ws[18], ws[19]
    depth_max = int(prm[RETRIES])
    nn = u.shape[0]
    # each level's target, and 1.0 where the level's second half is running (in the workspace:
    # allocated once per trace, not per step)
    tz, tf, second = ws[12][0], ws[12][1], ws[12][2]
    second[:] = 0.0
    _put(cu, u)
    _put(dl, du_last)
    cp = p
    lev = 0
    _put(su[0], cu)
    _put(sdl[0], dl)
    tz[0], tf[0] = zt, ft
    # node 0's residual at f = 0 of the state (cu, cp), which a failed step leaves as it was: the
    # halvings that follow one another from one state assemble it once
    r0, r0_known = 0.0, False
    while True:
        pn, ok = _step(m, ws, cu, cp, dl, tz[lev], tf[lev], pl, pscale)
        if ok:
            cp = pn
            r0_known = False
            # climb: a finished first half starts its sibling; a finished second half
            # finishes its parent, whose predictor becomes the parent's own secant
            while True:
                if lev == 0:
                    _put(u, cu)
                    _put(du_last, dl)
                    return cp, True
                parent = lev - 1
                if second[parent] == 0.0:
                    second[parent] = 1.0
                    _put(su[lev], cu)
                    _put(sdl[lev], dl)
                    tz[lev], tf[lev] = tz[parent], tf[parent]
                    second[lev] = 0.0
                    break
                lev = parent
                dz = tz[lev] - su[lev, 0, 1]
                if abs(dz) > 1e-14:
                    for i in range(nn):
                        for r in range(3):
                            dl[i, r] = (cu[i, r] - su[lev, i, r]) / dz
                else:
                    _put(dl, sdl[lev])
        else:
            if lev >= depth_max:
                return p, False
            ws[20][2] += 1.0
            if not r0_known:
                assemble(m, ws, cu, cp, pl, 0.0)
                r0, r0_known = ws[0][0, 1], True
            fm = 0.5 * (tf[lev] + 2.0 * r0)   # 2 x node 0's residual at f = 0
            zm = 0.5 * (tz[lev] + cu[0, 1])
            second[lev] = 0.0
            lev += 1
            _put(su[lev], cu)
            _put(sdl[lev], dl)
            tz[lev], tf[lev] = zm, fm
            second[lev] = 0.0


@njit(**_NOREF)
def _trace_rows(x, alpha, l0, ea, ga, ei, ecc, sc, trib, corner, neo, contact, prm, clamped,
                path, fpath, pl, pscale, ps, us, lams, counts, u0, du0, s0, u_end, du_end, s_end,
                ws, u, du_last):
    """`trace` with its scratch arrays, without reference counting."""
    dn, kk = path.shape
    nn = u.shape[0]
    for d in range(dn):
        m = (x[d], alpha[d], l0[d], ea[d], ga[d], ei[d], ecc[d], sc[d], trib[d], corner, neo, contact,
             prm, clamped)
        _put(u, u0[d])
        _put(du_last, du0[d])
        ws[20][:] = 0.0
        p = s0[d, 0]
        z_cur, f_cur = s0[d, 1], s0[d, 2]
        from_rest = p == 0.0 and z_cur == 0.0 and f_cur == 0.0
        for slot in range(2):
            _put(u_end[d, slot], u)
            _put(du_end[d, slot], du_last)
            s_end[d, slot, 0], s_end[d, slot, 1], s_end[d, slot, 2] = p, z_cur, f_cur
        for j in range(kk):
            z_to, f_to = path[d, j], fpath[d, j]
            # the row's own sub-steps of at most MAX_STEP
            nsub = max(1, int(math.ceil(abs(z_to - z_cur) / prm[MAX_STEP] - 1e-9)))
            if z_to == z_cur:
                nsub = 4 if f_to != f_cur else 0   # a force ramp at a fixed height; a padded path
            ok = True
            for i in range(1, nsub + 1):
                w = i / nsub
                p, ok = advance(m, ws, u, p, du_last, z_cur + w * (z_to - z_cur),
                                f_cur + w * (f_to - f_cur), pl[d], pscale[d])
                if not ok:
                    break
            if not ok:
                break
            if j == 0 and from_rest and f_to != f_cur:
                # from rest the first height's force is ramped in along the first step, so that
                # step's secant is the force's deformation over it, no predictor of the path's:
                # the next step starts from the state itself (random46 of bench section, whose
                # first height lies 0.15 um inside z0: the secant over 0.15 um predicted a
                # deformation 400 times the force's, and no step after it converged)
                for i in range(nn):
                    for r in range(3):
                        du_last[i, r] = 0.0
            z_cur, f_cur = z_to, f_to
            ps[d, j] = p
            if us.shape[1] == kk:            # u kept (pictures); else only p and the contact
                _put(us[d, j], u)
            if contact:
                # the contact force alone (its residual and tangent terms land in scratch)
                lams[d, j] = _contact(x[d], sc[d], prm, u, ws[0], ws[3], ws[4], ws[7], ws[8])
            _put(u_end[d, 1], u_end[d, 0])
            _put(du_end[d, 1], du_end[d, 0])
            for q in range(3):
                s_end[d, 1, q] = s_end[d, 0, q]
            _put(u_end[d, 0], u)
            _put(du_end[d, 0], du_last)
            s_end[d, 0, 0], s_end[d, 0, 1], s_end[d, 0, 2] = p, z_cur, f_cur
        for q in range(4):
            counts[d, q] = ws[20][q]


@njit(**_JIT)
def trace(x, alpha, l0, ea, ga, ei, ecc, sc, trib, corner, neo, contact, prm, clamped,
          path, fpath, pl, pscale, ps, us, lams, counts, u0, du0, s0, u_end, du_end, s_end):
    """Follow each design d from its start state through its tracked offsets path[d] (monotone
    away from the start), f ramped in with z; fills ps (D, K) (NaN from where a row's
    continuation fails), us (D, K, N, 3) (or (D, 0, N, 3): u not kept), the contact force
    lams (D, K) and counts (D, 4): each row's Newton iterations, Newton solves, step halvings
    and the iterations spent in solves that failed (diagnostics for profiling).

    The start state of row d: u0[d] (N, 3), the secant predictor du0[d] (N, 3) and s0[d] =
    (p, z, f), the pressure, tracked offset and force it is in equilibrium at (all zero: the
    undeformed state at z0, f = 0). The end states: u_end, du_end (D, 2, N, 3) and s_end
    (D, 2, 3) after the last requested height reached (slot 0) and the one before it (slot 1);
    the start state where fewer were reached. The continuation from a height depends on that
    state alone, so a row resumed from the state after its height j through the heights after j
    gives what the row traced from rest through all of them gives, bit for bit (what
    `frame._locate_ends` resumes its refined paths from).

    The mesh (frame._Mesh, dimensionless): x (D, N, 2) node positions; alpha, l0, ea,
    ga, ei, ecc (D, E) element angle, length, stiffnesses and eccentricity; sc (D, 8)
    the scalars (TAU ... W_HOUSE); trib (D, N) housing tributary lengths; corner the
    corner node (-1: clamped strip); neo the neo-Hookean law; contact the pocket
    contact; prm the numerical constants (K_HOUSE ...); clamped the support.
    """
    nn = x.shape[1]
    _trace_rows(x, alpha, l0, ea, ga, ei, ecc, sc, trib, corner, neo, contact, prm, clamped,
                path, fpath, pl, pscale, ps, us, lams, counts, u0, du0, s0, u_end, du_end, s_end,
                workspace(nn, int(prm[RETRIES])), np.empty((nn, 3)), np.empty((nn, 3)))
