"""`mehpp build DESIGN`: printable parts as STL/STEP/SVG, checked, with a manifest.

Everything is built and checked in memory first; files are written only
when every check passed. Exit codes: 0 ok; 2 invalid design or option (the
key is named), or a part that does not fit the printer (key `printer`);
1 any other failed mesh check (a part the validator accepted but the mesh
checks reject is a defect of the tool, reported with the part and check).
In every failing case nothing is written.
"""

from __future__ import annotations

import argparse
import sys

from ._common import positive_float


def _csv(text: str) -> tuple[str, ...]:
    return tuple(s.strip() for s in text.split(",") if s.strip())


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "build",
        help="build the printable parts (STL, STEP, SVG) with mesh checks and a manifest",
        description="Build the printable parts of a design with CadQuery: the Silicone 40A "
        "membrane, the Clear V4 housing body and the inlet and outlet end caps, each as a "
        "binary STL (mm, absolute tessellation tolerance), a STEP and an SVG preview, plus "
        "assembly.step with the magnets in place and manifest.json. Every STL is checked "
        "(watertight, winding, one body, no voids, volume vs CAD, build volume, minimum wall, "
        "pocket positions vs the model) before anything is written. Exit 2: invalid design "
        "or part too large for the printer; exit 1: another check failed; nothing written.",
    )
    p.add_argument("design", help="path to a design .toml file")
    p.add_argument("--out", default=None,
                   help="output folder (default exports/<design name>/); replaced whole (it then "
                   "holds exactly what manifest.json lists), so it must be new, empty or an "
                   "earlier export")
    p.add_argument("--parts", type=_csv, default=None,
                   help="comma-separated subset of membrane,housing_body,cap_inlet,cap_outlet,"
                   "assembly (default: all)")
    p.add_argument("--formats", type=_csv, default=("stl", "step", "svg"),
                   help="comma-separated subset of stl,step,svg (default: all)")
    p.add_argument("--tolerance-mm", type=positive_float, default=0.01,
                   help="absolute chord tolerance of the STL tessellation, mm (default 0.01)")
    p.add_argument("--json", action="store_true", help="print the manifest as JSON")
    return p


def checked_build(design, command: str, **options):
    """Build in memory; on a failed mesh check print one line, return (None, exit code).

    Exit code 2 when the part does not fit the printer (a design choice the
    user can change, key `printer`), 1 for any other failed check.
    """
    from ..cad.build import CheckFailed, build
    from . import interrupts_held

    with interrupts_held():   # Ctrl-C inside VTK's import (cadquery's) is a segfault
        import cadquery  # noqa: F401
    try:
        return build(design, **options), 0
    except CheckFailed as exc:
        hint, code = "", 1
        if exc.check == "fits_build_volume":
            hint = f" (printer = {design.printer.key!r}: choose a larger printer or a smaller design)"
            code = 2
        sys.stderr.write(f"mehpp {command}: error: {exc}{hint}; nothing written\n")
        return None, code


def run(args: argparse.Namespace) -> int:
    from ..atomic import atomic_dir
    from ..cad import check_buildable
    from ..design import load_design
    from ._common import print_json
    from ._export import BUILD_BYTES, export_folder, write_export

    design = load_design(args.design)
    check_buildable(design)
    out = export_folder(design.name, args.out, BUILD_BYTES)
    result, code = checked_build(design, "build", parts=args.parts, formats=args.formats,
                                 tolerance_mm=args.tolerance_mm)
    if result is None:
        return code
    with atomic_dir(out) as stage:
        written = write_export(stage, build_result=result)
    if args.json:
        print_json(result.manifest)
        return 0
    m = result.manifest
    print(f"design {design.name} ({design.content_hash[:12]}): {len(written)} files in {out}/ "
          f"in {m['build_time_s']:.2f} s")
    for part, info in m["parts"].items():
        if part == "assembly":
            print(f"  {part:<13} assembly.step ({info['magnets']} magnets)")
            continue
        wall = info["checks"]["min_wall"]["value"]
        print(f"  {part:<13} {info['material']:<13} {info['volume_mm3']:>10.1f} mm^3 "
              f"{info['triangle_count']:>7d} triangles  min wall {wall['min']:.3f} mm "
              f"(median {wall['median']:.3f})  checks passed")
    mm = m["model"]["measured"]
    print("  model heights measured on the meshes (mm): "
          + ", ".join(f"{k} {v:.4f}" for k, v in mm.items()))
    return 0
