"""`mehpp run [DESIGN]`: the main job -- screen, build and report one design."""

from __future__ import annotations

import argparse

from ._common import positive_float

DEFAULT_DESIGN = "designs/baseline.toml"


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "run",
        help="the main job: screen a design, build its printable parts and write a report",
        description="Screen a design (magnet forces -> k_mi, k_mo -> a vs a_crit -> hysteresis "
        "loop, with the high-fidelity comparison), build and check its printable parts "
        "(STL, STEP, SVG, manifest.json) and write a report (report.html, report.md) into "
        "exports/<design name>/. Everything is computed and checked in memory first: an "
        "invalid design or a failed check writes nothing.",
    )
    p.add_argument("design", nargs="?", default=DEFAULT_DESIGN,
                   help=f"path to a design .toml file (default {DEFAULT_DESIGN})")
    p.add_argument("--out", default=None, help="output folder (default exports/<design name>/)")
    p.add_argument("--tolerance-mm", type=positive_float, default=0.01,
                   help="absolute STL chord tolerance, mm (default 0.01)")
    p.add_argument("--no-build", action="store_true", help="screen and report only, no CAD")
    return p


def run(args: argparse.Namespace) -> int:
    import json

    from ..atomic import atomic_write_text
    from ..design import load_design
    from ..screen import screen
    from .build import checked_build, output_folder
    from .screen import print_report

    design = load_design(args.design)
    result = screen(design, hifi=True)
    build_result = None
    if not args.no_build:
        build_result, code = checked_build(design, "run", tolerance_mm=args.tolerance_mm)
        if build_result is None:
            return code
    out = output_folder(design, args.out)
    written = []
    if build_result is not None:
        from ..cad.build import write_build

        written += write_build(build_result, out)
    written.append(atomic_write_text(out / "screen.json", json.dumps(result.to_dict(), indent=2)))
    from ..report.design_report import write_design_report

    written += write_design_report(out, result, out / "manifest.json" if build_result is not None else None)

    print_report(result)
    print()
    verdict = "PASSES" if result.passes else "FAILS"
    pump = ("pumps " + result.sequence.direction.replace("_", " ")) if result.sequence.peristaltic \
        else "does not pump (no peristaltic sequence)"
    print(f"{design.name}: {verdict} the screen (a_mi = {result.a_mi:.4g} vs a_crit = {result.a_crit:.4g}, "
          f"margin {result.margin:.3g}) and {pump}")
    stls = sorted(p.name for p in written if p.suffix == ".stl")
    print(f"wrote {len(written)} files to {out}/" + (f": {', '.join(stls)} (print these), " if stls else ": ")
          + ", ".join(sorted(p.name for p in written if p.suffix in (".html", ".md", ".json", ".png"))))
    return 0
