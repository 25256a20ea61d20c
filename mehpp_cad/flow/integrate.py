"""Many cycles of a `PumpModel`: the compiled SDIRK stepper between the drive's switches, to the periodic state.

Each drive period is integrated as its four smooth segments (`Drive.corners`)
by `kernel` (two-stage L-stable SDIRK with error control on every volume and
line flow, Newton with the analytic Jacobian, the pressures as DAE
unknowns), so no step straddles a switch and sum V - Q_in + Q_out is kept to
rounding. After every cycle the cycle's net outlet volume and the state at
the cycle's end are compared with those of the previous cycle (whose end is
this cycle's start) and of the one before: the run stops at the periodic
state when consecutive cycles agree to `periodic_tol` (relative to the
largest section's stroke): the last two cycles each end where they started
(so the last, the one reported, closes) and have the same net volume; a
period-2 state (cycles n and n - 2 agree, n and n - 1 do not) is reported
as such. Optional warm-up cycles run first at a looser
tolerance: the transient from rest at a third of the steps; they are never
compared, so the periodic state is verified by at least two cycles at the
run's own tolerance.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from ..errors import InternalError
from . import kernel as K
from .network import N_EXTRA, PumpModel

__all__ = ["Periodicity", "CycleRecord", "Run", "integrate_cycles", "rest_state"]


class Periodicity(enum.Enum):
    PERIODIC = "periodic"        #: consecutive cycles agree
    PERIOD_2 = "period_2"        #: every other cycle agrees
    NOT_REACHED = "not_reached"  #: the cycle budget ran out first
    FIXED = "fixed"              #: ran the asked number of cycles without testing


class StepSizeUnderflow(InternalError):
    """The stepper's step fell below its floor: it cannot pass an event at this tolerance."""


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

    cycles: every cycle's record; t, y, p: the accepted steps over the last cycle
    (t from that cycle's start; y the state rows of `network`, p the cells' fluid
    pressures, Pa); y0, y_end: the state at the start and end of the run;
    periodicity; steps, rejected: accepted and rejected steps over the run;
    newton_iterations, newton_failures (steps cut for them), jacobian_refreshes (stages
    the simplified Newton handed to full Newton): over the run; warmup_cycles: the leading
    cycles run at the warm-up tolerance (in cycles, not in the periodicity test).
    """

    model: PumpModel
    cycles: list[CycleRecord]
    t: np.ndarray
    y: np.ndarray
    p: np.ndarray
    y0: np.ndarray
    y_end: np.ndarray
    periodicity: Periodicity
    steps: int
    rejected: int = 0
    newton_iterations: int = 0
    newton_failures: int = 0
    jacobian_refreshes: int = 0
    warmup_cycles: int = 0


def rest_state(model: PumpModel) -> np.ndarray:
    """Every cell at its equilibrium at the drive's p_low with the fluid at the inlet's pressure,
    lines at rest; with the axial coupling, the coupled chain's equilibrium (`_coupled_rest`)."""
    from .quasistatic import follow_branch

    z = np.empty(model.n_cells)
    for k, law in enumerate(model.laws):
        m = model.cell_law == k
        # from the open stop, as after filling the tube
        z[m] = follow_branch(law, law.z_out, model.drive.p_low - model.p_in)
    if model.d_x or model.t_x:
        z = _coupled_rest(model, z, model.drive.p_low - model.p_in)
    y = np.zeros(model.n_cells + N_EXTRA)
    y[:model.n_cells] = model.volumes(z)
    return y


def _coupled_rest(model: PumpModel, z: np.ndarray, p: float) -> np.ndarray:
    """Heights (m) with P_k(z_i) + (K w)_i = p in every cell, from the cells' own equilibria z.

    The ends are held at the printed height (the coupling's ghost cells), so a chain whose
    cells rest off z0 bends into it over a boundary layer of about (D_x / |dP/dz|)^(1/4); fine
    chains started from the uncoupled heights instead began with end-cell pressures of tens
    of MPa (the ghost's jump over one short cell) and the stepper could not take a first step.
    The chain relaxes by implicit pseudo-time steps, c (z_new - z) = R(z_new) with c (Pa/m)
    falling from ten times the coupling's stiffness to 0 (Newton on each), so it settles into
    the stable equilibrium next to the cells' own instead of jumping over a branch of a
    bistable cell (a stable wall has dR/dz negative definite: P falls as the wall moves out).
    """
    kmat = model.coupling_matrix().toarray()
    k_max = float(np.max(np.abs(np.diag(kmat))))
    z0 = np.array([model.laws[k].z0 for k in model.cell_law])
    masks = [model.cell_law == k for k in range(len(model.laws))]

    def wall(zz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(P(z), dP/dz) of every cell's own law."""
        pw, slope = np.empty_like(zz), np.empty_like(zz)
        for law, m in zip(model.laws, masks):
            pw[m], slope[m] = law.pressure(zz[m]), law.slope(zz[m])
        return pw, slope

    # a cell held by a stop (follow_branch gives the stop's height) sits in its contact's penalty
    r = wall(z)[0] - p
    for law, m in zip(model.laws, masks):
        z[m] += np.where(z[m] >= law.z_out, r[m], np.where(z[m] <= law.z_in, -r[m], 0.0)) / law.k_contact
    tol = 1e-9 * max(abs(p), 1.0)
    c = 10.0 * k_max
    for _ in range(400):
        z_prev = z.copy()
        ok = False
        for _ in range(30):
            pw, slope = wall(z)
            g = c * (z - z_prev) - (pw + kmat @ (z - z0) - p)
            if np.max(np.abs(g)) <= tol:
                ok = True
                break
            z = z + np.linalg.solve(np.diag(c - slope) - kmat, -g)
        if not ok:
            z, c = z_prev, 4.0 * c                     # a step too long: shorter
            continue
        if c == 0.0:
            return z
        c = 0.0 if c < 1e-6 * k_max else 0.3 * c
    residual = wall(z)[0] + kmat @ (z - z0) - p
    raise InternalError(f"no coupled rest state: residual {float(np.max(np.abs(residual))):.3g} Pa")


def _cell_strokes(model: PumpModel) -> np.ndarray:
    travel = np.array([model.laws[k].z_out - model.laws[k].z_in for k in model.cell_law])
    return model.area_rate() * travel * model.dx


def _stroke_scale(model: PumpModel) -> float:
    """The largest cell's stroke (m^3): the error control's volume scale."""
    return float(np.max(_cell_strokes(model)))


def _section_scale(model: PumpModel) -> float:
    """The largest section's stroke (m^3), its cells' together: the periodicity test's scale, so
    that the test does not tighten as the cells get finer."""
    strokes = _cell_strokes(model)
    return float(max(strokes[model.cell_law == k].sum() for k in range(len(model.laws))))


def kernel_arrays(model: PumpModel):
    """The model packed for `kernel`: (cell, laws, kmat) tuples of arrays (cached on the model)."""
    if "kernel" in model._cache:
        return model._cache["kernel"]
    n = model.n_cells
    law_of = np.asarray(model.cell_law, np.int64)
    ap = model.area_rate().astype(float)
    dx = np.asarray(model.dx, float)
    z0 = np.array([model.laws[k].z0 for k in law_of], float)
    bh2 = np.array([2.0 * model.laws[k].b * model.laws[k].h for k in law_of], float)
    rw = np.full(n, float(model.wall_damping)) / (ap * dx)
    mid = 0.5 * (dx[:-1] + dx[1:]) if n > 1 else np.zeros(0)
    lx, lc, ln = _pack_tables([law._pchip for law in model.laws])
    lzin = np.array([law.z_in for law in model.laws], float)
    lzout = np.array([law.z_out for law in model.laws], float)
    lkc = np.array([law.k_contact for law in model.laws], float)
    lb = np.array([law.b for law in model.laws], float)
    lgr = np.array([law.gap_rate for law in model.laws], float)
    # the laws' log-conductance tables (count 0: the law has none, its duct applies)
    gx, gc, gn = _pack_tables([law._log_g if law.tabulated_conductance else None for law in model.laws])
    kmat = (model.coupling_matrix().toarray() if (model.d_x or model.t_x) else np.zeros((n, n)))
    rows, cols = np.nonzero(kmat)
    reach = int(np.max(np.abs(rows - cols))) if rows.size else 0
    if reach > K.KMAT_BAND:
        raise InternalError(f"the coupling matrix reaches {reach} cells, the kernel {K.KMAT_BAND}")
    out = ((dx, ap, z0, bh2, law_of, rw, mid), (lx, lc, ln, lzin, lzout, lkc, lb, lgr, gx, gc, gn),
           np.ascontiguousarray(kmat, float))
    model._cache["kernel"] = out
    return out


def _pack_tables(tables) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-law piecewise cubics (scipy PPoly, or None) packed for the kernel: knots (padded with the
    last knot), coefficients and knot counts (0 where a law has no table)."""
    m = max([2] + [t.x.size for t in tables if t is not None])
    x, c, n = np.zeros((len(tables), m)), np.zeros((len(tables), 4, m - 1)), np.zeros(len(tables), np.int64)
    for k, t in enumerate(tables):
        if t is not None:
            n[k] = t.x.size
            x[k, :t.x.size], x[k, t.x.size:] = t.x, t.x[-1]
            c[k, :, :t.x.size - 1] = t.c
    return x, c, n


def _params(model: PumpModel, rtol: float, scale_v: float, max_step_fraction: float) -> np.ndarray:
    d = model.drive
    prm = np.zeros(K.N_PRM)
    prm[K.P_LOW], prm[K.P_HIGH], prm[K.PERIOD], prm[K.RISE] = d.p_low, d.p_high, d.period, d.rise_time
    prm[K.R_IN], prm[K.I_IN] = model.inlet.resistance, model.inlet.inertance
    prm[K.R_OUT], prm[K.I_OUT] = model.outlet.resistance, model.outlet.inertance
    prm[K.PRES_IN], prm[K.PRES_OUT] = model.p_in, model.p_out
    prm[K.UPW] = model.upwind_width
    # the line's half-cell switch is blended over the flow at which the line drops upwind_width
    prm[K.QW] = model.upwind_width / max(model.inlet.resistance, model.outlet.resistance)
    prm[K.MU], prm[K.LEAK] = model.fluid.viscosity, model.leak
    prm[K.RTOL] = rtol
    prm[K.ATOL_V] = rtol * scale_v
    prm[K.ATOL_Q] = rtol * scale_v / d.period
    prm[K.ATOL_P] = rtol * max(abs(d.p_high), abs(d.p_low), 1.0)
    prm[K.HMAX] = max_step_fraction * d.period
    prm[K.NEWTON_TOL] = 0.1
    prm[K.RE_IN], prm[K.RE_OUT] = model.inlet.reynolds_per_flow, model.outlet.reynolds_per_flow
    return prm


def consistent_pressures(model: PumpModel, y: np.ndarray, t: float = 0.0) -> np.ndarray:
    """The cells' fluid pressures (Pa) of state y at rest flow (the wall rows with dV/dt = 0)."""
    return np.asarray(model.fluid_pressure(float(t), model.heights(y[:model.n_cells])), float)


def integrate_cycles(model: PumpModel, max_cycles: int = 60, min_cycles: int = 3,
                     rtol: float = 1e-6, periodic_tol: float = 1e-6, y0: np.ndarray | None = None,
                     fixed: bool = False, max_step_fraction: float = 0.05, warmup_cycles: int = 0,
                     warmup_rtol: float | None = None) -> Run:
    """Integrate up to max_cycles periods (exactly max_cycles when fixed) from y0 (default rest).

    warmup_cycles: the first cycles run at warmup_rtol (None: rtol; looser than rtol: cheaper
    steps through the start's transient; where it cannot step through, the cycle is redone at
    rtol), counted in max_cycles, min_cycles and the run's cycles and steps but never in the
    periodicity test, which compares cycles at rtol only (at least two of them).
    """
    n = model.n_cells
    y = rest_state(model) if y0 is None else np.array(y0, float)
    start = y.copy()
    scale_v = _stroke_scale(model)
    scale_p = _section_scale(model)
    period = model.drive.period
    cell, laws, kmat = kernel_arrays(model)
    prm = _params(model, rtol, scale_v, max_step_fraction)
    warmup_cycles = max(0, min(int(warmup_cycles), max_cycles))
    prm_warm = (_params(model, warmup_rtol, scale_v, max_step_fraction) if warmup_cycles and warmup_rtol
                else prm)
    corners = np.asarray(model.drive.corners(), float)
    p = consistent_pressures(model, y)
    stats = np.zeros(K.N_STATS, np.int64)
    cap = 4096
    rec_t, rec_y, rec_p = np.empty(cap), np.empty((n + N_EXTRA, cap)), np.empty((n, cap))
    h = 1e-3 * model.drive.rise_time
    records: list[CycleRecord] = []
    # the state (volumes, line flows) at each cycle's end, ends[0] the start's: cycle c runs
    # from ends[c] to ends[c + 1]
    ends: list[np.ndarray] = [y[:n + 2].copy()]
    status = Periodicity.FIXED if fixed else Periodicity.NOT_REACHED
    for c in range(max_cycles):
        prm_c = prm_warm if c < warmup_cycles else prm
        y_cycle0, p_cycle0, h_cycle0 = y.copy(), p.copy(), h
        while True:
            rec_t[0], rec_y[:, 0], rec_p[:, 0] = c * period, y, p
            h, rec_n = K.integrate_cycle(cell, laws, kmat, prm_c, corners, c * period, y, p, h, stats,
                                         rec_t, rec_y, rec_p, 1)
            if stats[K.ST_STATUS] != 0 and prm_c is not prm:
                # the warm-up tolerance could not step through: this cycle and on at rtol
                stats[K.ST_STATUS] = 0
                prm_warm = prm_c = prm
                y[:], p[:], h = y_cycle0, p_cycle0, h_cycle0
                continue
            if stats[K.ST_STATUS] != 0:
                raise StepSizeUnderflow(f"flow integration failed in cycle {c}: step size underflow at "
                                    f"t = {rec_t[max(rec_n - 1, 0)]:.6g} s ({stats[K.ST_NEWTON_FAIL]} Newton "
                                    f"failures, {stats[K.ST_REJECTS]} rejected steps)")
            if rec_n < cap:
                break
            # the record buffers overflowed: redo the cycle with room for every step
            cap *= 4
            rec_t, rec_y, rec_p = np.empty(cap), np.empty((n + N_EXTRA, cap)), np.empty((n, cap))
            y[:], p[:], h = y_cycle0, p_cycle0, h_cycle0
        if not np.all(np.isfinite(y)):
            raise InternalError(f"flow integration gave a non-finite state in cycle {c}")
        d = y - y_cycle0
        records.append(CycleRecord(c, d[n + 2], d[n + 3], d[n + 4], d[n + 5], d[n + 6], d[n + 7]))
        ends.append(y[:n + 2].copy())
        tested = c + 1 - warmup_cycles          # cycles at rtol so far
        if fixed or c + 1 < min_cycles or tested < 2:
            continue
        # the last two cycles each end where they started, and their net volumes agree
        if (_agree(records[-1], records[-2], ends[-1], ends[-2], scale_p, period, periodic_tol)
                and _agree(records[-1], records[-2], ends[-2], ends[-3], scale_p, period, periodic_tol)):
            status = Periodicity.PERIODIC
            break
        if (tested >= 4 and _agree(records[-1], records[-3], ends[-1], ends[-3], scale_p, period,
                                   periodic_tol)
                and _agree(records[-2], records[-4], ends[-2], ends[-4], scale_p, period, periodic_tol)):
            status = Periodicity.PERIOD_2
            break
    c_last = len(records) - 1
    return Run(model=model, cycles=records, t=rec_t[:rec_n] - c_last * period, y=rec_y[:, :rec_n].copy(),
               p=rec_p[:, :rec_n].copy(), y0=start, y_end=y, periodicity=status,
               steps=int(stats[K.ST_STEPS]), rejected=int(stats[K.ST_REJECTS]),
               newton_iterations=int(stats[K.ST_NEWTON_ITERS]), newton_failures=int(stats[K.ST_NEWTON_FAIL]),
               jacobian_refreshes=int(stats[K.ST_REFRESH]), warmup_cycles=warmup_cycles)


def _agree(r1: CycleRecord, r2: CycleRecord, s1: np.ndarray, s2: np.ndarray, scale_v: float,
           period: float, tol: float) -> bool:
    n = len(s1) - 2
    dv = np.max(np.abs(s1[:n] - s2[:n])) / scale_v
    dq = np.max(np.abs(s1[n:] - s2[n:])) * period / scale_v
    dnet = abs(r1.net_out - r2.net_out) / scale_v
    return max(dv, dq, dnet) <= tol
