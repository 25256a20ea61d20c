"""Vectorised hysteresis loops: the periodic cycle of D curves at once, as arrays.

`power_law_loops(a_mi, a_mo, z1, z_in, z_out)` and `sampled_loops(z, p)` give,
row by row, the numbers `hysteresis.hysteresis_loop` gives with its default
pressure range (beyond every switching pressure): p_close, p_open, the loop
area, the classification and the state at p = 0. The tracer
(`hysteresis._Tracer`) stays the reference for full paths (plots, the CLI
table) and is what the tests hold these arrays to.

Why the cycle has a closed description. With p_max above and p_min below
every switching pressure the reported cycle is the major loop: lowered to
p_min the membrane rests on the outer stop, raised to p_max on the inner
contact. Cut [z_in, z_out] at the zeros of dp/dz into monotone pieces (pieces
of equal direction merged, so they alternate); the values P_j at the cuts
b_j are the only pressures where anything happens:

- raising from the outer stop (b_K): the stop releases at P_K; on a stable
  (decreasing) piece the membrane follows it inward to its left end, where it
  jumps inward at constant p onto the first stable piece to its left that
  reaches p (its left value P_i >= p), or onto the inner contact. Repeat
  until the inner contact: p_close is the pressure then.
- lowering from the inner contact: it releases at P_0 (= p_open, always);
  mirror image outward, a jump landing on the first stable piece to the right
  whose right value P_{i+1} <= p, or on the outer stop.
- loop area: the closed integral of p dz (jumps p dz exactly, branches by the
  curve's antiderivative), absolute value.
- classification: no jump -> no_hysteresis; every jump from a contact to a
  contact -> latching; else hysteresis_interior_branch (the tracer's rule; a
  jump landing exactly on a contact counts as reaching the contact).

Each raise or lower step is one masked numpy pass over the rows that still
move, so a row with many extrema costs more passes, never a Python loop per
row. Landing points by safeguarded Newton on the piece (the root is bracketed and the
piece monotone): `model.solve_increasing`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import model
from .errors import BadInput
from .hysteresis import Classification, ZeroPressureState

__all__ = ["LoopArrays", "LoopSummary", "power_law_loops", "sampled_loops", "not_a_knot_coefficients"]

_CLASSES = tuple(Classification)
_ZERO = tuple(ZeroPressureState)
_NO_HYST, _LATCH, _INTERIOR = (_CLASSES.index(c) for c in (
    Classification.NO_HYSTERESIS, Classification.LATCHING, Classification.INTERIOR_BRANCH))
_OPEN, _BISTABLE, _CLOSED = (_ZERO.index(s) for s in (
    ZeroPressureState.OPEN, ZeroPressureState.BISTABLE, ZeroPressureState.CLOSED))


@dataclass(frozen=True)
class LoopSummary:
    """The numbers of one loop (units of its curve): what the screen reports."""

    p_close: float
    p_open: float
    loop_area: float
    classification: Classification
    zero_pressure_state: ZeroPressureState
    n_jumps: int


@dataclass(frozen=True)
class LoopArrays:
    """Loops of D curves: arrays of shape (D,) in the curves' units.

    classification / zero_pressure_state: integer codes, indices into
    `tuple(Classification)` / `tuple(ZeroPressureState)` (see `row`).
    """

    p_close: np.ndarray
    p_open: np.ndarray
    loop_area: np.ndarray
    classification: np.ndarray
    zero_pressure_state: np.ndarray
    n_jumps: np.ndarray

    def __len__(self) -> int:
        return len(self.p_close)

    @cached_property
    def _lists(self) -> tuple[list, ...]:
        # Python lists once: indexing them is much cheaper than numpy scalars, row by row
        return (self.p_close.tolist(), self.p_open.tolist(), self.loop_area.tolist(),
                self.classification.tolist(), self.zero_pressure_state.tolist(), self.n_jumps.tolist())

    def row(self, i: int) -> LoopSummary:
        """Row i as a LoopSummary with the enums."""
        pc, po, area, cls, zero, nj = self._lists
        return LoopSummary(p_close=pc[i], p_open=po[i], loop_area=area[i], classification=_CLASSES[cls[i]],
                           zero_pressure_state=_ZERO[zero[i]], n_jumps=nj[i])


# --------------------------------------------------------------------------- curves, row-wise

class _PowerLawRows:
    """p*(z) of the paper's model per row (heights inside (0, z1), not re-validated)."""

    def __init__(self, a_mi: np.ndarray, a_mo: np.ndarray, z1: np.ndarray):
        self.a_mi, self.a_mo, self.z1 = a_mi, a_mo, z1

    def p(self, rows: np.ndarray, z: np.ndarray) -> np.ndarray:
        return model.p_star_kernel(z, self.a_mi[rows], self.a_mo[rows], self.z1[rows])

    def dpdz(self, rows: np.ndarray, z: np.ndarray) -> np.ndarray:
        return model.dp_star_dz_kernel(z, self.a_mi[rows], self.a_mo[rows], self.z1[rows])

    def antiderivative(self, rows: np.ndarray, z: np.ndarray) -> np.ndarray:
        return model.p_star_antiderivative(z, self.a_mi[rows], self.a_mo[rows], self.z1[rows])


class _SplineRows:
    """Not-a-knot cubic splines through (z_i, p_i) per row, as `hysteresis.SampledCurve`
    (`not_a_knot_coefficients`: a row's spline does not depend on its batch).

    c: (D, P-1, 4) coefficients of (z - z_k)^3, ^2, ^1, ^0 on interval k (scipy's
    PPoly layout, transposed); cum: (D, P) the antiderivative at the knots.
    """

    def __init__(self, z: np.ndarray, p: np.ndarray):
        self.x = z
        D = z.shape[0]
        c = not_a_knot_coefficients(z, p)
        self.c = c
        h = np.diff(z, axis=1)
        seg = ((c[..., 0] * h / 4 + c[..., 1] / 3) * h + c[..., 2] / 2) * h * h + c[..., 3] * h
        self.cum = np.concatenate([np.zeros((D, 1)), np.cumsum(seg, axis=1)], axis=1)

    def _local(self, rows, z):
        x = self.x[rows]
        k = np.sum(z[:, None] >= x[:, 1:-1], axis=1)
        return k, z - x[np.arange(len(rows)), k]

    def p(self, rows, z):
        k, s = self._local(rows, z)
        c = self.c[rows, k]
        return ((c[:, 0] * s + c[:, 1]) * s + c[:, 2]) * s + c[:, 3]

    def dpdz(self, rows, z):
        k, s = self._local(rows, z)
        c = self.c[rows, k]
        return (3 * c[:, 0] * s + 2 * c[:, 1]) * s + c[:, 2]

    def antiderivative(self, rows, z):
        k, s = self._local(rows, z)
        c = self.c[rows, k]
        return self.cum[rows, k] + (((c[:, 0] * s / 4 + c[:, 1] / 3) * s + c[:, 2] / 2) * s + c[:, 3]) * s

    def derivative_roots(self) -> tuple[np.ndarray, np.ndarray]:
        """Zeros of dp/dz strictly inside (z_0, z_{P-1}): (D, 2 (P-1)) heights and a validity mask."""
        a, b, cc = 3 * self.c[..., 0], 2 * self.c[..., 1], self.c[..., 2]
        h = np.diff(self.x, axis=1)
        # over: huge pressures (k_e near 0, a fuzzed design) overflow disc: inf roots are dropped, a
        # spurious root at a knot only adds a cut that _pieces merges (same direction either side)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            disc = b * b - 4 * a * cc
            sq = np.sqrt(np.maximum(disc, 0.0))
            q = -0.5 * (b + np.where(b >= 0, sq, -sq))   # no cancellation
            quad = (a != 0) & (disc >= 0)
            r1 = np.where(quad, q / np.where(a != 0, a, 1.0), np.where(b != 0, -cc / np.where(b != 0, b, 1.0), np.inf))
            r2 = np.where(quad & (q != 0), cc / np.where(q != 0, q, 1.0), np.inf)
        roots = np.concatenate([r1, r2], axis=1)
        hh = np.concatenate([h, h], axis=1)
        k = np.concatenate([np.arange(h.shape[1])] * 2)
        ok = np.isfinite(roots) & (roots >= 0) & (roots < hh) & ~((k[None, :] == 0) & (roots <= 0))
        z = np.where(ok, self.x[:, k] + np.where(ok, roots, 0.0), np.inf)
        return z, ok


def not_a_knot_coefficients(z: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Coefficients (D, P-1, 4) of (z - z_k)^3, ^2, ^1, ^0 of each row's not-a-knot cubic
    spline through (z[i], p[i]) (P >= 4): scipy's `CubicSpline` formulation (the slopes
    at the knots from its tridiagonal system, then the Hermite form), solved by the
    Thomas algorithm over the knots with the design axis as the array axis.

    Every operation is elementwise along the design axis, so a row's coefficients do
    not depend on the other rows of the batch (scipy's banded LAPACK solve of many
    right-hand sides rounds with the batch's composition). No pivoting: the interior
    rows are diagonally dominant, and the not-a-knot end rows' elimination leaves the
    pivot dx0 + dx1 (measured against scipy on random grids: 1e-14 relative).
    """
    dx = np.diff(z, axis=1)                         # (D, P-1)
    slope = np.diff(p, axis=1) / dx
    n = z.shape[1]
    lower = np.empty_like(z)                        # A[i, i-1]
    diag = np.empty_like(z)
    upper = np.empty_like(z)                        # A[i, i+1]
    rhs = np.empty_like(z)
    diag[:, 1:-1] = 2 * (dx[:, :-1] + dx[:, 1:])
    upper[:, 1:-1] = dx[:, :-1]
    lower[:, 1:-1] = dx[:, 1:]
    rhs[:, 1:-1] = 3 * (dx[:, 1:] * slope[:, :-1] + dx[:, :-1] * slope[:, 1:])
    d0 = z[:, 2] - z[:, 0]
    diag[:, 0], upper[:, 0] = dx[:, 1], d0
    rhs[:, 0] = ((dx[:, 0] + 2 * d0) * dx[:, 1] * slope[:, 0] + dx[:, 0] ** 2 * slope[:, 1]) / d0
    d1 = z[:, -1] - z[:, -3]
    diag[:, -1], lower[:, -1] = dx[:, -2], d1
    rhs[:, -1] = (dx[:, -1] ** 2 * slope[:, -2] + (2 * d1 + dx[:, -1]) * dx[:, -2] * slope[:, -1]) / d1
    # forward elimination, then back substitution (columns are knots, rows designs)
    cp = np.empty_like(z)
    dp = np.empty_like(z)
    cp[:, 0] = upper[:, 0] / diag[:, 0]
    dp[:, 0] = rhs[:, 0] / diag[:, 0]
    for i in range(1, n):
        m = diag[:, i] - lower[:, i] * cp[:, i - 1]
        if i < n - 1:
            cp[:, i] = upper[:, i] / m
        dp[:, i] = (rhs[:, i] - lower[:, i] * dp[:, i - 1]) / m
    s = np.empty_like(z)
    s[:, -1] = dp[:, -1]
    for i in range(n - 2, -1, -1):
        s[:, i] = dp[:, i] - cp[:, i] * s[:, i + 1]
    t = (s[:, :-1] + s[:, 1:] - 2 * slope) / dx
    return np.stack([t / dx, (slope - s[:, :-1]) / dx - t, s[:, :-1], p[:, :-1]], axis=-1)


# --------------------------------------------------------------------------- pieces

def _pieces(curve, z_in: np.ndarray, z_out: np.ndarray, cuts: np.ndarray):
    """Monotone pieces of each row: breakpoints b (D, M), values P, decreasing flags, count K.

    cuts: (D, m) candidate interior breakpoints (inf where none); those outside
    (z_in, z_out) are ignored, near-duplicates (closer than 1e-12 of the range)
    dropped, and neighbouring pieces of equal direction merged (the direction
    read at each piece's midpoint, as the tracer does), so pieces alternate.
    """
    D = len(z_in)
    rows = np.arange(D)
    span = z_out - z_in
    cuts = np.where((cuts > z_in[:, None]) & (cuts < z_out[:, None]), cuts, np.inf)
    cuts = np.sort(cuts, axis=1)
    # near-duplicate cuts (one zero of dp/dz found twice, e.g. at a knot from both sides)
    tol = 1e-12 * span[:, None]
    prev = np.concatenate([z_in[:, None], cuts[:, :-1]], axis=1)
    with np.errstate(invalid="ignore"):   # inf - inf where both are absent: compared False
        cuts = np.where((cuts - prev > tol) & (z_out[:, None] - cuts > tol), cuts, np.inf)
    b = np.sort(np.concatenate([z_in[:, None], cuts, z_out[:, None]], axis=1), axis=1)
    valid = np.isfinite(b)
    b = np.where(valid, b, z_out[:, None])
    n = np.sum(valid, axis=1)                      # breakpoints per row
    M = b.shape[1]
    idx = np.arange(M - 1)
    piece = idx[None, :] < (n - 1)[:, None]
    mid = 0.5 * (b[:, :-1] + b[:, 1:])
    flat_rows = np.repeat(rows, M - 1)
    dec = (curve.dpdz(flat_rows, mid.ravel()) < 0).reshape(D, M - 1) & piece
    # keep breakpoint j (0 < j < n-1) only where the direction changes
    keep = np.ones((D, M), bool)
    keep[:, 1:-1] = dec[:, :-1] != dec[:, 1:]
    keep &= np.arange(M)[None, :] < n[:, None]
    keep[:, 0] = True
    keep[rows, n - 1] = True
    dec_first = np.concatenate([dec, np.zeros((D, 1), bool)], axis=1)   # direction of the piece starting at j
    order = np.argsort(~keep, axis=1, kind="stable")
    b = np.take_along_axis(b, order, axis=1)
    dec = np.take_along_axis(dec_first, order, axis=1)[:, :-1]
    K = np.sum(keep, axis=1) - 1
    pad = np.arange(M)[None, :] > K[:, None]
    b = np.where(pad, z_out[:, None], b)
    dec &= np.arange(M - 1)[None, :] < K[:, None]
    P = curve.p(np.repeat(rows, M), b.ravel()).reshape(D, M)
    return b, P, dec, K


def _compact(b: np.ndarray, valid: np.ndarray, fill: np.ndarray) -> np.ndarray:
    order = np.argsort(~valid, axis=1, kind="stable")
    out = np.take_along_axis(np.where(valid, b, np.inf), order, axis=1)
    return np.where(np.isfinite(out), out, fill[:, None])


def _land(curve, rows, target, lo, hi):
    """z in [lo, hi] with p(z) = target on a decreasing piece, as the tracer's `_root`.

    Exact values at an end return that end (a jump landing exactly on a contact
    stays one); if rounding puts both ends on one side, the closer end.
    """
    f_lo = curve.p(rows, lo) - target
    f_hi = curve.p(rows, hi) - target
    z = model.solve_increasing(lambda z, r: target[r] - curve.p(rows[r], z),
                               lambda z, r: -curve.dpdz(rows[r], z), lo, hi)
    z = np.where(f_lo * f_hi > 0, np.where(np.abs(f_lo) < np.abs(f_hi), lo, hi), z)
    z = np.where(f_hi == 0, hi, z)
    return np.where(f_lo == 0, lo, z)


def _cycle(curve, b, P, dec, K) -> LoopArrays:
    """The major loop of each row's alternating pieces; see the module docstring."""
    D = len(b)
    area = np.zeros(D)
    n_jumps = np.zeros(D, int)
    all_contact = np.ones(D, bool)   # every jump so far contact -> contact
    p_close = _leg(curve, b, P, dec, K, area, n_jumps, all_contact, inward=True)
    _leg(curve, b, P, dec, K, area, n_jumps, all_contact, inward=False)
    p_open = P[:, 0].copy()          # the inner contact always lets go at p(z_in)
    cls = np.where(n_jumps == 0, _NO_HYST, np.where(all_contact, _LATCH, _INTERIOR))
    zero = np.where(p_close <= 0, _CLOSED, np.where(p_open > 0, _OPEN, _BISTABLE))
    return LoopArrays(p_close=p_close, p_open=p_open, loop_area=np.abs(area),
                      classification=cls.astype(np.int8), zero_pressure_state=zero.astype(np.int8),
                      n_jumps=n_jumps)


def _leg(curve, b, P, dec, K, area, n_jumps, all_contact, inward: bool) -> np.ndarray:
    """Raise p from the outer stop to the inner contact (inward) or lower it back (outward).

    Adds the leg's integral of p dz to `area`, counts its jumps into `n_jumps`
    and clears `all_contact` where a jump leaves or reaches a branch; returns
    the pressure at which each row reaches the far contact.
    """
    D, M = b.shape
    rows = np.arange(D)
    idx = np.arange(M - 1)[None, :]
    F = curve.antiderivative
    start = K if inward else np.zeros(D, int)           # breakpoint index of the contact left
    goal = np.zeros(D, int) if inward else K            # ... and of the contact to reach
    contact = b[rows, goal]
    first = K - 1 if inward else np.zeros(D, int)       # the piece next to the start
    # released onto a stable piece the membrane follows it to the piece's far end; else it jumps
    on_branch = dec[rows, first]
    end = np.where(inward, first, first + 1)
    j = np.where(on_branch, end, start)                 # where the next jump starts
    p = P[rows, j].copy()
    from_contact = ~on_branch
    r = rows[on_branch]
    area[r] += F(r, b[r, end[r]]) - F(r, b[r, start[r]])
    reached = np.empty(D)
    smooth = on_branch & (end == goal)
    reached[smooth] = P[smooth, goal[smooth]]
    active = ~smooth
    while active.any():
        a = rows[active]
        pa, ja = p[a], j[a]
        z_from = b[a, ja]
        # the first stable piece in the jump's direction that reaches p catches the membrane
        if inward:
            cand = dec[a] & (P[a, :-1] >= pa[:, None]) & (idx < ja[:, None])
            i = np.where(cand, idx, -1).max(axis=1)
            caught = i >= 0
        else:
            cand = dec[a] & (P[a, 1:] <= pa[:, None]) & (idx >= ja[:, None]) & (idx < K[a, None])
            i = np.where(cand, idx, M).min(axis=1)
            caught = i < M
        n_jumps[a] += 1
        miss = a[~caught]                               # nothing catches it: the far contact
        area[miss] += pa[~caught] * (contact[miss] - z_from[~caught])
        all_contact[miss] &= from_contact[miss]
        reached[miss] = pa[~caught]
        active[miss] = False
        c = a[caught]
        if not c.size:
            continue
        ic, pc = i[caught], pa[caught]
        zl = _land(curve, c, pc, b[c, ic], b[c, ic + 1])
        area[c] += pc * (zl - z_from[caught])
        on_contact = zl == contact[c]                   # landed exactly on the contact
        all_contact[c] &= from_contact[c] & on_contact
        reached[c[on_contact]] = pc[on_contact]
        active[c[on_contact]] = False
        g, ig, zg = c[~on_contact], ic[~on_contact], zl[~on_contact]
        e = ig if inward else ig + 1                    # follow the branch to its far end
        area[g] += F(g, b[g, e]) - F(g, zg)
        fin = e == goal[g]
        reached[g[fin]] = P[g[fin], e[fin]]
        active[g[fin]] = False
        nxt = g[~fin]
        j[nxt] = e[~fin]
        p[nxt] = P[nxt, e[~fin]]
        from_contact[nxt] = False
    return reached


# --------------------------------------------------------------------------- public

def power_law_loops(a_mi, a_mo, z1, z_in, z_out) -> LoopArrays:
    """Loops of p*(z) = 1 - z + a_mo/(z1 - z)^3 - a_mi/(8 z^3) on [z_in, z_out], row-wise.

    All arguments broadcast to (D,); units of `mehpp_cad.model` (z in z0, p in
    k_e z0). Equals `hysteresis_loop(PowerLawCurve(a_mi, a_mo, z1), z_in, z_out)`
    row by row. BadInput unless a >= 0 and 0 < z_in < z_out < z1.
    """
    a_mi, a_mo, z1, z_in, z_out = (np.atleast_1d(np.asarray(v, dtype=float)) for v in
                                   np.broadcast_arrays(a_mi, a_mo, z1, z_in, z_out))
    for name, v in (("a_mi", a_mi), ("a_mo", a_mo), ("z1", z1), ("z_in", z_in), ("z_out", z_out)):
        if not np.all(np.isfinite(v)):
            raise BadInput(name, "non-finite", "must be finite")
    if np.any(a_mi < 0) or np.any(a_mo < 0):
        raise BadInput("a_mi" if np.any(a_mi < 0) else "a_mo", "negative", "must be >= 0")
    if np.any(z_in <= 0) or np.any(z_out <= z_in) or np.any(z1 <= z_out):
        raise BadInput("z_in, z_out, z1", "out of order", "need 0 < z_in < z_out < z1 (units of z0)")
    ext = model.extrema(a_mi, a_mo, z1)
    cuts = np.stack([np.where(ext.has_max | ext.inflection, ext.z_max, np.inf),
                     np.where(ext.has_min, ext.z_min, np.inf)], axis=1)
    curve = _PowerLawRows(a_mi, a_mo, z1)
    return _cycle(curve, *_pieces(curve, z_in, z_out, cuts))


def sampled_loops(z, p) -> LoopArrays:
    """Loops of sampled curves: row i is the not-a-knot cubic spline through (z[i], p[i]).

    z, p: (D, P) with P >= 4, z strictly increasing along each row, finite, any
    consistent units (e.g. z in z0 and p in k_e z0). The contacts are the
    sampled ends z[i, 0], z[i, -1]. Equals
    `hysteresis_loop(SampledCurve(z[i], p[i]), z[i, 0], z[i, -1])` row by row.
    """
    z = np.asarray(z, dtype=float)
    p = np.asarray(p, dtype=float)
    if z.ndim == 1:
        z, p = z[None, :], p[None, :] if p.ndim == 1 else p
    if z.ndim != 2 or z.shape != p.shape or z.shape[1] < 4 or z.shape[0] < 1:
        raise BadInput("z", f"shape {z.shape}", "z and p must be (D, P) of equal shape with P >= 4")
    if not (np.all(np.isfinite(z)) and np.all(np.isfinite(p))):
        raise BadInput("p", "non-finite sample", "samples must be finite")
    if np.any(np.diff(z, axis=1) <= 0):
        raise BadInput("z", "not increasing", "sample heights must be strictly increasing along each row")
    curve = _SplineRows(z, p)
    cuts, _ = curve.derivative_roots()
    return _cycle(curve, *_pieces(curve, z[:, 0].copy(), z[:, -1].copy(), cuts))
