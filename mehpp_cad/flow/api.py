"""`simulate`: one design's flow at one operating point, by the chosen tier.

Tiers: `quasi-static` (the closed-form limit of `quasistatic`, instant; mean
flow = its net volume x frequency, so frequency only scales it), `lumped`
(one cell per section, BDF to the periodic state), `cells` (the N-cell chain
with the axial coupling; its transient from rest through one warm-up cycle at
ten times its tolerance, `CELLS_WARMUP_CYCLES`).
"""

from __future__ import annotations

import enum
import time

import numpy as np

from ..design import Design
from ..verdict import SectionVerdict
from .integrate import CycleRecord, Periodicity, StepSizeUnderflow, integrate_cycles
from .metrics import FlowResult, section_times
from .network import PumpModel
from .quasistatic import quasi_static_cycle
from .setup import FlowSettings, pump_model

__all__ = ["Tier", "simulate", "simulate_model", "design_verdict", "flow_section_model", "DEFAULT_RTOL", "CELLS_RTOL",
           "CELLS_WARMUP_CYCLES", "CELLS_WARMUP_RTOL_FACTOR"]


#: the dynamic tiers' solver tolerance: on the baseline the lumped tier's net volume per cycle
#: is within 2e-4 of rtol 1e-6's (bench simulate), a 20-point frequency sweep 0.5 % of rtol
#: 1e-5's at its worst point, at a quarter of 1e-5's steps
DEFAULT_RTOL = 1e-4
#: the cells tier's: at its default resolution (`setup.DEFAULT_CELL_LENGTH`) the baseline's net volume
#: per cycle at rtol 1e-3 is within 1e-3 of rtol 1e-5's (bench simulate), at a third of 1e-4's steps
CELLS_RTOL = 1e-3
#: the cells tier's warm-up: its first cycle from rest at 10 x its rtol (`integrate_cycles`'
#: warmup_cycles), the periodicity test on the cycles after it only. From rest the baseline's
#: 32 + 48 chain needs 5 cycles at rtol 1e-3 to agree; after one cycle at 1e-2 (a third of the
#: steps) it needs 2: 14434 -> 6768 steps, 1673.52 -> 1673.56 uL (64 + 96 at 1e-4: ~1674). At
#: other operating points it saves or costs up to ~15 % of the steps (README)
CELLS_WARMUP_CYCLES = 1
CELLS_WARMUP_RTOL_FACTOR = 10.0


#: a run whose step size underflows (the stepper cannot pass an event at its tolerance) is redone
#: at the tolerance / RETRY_RTOL_FACTOR, at most RETRY_ATTEMPTS times, and the result says the
#: tolerance it ran at (solver_rtol). Measured: a random design of bench flow_tiers (random17,
#: 32 + 48 cells) underflowed at rtol 1e-3 and 3e-3 before the warm-up cycle existed, and ran
#: at 3e-4 (-132.0 uL; -131.1 at 1e-4)
RETRY_RTOL_FACTOR = 3.0
RETRY_ATTEMPTS = 2


class Tier(enum.Enum):
    QUASI_STATIC = "quasi-static"
    LUMPED = "lumped"
    CELLS = "cells"


def flow_section_model(design: Design, requested: str | None = None) -> str:
    """The section model whose laws one design's flow runs on: `requested`, else the design's
    section.model, with `auto` resolved by the frame's domain: the screens' fast frame where a
    beam model of the walls holds, the FE where it does not (a rectangular lumen whose wall beside
    the magnet is under `frame.SHORT_WALL` thicknesses). bench flow_tiers measures the frame's laws
    against the FE's on the net volume per cycle: within a few % of the stroke for the beams, up
    to tens of % for the narrow walls (README: *Which tier to trust*); the FE costs about a minute
    per design, once (its curves are stored). Sweeps keep the frame (their verdicts are the screen's)."""
    name = requested if requested is not None else design.section.model
    if name != "auto" or design.channel.cross_section != "rectangular":
        return name
    from ..section.frame import FrameDomain, design_domain

    return "fe" if design_domain(design) is FrameDomain.SHORT_WALL else name


def design_verdict(design: Design, section_model: str | None = None) -> SectionVerdict:
    """The section verdict the flow model takes its laws from (magnet curves from the screen), by
    `flow_section_model(design, section_model)`."""
    from ..screen import magnet_curves
    from ..verdict import section_verdict

    c = magnet_curves(design)
    return section_verdict(design, c.z, c.closing, c.opening, model=flow_section_model(design, section_model))


def _section_volumes(model: PumpModel, v: np.ndarray) -> dict[str, np.ndarray]:
    out = {}
    for k, name in enumerate(model.section_names or [f"s{k}" for k in range(len(model.laws))]):
        out[name] = v[model.cell_law == k].sum(axis=0)
    return out


#: a run that does not settle reports the means over this fraction of its cycles, the last ones
UNSETTLED_TAIL = 0.5


def _reported_cycle(run) -> tuple[CycleRecord, int, tuple[float, float] | None]:
    """(the cycle to report, cycles averaged into it, their net outlet volumes' (min, max)): the last
    cycle of a periodic run (or one of a fixed count); the mean of the last two cycles of a period-2
    run (one period of its state: its cycles alternate, and either alone is half the story); for
    one that did not settle (an irregular state: leaky valves and snapping walls under line
    inertance need not lock to the drive) the mean of its last UNSETTLED_TAIL of cycles, whose
    spread says how far one cycle's volume wanders."""
    if run.periodicity is Periodicity.PERIOD_2:
        tail = run.cycles[-2:]
    elif run.periodicity is Periodicity.NOT_REACHED and len(run.cycles) >= 4:
        tail = run.cycles[-max(2, int(len(run.cycles) * UNSETTLED_TAIL)):]
    else:
        return run.cycles[-1], 0, None
    mean = {k: float(np.mean([getattr(c, k) for c in tail]))
            for k in ("net_in", "net_out", "fwd_in", "fwd_out", "pneumatic_work", "hydraulic_work")}
    nets = [c.net_out for c in tail]
    return CycleRecord(index=tail[-1].index, **mean), len(tail), (float(min(nets)), float(max(nets)))


def simulate_model(model: PumpModel, tier: Tier, design_name: str = "", max_cycles: int = 60,
                   rtol: float | None = None, fixed_cycles: int | None = None) -> FlowResult:
    """Run a model by a tier (LUMPED and CELLS differ only in the model's cells); rtol None:
    the tier's default (CELLS_RTOL for the cells tier, DEFAULT_RTOL otherwise)."""
    if rtol is None:
        rtol = CELLS_RTOL if tier is Tier.CELLS else DEFAULT_RTOL
    t0 = time.perf_counter()
    d = model.drive
    common = dict(design=design_name, tier=tier.value, frequency=d.frequency, fluid=model.fluid.name,
                  back_pressure=model.p_out - model.p_in, p_high=d.p_high, p_low=d.p_low,
                  valve_ratios=model.valve_ratios())
    if tier is Tier.QUASI_STATIC:
        qs = quasi_static_cycle(model)
        vols = _section_volumes(model, model.volumes(qs.z))
        dv = float(np.sum(np.diff(model.volumes(qs.z), axis=1)))
        return FlowResult(**common, displaced={k: float(v.max() - v.min()) for k, v in vols.items()},
                          net_out=qs.net_out, net_in=qs.net_out + dv, fwd_out=qs.fwd_out,
                          bwd_out=qs.fwd_out - qs.net_out, fwd_in=qs.fwd_in,
                          bwd_in=qs.fwd_in - (qs.net_out + dv), peak_pressure=None,
                          pneumatic_work=None, hydraulic_work=None,
                          closing_time={k: None for k in vols}, reopening_time={k: None for k in vols},
                          periodicity="periodic", cycles=1, steps=0,
                          run_time=time.perf_counter() - t0)
    fixed = fixed_cycles is not None
    for attempt in range(RETRY_ATTEMPTS + 1):
        # consecutive cycles agree to the error control's level, not better (measured: the net
        # volume per cycle wanders by ~6e-4 of the stroke at rtol 1e-3)
        warm = dict(warmup_cycles=CELLS_WARMUP_CYCLES, warmup_rtol=CELLS_WARMUP_RTOL_FACTOR * rtol) \
            if tier is Tier.CELLS and not fixed else {}
        try:
            run = integrate_cycles(model, max_cycles=fixed_cycles if fixed else max_cycles, rtol=rtol,
                                   fixed=fixed, periodic_tol=10.0 * rtol, **warm)
            break
        except StepSizeUnderflow:
            if attempt == RETRY_ATTEMPTS:
                raise
            rtol /= RETRY_RTOL_FACTOR
    n = model.n_cells
    last, averaged, net_range = _reported_cycle(run)
    vols = _section_volumes(model, run.y[:n])
    z = model.heights(run.y[:n])
    p = run.p
    closing, reopening = {}, {}
    for k, name in enumerate(model.section_names or [f"s{k}" for k in range(len(model.laws))]):
        law = model.laws[k]
        gap = law.gap(z[model.cell_law == k]).mean(axis=0) / law.gap(np.array(law.z0))
        closing[name], reopening[name] = section_times(run.t, gap, d.period / 2)
    return FlowResult(**common, displaced={k: float(v.max() - v.min()) for k, v in vols.items()},
                      net_out=last.net_out, net_in=last.net_in, fwd_out=last.fwd_out,
                      bwd_out=last.fwd_out - last.net_out, fwd_in=last.fwd_in,
                      bwd_in=last.fwd_in - last.net_in, peak_pressure=float(np.max(np.abs(p))),
                      pneumatic_work=last.pneumatic_work, hydraulic_work=last.hydraulic_work,
                      closing_time=closing, reopening_time=reopening,
                      periodicity=run.periodicity.value, cycles=len(run.cycles), steps=run.steps,
                      solver_rtol=rtol, averaged_cycles=averaged, net_range=net_range,
                      run_time=time.perf_counter() - t0, run=run)


def simulate(design: Design, settings: FlowSettings = FlowSettings(), tier: Tier = Tier.CELLS,
             verdict: SectionVerdict | None = None, **kw) -> FlowResult:
    """One design's flow (default: the cells tier at the settings' cells, by default cells of at
    most `setup.DEFAULT_CELL_LENGTH`); the other tiers force one cell per section."""
    v = verdict if verdict is not None else design_verdict(design)
    if tier is not Tier.CELLS:
        from dataclasses import replace

        settings = replace(settings, cells_left=1, cells_right=1)
    return simulate_model(pump_model(design, v, settings), tier, design.name, **kw)
