"""The quasi-static hysteresis loop of one membrane section over a pneumatic cycle.

The loop is computed for any equilibrium-pressure curve p(z) on the contact range
[z_in, z_out] (units as in `mehpp_cad.model`: z in z0, p in k_e z0, or any
consistent units for a `SampledCurve`). Two curves ship here:
`PowerLawCurve` (the paper's model, extrema exact) and `SampledCurve` (a cubic
spline through sampled (z, p), e.g. a computed magnet-force curve).

Mechanics. The pressure p pushes the membrane inward; at height z the net
outward force per unit area is p(z) - p. So at constant p the membrane moves
outward where p(z) > p and inward where p(z) < p, and rests where p(z) = p
with dp/dz < 0 (stable). The outer stop z_out holds the membrane while
p <= p(z_out) (compressive contact force); the inner contact z_in (lumen
closed) holds while p >= p(z_in). When a stable branch or a contact ends, the
membrane jumps at constant p in the direction of the net force to the first
state that catches it: a stable branch or the contact at the end.

The cycle: start at p = 0 in the state reached by relaxing from the natural
height z = 1 (z0), raise p to p_max, lower it to p_min, return to 0. If that
cycle does not end where it started (a bistable rest state), the next,
periodic, cycle is reported instead (`Loop.from_rest` is then False).

Point labels (the paper's Fig. 3):
  1  start, p = 0;
  2  the state from which the membrane moves into inner contact: the start of
     the closing jump (release from the outer stop, or the end of an interior
     branch); equal to 3 when inner contact is reached smoothly;
  3  inner contact reached (lumen closed), p = p_close;
  4  inner contact released, p = p_open;
  5  outer contact reached again (after the opening jump).
Other path points carry no number but an event name.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from functools import cached_property
from enum import Enum, StrEnum
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from . import model
from .errors import BadInput

__all__ = [
    "Classification",
    "ZeroPressureState",
    "zero_pressure_state",
    "Event",
    "PressureCurve",
    "PowerLawCurve",
    "SampledCurve",
    "CurveExtremum",
    "PathPoint",
    "Loop",
    "hysteresis_loop",
    "default_pressure_range",
    "SectionEvent",
    "SequenceVerdict",
    "SequenceReason",
    "SequenceArrays",
    "sequence_arrays",
    "two_section_sequence",
]

#: points per interior-branch piece in the dense plotting path
_BRANCH_SAMPLES = 200
#: Gauss-Legendre nodes for integrating p(z) over a branch piece (smooth there)
_GL_X, _GL_W = np.polynomial.legendre.leggauss(64)


# --------------------------------------------------------------------------- verdict names

class Classification(StrEnum):
    """What kind of loop a section has (the values are the JSON strings)."""

    NO_HYSTERESIS = "no_hysteresis"               # no jump: every pressure has one state
    LATCHING = "latching"                         # every jump goes from one contact to the other
    INTERIOR_BRANCH = "hysteresis_interior_branch"  # some jump starts or ends on an interior branch
    DOES_NOT_CLOSE = "does_not_close"             # inner contact never reached within the cycle


class ZeroPressureState(StrEnum):
    """The section's state at p = 0 on its loop."""

    OPEN = "open"           # p_open > 0: reopens by itself
    BISTABLE = "bistable"   # p_open <= 0 < p_close: latches closed, needs suction below p_open
    CLOSED = "closed"       # p_close <= 0
    UNKNOWN = "unknown"     # never closed


def zero_pressure_state(p_close: float | None, p_open: float | None) -> ZeroPressureState:
    """The state at p = 0 from the switching pressures (None: never)."""
    if p_close is None:
        return ZeroPressureState.UNKNOWN
    if p_close <= 0:
        return ZeroPressureState.CLOSED
    if p_open is not None and p_open > 0:
        return ZeroPressureState.OPEN
    return ZeroPressureState.BISTABLE


# --------------------------------------------------------------------------- curves

@dataclass(frozen=True)
class CurveExtremum:
    """A zero of dp/dz: location z, value p, kind 'max', 'min' or 'inflection'."""

    z: float
    p: float
    kind: str


@runtime_checkable
class PressureCurve(Protocol):
    """What the loop needs from an equilibrium-pressure curve."""

    def p(self, z: ArrayLike) -> Any: ...

    def dpdz(self, z: ArrayLike) -> Any: ...

    def extrema(self, z_in: float, z_out: float) -> list[CurveExtremum]:
        """Zeros of dp/dz strictly inside (z_in, z_out), sorted by z."""
        ...


class PowerLawCurve:
    """The paper's p*(z) = 1 - z + a_mo/(z1 - z)^3 - a_mi/(8 z^3), with exact extrema."""

    def __init__(self, a_mi: float, a_mo: float, z1: float):
        # computed once: the loop asks for the extrema several times
        self._extrema = model.extrema(a_mi, a_mo, z1).as_list()  # also validates
        self.a_mi, self.a_mo, self.z1 = float(a_mi), float(a_mo), float(z1)

    def p(self, z: ArrayLike) -> Any:
        return model.p_star(z, self.a_mi, self.a_mo, self.z1)

    def dpdz(self, z: ArrayLike) -> Any:
        return model.dp_star_dz(z, self.a_mi, self.a_mo, self.z1)

    def extrema(self, z_in: float, z_out: float) -> list[CurveExtremum]:
        return [CurveExtremum(e["z"], e["p"], e["kind"]) for e in self._extrema if z_in < e["z"] < z_out]

    def __repr__(self) -> str:
        return f"PowerLawCurve(a_mi={self.a_mi!r}, a_mo={self.a_mo!r}, z1={self.z1!r})"


class SampledCurve:
    """A not-a-knot cubic spline through samples (z_i, p_i), z strictly increasing.

    Evaluation outside [z_0, z_n] raises BadInput: the loop must not extrapolate.
    """

    def __init__(self, z: ArrayLike, p: ArrayLike):
        from scipy.interpolate import CubicSpline

        z = np.asarray(z, dtype=float)
        p = np.asarray(p, dtype=float)
        if z.ndim != 1 or z.shape != p.shape or z.size < 4:
            raise BadInput("z", f"shape {z.shape}", "z and p must be 1-d of equal length >= 4")
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(p))):
            raise BadInput("p", "non-finite sample", "samples must be finite")
        if np.any(np.diff(z) <= 0):
            raise BadInput("z", "not increasing", "sample heights must be strictly increasing")
        self._spline = CubicSpline(z, p)
        self._dspline = self._spline.derivative()
        self.z_lo, self.z_hi = float(z[0]), float(z[-1])

    def _check(self, z: ArrayLike) -> np.ndarray:
        z = np.asarray(z, dtype=float)
        tol = 1e-12 * max(1.0, abs(self.z_hi))
        if np.any(z < self.z_lo - tol) or np.any(z > self.z_hi + tol):
            raise BadInput("z", "outside the sampled range",
                           f"must lie in [{self.z_lo}, {self.z_hi}] (no extrapolation)")
        return np.clip(z, self.z_lo, self.z_hi)

    def p(self, z: ArrayLike) -> Any:
        v = self._spline(self._check(z))
        return v.item() if np.ndim(v) == 0 else v

    def dpdz(self, z: ArrayLike) -> Any:
        v = self._dspline(self._check(z))
        return v.item() if np.ndim(v) == 0 else v

    def extrema(self, z_in: float, z_out: float) -> list[CurveExtremum]:
        """Exact zeros of the spline's derivative (piecewise quadratic): no sampling gap.

        Kind from the second derivative; |p''| below 1e-9 of its typical size
        (a double root of p') is an inflection.
        """
        self._check([z_in, z_out])
        roots = np.asarray(self._dspline.roots(extrapolate=False), dtype=float)
        roots = np.unique(roots[np.isfinite(roots) & (roots > z_in) & (roots < z_out)])
        d2 = self._spline.derivative(2)
        scale = float(np.max(np.abs(d2(np.linspace(z_in, z_out, 257))))) or 1.0
        out = []
        for z in roots:
            c = float(d2(z))
            kind = "inflection" if abs(c) <= 1e-9 * scale else ("max" if c < 0 else "min")
            out.append(CurveExtremum(float(z), float(self._spline(z)), kind))
        return out


# --------------------------------------------------------------------------- the loop

class Event(StrEnum):
    """What happens at a path point (the values are the names `PathPoint.event` carries)."""

    START = "start"
    OUTER_RELEASE = "outer_release"                    # the outer stop lets go
    INNER_RELEASE = "inner_release"                    # the inner contact lets go (lumen opens)
    INNER_REACHED = "inner_reached"                    # inner contact reached along a branch
    OUTER_REACHED = "outer_reached"                    # outer stop reached along a branch
    INNER_REACHED_BY_JUMP = "inner_reached_by_jump"
    OUTER_REACHED_BY_JUMP = "outer_reached_by_jump"
    LAND_ON_BRANCH_BY_JUMP = "land_on_branch_by_jump"  # a jump caught by a stable branch
    BRANCH_END = "branch_end"                          # a stable branch ends: a jump starts here
    CLOSING_START = "closing_start"                    # point 2 when the lumen closes smoothly
    P_MAX = "p_max"
    P_MIN = "p_min"
    P_END = "p_end"

    @property
    def reaches_inner(self) -> bool:
        return self in (Event.INNER_REACHED, Event.INNER_REACHED_BY_JUMP)

    @property
    def reaches_outer(self) -> bool:
        return self in (Event.OUTER_REACHED, Event.OUTER_REACHED_BY_JUMP)

    @property
    def by_jump(self) -> bool:
        return self in (Event.INNER_REACHED_BY_JUMP, Event.OUTER_REACHED_BY_JUMP,
                        Event.LAND_ON_BRANCH_BY_JUMP)


class Where(Enum):
    """Where the membrane rests: on one of the two contacts or on a stable branch."""

    INNER = "inner"
    OUTER = "outer"
    BRANCH = "branch"


@dataclass(frozen=True)
class _State:
    """The membrane's state: where, the monotone piece index, the height z."""

    where: Where
    piece: int
    z: float


@dataclass(frozen=True)
class _Jump:
    """A snap-through at constant pressure: whether it left from / landed on a contact."""

    from_contact: bool
    to_contact: bool


_LANDING_EVENT = {Where.INNER: Event.INNER_REACHED_BY_JUMP, Where.OUTER: Event.OUTER_REACHED_BY_JUMP,
                  Where.BRANCH: Event.LAND_ON_BRANCH_BY_JUMP}


@dataclass(frozen=True)
class PathPoint:
    """A state on the loop: label '1'..'5' (or '' for unnumbered), event, z, p."""

    point: str
    event: Event
    z: float
    p: float


@dataclass(frozen=True)
class Loop:
    """One quasi-static pneumatic cycle of one section.

    path: the event points in order (see the module docstring for labels).
    dense_z, dense_p: the whole path sampled for plotting (branches sampled,
        jumps and contact segments as straight lines).
    p_close: pressure at which inner contact is reached (lumen closes), or None
        if the cycle never closes it. p_open: pressure at which inner contact is
        released (lumen opens), or None. p_outer_release / p_outer_reached: the
        pressures at which the outer stop is left / regained (None if not).
    loop_area: |closed integral of p dz| over the cycle (work per cycle per unit
        area, units k_e z0^2); exact for contacts and jumps, 64-point
        Gauss-Legendre on branch pieces.
    classification / zero_pressure_state: see `Classification`, `ZeroPressureState`.
    n_jumps: snap-through jumps in the cycle.
    from_rest: True if point 1 is the rest state reached from the natural height;
        False if the cycle from rest did not return to it (a bistable rest
        state) and the reported cycle is the periodic one that follows.
    latches_closed: the lumen closed and did not reopen above p = 0 (p_open <= 0,
        or not at all within this cycle): suction is needed to reopen it.
    """

    curve: Any
    z_in: float
    z_out: float
    p_max: float
    p_min: float
    path: list[PathPoint]
    dense_z: np.ndarray
    dense_p: np.ndarray
    p_close: float | None
    p_open: float | None
    p_outer_release: float | None
    p_outer_reached: float | None
    loop_area: float
    classification: Classification
    zero_pressure_state: ZeroPressureState
    latches_closed: bool
    n_jumps: int
    from_rest: bool = True
    extrema: list[CurveExtremum] = field(default_factory=list)

    def point(self, label: str) -> PathPoint | None:
        """The first path point with this label ('1'..'5'), or None."""
        return next((pt for pt in self.path if pt.point == label), None)


class _Tracer:
    """Event-driven quasi-static tracing over the monotone pieces of the curve.

    breaks: z_in, the extrema inside the range, z_out; p_breaks: p there;
    stable[i]: piece i (between breaks i and i+1) is decreasing, i.e. a stable branch.
    """

    def __init__(self, curve: PressureCurve, z_in: float, z_out: float):
        self.curve = curve
        self.z_in, self.z_out = z_in, z_out
        self.extrema = list(curve.extrema(z_in, z_out))
        self.breaks = [z_in] + [e.z for e in self.extrema] + [z_out]
        self.p_breaks = [float(curve.p(z)) for z in self.breaks]
        # the direction of each piece from its midpoint (robust: no zero of dp/dz inside)
        self.stable = [float(curve.dpdz(0.5 * (a + b))) < 0 for a, b in zip(self.breaks[:-1], self.breaks[1:])]
        self.n_pieces = len(self.breaks) - 1
        self.events: list[tuple[Event, float, float]] = []
        self.dense: list[tuple[float, float]] = []
        self.integral = 0.0   # of p dz along the path
        self.jumps: list[_Jump] = []

    # -- geometry of the curve
    def _root(self, p: float, lo: float, hi: float) -> float:
        """z in [lo, hi] with p(z) = p; p(z) - p changes sign there."""
        from scipy.optimize import brentq

        f = lambda t: float(self.curve.p(t)) - p  # noqa: E731
        f_lo, f_hi = f(lo), f(hi)
        if f_lo == 0:
            return lo
        if f_hi == 0:
            return hi
        if f_lo * f_hi > 0:  # rounding at a piece end: take the closer end
            return lo if abs(f_lo) < abs(f_hi) else hi
        return brentq(f, lo, hi, xtol=1e-14, rtol=4 * np.finfo(float).eps, maxiter=200)

    def _piece_of(self, z: float, going_up: bool) -> int:
        """Index of the piece containing z; at a breakpoint, the one in the direction of travel."""
        for i in range(self.n_pieces):
            lo, hi = self.breaks[i], self.breaks[i + 1]
            if (going_up and lo <= z < hi) or (not going_up and lo < z <= hi):
                return i
        return self.n_pieces - 1 if going_up else 0

    # -- recording the path
    def _add(self, z: float, p: float) -> None:
        if not self.dense or self.dense[-1] != (z, p):
            self.dense.append((z, p))

    def _event(self, event: Event, z: float, p: float) -> None:
        self.events.append((event, z, p))

    def _follow(self, za: float, zb: float) -> None:
        """Follow the curve from za to zb: dense samples and the integral of p dz."""
        if za == zb:
            return
        zz = np.linspace(za, zb, _BRANCH_SAMPLES)
        for z, p in zip(zz, np.asarray(self.curve.p(zz), dtype=float)):
            self._add(float(z), float(p))
        mid, half = 0.5 * (za + zb), 0.5 * (zb - za)
        self.integral += half * float(np.dot(_GL_W, np.asarray(self.curve.p(mid + half * _GL_X), dtype=float)))

    # -- jumps
    def _jump(self, z_from: float, p: float, inward: bool, from_contact: bool) -> _State:
        """Snap through at constant p from z_from; the first stable state in that direction catches it.

        Inward, a stable piece catches the membrane where its left end lies at or
        above p; outward, where its right end lies at or below p; else the contact.
        """
        if inward:
            for j in range(self._piece_of(z_from, going_up=False), -1, -1):
                lo, hi = self.breaks[j], min(self.breaks[j + 1], z_from)
                if self.stable[j] and self.p_breaks[j] >= p and hi > lo:
                    return self._land(z_from, p, from_contact, _State(Where.BRANCH, j, self._root(p, lo, hi)))
            return self._land(z_from, p, from_contact, _State(Where.INNER, 0, self.z_in))
        for j in range(self._piece_of(z_from, going_up=True), self.n_pieces):
            lo, hi = max(self.breaks[j], z_from), self.breaks[j + 1]
            if self.stable[j] and self.p_breaks[j + 1] <= p and hi > lo:
                return self._land(z_from, p, from_contact, _State(Where.BRANCH, j, self._root(p, lo, hi)))
        return self._land(z_from, p, from_contact, _State(Where.OUTER, self.n_pieces - 1, self.z_out))

    def _land(self, z_from: float, p: float, from_contact: bool, to: _State) -> _State:
        if to.where is Where.BRANCH and to.z in (self.z_in, self.z_out):   # landed exactly on a contact
            to = _State(Where.INNER if to.z == self.z_in else Where.OUTER, to.piece, to.z)
        self.jumps.append(_Jump(from_contact, to.where is not Where.BRANCH))
        self.integral += p * (to.z - z_from)
        self._add(to.z, p)
        self._event(_LANDING_EVENT[to.where], to.z, p)
        return to

    # -- the driver
    def leg(self, state: _State, p_from: float, p_to: float) -> _State:
        """Move p monotonically from p_from to p_to; returns the final state."""
        p = p_from
        up = p_to > p_from
        last = self.n_pieces - 1
        for _ in range(4 * (self.n_pieces + 2) + 8):  # each pass consumes an event; the bound guards bugs
            if p == p_to:
                return state
            where, i, z = state.where, state.piece, state.z
            if where is Where.OUTER:   # held by the stop while p <= p(z_out)
                p_release = self.p_breaks[-1]
                if not up or p_to <= p_release:
                    self._add(z, p_to)
                    return state
                self._add(z, p_release)
                p = p_release
                self._event(Event.OUTER_RELEASE, z, p)
                state = (_State(Where.BRANCH, last, z) if self.stable[last]
                         else self._jump(z, p, inward=True, from_contact=True))
            elif where is Where.INNER:   # held by the contact while p >= p(z_in)
                p_release = self.p_breaks[0]
                if up or p_to >= p_release:
                    self._add(z, p_to)
                    return state
                self._add(z, p_release)
                p = p_release
                self._event(Event.INNER_RELEASE, z, p)
                state = (_State(Where.BRANCH, 0, z) if self.stable[0]
                         else self._jump(z, p, inward=False, from_contact=True))
            elif up:   # on the stable branch of piece i, p = p(z): z moves to the piece's left end
                z_end, p_end = self.breaks[i], self.p_breaks[i]
                if p_to <= p_end:
                    z_new = self._root(p_to, z_end, z)
                    self._follow(z, z_new)
                    return _State(Where.BRANCH, i, z_new)
                self._follow(z, z_end)
                p = p_end
                if i == 0:
                    state = _State(Where.INNER, 0, z_end)
                    self._event(Event.INNER_REACHED, z_end, p)
                elif self.stable[i - 1]:   # an inflection: the branch goes on
                    state = _State(Where.BRANCH, i - 1, z_end)
                else:
                    self._event(Event.BRANCH_END, z_end, p)
                    state = self._jump(z_end, p, inward=True, from_contact=False)
            else:   # on the branch, p falling: z moves to the piece's right end
                z_end, p_end = self.breaks[i + 1], self.p_breaks[i + 1]
                if p_to >= p_end:
                    z_new = self._root(p_to, z, z_end)
                    self._follow(z, z_new)
                    return _State(Where.BRANCH, i, z_new)
                self._follow(z, z_end)
                p = p_end
                if i == last:
                    state = _State(Where.OUTER, i, z_end)
                    self._event(Event.OUTER_REACHED, z_end, p)
                elif self.stable[i + 1]:
                    state = _State(Where.BRANCH, i + 1, z_end)
                else:
                    self._event(Event.BRANCH_END, z_end, p)
                    state = self._jump(z_end, p, inward=False, from_contact=False)
        from .errors import InternalError

        raise InternalError("hysteresis tracing did not terminate")

    def start_state(self, z_rest: float = 1.0) -> _State:
        """The p = 0 state reached by relaxing from the natural height (clipped to the contacts)."""
        z = min(max(z_rest, self.z_in), self.z_out)
        f = float(self.curve.p(z))
        self._add(z, 0.0)
        if z == self.z_out and f >= 0:
            return _State(Where.OUTER, self.n_pieces - 1, z)
        if z == self.z_in and f <= 0:
            return _State(Where.INNER, 0, z)
        if f == 0 and float(self.curve.dpdz(z)) < 0:
            return _State(Where.BRANCH, self._piece_of(z, True), z)
        # the free relaxation at p = 0 is not a pressure-driven jump: `reset` forgets it
        return self._jump(z, 0.0, inward=f < 0, from_contact=False)

    def reset(self, state: _State) -> None:
        """Forget the traced path; continue from `state` at p = 0."""
        self.events, self.jumps, self.integral = [], [], 0.0
        self.dense = [(state.z, 0.0)]


def default_pressure_range(curve: PressureCurve, z_in: float, z_out: float) -> tuple[float, float]:
    """(p_max, p_min) beyond every switching pressure by 10 % of their spread (at least 0.05).

    The switching pressures are p(z_in), p(z_out) and the extremum values
    inside the contact range; p_max > 0 > p_min always.
    """
    crit = [float(curve.p(z_in)), float(curve.p(z_out))] + [e.p for e in curve.extrema(z_in, z_out)]
    hi, lo = max(crit), min(crit)
    pad = max(0.1 * (hi - lo), 0.05)
    return max(hi + pad, pad), min(lo - pad, -pad)


def _label(events: list[tuple[Event, float, float]]) -> list[PathPoint]:
    """Number the paper's points 2-5 on the cycle's events (1 is the start, already labelled)."""
    labels = ["1"] + [""] * (len(events) - 1)
    events = list(events)
    i3 = next((k for k, e in enumerate(events) if e[0].reaches_inner), None)
    if i3 is not None:
        labels[i3] = "3"
        if events[i3][0].by_jump:   # point 2: where the closing jump starts
            labels[i3 - 1] = labels[i3 - 1] or "2"
        else:                        # reached smoothly: 2 coincides with 3
            events.insert(i3, (Event.CLOSING_START, events[i3][1], events[i3][2]))
            labels.insert(i3, "2")
    i4 = next((k for k, e in enumerate(events) if e[0] is Event.INNER_RELEASE), None)
    if i4 is not None:
        labels[i4] = "4"
        i5 = next((k for k in range(i4 + 1, len(events)) if events[k][0].reaches_outer), None)
        if i5 is not None:
            labels[i5] = "5"
    return [PathPoint(lab, ev, float(z), float(p)) for lab, (ev, z, p) in zip(labels, events)]


def _classify(p_close: float | None, jumps: list[_Jump]) -> Classification:
    if p_close is None:
        return Classification.DOES_NOT_CLOSE
    if not jumps:
        return Classification.NO_HYSTERESIS
    if all(j.from_contact and j.to_contact for j in jumps):
        return Classification.LATCHING
    return Classification.INTERIOR_BRANCH


def hysteresis_loop(curve: PressureCurve, z_in: float = 0.25, z_out: float = 1.25,
                    p_max: float | None = None, p_min: float | None = None,
                    z_rest: float = 1.0) -> Loop:
    """Trace one cycle 0 -> p_max -> p_min -> 0 of `curve` between the contacts; see `Loop`.

    z_in < z_out in the curve's units; p_max >= 0 >= p_min (defaults from
    `default_pressure_range`). For a `PowerLawCurve` also z_out < z1.
    z_rest: the unpressurised natural height the cycle starts relaxing from
    (1 in units of z0; clipped to the contacts).
    """
    if not isinstance(z_rest, (int, float)) or not math.isfinite(z_rest):
        raise BadInput("z_rest", z_rest, "must be a finite number")
    for name, v in (("z_in", z_in), ("z_out", z_out)):
        if not isinstance(v, (int, float)) or not math.isfinite(v):
            raise BadInput(name, v, "must be a finite number")
    if z_in <= 0:
        raise BadInput("z_in", z_in, "must be > 0")
    if z_out <= z_in:
        raise BadInput("z_out", z_out, f"must be > z_in = {z_in}")
    if isinstance(curve, PowerLawCurve):
        model.validate_bounds(curve.z1, z_in, z_out)
    d_max, d_min = default_pressure_range(curve, z_in, z_out)
    p_max = d_max if p_max is None else p_max
    p_min = d_min if p_min is None else p_min
    for name, v in (("p_max", p_max), ("p_min", p_min)):
        if not isinstance(v, (int, float)) or not math.isfinite(v):
            raise BadInput(name, v, "must be a finite number")
    if p_max < 0:
        raise BadInput("p_max", p_max, "must be >= 0 (the cycle first raises p from 0)")
    if p_min > 0:
        raise BadInput("p_min", p_min, "must be <= 0 (the cycle then lowers p below 0)")

    tr = _Tracer(curve, float(z_in), float(z_out))
    state = tr.start_state(float(z_rest))
    from_rest = True
    # A bistable rest state (e.g. relaxed onto the inner contact) may not be regained after
    # one cycle; the cycle after it is periodic (p_min beyond all switching pressures leaves
    # one state), so report that one. Three passes bound user-chosen narrow ranges.
    for _ in range(3):
        start = state
        tr.reset(start)
        events: list[tuple[Event, float, float]] = [(Event.START, start.z, 0.0)]
        for p_from, p_to, end in ((0.0, p_max, Event.P_MAX), (p_max, p_min, Event.P_MIN),
                                  (p_min, 0.0, Event.P_END)):
            n_before = len(tr.events)
            state = tr.leg(state, p_from, p_to)
            events += tr.events[n_before:]
            events.append((end, state.z, p_to))
        if state.where is start.where and abs(state.z - start.z) <= 1e-12 * max(1.0, abs(start.z)):
            break
        from_rest = False

    path = _label(events)
    p_close = next((pt.p for pt in path if pt.point == "3"), None)
    p_open = next((pt.p for pt in path if pt.event is Event.INNER_RELEASE), None)
    dense = np.array(tr.dense, dtype=float)
    return Loop(
        curve=curve, z_in=float(z_in), z_out=float(z_out), p_max=float(p_max), p_min=float(p_min),
        path=path, dense_z=dense[:, 0], dense_p=dense[:, 1], p_close=p_close, p_open=p_open,
        p_outer_release=next((pt.p for pt in path if pt.event is Event.OUTER_RELEASE), None),
        p_outer_reached=next((pt.p for pt in path if pt.point == "5"), None),
        loop_area=abs(tr.integral), classification=_classify(p_close, tr.jumps),
        zero_pressure_state=zero_pressure_state(p_close, p_open),
        latches_closed=p_close is not None and (p_open is None or p_open <= 0),
        n_jumps=len(tr.jumps), from_rest=from_rest, extrema=tr.extrema,
    )


# --------------------------------------------------------------------------- two sections

@dataclass(frozen=True)
class SectionEvent:
    """A switching event of one section: section 'left'/'right', event 'close'/'open', physical p."""

    section: str
    event: str
    pressure: float


@dataclass(frozen=True)
class SequenceVerdict:
    """The order of events when both sections see the same chamber pressure.

    closing_order / opening_order: sections in the order they close while p
    rises / open while p falls ('left' first on a tie is not assumed: a tie
    makes `peristaltic` False). peristaltic: the same section closes first and
    opens first (then the other section squeezes the trapped fluid away and
    the first refills from its side); direction 'left_to_right',
    'right_to_left' or 'none'. p_high / p_low: the two controller levels (see
    `two_section_sequence`), in the physical units of the scales.
    """

    events: list[SectionEvent]
    closing_order: list[str]
    opening_order: list[str]
    peristaltic: bool
    direction: str
    p_high: float | None
    p_low: float | None
    safety_factor: float
    reason: str


class SequenceReason(Enum):
    """Why two sections do or do not pump; `message` gives the sentence the reports print."""

    TIE = "both sections switch at the same pressure: no ordering, no net flow"
    PERISTALTIC = ("{first} closes first and opens first: closing, {second} then squeezes the fluid "
                   "out on its far side; opening, {first} refills from its side while {second} is "
                   "still closed: net flow {first} to {second}")
    REVERSED = ("the section that closes first opens last: the stroke's flow is reversed on "
                "depressurising, no net flow")
    NEVER_SWITCHES = "{missing} section never closes and reopens within its cycle"

    def message(self, first: str = "", second: str = "", missing: str = "") -> str:
        return self.value.format(first=first, second=second, missing=missing)


_REASONS = tuple(SequenceReason)


@dataclass(frozen=True)
class SequenceArrays:
    """`two_section_sequence` for D pairs of sections, as arrays (D,).

    right_close, right_open, left_close, left_open: the physical switching
    pressures (scale x loop pressure); left_closes_first / left_opens_first:
    the closing and opening orders (a tie puts left first, as a stable sort
    would); peristaltic; reason: codes into `tuple(SequenceReason)`; p_high,
    p_low: the controller levels (physical units).
    """

    right_close: np.ndarray
    right_open: np.ndarray
    left_close: np.ndarray
    left_open: np.ndarray
    left_closes_first: np.ndarray
    left_opens_first: np.ndarray
    peristaltic: np.ndarray
    reason: np.ndarray
    p_high: np.ndarray
    p_low: np.ndarray
    safety_factor: float

    @cached_property
    def _lists(self) -> tuple[list, ...]:
        # Python lists once: indexing them is much cheaper than numpy scalars, row by row
        return tuple(a.tolist() for a in (self.right_close, self.right_open, self.left_close, self.left_open,
                                          self.left_closes_first, self.left_opens_first, self.peristaltic,
                                          self.reason, self.p_high, self.p_low))

    def verdict(self, i: int) -> SequenceVerdict:
        """Row i as a SequenceVerdict."""
        rc, ro, lc, lo, lcf, lof, per, reason, hi, low = (v[i] for v in self._lists)
        close_order, open_order, direction, text = _orders(lcf, lof, per, reason)
        closes = [SectionEvent("left", "close", lc), SectionEvent("right", "close", rc)]
        opens = [SectionEvent("left", "open", lo), SectionEvent("right", "open", ro)]
        events = (closes if lcf else closes[::-1]) + (opens if lof else opens[::-1])
        return SequenceVerdict(events=events, closing_order=list(close_order), opening_order=list(open_order),
                               peristaltic=per, direction=direction, p_high=hi, p_low=low,
                               safety_factor=self.safety_factor, reason=text)

    def text_columns(self) -> tuple[list, list, list, list, list]:
        """Columns (D,) of the verdicts' peristaltic, direction, closing_order, opening_order and
        reason, as `verdict(i)` gives them (the orders as new lists), without the verdict objects."""
        lcf, lof, per, reason = self._lists[4:8]
        rows = [_orders(*key) for key in zip(lcf, lof, per, reason)]
        return (list(per), [r[2] for r in rows], [list(r[0]) for r in rows], [list(r[1]) for r in rows],
                [r[3] for r in rows])


@functools.lru_cache(maxsize=None)
def _orders(lcf: bool, lof: bool, per: bool, reason: int) -> tuple[tuple[str, str], tuple[str, str], str, str]:
    """(closing order, opening order, direction, reason sentence) of one pair of sections from the
    order flags and the reason code (a handful of distinct keys: computed once each)."""
    close_order = ("left", "right") if lcf else ("right", "left")
    open_order = ("left", "right") if lof else ("right", "left")
    direction = ("left_to_right" if lcf else "right_to_left") if per else "none"
    return close_order, open_order, direction, _REASONS[reason].message(*close_order)


def sequence_arrays(right_close, right_open, left_close, left_open, right_scale=1.0, left_scale=1.0,
                    safety_factor: float = 1.2) -> SequenceArrays:
    """Two sections on one chamber pressure, D pairs at once; see `two_section_sequence`.

    The four switching pressures are loop pressures (arrays (D,), every
    section closing and reopening); the scales (D,) or scalars convert them
    to physical pressures.
    """
    rs, ls = (np.broadcast_to(np.asarray(v, dtype=float), np.shape(right_close)) for v in
              (right_scale, left_scale))
    for name, v in (("right_scale", rs), ("left_scale", ls)):
        if not np.all(np.isfinite(v) & (v > 0)):
            raise BadInput(name, "non-positive or non-finite", "must be a finite number > 0")
    if not math.isfinite(safety_factor) or safety_factor < 1:
        raise BadInput("safety_factor", safety_factor, "must be a finite number >= 1")
    rc, ro = rs * np.asarray(right_close, float), rs * np.asarray(right_open, float)
    lc, lo = ls * np.asarray(left_close, float), ls * np.asarray(left_open, float)
    left_closes_first = lc <= rc
    left_opens_first = lo >= ro
    tie = (lc == rc) | (lo == ro)
    peristaltic = ~tie & (left_closes_first == left_opens_first)
    reason = np.where(tie, _REASONS.index(SequenceReason.TIE),
                      np.where(peristaltic, _REASONS.index(SequenceReason.PERISTALTIC),
                               _REASONS.index(SequenceReason.REVERSED))).astype(np.int8)
    # controller levels: the switching window [P_o, P_c] widened about its centre
    p_c, p_o = np.maximum(lc, rc), np.minimum(lo, ro)
    c, h = 0.5 * (p_c + p_o), 0.5 * (p_c - p_o)
    h = np.where(h <= 0, 0.05 * np.maximum(np.abs(c), np.maximum(ls, rs)), h)
    return SequenceArrays(right_close=rc, right_open=ro, left_close=lc, left_open=lo,
                          left_closes_first=left_closes_first, left_opens_first=left_opens_first,
                          peristaltic=peristaltic, reason=reason, p_high=c + safety_factor * h,
                          p_low=c - safety_factor * h, safety_factor=float(safety_factor))


def two_section_sequence(right_loop, left_loop, right_scale: float = 1.0,
                         left_scale: float = 1.0, safety_factor: float = 1.2) -> SequenceVerdict:
    """Two sections (left: usually magnet-free, right: the design) on one chamber pressure.

    right_loop, left_loop: anything with p_close and p_open (a `Loop`, a
    `loops.LoopSummary`). Physical switching pressure = scale x loop pressure
    (scale = k_e z0 in Pa of each section; 1 keeps it non-dimensional).
    Pressurising, a section closes at its p_close; depressurising, it opens at
    its p_open. peristaltic: the same section closes first and opens first
    (a tie in either order is not peristaltic).

    Controller levels. With P_c = the last closing pressure (max of the two
    p_close) and P_o = the last opening pressure (min of the two p_open), the
    switching window [P_o, P_c] is widened about its centre by the safety
    factor: c = (P_c + P_o)/2, h = (P_c - P_o)/2, p_high = c + sf h,
    p_low = c - sf h (so each level lies (sf - 1) h beyond its switching
    pressure). If the window is degenerate (h <= 0) h is replaced by
    0.05 max(|c|, scale) so the levels still straddle the switching pressure.
    """
    for name, v in (("right_scale", right_scale), ("left_scale", left_scale)):
        if not math.isfinite(v) or v <= 0:
            raise BadInput(name, v, "must be a finite number > 0")
    if not math.isfinite(safety_factor) or safety_factor < 1:
        raise BadInput("safety_factor", safety_factor, "must be a finite number >= 1")
    missing = [n for n, lp in (("left", left_loop), ("right", right_loop))
               if lp.p_close is None or lp.p_open is None]
    if missing:
        return SequenceVerdict([], [], [], False, "none", None, None, safety_factor,
                               SequenceReason.NEVER_SWITCHES.message(missing=" and ".join(missing)))
    arrays = sequence_arrays(np.array([right_loop.p_close]), np.array([right_loop.p_open]),
                             np.array([left_loop.p_close]), np.array([left_loop.p_open]),
                             right_scale, left_scale, safety_factor)
    return arrays.verdict(0)
