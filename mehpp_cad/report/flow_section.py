"""The design report's flow section: how much the pump pumps (`mehpp simulate`'s tiers).

One operating point on the cells tier (1 Hz, water, default tubing, the
screen's controller levels, cells of `flow.setup.DEFAULT_CELL_LENGTH`): its
numbers and its cycle figure; and the two curves on the cells tier at
`flow.setup.COARSE_CELL_LENGTH` (a frequency sweep and a pump curve, about
15-25 s of CPU for the baseline; the one-state lumped tier would take two
seconds but is far from the cells tier, even in the direction of the flow:
bench flow_tiers). The flow runs on the screen's own section verdict, so its
drive levels and wall laws are the report's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["FlowReport", "flow_report", "add_flow_section", "CURVE_FREQUENCIES", "CURVE_BACK_PRESSURES"]

#: the report's frequency sweep (Hz) and pump curve (Pa), cells tier at COARSE_CELL_LENGTH
CURVE_FREQUENCIES = (0.25, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0)
CURVE_BACK_PRESSURES = (0.0, 250.0, 500.0, 1000.0, 2000.0, 4000.0)
#: the curves' points run at most this many cycles (the headline point the simulate default, 60): a
#: pump whose valves leak does not settle, and each unsettled point then costs its whole budget
#: (the baseline's 14 points: 125 s of CPU at 60 cycles); a point that does not settle reports the
#: mean of its last half
CURVE_MAX_CYCLES = 24


@dataclass(frozen=True)
class FlowReport:
    """The report's flow numbers: the cells-tier point and the coarse cells tier's curves."""

    point: Any            #: flow.metrics.FlowResult, cells tier, 1 Hz (None: the design does not pump)
    cells: tuple[int, int]
    sweep: Any            #: flow.curves.SweepSummary, cells tier at curve_cells
    curve: Any            #: flow.curves.SweepSummary, cells tier at curve_cells, 1 Hz
    failure: str = ""     #: why the flow model gave no answer (point None), "" otherwise
    curve_cells: tuple[int, int] = (0, 0)   #: the curves' cells (COARSE_CELL_LENGTH)
    wall_loss: str = "0 (undamped)"         #: the wall's loss factor as run, and its source


def flow_report(design: Any, verdict: Any) -> FlowReport:
    """The flow section's runs for a screened design (point, sweep and curve None when it has no
    controller levels: a pump that does not pump has no flow to report)."""
    from ..errors import BadInput, InternalError
    from ..flow.api import Tier, simulate
    from ..flow.curves import frequency_sweep, pump_curve
    from ..flow.setup import COARSE_CELL_LENGTH, FlowSettings, cells_settings, default_cells, wall_loss_factor

    cl, cr = default_cells(design)
    coarse = default_cells(design, COARSE_CELL_LENGTH)
    if verdict.sequence.p_high is None or verdict.sequence.p_low is None:
        return FlowReport(point=None, cells=(cl, cr), sweep=None, curve=None)
    base = FlowSettings()
    wall_loss = wall_loss_factor(design, base).describe()
    try:
        point = simulate(design, cells_settings(design, base), Tier.CELLS, verdict=verdict)
        curves = cells_settings(design, base, COARSE_CELL_LENGTH)
        sweep = frequency_sweep(design, curves, CURVE_FREQUENCIES, Tier.CELLS, verdict=verdict,
                                max_cycles=CURVE_MAX_CYCLES)
        curve = pump_curve(design, curves, CURVE_BACK_PRESSURES, Tier.CELLS, verdict=verdict,
                           max_cycles=CURVE_MAX_CYCLES)
    except (BadInput, InternalError) as exc:
        # the report (and the parts) still come out; the failure is said there and by the caller
        return FlowReport(point=None, cells=(cl, cr), sweep=None, curve=None,
                          failure=f"{type(exc).__name__}: {exc}", wall_loss=wall_loss)
    return FlowReport(point=point, cells=(cl, cr), sweep=sweep, curve=curve, curve_cells=coarse,
                      wall_loss=wall_loss)


def _coarse_vs_default(fr: FlowReport) -> str:
    """The curves' net volume at the point's frequency against the point's own, in words."""
    same = [p for p in fr.sweep.points if abs(p.frequency - fr.point.frequency) < 1e-9]
    if not same or fr.point.net_out == 0.0:
        return ""
    ratio = same[0].net_out / fr.point.net_out
    return (f"At {fr.point.frequency:g} Hz the curves' chain pumps {same[0].net_out * 1e9:.0f} uL per cycle, "
            f"{ratio:.0%} of the point's.")


def _rows(fr: FlowReport) -> list[list[Any]]:
    from ..flow.curves import is_periodic
    from ..flow.metrics import valve_advice, valve_ratio_text

    d = fr.point.to_dict()
    advice = valve_advice(d["valve_ratio"])
    dv = d["displaced_volume_ul"]
    bf = d["backflow_fraction"]
    rows = [["tier", f"cells ({fr.cells[0]} + {fr.cells[1]}), {d['periodicity']} after {d['cycles']} cycles"],
            ["drive", f"{d['p_low_kpa']:.3g} -> {d['p_high_kpa']:.3g} kPa at {d['frequency_hz']:g} Hz, "
                      f"{d['fluid']}"],
            ["displaced volume left / right", f"{dv['left']:.0f} / {dv['right']:.0f} uL"],
            ["net volume per cycle", f"{d['net_volume_per_cycle_ul']:.0f} uL" + (
                "" if d["net_volume_range_ul"] is None else
                " (mean of the last {} cycles, which range {:.0f} to {:.0f} uL)".format(
                    d["averaged_cycles"], *d["net_volume_range_ul"]))],
            ["valve ratio left / right (a valve needs >> 1)",
             valve_ratio_text(d["valve_ratio"], " / ", names=False) + ("" if advice is None else ": " + advice)],
            ["mean flow", f"{d['mean_flow_ml_min']:.3g} mL/min"],
            ["outlet forward / backward", f"{d['outlet']['forward_ul']:.0f} / {d['outlet']['backward_ul']:.0f} uL"],
            ["backflow fraction", "n/a" if bf is None else f"{bf:.2f}"],
            ["peak fluid pressure", f"{d['peak_fluid_pressure_kpa']:.3g} kPa"],
            ["pneumatic work per cycle", f"{d['pneumatic_work_mj']:.3g} mJ"]]
    sw, pc = fr.sweep, fr.curve
    span = f"{CURVE_FREQUENCIES[0]:g}-{CURVE_FREQUENCIES[-1]:g} Hz"
    if sw.optimum_frequency is not None:
        optimum = f"{sw.optimum_frequency:.3g} Hz (over the periodic points)"
    elif not any(is_periodic(p) for p in sw.points):
        optimum = f"none: no point in {span} settled to a periodic cycle"
    else:
        optimum = f"none: no periodic point in {span} pumps forward"
    rows.append(["optimum frequency (curves' chain)", optimum])
    rows.append(["magnet section stops reopening (curves' chain)",
                 f"not up to {CURVE_FREQUENCIES[-1]:g} Hz" if sw.no_reopening_frequency is None
                 else f"from {sw.no_reopening_frequency:.3g} Hz"])
    rows.append(["stall back-pressure (curves' chain)",
                 f"above {CURVE_BACK_PRESSURES[-1] / 1e3:g} kPa or none" if pc.stall_pressure is None
                 else f"{pc.stall_pressure / 1e3:.3g} kPa"])
    return rows


def add_flow_section(rep: Any, fr: FlowReport, design_name: str) -> None:
    """The report's "Flow" heading: the point's numbers and figure, the curves' figure."""
    from ..flow.plots import curves_figure, cycle_figure
    from .html import figure_png

    rep.heading("Flow (mehpp simulate)")
    if fr.point is None:
        rep.para(f"No flow: the flow model failed ({fr.failure})." if fr.failure else
                 "No flow: the design has no controller levels (it does not pump in the screen).")
        return
    from ..flow.curves import is_periodic

    not_periodic = [f"{p.frequency:g} Hz ({p.periodicity})" for p in fr.sweep.points if not is_periodic(p)]
    from ..flow.tier_errors import seal_sentence

    rep.para("One operating point on the cells tier, the tool's converged flow model (the baseline's "
             "net volume per cycle is within 0.5 % of finer chains and tighter time steps), then the "
             f"frequency sweep and the pump curve on the cells tier at twice the cell length "
             f"({fr.curve_cells[0]} + {fr.curve_cells[1]} cells), at under half the cost. "
             f"{_coarse_vs_default(fr)} "
             + (f"Points that do not settle to one periodic cycle: {', '.join(not_periodic)}; their "
                "volume is the mean of their last half of cycles, and the optimum is not taken among them. "
                if not_periodic else "")
             + f"Water, 4 mm tubing of 0.2 m each side, wall loss factor {fr.wall_loss} "
               "(README: How much it pumps). "
             + seal_sentence("deformed"))
    rep.table(["quantity", "value"], _rows(fr), text_cols=2)
    rep.image("flow_cycle.png", figure_png(cycle_figure(fr.point.run, f"{design_name}: cells tier, "
                                                        f"{fr.point.frequency:g} Hz, last cycle"), dpi=100),
              "wall height along the tube over the last cycle, inlet and outlet flows, accumulated volume")
    title = f"{design_name}: cells tier, {fr.curve_cells[0]} + {fr.curve_cells[1]} cells"
    rep.image("flow_curves.png", figure_png(curves_figure(fr.sweep, fr.curve, title), dpi=100),
              f"mean flow against frequency and against outlet back-pressure ({title})")
