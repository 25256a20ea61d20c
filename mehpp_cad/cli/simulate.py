"""`mehpp simulate DESIGN`: how much the pump pumps (volume per cycle, mean flow, backflow).

Tiers (--tier): `cells` (default; the N-cell chain with the wall's axial
coupling, cells of at most 0.625 mm unless --cells-left/--cells-right say
otherwise), `lumped` (one cell per section and the line inertances,
integrated to the periodic state), `quasi-static` (the closed-form
slow-drive limit, sections switching on their hysteresis loops, each stroke
split by the resistances of the lines and the sections). The two one-state
tiers are far from the cells tier (bench flow_tiers: the output says how far).
The section laws come from the design's section model unless --section says
otherwise; auto is the frame where a beam model of the walls holds and the FE
where the wall beside the magnet is under 2.5 wall thicknesses (there the
frame's laws move the net volume by up to tens of % of the stroke: bench
flow_tiers; the FE takes about a minute the first time, its curves are stored). Tubing defaults: 4 mm inner diameter, 0.2 m per line.

JSON keys (--json), volumes in microlitres per cycle, + towards the outlet:
  design, tier, frequency_hz, fluid, back_pressure_kpa, p_high_kpa, p_low_kpa
  displaced_volume_ul: {left, right}   stroke (max - min lumen volume) per section
  outlet, inlet: {forward_ul, backward_ul, net_ul}
  net_volume_per_cycle_ul              = outlet.net_ul
  mean_flow_ml_min                     net volume x frequency
  backflow_fraction                    outlet backward / forward (null if no forward flow)
  peak_fluid_pressure_kpa              max |lumen pressure| over the cycle (null: quasi-static)
  pneumatic_work_mj, hydraulic_efficiency   (null: quasi-static; efficiency null at zero work)
  closing_time_s, reopening_time_s: {left, right}   from the switch (null: not reached / quasi-static)
  periodicity ("periodic", "period_2", "not_reached", "fixed"), cycles, solver_steps, run_time_s
  averaged_cycles, net_volume_range_ul   a period-2 run reports the means over its last two cycles,
                                       one that did not settle (not_reached) over its last half
                                       (averaged_cycles of them), whose net volumes span [min, max];
                                       else 0 and null
  solver_rtol                          the dynamic tiers' tolerance as run: the tier's default, or
                                       smaller after a step-size underflow (null: quasi-static)
  section_model                        the section law's model
  lumen                                "deformed" or "sealed" (--lumen)
  wall_loss_factor                     the wall's loss factor as run (--wall-loss-factor, else the
                                       design's stiffness.wall_loss_factor or free decay; 0: undamped)
  wall_loss_factor_source              "override" (the option), "given", "free_decay" or "undamped"
  valve_ratio: {left, right}           each section's resistance when closed (its conductance at
                                       touchdown) over a line's: a valve needs >> 1
  tier_error                           the tier against the cells tier, from bench flow_tiers
                                       (null for the cells tier or when unmeasured): {median,
                                       max (net volume error in units of the stroke), designs,
                                       direction_right, direction_judged, rank_correlation}
  section_law_error                    the same keys for the section model's laws against the FE's
                                       (cells tier; bench flow_tiers; null for --section fe or
                                       where unmeasured)
With --frequency-sweep F1,F2,... the object is {design, tier, section_model, wall_loss_factor,
wall_loss_factor_source, tier_error,
section_law_error, frequency_sweep: {points: [the above per point], optimum_frequency_hz (over the periodic
points; null if none pumps forward), no_reopening_frequency_hz}} (dynamic tiers only: the
quasi-static tier has no frequency dependence); with --pump-curve P1,P2,... (kPa) it has
pump_curve: {points, stall_pressure_kpa}. On the dynamic tiers each point runs to its
periodic state (the baseline: a tenth of a second per point on the lumped tier, 2-3 s of CPU
on the cells tier's default 32 + 48 cells; a point that does not settle runs its 60 cycles).
"""

from __future__ import annotations

import argparse

from ._common import SECTION_CHOICES, number_type, positive_float


_float = number_type()

#: FlowSettings field -> the option that sets it (the same value and unit)
_OPTION = {"cells_left": "--cells-left", "cells_right": "--cells-right",
           "wall_loss_factor": "--wall-loss-factor"}


def _floats(text: str) -> list[float]:
    return [_float(t) for t in text.split(",") if t.strip()]


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "simulate",
        help="the pump's volume per cycle and mean flow: a reduced-order many-cycle flow model",
        description="Simulate the pump's flow: displaced volume per section, forward, backward and "
        "net volume per cycle at inlet and outlet, mean flow, backflow fraction. The section walls "
        "follow the section model's law p(z); the fluid is 1-D lubrication flow with duct "
        "conductances, inlet and outlet tubing with resistance and inertance, reservoirs and a "
        "back-pressure.")
    p.add_argument("design", help="path to a design .toml file")
    p.add_argument("--tier", default="cells", choices=("cells", "lumped", "quasi-static"),
                   help="flow model (default cells; lumped and quasi-static are one state per section, "
                        "far from it: see bench flow_tiers)")
    p.add_argument("--frequency-hz", type=positive_float, default=1.0)
    p.add_argument("--cycles", type=int, default=60, help="most cycles to reach the periodic state")
    p.add_argument("--fluid", default="water", choices=("water", "blood", "glycerol50"))
    p.add_argument("--viscosity-mpas", type=positive_float, default=None, help="override the fluid's viscosity")
    p.add_argument("--density", type=positive_float, default=None, help="override the density (kg/m^3)")
    p.add_argument("--back-pressure-kpa", type=_float, default=0.0)
    p.add_argument("--tube-id-mm", type=positive_float, default=4.0)
    p.add_argument("--tube-length-mm", type=positive_float, default=200.0, help="each line's length")
    p.add_argument("--p-high-kpa", type=_float, default=None)
    p.add_argument("--p-low-kpa", type=_float, default=None)
    p.add_argument("--rise-time-ms", type=positive_float, default=20.0)
    p.add_argument("--wall-loss-factor", type=_float, default=None,
                   help="loss factor of a viscoelastic (Kelvin-Voigt) wall in the dynamic tiers (default: the "
                        "design's [stiffness] wall_loss_factor or decay_peaks_mm; without them 0, undamped)")
    p.add_argument("--cells-left", type=int, default=None,
                   help="cells in the left section (default: cells of at most 0.625 mm, 32 for the baseline)")
    p.add_argument("--cells-right", type=int, default=None,
                   help="cells in the right section (default: cells of at most 0.625 mm, 48 for the baseline)")
    p.add_argument("--lumen", default="deformed", choices=("deformed", "sealed"),
                   help="the lumen's conductance: the section model's deformed lumen, open at its corners "
                        "past touchdown (default), or sealed at touchdown (the optimistic bound)")
    p.add_argument("--section", default=None, choices=SECTION_CHOICES,
                   help="section model for the wall law (default: the design's section.model; auto is the "
                        "frame, or the FE where the wall beside the magnet is under 2.5 wall thicknesses)")
    p.add_argument("--frequency-sweep", metavar="F1,F2,...", type=_floats, default=None,
                   help="mean flow at these frequencies (Hz): the optimum, where the magnet section stops reopening")
    p.add_argument("--pump-curve", metavar="P1,P2,...", type=_floats, default=None,
                   help="net flow at these back-pressures (kPa) and the stall pressure (dynamic tiers)")
    p.add_argument("--json", action="store_true", help="print one JSON object (keys in the module docstring)")
    p.add_argument("--plot", metavar="FILE.png",
                   help="space-time wall heights, flows and volume (dynamic tiers); with --frequency-sweep or "
                        "--pump-curve, the curves")
    return p


def run(args: argparse.Namespace) -> int:
    from ._common import check_plot, print_json

    check_plot(args.plot)   # before the flow model's imports (a second or two)
    from ..design import load_design
    from ..errors import BadInput
    from ..flow.api import Tier, design_verdict, simulate
    from ..flow.fluids import fluid
    from ..flow.setup import (FlowSettings, LumenLaw, Tubing, check_settings, check_tubing_mm, default_cells,
                              wall_loss_factor)

    check_tubing_mm("--tube-id-mm", args.tube_id_mm, "inner_diameter")
    check_tubing_mm("--tube-length-mm", args.tube_length_mm, "length")
    if args.plot and args.tier == "quasi-static":
        raise BadInput("--plot", args.plot, "needs a dynamic tier (--tier lumped or cells)")
    if args.cycles < 2:
        raise BadInput("--cycles", args.cycles, "must be at least 2")
    design = load_design(args.design)
    auto_left, auto_right = default_cells(design)
    fl = fluid(args.fluid, None if args.viscosity_mpas is None else args.viscosity_mpas * 1e-3, args.density)
    settings = FlowSettings(
        frequency=args.frequency_hz, rise_time=args.rise_time_ms * 1e-3, fluid=fl,
        back_pressure=args.back_pressure_kpa * 1e3,
        tubing=Tubing(args.tube_id_mm * 1e-3, args.tube_length_mm * 1e-3, args.tube_length_mm * 1e-3),
        p_high=None if args.p_high_kpa is None else args.p_high_kpa * 1e3,
        p_low=None if args.p_low_kpa is None else args.p_low_kpa * 1e3,
        cells_left=auto_left if args.cells_left is None else args.cells_left,
        cells_right=auto_right if args.cells_right is None else args.cells_right,
        wall_loss_factor=args.wall_loss_factor, lumen=LumenLaw(args.lumen))
    try:
        check_settings(settings)
    except BadInput as exc:   # the option the user typed, not the field's name
        raise BadInput(_OPTION.get(exc.key, exc.key), exc.value, exc.rule) from None
    tier = Tier(args.tier)
    if tier is Tier.QUASI_STATIC and args.back_pressure_kpa != 0.0:
        raise BadInput("--back-pressure-kpa", args.back_pressure_kpa,
                       "needs a dynamic tier (--tier lumped or cells); the quasi-static limit has none")
    if args.frequency_sweep is not None and any(f <= 0 for f in args.frequency_sweep):
        raise BadInput("--frequency-sweep", args.frequency_sweep, "frequencies must be > 0 Hz")
    if args.pump_curve is not None and tier is Tier.QUASI_STATIC:
        raise BadInput("--pump-curve", args.pump_curve, "needs a dynamic tier (--tier lumped or cells)")
    if args.frequency_sweep is not None and tier is Tier.QUASI_STATIC:
        raise BadInput("--frequency-sweep", args.frequency_sweep, "needs a dynamic tier (--tier lumped or "
                       "cells); the quasi-static tier has no frequency dependence")
    verdict = design_verdict(design, args.section)
    eta = wall_loss_factor(design, settings)
    if args.frequency_sweep is not None or args.pump_curve is not None:
        return _curves(args, design, settings, tier, verdict, eta)
    result = simulate(design, settings, tier, verdict=verdict, max_cycles=args.cycles)
    data = result.to_dict()
    data["section_model"] = verdict.model.value
    data["lumen"] = settings.lumen.value
    data["tier_error"] = _tier_error(tier)
    data["section_law_error"] = _section_law_error(design, verdict.model.value)
    data["wall_loss_factor"] = eta.value
    data["wall_loss_factor_source"] = eta.source.value
    if args.plot:
        from ..flow.plots import write_flow_figure

        write_flow_figure(args.plot, result.run, f"{design.name}: {tier.value} tier, "
                          f"{args.frequency_hz:g} Hz, last of {result.cycles} cycles ({result.periodicity})")
    if args.json:
        print_json(data)
        return 0
    _print_point(design, data, eta.describe())
    _print_laws_choice(design, args.section, verdict.model.value)
    _print_tier_error(tier, design, verdict.model.value, settings.lumen.value)
    if args.plot:
        print(f"wrote {args.plot}")
    return 0


def _curves(args, design, settings, tier, verdict, eta) -> int:
    """The frequency sweep and the pump curve; eta: the run's `wall_damping.LossFactor`."""
    from ..flow.curves import frequency_sweep, pump_curve
    from ._common import print_json

    out: dict = {"design": design.name, "tier": tier.value, "section_model": verdict.model.value,
                 "wall_loss_factor": eta.value, "wall_loss_factor_source": eta.source.value,
                 "tier_error": _tier_error(tier), "section_law_error": _section_law_error(design, verdict.model.value)}
    if args.frequency_sweep is not None:
        sw = frequency_sweep(design, settings, args.frequency_sweep, tier, verdict=verdict,
                             max_cycles=args.cycles)
        out["frequency_sweep"] = {"points": [p.to_dict() for p in sw.points],
                                  "optimum_frequency_hz": sw.optimum_frequency,
                                  "no_reopening_frequency_hz": sw.no_reopening_frequency}
    if args.pump_curve is not None:
        pc = pump_curve(design, settings, [p * 1e3 for p in args.pump_curve], tier, verdict=verdict,
                        max_cycles=args.cycles)
        out["pump_curve"] = {"points": [p.to_dict() for p in pc.points],
                             "stall_pressure_kpa": None if pc.stall_pressure is None else pc.stall_pressure / 1e3}
    if args.plot:
        from ..flow.plots import write_curves_figure

        write_curves_figure(args.plot, sw if args.frequency_sweep is not None else None,
                            pc if args.pump_curve is not None else None,
                            f"{design.name}: {tier.value} tier, section model {verdict.model.value}")
    if args.json:
        print_json(out)
        return 0
    if "frequency_sweep" in out:
        print(f"design {design.name}: frequency sweep, {tier.value} tier")
        for p in out["frequency_sweep"]["points"]:
            print(f"  {p['frequency_hz']:8.3g} Hz  net {p['net_volume_per_cycle_ul']:9.1f} uL  "
                  f"{p['mean_flow_ml_min']:8.3g} mL/min  {_settled(p)}")
        fs = out["frequency_sweep"]
        opt, late = fs["optimum_frequency_hz"], fs["no_reopening_frequency_hz"]
        print("  optimum " + ("none (no periodic point pumps forward)" if opt is None
                              else f"{opt:g} Hz (over the periodic points)")
              + "; magnet section " + ("reopens at every sampled frequency" if late is None
                                       else f"no longer reopens from {late:g} Hz"))
    if "pump_curve" in out:
        print(f"design {design.name}: pump curve, {tier.value} tier")
        for p in out["pump_curve"]["points"]:
            print(f"  {p['back_pressure_kpa']:8.3g} kPa  net {p['net_volume_per_cycle_ul']:9.1f} uL  "
                  f"{p['mean_flow_ml_min']:8.3g} mL/min  {_settled(p)}")
        stall = out["pump_curve"]["stall_pressure_kpa"]   # full precision in the JSON
        print("  stall pressure " + ("none: the net flow does not change sign over the curve" if stall is None
                                     else f"{stall:.3g} kPa"))
    _print_laws_choice(design, args.section, verdict.model.value)
    _print_tier_error(tier, design, verdict.model.value, settings.lumen.value)
    if args.plot:
        print(f"wrote {args.plot}")
    return 0


def _settled(point: dict) -> str:
    """A curve point's periodicity in words: 'periodic after 6 cycles'."""
    return f"{point['periodicity']} after {point['cycles']} cycles"


def _tier_error(tier) -> dict | None:
    """The tier's measured error bar against the cells tier (None for cells or unmeasured)."""
    from dataclasses import asdict

    from ..flow.tier_errors import tier_error

    bar = None if tier.value == "cells" else tier_error(tier.value)
    return None if bar is None else asdict(bar)


def _section_law_error(design, model: str) -> dict | None:
    """The section model's laws' measured effect on the net volume, over the bench designs of the
    design's frame domain where measured (None for the FE or unmeasured)."""
    from dataclasses import asdict

    from ..flow.tier_errors import section_law_error
    from ..section.frame import design_domain

    bar = None if model == "fe" else section_law_error(model, design_domain(design).value)
    return None if bar is None else asdict(bar)


def _print_laws_choice(design, requested: str | None, used: str) -> None:
    """Why auto ran this design on the FE's laws (a wall too narrow for the frame's beam model)."""
    from ..section.frame import SHORT_WALL, short_wall_thicknesses
    from ..section.geometry import section_geometry

    if requested is not None or design.section.model != "auto" or used != "fe":
        return
    free = short_wall_thicknesses(section_geometry(design, with_magnet=True))
    if free is None:
        return
    print(f"  section laws: the FE's, since the wall beside the magnet is {free:.2g} wall thicknesses wide "
          f"(under {SHORT_WALL:g}: the frame's beam model does not hold there); --section frame for the fast laws")


def _print_tier_error(tier, design, section_model: str, lumen: str) -> None:
    from ..flow.tier_errors import SEAL_ASSUMPTIONS, describe_section_law_error, describe_tier_error
    from ..section.frame import design_domain

    if tier.value != "cells":
        print(f"  {describe_tier_error(tier.value)}")
    if section_model != "fe":
        print(f"  {describe_section_law_error(section_model, design_domain(design).value)}")
    print(f"  {SEAL_ASSUMPTIONS[lumen]}")


def _print_point(design, d: dict, wall_loss: str) -> None:
    print(f"design {design.name}: {d['tier']} tier, section model {d['section_model']}, "
          f"{d['frequency_hz']:g} Hz, {d['fluid']}, back-pressure {d['back_pressure_kpa']:g} kPa, "
          f"drive {d['p_low_kpa']:.3g} -> {d['p_high_kpa']:.3g} kPa")
    print(f"  wall loss factor {wall_loss}")
    dv = d["displaced_volume_ul"]
    print(f"  displaced volume: left {dv['left']:.1f} uL, right {dv['right']:.1f} uL")
    for side in ("inlet", "outlet"):
        s = d[side]
        print(f"  {side:>6}: forward {s['forward_ul']:.1f} uL, backward {s['backward_ul']:.1f} uL, "
              f"net {s['net_ul']:.1f} uL per cycle")
    bf = d["backflow_fraction"]
    print(f"  mean flow {d['mean_flow_ml_min']:.3g} mL/min; backflow fraction "
          + ("n/a" if bf is None else f"{bf:.3f}"))
    from ..flow.metrics import valve_advice, valve_ratio_text

    vr = d.get("valve_ratio")
    if vr:
        print("  valve ratio (a closed section's resistance / a line's; a valve needs >> 1): "
              + valve_ratio_text(vr))
        advice = valve_advice(vr)
        if advice:
            print("  " + advice)
    if d["peak_fluid_pressure_kpa"] is not None:
        print(f"  peak fluid pressure {d['peak_fluid_pressure_kpa']:.3g} kPa; pneumatic work "
              f"{d['pneumatic_work_mj']:.3g} mJ per cycle")
        print(f"  {d['periodicity']} after {d['cycles']} cycles ({d['solver_steps']} steps at rtol "
              f"{d['solver_rtol']:.2g}, {d['run_time_s']:.2f} s)")
        if d["net_volume_range_ul"] is not None:
            lo, hi = d["net_volume_range_ul"]
            what = "period 2" if d["periodicity"] == "period_2" else "not settled"
            print(f"  {what}: the volumes are the means of the last {d['averaged_cycles']} cycles, whose "
                  f"net ranges {lo:.1f} to {hi:.1f} uL")
            if d["periodicity"] == "not_reached" and d.get("wall_loss_factor") == 0.0:
                print("  the wall is undamped (for want of Silicone 40A loss data: give the design's measured "
                      "[stiffness] decay_peaks_mm or wall_loss_factor, or --wall-loss-factor): on the "
                      "baseline any loss factor from 0.02 up settles the cycles (README: wall damping)")
