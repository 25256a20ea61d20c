"""The dynamic tiers' compiled stepper: residual, analytic Jacobian and an L-stable SDIRK (numba).

Unknowns per stage u = [V_0..V_{n-1}, p_0..p_{n-1}, q_in, q_out] (SI): the
cells' lumen volumes, their fluid pressures and the two line flows. The
equations are those of `network` (its docstring derives them) written as an
index-1 DAE, so that a wall with viscous damping fits in:

    dV_i/dt = F_i - F_{i+1}                     (continuity; F the face flows)
    0 = p_c - p_i - P(z_i) - C_i + r_i dV_i/dt  (the wall: r_i = c_w / (A' dx_i))
    I dq/dt = (line pressure drop) - R phi(Re) q

phi(Re) >= 1 is the line's friction over its laminar (Hagen-Poiseuille) value:
a smooth maximum of the laminar and the Blasius friction factors
(`friction_factor_ratio`), because the dynamic tiers' line flows reach
Re ~ 1e4 (tens of mL/s in 4 mm tubing at a snap), where the laminar R
underestimates the drop several-fold. Re = (4 rho / (pi d mu)) |q|, the
factor per flow given by `Line.reynolds_per_flow` (0: laminar only).

With r_i = 0 the second line is `network.fluid_pressure` (the massless,
undamped wall); the pressure is then still an unknown (it costs n more rows
of a small dense solve, nothing else).

Integrator: the two-stage, stiffly accurate, L-stable SDIRK of Alexander
(SIAM J. Numer. Anal. 14:1006, 1977), gamma = 1 - 1/sqrt(2), second order,
with the first-order embedded solution b^ = (1, 0); its error estimate
gamma h (K2 - K1) is filtered through the stage matrix (Shampine's device for
stiff problems: Hairer & Wanner, Solving ODEs II, section IV.8), measured on
the volumes and the line flows. Newton on each stage with the analytic
Jacobian (banded in structure: a cell couples to two neighbours each side
through the bending term; solved densely here, the systems have at most a few
tens of unknowns at the tiers' resolutions). Steps end exactly on each
segment's end (the drive's switches). Volume: the new volumes and the line
totals Q_in, Q_out are formed from the same stages with the same weights, and
each stage's derivatives are K = (u - base) / (gamma h) of its solved value
(`_stage_rates`, no residual after the converged update), whose volume rows
sum to q_in - q_out after every Newton update (the sum is linear in u), so
sum V - Q_in + Q_out changes only by rounding, whatever Newton's residual.
Stage 1 is guessed from the last step's end rates, stage 2 from the rates
linear in time through the step's start and stage 1: together a third fewer
residual evaluations than f(u) after the last update and K1 held over the
step (baseline lumped tier; README).

error_model="numpy": a singular matrix or a wild iterate gives inf/NaN, caught
by the step test (the step is retried smaller), never a raised exception.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_JIT = dict(cache=True, nogil=True, error_model="numpy")
#: the small functions and the Newton drivers are inlined into their callers (numba IR): a call
#: between compiled functions passes the tuples of arrays and increfs and decrefs each array it
#: unpacks, which cost a quarter of a step (measured on the baseline's lumped tier: 12.3 -> 9.2 ms
#: CPU at rtol 1e-3, the same steps and results to the last digit). `_stage` itself stays a
#: call: inlining it too gained 15 % more but tripled the compile time.
_INLINE = dict(_JIT, inline="always")
#: the stepper itself runs without numba's reference counting (NRT): every array it touches is owned
#: by its caller (`integrate_cycle` allocates the scratch, `_workspace`), yet with NRT each inlined
#: call and each call of `_stage` or `lu_factor` increfs and decrefs its array arguments, atomic
#: operations that took 36 % of the kernel's samples (perf, baseline lumped tier at rtol 1e-3).
#: Without them: 14.3 -> 9.4 ms of CPU for the 3 cycles at rtol 1e-3, every step and result
#: bit-identical. Functions called from here are compiled with the caller's flags, so they must
#: not allocate (no temporaries: copies are written as loops).
_NOREF = dict(_JIT, _nrt=False)

#: the coupling matrix K's half-bandwidth: T_x D2 - D_x D2 D2 on the cell centres is pentadiagonal
#: (`network.PumpModel.coupling_matrix`; `integrate.kernel_arrays` checks it)
KMAT_BAND = 2
#: systems of at least this many unknowns are factored in the band ordering (`band_layout`); the
#: smaller ones densely, as before (the lumped tier and the 4 + 6 default keep their arithmetic)
BAND_MIN_UNKNOWNS = 32


GAMMA = 1.0 - 1.0 / math.sqrt(2.0)
#: sum over odd n >= 5 of 1/n^5 (as `duct._TAIL`)
_TAIL = 1.0045237627325392 - 1.0 - 1.0 / 243.0

# scalar parameters, array `prm`
(P_LOW, P_HIGH, PERIOD, RISE, R_IN, I_IN, R_OUT, I_OUT, PRES_IN, PRES_OUT, UPW, QW, MU, LEAK,
 RTOL, ATOL_V, ATOL_Q, ATOL_P, HMAX, NEWTON_TOL, RE_IN, RE_OUT) = range(22)
N_PRM = 22
#: Blasius over laminar friction factor per Re^(3/4): 0.316 / 64
_BLASIUS = 0.316 / 64.0


#: |x| beyond which tanh(x) rounds to +-1 in double precision (1 - tanh(x) ~ 2 exp(-2x) < 2^-53)
_TANH_ONE = 19.1
_DUCT_C = 192.0 / math.pi**5


@njit(**_INLINE)
def _tanh(x):
    """tanh(x) = (1 - e) / (1 + e), e = exp(-2|x|), with the sign of x (through expm1 for small |x|,
    so to ~1 ulp everywhere), and +-1 where tanh rounds to it. libm's tanh cost ~32 ns a call, half of
    a fine chain's residual (80 cells: 14.6 -> 7.4 us a residual with this and `_bracket`'s
    tanh(3x) from tanh(x), in-process)."""
    if x > _TANH_ONE:
        return 1.0
    if x < -_TANH_ONE:
        return -1.0
    ax = abs(x)
    if ax > 0.5:                        # no cancellation in 1 - e: exp is cheaper than expm1
        e = math.exp(-2.0 * ax)
        t = (1.0 - e) / (1.0 + e)
    else:
        em = math.expm1(-2.0 * ax)
        t = -em / (2.0 + em)
    return t if x >= 0.0 else -t


@njit(**_INLINE)
def friction_factor_ratio(re):
    """(phi, phi + Re dphi/dRe): the line's friction over its laminar value at Reynolds number re.

    phi = (1 + (f_Blasius / f_laminar)^4)^(1/4), a smooth maximum of the laminar
    64/Re and Blasius' 0.316 Re^(-1/4) (smooth tubes, Re 4e3-1e5; Blasius 1913).
    """
    a4 = _BLASIUS**4
    s = 1.0 + a4 * re * re * re
    phi = math.sqrt(math.sqrt(s))          # s^(1/4) without pow
    return phi, phi + re * 0.75 * a4 * re * re / (phi * phi * phi)


# counters returned in `stats`
ST_STEPS, ST_REJECTS, ST_NEWTON_FAIL, ST_NEWTON_ITERS, ST_STATUS, ST_REFRESH = range(6)
N_STATS = 6


@njit(**_INLINE)
def drive_pressure(prm, t):
    """The trapezoid drive p_c(t) (Pa), as `Drive.pressure`."""
    T, r, lo, hi = prm[PERIOD], prm[RISE], prm[P_LOW], prm[P_HIGH]
    # t mod T by floor, not %: numba's % (Python's sign rule, a helper call) was 3 % of the lumped
    # tier's CPU; a rounding at a period's end moves tau by an ulp where p_c is continuous
    tau = t - T * math.floor(t / T)
    if tau < 0.5 * T:
        return lo + (hi - lo) * min(tau / r, 1.0)
    return hi - (hi - lo) * min((tau - 0.5 * T) / r, 1.0)


@njit(**_INLINE)
def _cubic_table(lx, lc, ln, k, zc, guess):
    """(value, slope, knot interval) of table k's piecewise cubic (PCHIP coefficients, the
    scipy layout) at zc inside its knots. guess: an interval to try first (-1 none): where it
    holds zc it is the one the bisection would find (the knots increase strictly), so the
    result is the same, without the search's mispredicted branches."""
    m = ln[k]
    if (0 <= guess < m - 1 and (guess == 0 or lx[k, guess] <= zc)
            and (guess == m - 2 or zc < lx[k, guess + 1])):
        lo = guess
    else:
        lo, hi = 0, m - 1
        while hi - lo > 1:              # the knot interval holding zc
            mid = (lo + hi) // 2
            if lx[k, mid] <= zc:
                lo = mid
            else:
                hi = mid
    d = zc - lx[k, lo]
    c0, c1, c2, c3 = lc[k, 0, lo], lc[k, 1, lo], lc[k, 2, lo], lc[k, 3, lo]
    return ((c0 * d + c1) * d + c2) * d + c3, (3.0 * c0 * d + 2.0 * c1) * d + c2, lo


@njit(**_INLINE)
def wall_law(lx, lc, ln, lzin, lzout, lkc, k, z, guess=-1):
    """(P, dP/dz, knot interval) of law k at z: the PCHIP table inside [z_in, z_out], penalty
    contacts outside. guess: an interval to try first (the cell's last; -1 none)."""
    zc = min(max(z, lzin[k]), lzout[k])
    p, dp, lo = _cubic_table(lx, lc, ln, k, zc, guess)
    if z < lzin[k]:
        return p + lkc[k] * (lzin[k] - z), -lkc[k], lo
    if z > lzout[k]:
        return p - lkc[k] * (z - lzout[k]), -lkc[k], lo
    return p, dp, lo


@njit(**_INLINE)
def _bracket(a):
    """(S, dS/da) of the duct formula's aspect-ratio bracket (as `duct.duct_shape_factor`)."""
    a = min(max(a, 1e-12), 1.0)
    t1 = _tanh(math.pi / (2.0 * a))
    t3 = t1 * (3.0 + t1 * t1) / (1.0 + 3.0 * t1 * t1)     # tanh(3x) from t1 = tanh(x)
    s = t1 + t3 / 243.0 + _TAIL
    ds = (-(math.pi / (2.0 * a * a)) * (1.0 - t1 * t1)
          - (3.0 * math.pi / (2.0 * a * a)) * (1.0 - t3 * t3) / 243.0)
    c = _DUCT_C
    return 1.0 - c * a * s, -c * (s + a * ds)


@njit(**_INLINE)
def duct_conductance(b, zin, rate, mu, leak, z):
    """(G, dG/dz) of a cell (m^4/(Pa s)): the duct of gap H = rate (z - z_in) plus the leak
    (rate = dA/dz / b, `wall.SectionLaw.gap_rate`)."""
    h = rate * (z - zin)
    if h <= 0.0:
        return leak, 0.0
    if h <= b:
        s, ds = _bracket(h / b)
        h3 = h * h * h
        g = b * h3 / (12.0 * mu) * s
        dg = b / (12.0 * mu) * (3.0 * h * h * s + h3 * ds / b)
    else:
        s, ds = _bracket(b / h)
        b3 = b * b * b
        g = h * b3 / (12.0 * mu) * s
        dg = b3 / (12.0 * mu) * (s - ds * b / h)
    return g + leak, dg * rate


@njit(**_INLINE)
def conductance(gx, gc, gn, lb, lzin, lgr, k, mu, leak, z):
    """(G, dG/dz) of a cell of law k (`wall.SectionLaw.conductance`): its table's exp(PCHIP of
    log G mu) / mu, held at the table's ends, where it has one (gn[k] > 0); else the duct's."""
    m = gn[k]
    if m == 0:
        return duct_conductance(lb[k], lzin[k], lgr[k], mu, leak, z)
    lo_z, hi_z = gx[k, 0], gx[k, m - 1]
    zc = min(max(z, lo_z), hi_z)
    lg, dlg, _ = _cubic_table(gx, gc, gn, k, zc, -1)
    g = math.exp(lg) / mu
    return g, (g * dlg if lo_z < z < hi_z else 0.0)


@njit(**_INLINE)
def _zero_pattern(jac, n):
    """Zero the entries a stage matrix of n cells can hold (the rest is never written)."""
    for i in range(n):
        for col in range(max(0, i - KMAT_BAND), min(n, i + KMAT_BAND + 1)):
            jac[i, col] = 0.0
            jac[n + i, col] = 0.0
        for col in range(n + max(0, i - 1), n + min(n, i + 2)):
            jac[i, col] = 0.0
            jac[n + i, col] = 0.0
        for col in range(2 * n, 2 * n + 2):
            jac[i, col] = 0.0
            jac[n + i, col] = 0.0
    for row in range(2 * n, 2 * n + 2):
        for col in range(2 * n + 2):
            jac[row, col] = 0.0


@njit(**_INLINE)
def _scaled_continuity_row(jac, dst, i, f, n):
    """jac[dst, c] = f jac[i, c] over the columns cell i's continuity row can hold (V and p of
    cells i - 1..i + 1, the two line flows); the other columns are zero in both rows."""
    for col in range(max(0, i - 1), min(n, i + 2)):
        jac[dst, col] = f * jac[i, col]
    for col in range(n + max(0, i - 1), n + min(n, i + 2)):
        jac[dst, col] = f * jac[i, col]
    jac[dst, 2 * n] = f * jac[i, 2 * n]
    jac[dst, 2 * n + 1] = f * jac[i, 2 * n + 1]


@njit(**_JIT)
def stage_system(cell, laws, kmat, prm, t, hg, u, base, res, jac, kv, kq, wk):
    """Residual res and Jacobian jac of one stage u = base + hg K(u) (with the wall rows).

    For 2n + 2 >= BAND_MIN_UNKNOWNS only the entries the stage matrix can hold are written
    (O(n), not O(n^2)): jac must be zero elsewhere (allocate it with np.zeros).

    cell = (dx, ap, z0, bh2, law_of, rw, mid); laws = (lx, lc, ln, lzin, lzout, lkc, lb, lgr, gx, gc, gn);
    kmat: the coupling matrix K (Pa/m per m of deflection). kv (n,), kq (2,): the stage
    derivatives dV/dt and dq/dt at u, written here; wk (6, n): scratch, or (7, n) with each cell's
    last knot interval in its last row (the table search's guess; `_knot_rows`).
    """
    _stage(cell, laws, kmat, prm, t, hg, u, base, res, jac, kv, kq, wk, True)


@njit(**_NOREF)
def _stage(cell, laws, kmat, prm, t, hg, u, base, res, jac, kv, kq, wk, jac_too):
    """`stage_system`; jac is left untouched unless jac_too (the simplified Newton's residuals)."""
    dx, ap, z0, bh2, law_of, rw, mid = cell
    lx, lc, ln, lzin, lzout, lkc, lb, lgr, gx, gc, gn = laws
    n = dx.size
    nu = 2 * n + 2
    iqi, iqo = 2 * n, 2 * n + 1
    mu, leak, upw, qw = prm[MU], prm[LEAK], prm[UPW], prm[QW]
    pc = drive_pressure(prm, t)
    z, dzdv, g, dg, pw, dpw = wk[0], wk[1], wk[2], wk[3], wk[4], wk[5]
    # wk[6], where the caller gave the row (`_workspace`): each cell's last knot interval, the
    # table search's first guess (a float holding an integer; -1 none)
    hunt = wk.shape[0] > 6
    knot = wk[6] if hunt else wk[5]
    for i in range(n):
        dzdv[i] = 1.0 / (ap[i] * dx[i])
        z[i] = z0[i] - (bh2[i] - u[i] / dx[i]) / ap[i]
        k = law_of[i]
        pw[i], dpw[i], lo = wall_law(lx, lc, ln, lzin, lzout, lkc, k, z[i], int(knot[i]) if hunt else -1)
        if hunt:
            knot[i] = lo
        g[i], dg[i] = conductance(gx, gc, gn, lb, lzin, lgr, k, mu, leak, z[i])
    if jac_too:
        if nu < BAND_MIN_UNKNOWNS:
            jac[:, :] = 0.0
        else:
            _zero_pattern(jac, n)
    # dkv: rows of d(dV_i/dt)/du, kept in jac's V rows first (scaled below)
    for i in range(n):
        kv[i] = 0.0
    qin, qout = u[iqi], u[iqo]
    kv[0] += qin
    if jac_too:
        jac[0, iqi] += 1.0
    kv[n - 1] -= qout
    if jac_too:
        jac[n - 1, iqo] -= 1.0
    for j in range(n - 1):
        dp = u[n + j] - u[n + j + 1]
        th = _tanh(dp / upw)
        w = 0.5 * (1.0 + th)
        gf = w * g[j] + (1.0 - w) * g[j + 1]
        f = dp * gf / mid[j]
        dfdp = (gf + dp * 0.5 * (1.0 - th * th) / upw * (g[j] - g[j + 1])) / mid[j]
        dfv0 = dp * w * dg[j] * dzdv[j] / mid[j]
        dfv1 = dp * (1.0 - w) * dg[j + 1] * dzdv[j + 1] / mid[j]
        kv[j] -= f
        kv[j + 1] += f
        # the face flow leaves cell j and enters cell j + 1
        if jac_too:
            jac[j, n + j] -= dfdp
            jac[j, n + j + 1] += dfdp
            jac[j, j] -= dfv0
            jac[j, j + 1] -= dfv1
            jac[j + 1, n + j] += dfdp
            jac[j + 1, n + j + 1] -= dfdp
            jac[j + 1, j] += dfv0
            jac[j + 1, j + 1] += dfv1
    # wall rows: 0 = pc - p_i - P(z_i) - C_i + rw_i dV_i/dt (a damper resists the wall's speed:
    # an inflow, dz/dt > 0, needs a higher fluid pressure)
    for i in range(n):
        lo, hi = max(0, i - KMAT_BAND), min(n, i + KMAT_BAND + 1)
        c = 0.0
        for k2 in range(lo, hi):
            c += kmat[i, k2] * (z[k2] - z0[k2])
        res[n + i] = pc - u[n + i] - pw[i] - c + rw[i] * kv[i]
        if jac_too:
            _scaled_continuity_row(jac, n + i, i, rw[i], n)
            jac[n + i, n + i] -= 1.0
            jac[n + i, i] -= dpw[i] * dzdv[i]
            for k2 in range(lo, hi):
                jac[n + i, k2] -= kmat[i, k2] * dzdv[k2]
    # lines; a flow leaving an end cell crosses its half length (smoothed over qw)
    th = _tanh(qin / qw)
    s = 0.5 * (1.0 - th)
    half = 0.5 * dx[0] / g[0]
    phi, dphi = friction_factor_ratio(prm[RE_IN] * abs(qin))
    r_in = prm[R_IN] * phi + s * half
    kq[0] = (prm[PRES_IN] - u[n] - r_in * qin) / prm[I_IN]
    dkq_dq = -(prm[R_IN] * dphi + s * half + qin * (-0.5 * (1.0 - th * th) / qw) * half) / prm[I_IN]
    dkq_dv = -qin * s * (-0.5 * dx[0] * dg[0] / (g[0] * g[0])) * dzdv[0] / prm[I_IN]
    dkq_dp = -1.0 / prm[I_IN]
    res[iqi] = qin - base[iqi] - hg * kq[0]
    if jac_too:
        jac[iqi, iqi] = 1.0 - hg * dkq_dq
        jac[iqi, 0] = -hg * dkq_dv
        jac[iqi, n] = -hg * dkq_dp
    th = _tanh(qout / qw)
    s = 0.5 * (1.0 + th)
    half = 0.5 * dx[n - 1] / g[n - 1]
    phi, dphi = friction_factor_ratio(prm[RE_OUT] * abs(qout))
    r_out = prm[R_OUT] * phi + s * half
    kq[1] = (u[2 * n - 1] - prm[PRES_OUT] - r_out * qout) / prm[I_OUT]
    dkq_dq = -(prm[R_OUT] * dphi + s * half + qout * (0.5 * (1.0 - th * th) / qw) * half) / prm[I_OUT]
    dkq_dv = -qout * s * (-0.5 * dx[n - 1] * dg[n - 1] / (g[n - 1] * g[n - 1])) * dzdv[n - 1] / prm[I_OUT]
    res[iqo] = qout - base[iqo] - hg * kq[1]
    if jac_too:
        jac[iqo, iqo] = 1.0 - hg * dkq_dq
        jac[iqo, n - 1] = -hg * dkq_dv
        jac[iqo, 2 * n - 1] = -hg / prm[I_OUT]
    # volume rows: V - base - hg dV/dt
    for i in range(n):
        res[i] = u[i] - base[i] - hg * kv[i]
        if jac_too:
            _scaled_continuity_row(jac, i, i, -hg, n)
            jac[i, i] += 1.0


@njit(**_JIT)
def band_layout(n, piv):
    """Write the band ordering of the 2n + 2 stage unknowns into piv[nu:] (piv: (2 nu + 2,) int64).

    Interleaved [q_in, V_0, p_0, V_1, p_1, ..., q_out]: a cell's rows then couple only to cells
    within KMAT_BAND, so the stage matrix is banded with kl = 2 KMAT_BAND + 1 sub- and
    ku = max(3, 2 KMAT_BAND - 1) superdiagonals (the wall row of cell i reaches V_{i-2}..V_{i+2},
    the continuity row p_{i-1}..p_{i+1}). piv[nu + r] is the natural index of ordered unknown r;
    piv[2 nu], piv[2 nu + 1] = kl, ku.
    """
    nu = 2 * n + 2
    piv[nu] = 2 * n
    for i in range(n):
        piv[nu + 1 + 2 * i] = i
        piv[nu + 2 + 2 * i] = n + i
    piv[nu + 2 * n + 1] = 2 * n + 1
    piv[2 * nu] = min(nu - 1, 2 * KMAT_BAND + 1)
    piv[2 * nu + 1] = min(nu - 1, max(3, 2 * KMAT_BAND - 1))


@njit(**_JIT)
def lu_factor(a, lu, piv):
    """LU of a with partial pivoting into lu (row swaps in piv); False for a singular or non-finite pivot.

    Written out because the systems are small (2n + 2 unknowns): LAPACK's call overhead
    would dominate. piv of size m: dense. piv of size 2m + 2 carrying a `band_layout`: the
    rows and columns are taken in that ordering and eliminated within the band (LAPACK gbtrf's
    scheme: pivoting widens U to kl + ku superdiagonals), O(m kl (kl + ku)) instead of O(m^3);
    lu, (m + 1, m), then holds the ordered factors in its first m rows, valid within the band
    only; its last row is `lu_solve`'s scratch.
    """
    m = a.shape[0]
    if piv.size == m:
        return _lu_factor_dense(a, lu, piv)
    kl, ku = piv[2 * m], piv[2 * m + 1]
    wu = min(m - 1, kl + ku)
    for i in range(m):
        ri = piv[m + i]
        for j in range(max(0, i - kl), min(m, i + wu + 1)):
            lu[i, j] = a[ri, piv[m + j]]
    for k in range(m):
        last = min(m - 1, k + kl)
        p, big = k, abs(lu[k, k])
        for i in range(k + 1, last + 1):
            if abs(lu[i, k]) > big:
                p, big = i, abs(lu[i, k])
        if not (big > 0.0) or not math.isfinite(big):
            return False
        piv[k] = p
        right = min(m - 1, k + wu)
        if p != k:
            for j in range(k, right + 1):
                lu[k, j], lu[p, j] = lu[p, j], lu[k, j]
        inv = 1.0 / lu[k, k]
        for i in range(k + 1, last + 1):
            f = lu[i, k] * inv
            lu[i, k] = f
            if f != 0.0:
                for j in range(k + 1, right + 1):
                    lu[i, j] -= f * lu[k, j]
    return True


@njit(**_INLINE)
def _lu_factor_dense(a, lu, piv):
    m = a.shape[0]
    for i in range(m):          # a copy without a temporary (the stepper runs without NRT)
        for j in range(m):
            lu[i, j] = a[i, j]
    for k in range(m):
        p, big = k, abs(lu[k, k])
        for i in range(k + 1, m):
            if abs(lu[i, k]) > big:
                p, big = i, abs(lu[i, k])
        if not (big > 0.0) or not math.isfinite(big):
            return False
        piv[k] = p
        if p != k:
            for j in range(m):
                lu[k, j], lu[p, j] = lu[p, j], lu[k, j]
        inv = 1.0 / lu[k, k]
        for i in range(k + 1, m):
            f = lu[i, k] * inv
            lu[i, k] = f
            if f != 0.0:
                for j in range(k + 1, m):
                    lu[i, j] -= f * lu[k, j]
    return True


@njit(**_INLINE)
def lu_solve(lu, piv, b):
    """Solve a x = b in place of b with `lu_factor`'s lu, piv (dense or banded, as factored)."""
    m = b.size
    if piv.size != m:
        _lu_solve_band(lu, piv, b)
        return
    for k in range(m):          # the row swaps first: lu's multipliers were swapped with their rows
        p = piv[k]
        if p != k:
            b[k], b[p] = b[p], b[k]
    for k in range(m):
        for i in range(k + 1, m):
            b[i] -= lu[i, k] * b[k]
    for k in range(m - 1, -1, -1):
        acc = b[k]
        for j in range(k + 1, m):
            acc -= lu[k, j] * b[j]
        b[k] = acc / lu[k, k]


@njit(**_JIT)
def _lu_solve_band(lu, piv, b):
    """`lu_solve` for banded factors: order b, eliminate (swaps interleaved, multipliers not
    swapped, as gbtrs), back-substitute within kl + ku, restore the natural order. lu's row m
    (banded factors are kept in an (m + 1, m) array) is the scratch vector."""
    m = b.size
    kl, ku = piv[2 * m], piv[2 * m + 1]
    wu = min(m - 1, kl + ku)
    x = lu[m]                   # the scratch row (no allocation per solve)
    for r in range(m):
        x[r] = b[piv[m + r]]
    for k in range(m):
        p = piv[k]
        if p != k:
            x[k], x[p] = x[p], x[k]
        xk = x[k]
        for i in range(k + 1, min(m, k + kl + 1)):
            x[i] -= lu[i, k] * xk
    for k in range(m - 1, -1, -1):
        acc = x[k]
        for j in range(k + 1, min(m, k + wu + 1)):
            acc -= lu[k, j] * x[j]
        x[k] = acc / lu[k, k]
    for r in range(m):
        b[piv[m + r]] = x[r]


@njit(**_JIT)
def solve_dense(a, b, lu, piv):
    """Solve a x = b in place of b (lu, piv: the factors, kept); False for a singular matrix."""
    if not lu_factor(a, lu, piv):
        return False
    lu_solve(lu, piv, b)
    return True


@njit(**_INLINE)
def _scaled_max(v, wt):
    out = 0.0
    for i in range(v.size):
        out = max(out, abs(v[i]) * wt[i])
    return out if math.isfinite(out) else np.inf


@njit(**_JIT)
def _newton(cell, laws, kmat, prm, t, hg, u, base, res, jac, kv, kq, wt, stats, wk, lu, piv, du, ut):
    """Solve one stage in place from the guess u; True when the scaled update is below NEWTON_TOL.

    Full Newton (the Jacobian at every iterate), the fallback of `_simplified_newton`. A
    backtracking line search on the scaled residual keeps Newton from overshooting where the
    upwind blend turns sharply (a damped wall makes the pressures enter the flows nonlinearly);
    on return res, kv, kq are those of the final u, and lu, piv the factors of the last
    iterate's matrix.
    """
    nu = u.size
    stage_system(cell, laws, kmat, prm, t, hg, u, base, res, jac, kv, kq, wk)
    rn = _scaled_max(res, wt)
    for it in range(12):
        for i in range(nu):
            du[i] = -res[i]
        if not solve_dense(jac, du, lu, piv):
            return False
        step = _scaled_max(du, wt)
        if not math.isfinite(step):
            return False
        lam = 1.0
        for ls in range(12):
            for i in range(nu):
                ut[i] = u[i] + lam * du[i]
            stage_system(cell, laws, kmat, prm, t, hg, ut, base, res, jac, kv, kq, wk)
            rt = _scaled_max(res, wt)
            stats[ST_NEWTON_ITERS] += 1
            if rt <= (1.0 - 1e-4 * lam) * rn or lam * step <= prm[NEWTON_TOL]:
                break
            lam *= 0.5
        for i in range(nu):
            u[i] = ut[i]
        rn = rt
        if lam * step <= prm[NEWTON_TOL]:
            return True
    return False


@njit(**_INLINE)
def _simplified_newton(cell, laws, kmat, prm, t, hg, u, base, res, jac, kv, kq, wt, stats, wk, lu, piv, du,
                       evaluated):
    """Solve one stage in place from the guess u with the step's factored matrix lu, piv
    (both stages of a step share it: the same hg); residuals only, no Jacobian. True when
    the scaled update is below NEWTON_TOL; False when it does not contract
    within 12 iterations (rate > 0.9), u then spoilt. evaluated: res is that of u already.
    On return kv, kq are the stage derivatives (u - base) / hg of the final u (`_stage_rates`);
    res is that of the iterate before the last update.
    """
    nu = u.size
    if not evaluated:
        _stage(cell, laws, kmat, prm, t, hg, u, base, res, jac, kv, kq, wk, False)
    prev = np.inf
    for it in range(12):
        for i in range(nu):
            du[i] = -res[i]
        lu_solve(lu, piv, du)
        step = _scaled_max(du, wt)
        if not math.isfinite(step) or step > 0.9 * prev:
            return False
        for i in range(nu):
            u[i] += du[i]
        stats[ST_NEWTON_ITERS] += 1
        if step <= prm[NEWTON_TOL]:
            _stage_rates(u, base, hg, kv, kq)
            return True
        _stage(cell, laws, kmat, prm, t, hg, u, base, res, jac, kv, kq, wk, False)
        prev = step
    return False


@njit(**_INLINE)
def _stage_rates(u, base, hg, kv, kq):
    """The stage derivatives K = (u - base) / hg of a solved stage u = base + hg K (volumes, line flows).

    Hairer & Wanner (Solving ODEs II, IV.8) take K so rather than as f(u): no residual evaluation
    after the converged update, and f would amplify Newton's remaining error by the stiffness.
    The volume budget still holds to rounding: the continuity rows' sum, sum V - sum base -
    hg (q_in - q_out), is linear in u with its exact gradient in the iteration matrix, so each
    Newton update zeroes it, and sum K_V = q_in - q_out whatever the iterate's remaining error.
    """
    n = kv.size
    for i in range(n):
        kv[i] = (u[i] - base[i]) / hg
    kq[0] = (u[2 * n] - base[2 * n]) / hg
    kq[1] = (u[2 * n + 1] - base[2 * n + 1]) / hg


@njit(**_INLINE)
def _solve_stage(cell, laws, kmat, prm, t, hg, u, base, res, jac, kv, kq, wt, stats, wk, lu, piv, du, ut, ug,
                 evaluated):
    """A stage by `_simplified_newton`, falling back to full Newton from the same guess."""
    for i in range(u.size):
        ug[i] = u[i]
    if _simplified_newton(cell, laws, kmat, prm, t, hg, u, base, res, jac, kv, kq, wt, stats, wk, lu, piv, du,
                          evaluated):
        return True
    stats[ST_REFRESH] += 1
    for i in range(u.size):
        u[i] = ug[i]
    return _newton(cell, laws, kmat, prm, t, hg, u, base, res, jac, kv, kq, wt, stats, wk, lu, piv, du, ut)


@njit(**_JIT)
def _knot_rows(n):
    """`_stage`'s scratch wk: six rows, and a seventh of knot-interval guesses (none yet)."""
    wk = np.empty((7, n))
    wk[6, :] = -1.0
    return wk


@njit(**_JIT)
def _workspace(n):
    """The stepper's scratch arrays for n cells (`integrate_span`'s ws)."""
    nu = 2 * n + 2
    if nu >= BAND_MIN_UNKNOWNS:
        piv = np.empty(2 * nu + 2, np.int64)
        band_layout(n, piv)
    else:
        piv = np.empty(nu, np.int64)
    # jac: zero outside the stage pattern for good (`stage_system`); lu: banded factors keep the
    # solve's scratch vector in the last row
    return (np.empty(nu), np.empty(nu), np.zeros(nu), np.empty(nu), np.zeros((nu, nu)), np.empty(n),
            np.empty(2), np.empty(n), np.empty(2), np.empty(nu), _knot_rows(n), np.empty((nu + 1, nu)),
            np.empty(nu), np.empty(nu), np.empty(nu), piv, np.empty(nu), np.zeros(nu))


@njit(**_NOREF)
def integrate_span(cell, laws, kmat, prm, t0, t1, y, p, h, stats, rec_t, rec_y, rec_p, rec_n, ws):
    """Advance y (n + 8: V, q_in, q_out, Q_in, Q_out, Qf_in, Qf_out, W_pn, W_hy) and the
    pressures p (n,) from t0 to exactly t1 by SDIRK steps. h: the first step to try. ws: the scratch
    arrays of `_workspace`. Accepted
    steps are appended to the records from index rec_n (while there is room). Returns
    (the next step to try, the new record count); stats[ST_STATUS] = 1 on failure."""
    n = p.size
    gam = GAMMA
    u1, u2, base, res, jac, k1v, k1q, k2v, k2q, wt, wk, lu, du, ut, ug, piv, e, rate = ws
    base[:] = 0.0
    rate[:] = 0.0            # d(V, p, q)/dt at the last accepted step's end: stage 1's predictor
    have_rate = False
    for i in range(n):
        wt[i] = 1.0 / prm[ATOL_V]
        wt[n + i] = 1.0 / prm[ATOL_P]
    wt[2 * n] = 1.0 / prm[ATOL_Q]
    wt[2 * n + 1] = 1.0 / prm[ATOL_Q]
    t = t0
    span = t1 - t0
    while t1 - t > 1e-13 * span:
        h = min(h, prm[HMAX])
        last = False
        if t + h >= t1 - 1e-9 * h:
            h = t1 - t
            last = True
        # stage 1 from y, guessed by the last step's end rates
        gh = gam * h
        for i in range(n):
            u1[i] = y[i] + gh * rate[i]
            u1[n + i] = p[i] + gh * rate[n + i]
            base[i] = y[i]
        u1[2 * n], u1[2 * n + 1] = y[n] + gh * rate[2 * n], y[n + 1] + gh * rate[2 * n + 1]
        base[2 * n], base[2 * n + 1] = y[n], y[n + 1]
        # the step's iteration matrix I - gamma h J, J at the step's start (both stages, the
        # error filter): one Jacobian and one factorisation per step attempt
        _stage(cell, laws, kmat, prm, t + gam * h, gam * h, u1, base, res, jac, k1v, k1q, wk, True)
        ok = lu_factor(jac, lu, piv)
        if ok:
            ok = _solve_stage(cell, laws, kmat, prm, t + gam * h, gam * h, u1, base, res, jac, k1v, k1q, wt,
                              stats, wk, lu, piv, du, ut, ug, True)
        if ok:
            # stage 2's guess: the rates linear in time through the step's start (the last step's
            # end rates, once there is one) and stage 1, the pressures linear through p and stage 1
            w0 = 1.0 - 0.5 / gam if have_rate else 0.0
            w1 = 0.5 / gam if have_rate else 1.0
            wp = 1.0 / gam if have_rate else 1.0
            for i in range(n):
                base[i] = y[i] + h * (1.0 - gam) * k1v[i]
                u2[i] = y[i] + h * (w0 * rate[i] + w1 * k1v[i])
                u2[n + i] = p[i] + wp * (u1[n + i] - p[i]) if have_rate else u1[n + i]
            base[2 * n] = y[n] + h * (1.0 - gam) * k1q[0]
            base[2 * n + 1] = y[n + 1] + h * (1.0 - gam) * k1q[1]
            u2[2 * n] = y[n] + h * (w0 * rate[2 * n] + w1 * k1q[0])
            u2[2 * n + 1] = y[n + 1] + h * (w0 * rate[2 * n + 1] + w1 * k1q[1])
            ok = _solve_stage(cell, laws, kmat, prm, t + h, gam * h, u2, base, res, jac, k2v, k2q, wt, stats,
                              wk, lu, piv, du, ut, ug, False)
        if not ok:
            stats[ST_NEWTON_FAIL] += 1
            h *= 0.25
            if h < 1e-14 * prm[PERIOD]:
                stats[ST_STATUS] = 1
                return h, rec_n
            continue
        # embedded estimate gamma h (K2 - K1), filtered by the step's iteration matrix
        e[:] = 0.0
        for i in range(n):
            e[i] = gam * h * (k2v[i] - k1v[i])
        e[2 * n] = gam * h * (k2q[0] - k1q[0])
        e[2 * n + 1] = gam * h * (k2q[1] - k1q[1])
        lu_solve(lu, piv, e)
        ef = e
        err = 0.0
        for i in range(n):
            err = max(err, abs(ef[i]) / prm[ATOL_V])
        for i in range(2):
            err = max(err, abs(ef[2 * n + i]) / (prm[ATOL_Q] + prm[RTOL] * abs(u2[2 * n + i])))
        if not math.isfinite(err):
            err = 1e10
        fac = 0.9 / math.sqrt(max(err, 1e-10))
        if err > 1.0:
            stats[ST_REJECTS] += 1
            h *= max(0.2, fac)
            if h < 1e-14 * prm[PERIOD]:
                stats[ST_STATUS] = 1
                return h, rec_n
            continue
        # accept: volumes and line totals from the same stage flows and weights
        b1, b2 = h * (1.0 - gam), h * gam
        dvsum1, dvsum2 = 0.0, 0.0
        for i in range(n):
            y[i] += b1 * k1v[i] + b2 * k2v[i]
            dvsum1 += k1v[i]
            dvsum2 += k2v[i]
            rate[i] = k2v[i]
            rate[n + i] = (u2[n + i] - p[i]) / h
            p[i] = u2[n + i]
        rate[2 * n], rate[2 * n + 1] = k2q[0], k2q[1]
        have_rate = True
        q1i, q1o, q2i, q2o = u1[2 * n], u1[2 * n + 1], u2[2 * n], u2[2 * n + 1]
        y[n] += b1 * k1q[0] + b2 * k2q[0]
        y[n + 1] += b1 * k1q[1] + b2 * k2q[1]
        y[n + 2] += b1 * q1i + b2 * q2i
        y[n + 3] += b1 * q1o + b2 * q2o
        y[n + 4] += b1 * max(q1i, 0.0) + b2 * max(q2i, 0.0)
        y[n + 5] += b1 * max(q1o, 0.0) + b2 * max(q2o, 0.0)
        y[n + 6] += -(b1 * drive_pressure(prm, t + gam * h) * dvsum1 + b2 * drive_pressure(prm, t + h) * dvsum2)
        y[n + 7] += (b1 * (prm[PRES_OUT] * q1o - prm[PRES_IN] * q1i)
                     + b2 * (prm[PRES_OUT] * q2o - prm[PRES_IN] * q2i))
        t = t1 if last else t + h
        stats[ST_STEPS] += 1
        if rec_n < rec_t.size:
            rec_t[rec_n] = t
            for i in range(y.size):
                rec_y[i, rec_n] = y[i]
            for i in range(n):
                rec_p[i, rec_n] = p[i]
            rec_n += 1
        h *= min(4.0, fac)
    return h, rec_n


@njit(**_JIT)
def integrate_cycle(cell, laws, kmat, prm, corners, t0, y, p, h, stats, rec_t, rec_y, rec_p, rec_n):
    """One drive period from t0 (a period start): each segment between corners on its own."""
    ws = _workspace(p.size)
    for s in range(corners.size - 1):
        h, rec_n = integrate_span(cell, laws, kmat, prm, t0 + corners[s], t0 + corners[s + 1], y, p, h,
                                  stats, rec_t, rec_y, rec_p, rec_n, ws)
        if stats[ST_STATUS] != 0:
            break
    return h, rec_n
