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

The pieces and the two legs run row by row in a compiled kernel
(`loops_kernel`, numba): one screen is a batch of one, and a chunk costs its
rows, not numpy calls per step. Landing points by safeguarded Newton on the
piece (the root is bracketed and the piece monotone):
`loops_kernel.solve_increasing`. Classification and the zero-pressure state
are read off the kernel's numbers here.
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
_CLASS_NAMES, _ZERO_NAMES = tuple(str(c) for c in _CLASSES), tuple(str(z) for z in _ZERO)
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

    def class_names(self) -> list[str]:
        """The classifications as their JSON strings, row by row."""
        return [_CLASS_NAMES[c] for c in self._lists[3]]

    def zero_state_names(self) -> list[str]:
        """The zero-pressure states as their JSON strings, row by row."""
        return [_ZERO_NAMES[c] for c in self._lists[4]]

    def row(self, i: int) -> LoopSummary:
        """Row i as a LoopSummary with the enums."""
        pc, po, area, cls, zero, nj = self._lists
        return LoopSummary(p_close=pc[i], p_open=po[i], loop_area=area[i], classification=_CLASSES[cls[i]],
                           zero_pressure_state=_ZERO[zero[i]], n_jumps=nj[i])


# --------------------------------------------------------------------------- the kernel's rows

def _arrays(out: np.ndarray) -> LoopArrays:
    """LoopArrays from the kernel's (D, 5) rows: p_close, p_open, signed area, jumps, all-contact."""
    p_close, p_open = out[:, 0].copy(), out[:, 1].copy()
    n_jumps = out[:, 3].astype(int)
    all_contact = out[:, 4] != 0
    cls = np.where(n_jumps == 0, _NO_HYST, np.where(all_contact, _LATCH, _INTERIOR))
    zero = np.where(p_close <= 0, _CLOSED, np.where(p_open > 0, _OPEN, _BISTABLE))
    return LoopArrays(p_close=p_close, p_open=p_open, loop_area=np.abs(out[:, 2]),
                      classification=cls.astype(np.int8), zero_pressure_state=zero.astype(np.int8),
                      n_jumps=n_jumps)


def not_a_knot_coefficients(z: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Coefficients (D, P-1, 4) of (z - z_k)^3, ^2, ^1, ^0 of each row's not-a-knot cubic
    spline through (z[i], p[i]) (P >= 4): scipy's `CubicSpline` formulation (the slopes
    at the knots from its tridiagonal system, then the Hermite form), solved by the
    Thomas algorithm row by row (`loops_kernel.not_a_knot_row`).

    A row's coefficients do not depend on the other rows of the batch (scipy's banded
    LAPACK solve of many right-hand sides rounds with the batch's composition). No
    pivoting: the interior rows are diagonally dominant, and the not-a-knot end rows'
    elimination leaves the pivot dx0 + dx1 (measured against scipy on random grids:
    1e-14 relative).
    """
    from .loops_kernel import not_a_knot_row

    z, p = np.atleast_2d(np.asarray(z, float)), np.atleast_2d(np.asarray(p, float))
    return np.stack([not_a_knot_row(zi, pi) for zi, pi in zip(z, p)])


# --------------------------------------------------------------------------- public

def power_law_loops(a_mi, a_mo, z1, z_in, z_out) -> LoopArrays:
    """Loops of p*(z) = 1 - z + a_mo/(z1 - z)^3 - a_mi/(8 z^3) on [z_in, z_out], row-wise.

    All arguments broadcast to (D,); units of `mehpp_cad.model` (z in z0, p in
    k_e z0). Equals `hysteresis_loop(PowerLawCurve(a_mi, a_mo, z1), z_in, z_out)`
    row by row. BadInput unless a >= 0 and 0 < z_in < z_out < z1.
    """
    from .loops_kernel import power_cycle_rows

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
    return _arrays(power_cycle_rows(np.stack([a_mi, a_mo, z1], axis=1), z_in, z_out, cuts))


def sampled_loops(z, p) -> LoopArrays:
    """Loops of sampled curves: row i is the not-a-knot cubic spline through (z[i], p[i]).

    z, p: (D, P) with P >= 4, z strictly increasing along each row, finite, any
    consistent units (e.g. z in z0 and p in k_e z0). The contacts are the
    sampled ends z[i, 0], z[i, -1]. Equals
    `hysteresis_loop(SampledCurve(z[i], p[i]), z[i, 0], z[i, -1])` row by row.
    """
    from .loops_kernel import spline_cycle_rows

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
    return _arrays(spline_cycle_rows(np.ascontiguousarray(z), np.ascontiguousarray(p)))
