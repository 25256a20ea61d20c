"""`mehpp run [DESIGN]`: the main job -- screen, build and report one design."""

from __future__ import annotations

import argparse
import sys

from ._common import SECTION_CHOICES, positive_float

DEFAULT_DESIGN = "designs/baseline.toml"


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "run",
        help="the main job: screen a design, build its printable parts and write a report",
        description="Screen a design (magnet forces -> k_mi, k_mo -> a vs a_crit -> hysteresis "
        "loop, with the high-fidelity comparison), build and check its printable parts "
        "(STL, STEP, SVG, manifest.json) and write a report (report.html, report.md) into "
        "exports/<design name>/ of the current directory. Everything is computed and checked "
        "in memory first, then written as one unit (a staging folder swapped in): an invalid "
        "design, a failed check or an interrupt leaves any earlier export untouched.",
    )
    p.add_argument("design", nargs="?", default=None,
                   help=f"path to a design .toml file (default {DEFAULT_DESIGN} of the current "
                   "directory, else the baseline shipped with mehpp-cad)")
    p.add_argument("--out", default=None,
                   help="output folder (default exports/<design name>/); replaced whole, so it "
                   "must be new, empty or an earlier export")
    p.add_argument("--tolerance-mm", type=positive_float, default=0.01,
                   help="absolute STL chord tolerance, mm (default 0.01)")
    p.add_argument("--no-build", action="store_true", help="screen and report only, no CAD")
    p.add_argument("--no-flow", action="store_true",
                   help="no flow section in the report (saves the few seconds of mehpp simulate)")
    p.add_argument("--section", choices=SECTION_CHOICES, default=None,
                   help="section model of the verdict (default: the design's section.model; its "
                   "auto here means fe, the finite-element reference: about a minute per design "
                   "the first time, then read from its store; the fast frame model's numbers are "
                   "printed beside it; on a circular lumen auto is the linear ring)")
    return p


def verdict_model(design, requested: str | None) -> str:
    """The section model `run` screens with: --section, else the design's, with auto -> RUN_MODEL
    for a rectangular lumen. On a circular lumen auto stays the screens' linear ring: the FE
    traces it (`--section fe`) but its path in contact is not converged and takes minutes
    (README: the circular lumen)."""
    from ..section.models import RUN_MODEL
    from ..verdict import _model_for

    name = requested if requested is not None else design.section.model
    if name != "auto":
        return name
    return RUN_MODEL.value if design.channel.cross_section == "rectangular" else _model_for(design, name).value


def _fast_model_line(design, result) -> str | None:
    """The default fast model's switching pressures beside the FE's (None unless run used the FE)."""
    from ..errors import BadInput
    from ..screen import screen
    from ..section.models import SectionModel

    if result.section.model is not SectionModel.FE:
        return None
    from ..verdict import _model_for

    # the screens' own resolution of auto for this design (the linear ring for a circular lumen)
    fast_name = _model_for(design, "auto").value
    try:
        fast = screen(design, section_model=fast_name).to_dict()
    except BadInput as exc:
        return f"the fast {fast_name} model (sweeps, screens) cannot screen this design: {exc}"
    fe = result.to_dict()

    def fmt(x):
        return "/".join("never" if v is None else f"{v:.4g}" for v in
                        (x["right"]["p_close_kpa"], x["right"]["p_open_kpa"], x["left"]["p_close_kpa"]))

    return (f"the fast {fast_name} model (sweeps, screens) gives right close/open, left close "
            f"{fmt(fast)} kPa where the FE gives {fmt(fe)} kPa")


def _magnet_length_line(design, result) -> str | None:
    """The right section's switching pressures with the gaps between the magnets coupled more weakly
    than the plane model's full strip (`section.magnet_length`; None without magnets)."""
    from ..errors import BadInput
    from ..section.magnet_length import design_magnet_length_limits

    if result.section is None or design.inner.count == 0:
        return None
    try:
        lim = design_magnet_length_limits(design, result.section)
    except BadInput as exc:
        return f"3-D magnet length: not estimated ({exc})"
    if lim.fill >= 1.0:
        return None

    def kpa(pair):
        return "/".join(f"{x / 1e3:.4g}" for x in pair)

    levels = result.controller_levels()

    def served(pair) -> str:
        """Whether the printed controller levels still close and reopen the right section."""
        if levels.p_high_kpa is None or levels.p_low_kpa is None:
            return ""
        ok = levels.p_high_kpa * 1e3 >= pair[0] and levels.p_low_kpa * 1e3 <= pair[1]
        return ", the controller levels above " + ("still switch it" if ok else "do NOT switch it")

    est = ""
    if lim.estimate is not None and lim.coupling is not None:
        est = (f"; a linear plate cell of one pitch puts the wall at {lim.coupling[0]:.0%} of the "
               f"centre-tied softening and {lim.coupling[1]:.1%} of the independent force: close/open "
               f"{kpa(lim.estimate)} kPa{served(lim.estimate)}")
    return (f"3-D magnet length (an estimate): a magnet fills {lim.fill:.0%} of its pitch, which the plane "
            f"model ({kpa(lim.modelled)} kPa) treats as full{est}; bounds: the slices tied only at their centre "
            f"heights {kpa(lim.centre_tied)} kPa{served(lim.centre_tied)}, no axial coupling at all "
            f"{kpa(lim.independent)} kPa{served(lim.independent)} (README: magnet length)")


def run(args: argparse.Namespace) -> int:
    import time

    from ..atomic import atomic_dir
    from ..design import load_design
    from ..screen import screen
    from ._export import BUILD_BYTES, REPORT_BYTES, default_design, export_folder, list_written, \
        say, write_export
    from .build import checked_build
    from .screen import print_report

    design = load_design(args.design if args.design else default_design())
    if not args.no_build:
        from ..cad import check_buildable

        check_buildable(design)
    out = export_folder(design.name, args.out, REPORT_BYTES if args.no_build else BUILD_BYTES)
    t0 = time.perf_counter()
    model = verdict_model(design, args.section)
    say(f"screening {design.name}: magnet forces, the section mechanics' wall law ({model} model"
        + (", about a minute the first time" if model == "fe" else "")
        + "), the hysteresis loops (and the paper's 1/d^3 model beside them) ...")
    result = screen(design, hifi=True, section_model=model)
    fast_line = _fast_model_line(design, result)
    length_line = _magnet_length_line(design, result)
    flow = None
    if not args.no_flow:
        from ..report.flow_section import flow_report

        t1 = time.perf_counter()
        say("  simulating the flow (cells tier at 1 Hz; frequency sweep and pump curve on coarser cells) ...")
        flow = flow_report(design, result.section)
        say(f"  simulated in {time.perf_counter() - t1:.1f} s")
        if flow.failure:
            sys.stderr.write(f"mehpp run: warning: no flow section: {flow.failure}\n")
    build_result = None
    if not args.no_build:
        say(f"  screened in {time.perf_counter() - t0:.1f} s; building the printable parts "
            "(CadQuery) and checking their meshes ...")
        t1 = time.perf_counter()
        build_result, code = checked_build(design, "run", tolerance_mm=args.tolerance_mm)
        if build_result is None:
            return code
        say(f"  built and checked in {time.perf_counter() - t1:.1f} s")
    say(f"writing the export and its report into {out}/ ...")
    with atomic_dir(out) as stage:
        written = write_export(stage, result, build_result, flow=flow)
    print()
    print_report(result)
    print()
    verdict = "PASSES" if result.passes else "FAILS"
    pump = ("pumps " + result.sequence.direction.replace("_", " ")) if result.sequence.peristaltic \
        else "does not pump (no peristaltic sequence)"
    if fast_line:
        print(fast_line)
    if length_line:
        print(length_line)
    if flow is not None and flow.point is not None:
        d = flow.point.to_dict()
        unsettled = "" if d["net_volume_range_ul"] is None else \
            " ({}: the mean of {} cycles, {:.0f} to {:.0f})".format(d["periodicity"], d["averaged_cycles"],
                                                                          *d["net_volume_range_ul"])
        from ..flow.metrics import valve_ratio_text

        valves = valve_ratio_text(d["valve_ratio"], digits=2)
        print(f"flow (cells tier, {flow.cells[0]} + {flow.cells[1]} cells, 1 Hz, water, wall loss factor "
              f"{flow.wall_loss}): net "
              f"{d['net_volume_per_cycle_ul']:.0f} uL per cycle{unsettled}, mean {d['mean_flow_ml_min']:.3g} "
              "mL/min, " + ("" if d["backflow_fraction"] is None else f"backflow fraction {d['backflow_fraction']:.2f}, ")
              + f"valve ratios {valves} (a valve needs >> 1; report: flow section)")
    print(f"{design.name}: {verdict} the screen (a_mi = {result.a_mi:.4g} vs a_crit = {result.a_crit:.4g}, "
          f"margin {result.margin:.3g}) and {pump}")
    stls = sorted(p.name for p in written if p.suffix == ".stl")
    if stls:
        print(f"print these: {', '.join(stls)}; open {out / 'report.html'} for the builder's page")
    list_written(out, written)
    return 0
