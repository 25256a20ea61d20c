"""The vectorised loops' compiled kernel (numba, cache=True): one curve row at a time.

The algorithm is documented in `loops.py` (monotone pieces between the zeros
of dp/dz, the two legs of the major loop, landing points by safeguarded
Newton); this module is its only implementation. `loops.power_law_loops` and
`loops.sampled_loops` validate, call `cycle_rows` and classify; `model.extrema`
is `extrema_rows`. Row by row, so a row's result never
depends on the rows it is batched with (a sweep's chunk or a single screen).

Why compiled: one screen is a batch of one, and the array version of the
same steps paid ~1,500 small numpy calls per design (~10 ms); here a row
costs microseconds and a chunk scales with its rows.

Curves (`kind`): POWER, p*(z) of `model` with prm = (a_mi, a_mo, z1) (the
formulas are `model.p_star_kernel` and friends, compiled here, not copied);
SPLINE, the not-a-knot cubic spline through a row's samples (x, c, cum: knots,
coefficients of (z - x_k)^3, ^2, ^1, ^0 and the antiderivative at the knots).
error_model="numpy": an overflow gives inf (dropped or caught by the
bracket test, as the array code did under np.errstate), never a warning.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import model

_JIT = dict(cache=True, nogil=True, error_model="numpy")

#: curve kinds, and the two root problems of `extrema_rows`
POWER, SPLINE, EXT_LEFT, EXT_RIGHT = 0, 1, 2, 3
_EPS = float(np.finfo(float).eps)
_BIG = float(np.finfo(float).max)
_TINY = float(np.finfo(float).tiny)

_p_star = njit(**_JIT)(model.p_star_kernel)
_dp_star = njit(**_JIT)(model.dp_star_dz_kernel)
_F_star = njit(**_JIT)(model.p_star_antiderivative)


# --------------------------------------------------------------------------- one curve

@njit(**_JIT)
def _interval(x, z):
    """Spline interval k of z (the interior knots at or below z) and z - x_k."""
    k = 0
    for j in range(1, x.size - 1):
        if z >= x[j]:
            k += 1
    return k, z - x[k]


@njit(**_JIT)
def _p(kind, prm, x, c, cum, z):
    if kind == POWER:
        return _p_star(z, prm[0], prm[1], prm[2])
    k, s = _interval(x, z)
    return ((c[k, 0] * s + c[k, 1]) * s + c[k, 2]) * s + c[k, 3]


@njit(**_JIT)
def _dp(kind, prm, x, c, cum, z):
    if kind == POWER:
        return _dp_star(z, prm[0], prm[1], prm[2])
    k, s = _interval(x, z)
    return (3 * c[k, 0] * s + 2 * c[k, 1]) * s + c[k, 2]


@njit(**_JIT)
def _F(kind, prm, x, c, cum, z):
    if kind == POWER:
        return _F_star(z, prm[0], prm[1], prm[2])
    k, s = _interval(x, z)
    return cum[k] + (((c[k, 0] * s / 4 + c[k, 1] / 3) * s + c[k, 2] / 2) * s + c[k, 3]) * s


@njit(**_JIT)
def _f_df(kind, prm, x, c, cum, target, u):
    """f and f' of a root problem, f increasing in u (see `solve_increasing`).

    EXT_LEFT / EXT_RIGHT (prm = a_mi^(1/4), a_mo^(1/4), z1): -dp*/dz in u = log z
    on (0, z*), and in v = log(z1 - z) on (z*, z1), in the scaled form of
    `model.extrema`; a curve kind: target - p(u) on a decreasing piece.
    """
    if kind == EXT_LEFT:
        z = math.exp(u)
        w = prm[2] - z
        f = -(0.375 * (prm[0] / z) ** 4.0 + 3.0 * (prm[1] / w) ** 4.0 - 1.0)
        return f, 1.5 * (prm[0] / z) ** 4.0 - 12.0 * (prm[1] / w) ** 4.0 * (z / w)
    if kind == EXT_RIGHT:
        w = math.exp(u)
        z = prm[2] - w
        f = -(0.375 * (prm[0] / z) ** 4.0 + 3.0 * (prm[1] / w) ** 4.0 - 1.0)
        return f, 12.0 * (prm[1] / w) ** 4.0 - 1.5 * (prm[0] / z) ** 4.0 * (w / z)
    return target - _p(kind, prm, x, c, cum, u), -_dp(kind, prm, x, c, cum, u)


@njit(**_JIT)
def solve_increasing(kind, prm, x, c, cum, target, lo, hi, iters=200):
    """The root of f (`_f_df`) increasing on [lo, hi] (f(lo) <= 0 <= f(hi)): safeguarded Newton.

    Why not plain Newton: near a double root f' -> 0 and a Newton step can
    leave the bracket. Here every evaluation shrinks the bracket by the sign of
    f, and a Newton step that would land outside it (or is not finite) is
    replaced by the bracket's midpoint, so the iteration never leaves the
    bracket and is at worst bisection; away from a double root it converges
    quadratically (a handful of steps instead of ~60 halvings). It stops when
    the step or bracket is below 8 ulp of the root (or of the initial
    bracket's width where the root is near 0, e.g. a log variable near z = 1:
    below that f is rounding noise), or f is exactly 0.
    """
    x0 = 0.5 * (lo + hi)
    floor = abs(hi - lo)
    for _ in range(iters):
        fx, dfx = _f_df(kind, prm, x, c, cum, target, x0)
        exact = fx == 0
        above = fx > 0
        if above:
            hi = x0
        elif not exact:
            lo = x0
        xn = x0 - fx / dfx
        tol = 8 * _EPS * max(abs(x0), floor)
        if exact or abs(xn - x0) <= tol:
            return x0
        if not math.isfinite(xn) or xn < lo or xn > hi:
            x0 = 0.5 * (lo + hi)
        else:
            x0 = xn
        if hi - lo <= tol:
            return x0
    return x0


@njit(**_JIT)
def _p_scaled(a_mi, a_mo, c4, d4, z, w):
    # a_mo/w^3 = d (d/w)^3 and a_mi/(8 z^3) = c (c/z)^3 / 8 -- bounded (see `extrema_rows`)
    t_out = d4 * (d4 / w) ** 3.0 if a_mo > 0 else 0.0
    t_in = c4 * (c4 / z) ** 3.0 / 8.0 if a_mi > 0 else 0.0
    return min(max(1.0 - z + t_out - t_in, -_BIG), _BIG)


@njit(**_JIT)
def extrema_rows(a_mi, a_mo, z1, double_root_rtol):
    """`model.extrema` row by row (flat arrays a >= 0, z1 > 0, validated by the caller):
    (D, 7) = z_max, p_max, has_max, z_min, p_min, has_min, inflection (flags 0/1).

    Scaled forms keep every intermediate O(1): with c = a_mi^(1/4), d = a_mo^(1/4),
    3 a_mi/(8 z^4) = (3/8)(c/z)^4 and 3 a_mo/(z1 - z)^4 = 3 (d/(z1 - z))^4. The brackets
    below guarantee c/z <= (8/3)^(1/4) and d/(z1 - z) <= 3^(-1/4), so nothing overflows
    even for denormal a. Both roots by safeguarded Newton (`solve_increasing`): the max
    in u = log z over [log z_lo, log z*] (h <= 0 needs z >= (3/8)^(1/4) c), the min in
    v = log w, w = z1 - z, over [log w_lo, log(z1 - z*)] (h <= 0 needs w >= 3^(1/4) d).
    """
    D = a_mi.size
    out = np.empty((D, 7))
    prm = np.empty(3)
    dummy1, dummy2 = np.empty(1), np.empty((1, 4))
    for i in range(D):
        ai, ao, zz = a_mi[i], a_mo[i], z1[i]
        both = ai > 0 and ao > 0
        only_in = ai > 0 and ao == 0
        only_out = ai == 0 and ao > 0
        r = 0.0
        if both:
            r = ao / ai
            r = min(r, 1e300) if math.isfinite(r) else 1e300
        s = (8.0 * r) ** 0.2
        zs = zz / (1.0 + s) if both else 0.5 * zz      # minimiser of g; also the placeholder
        q = 0.0
        if both:
            q = ai / (8.0 * zz ** 4.0 / (3.0 * (1.0 + s) ** 5.0))   # a / a_crit
        two = both and q < 1.0 - double_root_rtol
        infl = both and abs(q - 1.0) <= double_root_rtol
        c4, d4 = ai ** 0.25, ao ** 0.25
        z_max, z_min, w_min = zs, zs, zz - zs
        has_max, has_min = False, False
        if two:
            prm[0], prm[1], prm[2] = c4, d4, zz
            z_lo = min((0.375 ** 0.25) * c4, zs)
            z_lo = z_lo if z_lo > 0 else _TINY
            w_hi = zz - zs
            w_lo = min((3.0 ** 0.25) * d4, w_hi)
            w_lo = w_lo if w_lo > 0 else _TINY
            z_max = math.exp(solve_increasing(EXT_LEFT, prm, dummy1, dummy2, dummy1, 0.0,
                                              math.log(z_lo), math.log(zs)))
            w_min = math.exp(solve_increasing(EXT_RIGHT, prm, dummy1, dummy2, dummy1, 0.0,
                                              math.log(w_lo), math.log(w_hi)))
            z_min = zz - w_min
            has_max = has_min = True
        else:
            # single-magnet-family cases in closed form: 3 a_mi/(8 z^4) = 1, 3 a_mo/(z1 - z)^4 = 1
            z_in_only = (0.375 ** 0.25) * c4
            w_out_only = (3.0 ** 0.25) * d4
            if only_in and z_in_only < zz:
                z_max, has_max = z_in_only, True
            if only_out and w_out_only < zz:
                z_min, w_min, has_min = zz - w_out_only, w_out_only, True
        out[i, 0] = z_max
        out[i, 1] = _p_scaled(ai, ao, c4, d4, z_max, zz - z_max)
        out[i, 2] = has_max
        out[i, 3] = z_min
        out[i, 4] = _p_scaled(ai, ao, c4, d4, z_min, w_min)
        out[i, 5] = has_min
        out[i, 6] = infl
    return out


# --------------------------------------------------------------------------- the spline

@njit(**_JIT)
def not_a_knot_row(z, p):
    """Coefficients (P-1, 4) of one row's not-a-knot spline (see `loops.not_a_knot_coefficients`)."""
    n = z.size
    dx = np.empty(n - 1)
    slope = np.empty(n - 1)
    for k in range(n - 1):
        dx[k] = z[k + 1] - z[k]
        slope[k] = (p[k + 1] - p[k]) / dx[k]
    lower, diag, upper, rhs = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    for i in range(1, n - 1):
        diag[i] = 2 * (dx[i - 1] + dx[i])
        upper[i] = dx[i - 1]
        lower[i] = dx[i]
        rhs[i] = 3 * (dx[i] * slope[i - 1] + dx[i - 1] * slope[i])
    d0 = z[2] - z[0]
    diag[0], upper[0] = dx[1], d0
    rhs[0] = ((dx[0] + 2 * d0) * dx[1] * slope[0] + dx[0] ** 2 * slope[1]) / d0
    d1 = z[n - 1] - z[n - 3]
    diag[n - 1], lower[n - 1] = dx[n - 3], d1
    rhs[n - 1] = (dx[n - 2] ** 2 * slope[n - 3] + (2 * d1 + dx[n - 2]) * dx[n - 3] * slope[n - 2]) / d1
    # Thomas: forward elimination, back substitution (no pivoting; see the caller's docstring)
    cp, dp = np.empty(n), np.empty(n)
    cp[0] = upper[0] / diag[0]
    dp[0] = rhs[0] / diag[0]
    for i in range(1, n):
        m = diag[i] - lower[i] * cp[i - 1]
        if i < n - 1:
            cp[i] = upper[i] / m
        dp[i] = (rhs[i] - lower[i] * dp[i - 1]) / m
    s = np.empty(n)
    s[n - 1] = dp[n - 1]
    for i in range(n - 2, -1, -1):
        s[i] = dp[i] - cp[i] * s[i + 1]
    c = np.empty((n - 1, 4))
    for k in range(n - 1):
        t = (s[k] + s[k + 1] - 2 * slope[k]) / dx[k]
        c[k, 0] = t / dx[k]
        c[k, 1] = (slope[k] - s[k]) / dx[k] - t
        c[k, 2] = s[k]
        c[k, 3] = p[k]
    return c


@njit(**_JIT)
def _antiderivative_at_knots(x, c):
    n = x.size
    cum = np.empty(n)
    cum[0] = 0.0
    for k in range(n - 1):
        h = x[k + 1] - x[k]
        cum[k + 1] = cum[k] + (((c[k, 0] * h / 4 + c[k, 1] / 3) * h + c[k, 2] / 2) * h * h + c[k, 3] * h)
    return cum


@njit(**_JIT)
def _derivative_roots(x, c):
    """Zeros of dp/dz strictly inside (x_0, x_{P-1}) per interval (inf where none): 2 (P-1) values.

    Huge pressures (k_e near 0, a fuzzed design) overflow the discriminant: inf
    roots are dropped, a spurious root at a knot only adds a cut that the pieces
    merge (same direction either side).
    """
    m = x.size - 1
    out = np.full(2 * m, np.inf)
    for k in range(m):
        a, b, cc = 3 * c[k, 0], 2 * c[k, 1], c[k, 2]
        h = x[k + 1] - x[k]
        disc = b * b - 4 * a * cc
        sq = math.sqrt(disc) if disc > 0.0 else 0.0
        q = -0.5 * (b + (sq if b >= 0 else -sq))   # no cancellation
        quad = (a != 0) and (disc >= 0)
        if quad:
            r1 = q / a
        elif b != 0:
            r1 = -cc / b
        else:
            r1 = np.inf
        r2 = cc / q if (quad and q != 0) else np.inf
        for j, r in ((k, r1), (m + k, r2)):
            if math.isfinite(r) and r >= 0 and r < h and not (k == 0 and r <= 0):
                out[j] = x[k] + r
    return out


# --------------------------------------------------------------------------- pieces and legs

@njit(**_JIT)
def _pieces(kind, prm, x, c, cum, z_in, z_out, cuts):
    """Monotone pieces of one curve: breakpoints b (K+1), values P (K+1), decreasing flags (K).

    Cuts outside (z_in, z_out) are ignored, near-duplicates (closer than 1e-12
    of the range, one zero of dp/dz found twice) dropped, and neighbouring pieces
    of equal direction merged (the direction read at each piece's midpoint, as
    the tracer does), so pieces alternate.
    """
    m = cuts.size
    inside = np.empty(m)
    for j in range(m):
        v = cuts[j]
        inside[j] = v if (v > z_in and v < z_out) else np.inf
    inside = np.sort(inside)
    tol = 1e-12 * (z_out - z_in)
    b = np.empty(m + 2)
    b[0] = z_in
    n = 1
    prev = z_in
    for j in range(m):
        v = inside[j]
        if v - prev > tol and z_out - v > tol:   # inf - inf is NaN: compared False
            b[n] = v
            n += 1
        prev = v
    b[n] = z_out
    n += 1
    dec = np.empty(n - 1, np.bool_)
    for j in range(n - 1):
        dec[j] = _dp(kind, prm, x, c, cum, 0.5 * (b[j] + b[j + 1])) < 0
    # keep breakpoint j (0 < j < n-1) only where the direction changes
    keep = np.empty(n, np.int64)
    K1 = 1
    keep[0] = 0
    for j in range(1, n - 1):
        if dec[j - 1] != dec[j]:
            keep[K1] = j
            K1 += 1
    keep[K1] = n - 1
    K = K1
    bk, Pk, dk = np.empty(K + 1), np.empty(K + 1), np.empty(K, np.bool_)
    for i in range(K + 1):
        bk[i] = b[keep[i]]
        Pk[i] = _p(kind, prm, x, c, cum, bk[i])
        if i < K:
            dk[i] = dec[keep[i]]
    return bk, Pk, dk


@njit(**_JIT)
def _land(kind, prm, x, c, cum, target, lo, hi):
    """z in [lo, hi] with p(z) = target on a decreasing piece, as the tracer's `_root`.

    Exact values at an end return that end (a jump landing exactly on a contact
    stays one); if rounding puts both ends on one side, the closer end.
    """
    f_lo = _p(kind, prm, x, c, cum, lo) - target
    f_hi = _p(kind, prm, x, c, cum, hi) - target
    if f_lo == 0:
        return lo
    if f_hi == 0:
        return hi
    if f_lo * f_hi > 0:
        return lo if abs(f_lo) < abs(f_hi) else hi
    return solve_increasing(kind, prm, x, c, cum, target, lo, hi)


@njit(**_JIT)
def _leg(kind, prm, x, c, cum, b, P, dec, inward, acc):
    """Raise p from the outer stop to the inner contact (inward) or lower it back (outward).

    acc = [area, n_jumps, all_contact]: adds the leg's integral of p dz, counts its
    jumps, clears all_contact where a jump leaves or reaches a branch; returns the
    pressure at which the far contact is reached.
    """
    K = dec.size
    start = K if inward else 0            # breakpoint of the contact left
    goal = 0 if inward else K             # ... and of the contact to reach
    contact = b[goal]
    first = K - 1 if inward else 0        # the piece next to the start
    # released onto a stable piece the membrane follows it to the piece's far end; else it jumps
    on_branch = dec[first]
    end = first if inward else first + 1
    j = end if on_branch else start       # where the next jump starts
    p = P[j]
    from_contact = not on_branch
    if on_branch:
        acc[0] += _F(kind, prm, x, c, cum, b[end]) - _F(kind, prm, x, c, cum, b[start])
        if end == goal:
            return P[goal]
    while True:
        z_from = b[j]
        # the first stable piece in the jump's direction that reaches p catches the membrane
        i = -1
        if inward:
            for q in range(j - 1, -1, -1):
                if dec[q] and P[q] >= p:
                    i = q
                    break
        else:
            for q in range(j, K):
                if dec[q] and P[q + 1] <= p:
                    i = q
                    break
        acc[1] += 1
        if i < 0:                          # nothing catches it: the far contact
            acc[0] += p * (contact - z_from)
            if not from_contact:
                acc[2] = 0.0
            return p
        zl = _land(kind, prm, x, c, cum, p, b[i], b[i + 1])
        acc[0] += p * (zl - z_from)
        if zl == contact:                  # landed exactly on the contact
            if not from_contact:
                acc[2] = 0.0
            return p
        acc[2] = 0.0
        e = i if inward else i + 1         # follow the branch to its far end
        acc[0] += _F(kind, prm, x, c, cum, b[e]) - _F(kind, prm, x, c, cum, zl)
        if e == goal:
            return P[e]
        j = e
        p = P[e]
        from_contact = False


@njit(**_JIT)
def _cycle(kind, prm, x, c, cum, z_in, z_out, cuts, out, r):
    b, P, dec = _pieces(kind, prm, x, c, cum, z_in, z_out, cuts)
    acc = np.array([0.0, 0.0, 1.0])
    out[r, 0] = _leg(kind, prm, x, c, cum, b, P, dec, True, acc)
    _leg(kind, prm, x, c, cum, b, P, dec, False, acc)
    out[r, 1] = P[0]                       # the inner contact always lets go at p(z_in)
    out[r, 2] = acc[0]
    out[r, 3] = acc[1]
    out[r, 4] = acc[2]


@njit(**_JIT)
def power_cycle_rows(prm, z_in, z_out, cuts):
    """Loops of p*(z) rows (prm (D, 3) = a_mi, a_mo, z1; cuts (D, m): the extrema, inf where
    none): (D, 5) = p_close, p_open, signed area, jumps, all jumps contact to contact."""
    D = prm.shape[0]
    out = np.empty((D, 5))
    dummy1, dummy2 = np.empty(1), np.empty((1, 4))
    for r in range(D):
        _cycle(POWER, prm[r], dummy1, dummy2, dummy1, z_in[r], z_out[r], cuts[r], out, r)
    return out


@njit(**_JIT)
def spline_cycle_rows(z, p):
    """Loops of the not-a-knot splines through rows (z[r], p[r]), contacts at the ends; as
    `power_cycle_rows`."""
    D = z.shape[0]
    out = np.empty((D, 5))
    prm = np.empty(3)
    for r in range(D):
        x = z[r]
        c = not_a_knot_row(x, p[r])
        cum = _antiderivative_at_knots(x, c)
        _cycle(SPLINE, prm, x, c, cum, x[0], x[-1], _derivative_roots(x, c), out, r)
    return out
