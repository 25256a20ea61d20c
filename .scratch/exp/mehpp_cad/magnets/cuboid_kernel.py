"""The compiled Akoun-Yonnet sum of `analytic_cuboid` (numba, cache=True): rows of points,
each row its own pair of cuboids.

The formula, its removable singularities and its rounding model are documented in
`analytic_cuboid`; this module is its only implementation. Inputs are scaled
(lengths / the row's largest side) and the prefactor J_s J_t / (4 pi mu0) is left
out. Point by point, so a point's result never depends on the rows or points it is
batched with.

What the kernel adds to the 64-term sum, all exact rearrangements of it:

- exactly coincident corner coordinates are one term with their signs summed
  (equal sides along an axis, A = a, give u = alpha twice with the same sign, so a
  pair of equal magnets needs 3 coordinates per axis, not 4);
- an axis along which the offset is exactly 0 pairs each coordinate d with -d
  (they carry the same sign) and sums phi(d) + phi(-d) in closed form. Along y
  (beta = 0): phi_y cancels over the pairs (F_y = 0) and, with L_v^+- = ln(r -+ v),
  phi_x + phi_x' = (v^2 - w^2) ln(r - u) + u v (L_v^+ - L_v^-) + 2 v w A + r u and
  phi_z + phi_z' = -2 u w ln(r - u) - v w (L_v^+ - L_v^-) + 2 u v A - 2 r w, where
  L_v^+ - L_v^- = ln((u^2 + w^2) / (r + v)^2) (no cancellation) and A the atan term
  (odd in v). Along x and y (alpha = beta = 0, coaxial): F_x cancels too and the
  four terms of +-u, +-v are phi_z^(4) = -2 u w Lam_u - 2 v w Lam_v + 4 u v A - 4 r w.
  One square root, one atan2 and two logs then stand for two (four) terms of the
  plain sum, which needs two logs and an atan2 per term.

error_model="numpy": no exception and no warning from a float operation (the guards
below keep every log argument positive and every atan2 finite).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_JIT = dict(cache=True, nogil=True, error_model="numpy")

#: |w| below this (in units of the largest side) counts as touching faces (analytic_cuboid)
TOUCH = 1e-13


@njit(**_JIT)
def _corners(offset, h_src, h_tgt, vals, wts):
    """The corner coordinates offset + (-1)^j A - (-1)^i a, (i, j) = (0,0), (0,1), (1,0),
    (1,1), with their signs (+, -, -, +); exact duplicates merged, zero weights dropped.
    Returns how many of vals / wts are set."""
    n = 0
    for c in range(4):
        if c == 0:
            x, s = offset + (h_tgt - h_src), 1.0
        elif c == 1:
            x, s = offset + (-h_tgt - h_src), -1.0
        elif c == 2:
            x, s = offset + (h_tgt + h_src), -1.0
        else:
            x, s = offset + (h_src - h_tgt), 1.0
        found = False
        for m in range(n):
            if vals[m] == x:
                wts[m] += s
                found = True
                break
        if not found:
            vals[n] = x
            wts[n] = s
            n += 1
    k = 0
    for m in range(n):
        if wts[m] != 0.0:
            vals[k] = vals[m]
            wts[k] = wts[m]
            k += 1
    return k


@njit(**_JIT)
def _pairs(h_src, h_tgt, vals, wts):
    """An axis with zero offset: the coordinates +-(A - a) (sign +) and +-(A + a) (sign -)
    as the two pairs |A - a|, A + a."""
    vals[0] = abs(h_tgt - h_src)
    wts[0] = 1.0
    vals[1] = h_tgt + h_src
    wts[1] = -1.0
    return 2


@njit(**_JIT)
def _log_r_minus(x, rest, r):
    """ln(r - x) with rest = r^2 - x^2 (the other two squares): ln(rest / (r + x)) for
    x > 0 (no cancellation), 0 where the argument vanishes (its coefficient does too)."""
    arg = rest / (r + x) if x > 0.0 else r - x
    return math.log(arg) if arg > 0.0 else 0.0


@njit(**_JIT)
def _log_ratio(d, rest, r):
    """ln((r - d) / (r + d)) = ln(rest / (r + d)^2) for d >= 0; 0 where rest = 0 (its
    coefficients vanish there) or d = 0."""
    if d == 0.0 or rest <= 0.0:
        return 0.0
    rd = r + d
    return math.log(rest / (rd * rd))


@njit(**_JIT)
def _side_sign(w, side):
    """sgn(w), with |w| <= TOUCH (touching faces) taken from the side the target is on."""
    if w > TOUCH:
        return 1.0
    if w < -TOUCH:
        return -1.0
    return side


@njit(**_JIT)
def _point(a, b, c, aa, bb, cc, al, be, ga, us, uw, vs, vw, ws, ww_, res):
    """The sum at one offset (al, be, ga) for half sides (a, b, c) source, (aa, bb, cc)
    target, into res[0:3]."""
    side = -1.0 if ga < 0.0 else 1.0
    nw = _corners(ga, c, cc, ws, ww_)
    fx = 0.0
    fy = 0.0
    fz = 0.0
    if be == 0.0 and al == 0.0:
        nu = _pairs(a, aa, us, uw)
        nv = _pairs(b, bb, vs, vw)
        for i in range(nu):
            u = us[i]
            uu = u * u
            for j in range(nv):
                v = vs[j]
                vv = v * v
                wij = uw[i] * vw[j]
                for k in range(nw):
                    w = ws[k]
                    w2 = w * w
                    r = math.sqrt(uu + vv + w2)
                    g = -4.0 * r * w - 2.0 * u * w * _log_ratio(u, vv + w2, r) \
                        - 2.0 * v * w * _log_ratio(v, uu + w2, r)
                    if u > 0.0 and v > 0.0:
                        g += 4.0 * u * v * _side_sign(w, side) * math.atan2(u * v, r * abs(w))
                    fz += wij * ww_[k] * g
    elif be == 0.0:
        nu = _corners(al, a, aa, us, uw)
        nv = _pairs(b, bb, vs, vw)
        for i in range(nu):
            u = us[i]
            uu = u * u
            for j in range(nv):
                d = vs[j]
                dd = d * d
                wij = uw[i] * vw[j]
                for k in range(nw):
                    w = ws[k]
                    w2 = w * w
                    r = math.sqrt(uu + dd + w2)
                    lu = _log_r_minus(u, dd + w2, r)
                    lam = _log_ratio(d, uu + w2, r)
                    at = 0.0
                    if d > 0.0:
                        at = _side_sign(w, side) * math.atan2(u * d, r * abs(w))
                    s = wij * ww_[k]
                    fx += s * ((dd - w2) * lu + u * d * lam + 2.0 * d * w * at + r * u)
                    fz += s * (-2.0 * u * w * lu - d * w * lam + 2.0 * u * d * at - 2.0 * r * w)
    else:
        nu = _corners(al, a, aa, us, uw)
        nv = _corners(be, b, bb, vs, vw)
        for i in range(nu):
            u = us[i]
            uu = u * u
            for j in range(nv):
                v = vs[j]
                vv = v * v
                uv = u * v
                wij = uw[i] * vw[j]
                for k in range(nw):
                    w = ws[k]
                    w2 = w * w
                    r = math.sqrt(uu + vv + w2)
                    lu = _log_r_minus(u, vv + w2, r)
                    lv = _log_r_minus(v, uu + w2, r)
                    at = _side_sign(w, side) * math.atan2(uv, r * abs(w))
                    s = wij * ww_[k]
                    fx += s * (0.5 * (vv - w2) * lu + uv * lv + v * w * at + 0.5 * r * u)
                    fy += s * (0.5 * (uu - w2) * lv + uv * lu + u * w * at + 0.5 * r * v)
                    fz += s * (-u * w * lu - v * w * lv + uv * at - r * w)
    res[0] = fx
    res[1] = fy
    res[2] = fz


@njit(**_JIT)
def akoun_rows(hs, ht, off, out):
    """The sum for rows of points: hs, ht (R, 3) scaled half sides of each row's source and
    target, off (R, P, 3) scaled offsets (target centre minus source centre); writes
    out (R, P, 3), the force on the target without the prefactor J_s J_t / (4 pi mu0)."""
    us, uw = np.empty(4), np.empty(4)
    vs, vw = np.empty(4), np.empty(4)
    ws, ww_ = np.empty(4), np.empty(4)
    res = np.empty(3)
    for q in range(off.shape[0]):
        a, b, c = hs[q, 0], hs[q, 1], hs[q, 2]
        aa, bb, cc = ht[q, 0], ht[q, 1], ht[q, 2]
        for p in range(off.shape[1]):
            _point(a, b, c, aa, bb, cc, off[q, p, 0], off[q, p, 1], off[q, p, 2],
                   us, uw, vs, vw, ws, ww_, res)
            out[q, p, 0] = res[0]
            out[q, p, 1] = res[1]
            out[q, p, 2] = res[2]
