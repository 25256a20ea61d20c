"""Many cycles of a `PumpModel`: implicit BDF between the drive's switches, to the periodic state.

Each drive period is integrated as its four smooth segments (`Drive.corners`),
each by scipy's variable-order BDF (error control on every state, Newton with
a dense forward-difference Jacobian corrected to keep the volume invariant;
see `_conserving_jacobian`), so no step straddles a switch. A banded analytic
Jacobian is not written yet. After every cycle the cycle's net outlet volume and
the state at the cycle's start are compared with those of the previous cycle
and of the one before: the run stops at the periodic state when consecutive
cycles agree to `periodic_tol` (relative to the largest cell stroke), and a
period-2 state (cycles n and n - 2 agree, n and n - 1 do not) is reported as
such.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from ..errors import InternalError
from .network import N_EXTRA, PumpModel

__all__ = ["Periodicity", "CycleRecord", "Run", "integrate_cycles", "rest_state"]


class Periodicity(enum.Enum):
    PERIODIC = "periodic"        #: consecutive cycles agree
    PERIOD_2 = "period_2"        #: every other cycle agrees
    NOT_REACHED = "not_reached"  #: the cycle budget ran out first
    FIXED = "fixed"              #: ran the asked number of cycles without testing


@dataclass(frozen=True)
class CycleRecord:
    """One cycle's integrals (SI): volumes through each line (+ = towards the outlet), work."""

    index: int
    net_in: float
    net_out: float
    fwd_in: float
    fwd_out: float
    pneumatic_work: float
    hydraulic_work: float


@dataclass(frozen=True)
class Run:
    """The result of `integrate_cycles`.

    cycles: every cycle's record; t, y: the solver's steps over the last cycle
    (t from that cycle's start); y0, y_end: the state at the start and end of
    the run; periodicity; steps: solver steps over the run.
    """

    model: PumpModel
    cycles: list[CycleRecord]
    t: np.ndarray
    y: np.ndarray
    y0: np.ndarray
    y_end: np.ndarray
    periodicity: Periodicity
    steps: int


def rest_state(model: PumpModel) -> np.ndarray:
    """Every cell at its equilibrium at the drive's p_low with zero fluid pressure, lines at rest."""
    from .quasistatic import follow_branch

    z = np.empty(model.n_cells)
    for k, law in enumerate(model.laws):
        m = model.cell_law == k
        # from the open stop, as after filling the tube
        z[m] = follow_branch(law, law.z_out, model.drive.p_low - model.p_in)
    y = np.zeros(model.n_cells + N_EXTRA)
    y[:model.n_cells] = model.volumes(z)
    return y


def _stroke_scale(model: PumpModel) -> float:
    travel = np.array([model.laws[k].z_out - model.laws[k].z_in for k in model.cell_law])
    return float(np.max(model.area_rate() * travel * model.dx))


def integrate_cycles(model: PumpModel, max_cycles: int = 60, min_cycles: int = 3,
                     rtol: float = 1e-6, periodic_tol: float = 1e-6, y0: np.ndarray | None = None,
                     fixed: bool = False, max_step_fraction: float = 0.05) -> Run:
    """Integrate up to max_cycles periods (exactly max_cycles when fixed) from y0 (default rest)."""
    n = model.n_cells
    y = rest_state(model) if y0 is None else np.array(y0, float)
    start = y.copy()
    scale_v = _stroke_scale(model)
    period = model.drive.period
    atol = np.empty(n + N_EXTRA)
    atol[:n] = rtol * scale_v
    atol[n:n + 2] = rtol * scale_v / period
    atol[n + 2:n + 6] = rtol * scale_v
    atol[n + 6:] = rtol * scale_v * max(abs(model.drive.p_high), abs(model.drive.p_low), 1.0)
    jac = _conserving_jacobian(model, np.maximum(atol / rtol, 1e-300))
    corners = model.drive.corners()
    records: list[CycleRecord] = []
    starts: list[np.ndarray] = []
    steps = 0
    status = Periodicity.FIXED if fixed else Periodicity.NOT_REACHED
    t_last: list[np.ndarray] = []
    y_last: list[np.ndarray] = []
    for c in range(max_cycles):
        starts.append(y[:n + 2].copy())
        y_cycle0 = y.copy()
        t_last, y_last = [], []
        for a, b in zip(corners[:-1], corners[1:]):
            sol = solve_ivp(model.rhs, (c * period + a, c * period + b), y, method="BDF",
                            rtol=rtol, atol=atol, jac=jac,
                            max_step=max_step_fraction * period)
            if sol.status != 0 or not np.all(np.isfinite(sol.y)):
                raise InternalError(f"flow integration failed in cycle {c}: {sol.message}")
            steps += sol.t.size - 1
            t_last.append(sol.t - c * period)
            y_last.append(sol.y)
            y = sol.y[:, -1].copy()
        d = y - y_cycle0
        records.append(CycleRecord(c, d[n + 2], d[n + 3], d[n + 4], d[n + 5], d[n + 6], d[n + 7]))
        if fixed or c + 1 < min_cycles:
            continue
        if _agree(records[-1], records[-2], starts[-1], starts[-2], scale_v, period, periodic_tol):
            status = Periodicity.PERIODIC
            break
        if (len(records) >= 4 and _agree(records[-1], records[-3], starts[-1], starts[-3], scale_v,
                                         period, periodic_tol)
                and _agree(records[-2], records[-4], starts[-2], starts[-4], scale_v, period,
                           periodic_tol)):
            status = Periodicity.PERIOD_2
            break
    return Run(model=model, cycles=records, t=np.concatenate(t_last), y=np.concatenate(y_last, axis=1),
               y0=start, y_end=y, periodicity=status, steps=steps)


def _conserving_jacobian(model: PumpModel, scale: np.ndarray):
    """Forward-difference Jacobian whose Q_in row is rebuilt as sum(V rows) + Q_out row.

    BDF's Newton keeps the linear invariant c.y (sum V - Q_in + Q_out) only if
    c.J = 0; a difference quotient of a stiff system breaks that by ~1e-8 |J|,
    which with h |J| ~ 1e4 leaves a volume drift of 1e-6 of the stroke. Rebuilding
    one row makes c.J vanish to rounding.
    """
    n = model.n_cells
    eps = np.sqrt(np.finfo(float).eps)

    def jac(t: float, y: np.ndarray) -> np.ndarray:
        f0 = model.rhs(t, y)
        cols = n + 2           # only V and q feed the right-hand side
        j = np.zeros((y.size, y.size))
        for k in range(cols):
            h = eps * max(abs(y[k]), scale[k])
            yk = y.copy()
            yk[k] += h
            j[:, k] = (model.rhs(t, yk) - f0) / h
        j[n + 2, :] = j[:n, :].sum(axis=0) + j[n + 3, :]
        return j

    return jac


def _agree(r1: CycleRecord, r2: CycleRecord, s1: np.ndarray, s2: np.ndarray, scale_v: float,
           period: float, tol: float) -> bool:
    n = len(s1) - 2
    dv = np.max(np.abs(s1[:n] - s2[:n])) / scale_v
    dq = np.max(np.abs(s1[n:] - s2[n:])) * period / scale_v
    dnet = abs(r1.net_out - r2.net_out) / scale_v
    return max(dv, dq, dnet) <= tol
