"""`mehpp force`: axial force between two identical coaxial magnets."""

from __future__ import annotations

import argparse
import textwrap

from ..errors import BadInput
from ._common import positive_float, print_json

_EPILOG = """\
examples:
  mehpp force --shape cuboid --size-mm 5 5 2 --grade N52 --distance-mm 2.5 3 4 6 10
  mehpp force --shape cylinder --size-mm 5 2 --polarization-t 1.44 --distance-mm 2 3 --json
  mehpp force --shape cuboid --size-mm 5 5 2 --grade N42 --distance-mm 3 --method surface:16

The two magnets are identical, share the z-axis and are both polarised along
+z, so they attract; the force printed is the magnitude of that attraction.
Distances are centre to centre: the magnets touch when the distance equals the
thickness (cuboid) or height (cylinder); smaller distances are refused.
"""


#: kept here (not imported from the engine) so that building the parser never
#: imports the magnet code
_METHODS = ("auto (closed form where it exists, else surface quadrature refined until the "
            "estimate meets --rtol), analytic (closed form only), surface:N (surface-charge "
            "integral, N x N Gauss nodes per face, e.g. surface:16), mesh:N (magpylib getFT "
            "with about N cells, e.g. mesh:512)")


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "force",
        help="attraction between two identical coaxial magnets at given distances",
        description=textwrap.fill("Compute the axial attraction (N) between two identical permanent magnets "
        "on a common axis, both magnetised along that axis, at one or more centre-to-centre "
        "distances. Exact closed forms are used where they exist; numerical methods can be "
        "chosen to compare. Every result states the method used and its estimated relative "
        "error.", 79),
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--shape", required=True, choices=["cuboid", "cylinder"],
                   help="magnet shape; a cuboid is magnetised through its thickness, a cylinder "
                   "along its axis")
    p.add_argument("--size-mm", required=True, nargs="+", type=positive_float, metavar="MM",
                   help="cuboid: LENGTH WIDTH THICKNESS; cylinder: DIAMETER HEIGHT (mm)")
    mag = p.add_argument_group("magnetisation (give exactly one)")
    mag.add_argument("--grade", help="NdFeB grade, e.g. N42 or N52 (sets the polarization to "
                     "the grade's nominal remanence)")
    mag.add_argument("--polarization-t", type=positive_float, metavar="T",
                     help="polarization J = mu0 M in tesla (about the remanence Br, e.g. 1.44)")
    p.add_argument("--distance-mm", required=True, nargs="+", type=float, metavar="MM",
                   help="centre-to-centre distances (mm), at least the magnet thickness/height")
    p.add_argument("--method", default="auto", metavar="METHOD",
                   help=f"force method (default auto): {_METHODS}")
    p.add_argument("--rtol", type=positive_float, default=1e-3,
                   help="relative tolerance auto must meet (default 1e-3)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    return p


#: the command's physical range of magnet sizes and distances (mm)
MAX_MM = 1000.0
MIN_MM = 1e-3


def _inputs(args: argparse.Namespace) -> tuple[tuple[float, ...], float, list[float]]:
    import math

    from ..materials import GRADE_REMANENCE_T

    want = 3 if args.shape == "cuboid" else 2
    if len(args.size_mm) != want:
        layout = "LENGTH WIDTH THICKNESS" if want == 3 else "DIAMETER HEIGHT"
        raise BadInput("--size-mm", args.size_mm, f"a {args.shape} needs {want} sizes: {layout}")
    if (args.grade is None) == (args.polarization_t is None):
        raise BadInput("--grade", args.grade, "give exactly one of --grade and --polarization-t")
    if args.grade is not None:
        grade = args.grade.upper()
        if grade not in GRADE_REMANENCE_T:
            raise BadInput("--grade", args.grade,
                           f"must be one of {', '.join(GRADE_REMANENCE_T)}")
        j = GRADE_REMANENCE_T[grade]
    else:
        j = args.polarization_t
    for opt, values in (("--size-mm", args.size_mm), ("--distance-mm", args.distance_mm)):
        big = [v for v in values if not math.isfinite(v) or v > MAX_MM]
        if big:
            raise BadInput(opt, big, f"must be at most {MAX_MM:g} mm (the tool's physical range: "
                           "magnets and distances up to a metre)")
    tiny = [v for v in args.size_mm if v < MIN_MM]
    if tiny:
        raise BadInput("--size-mm", tiny, f"must be at least {MIN_MM:g} mm")
    if not 0 < args.rtol < 1:
        raise BadInput("--rtol", args.rtol, "must lie in (0, 1)")
    thickness = args.size_mm[-1]
    bad = [d for d in args.distance_mm if not math.isfinite(d) or d < thickness]
    if bad:
        raise BadInput("--distance-mm", bad, f"centre distances must be at least the magnet "
                       f"{'thickness' if want == 3 else 'height'} {thickness:g} mm (closer, the "
                       "magnets would overlap; equal means touching)")
    return tuple(v * 1e-3 for v in args.size_mm), j, [d * 1e-3 for d in args.distance_mm]


def run(args: argparse.Namespace) -> int:
    from ..magnets.engine import pair_force, parse_method

    dims, j, dist = _inputs(args)
    try:
        parse_method(args.method)
    except BadInput as exc:
        raise BadInput("--method", args.method, exc.rule) from None
    curve = pair_force(args.shape, dims, dims, j, j, dist, method=args.method, rtol=args.rtol)
    if args.json:
        print_json({
            "distance_mm": [float(d) for d in args.distance_mm],  # as given, no mm->m->mm rounding
            "force_n": [float(f) for f in curve.force],
            "method": curve.method,
            "rel_error_estimate": curve.rel_error_estimate,
            "shape": args.shape,
            "size_mm": list(args.size_mm),
            "polarization_t": j,
            "gap_mm": [float(d) - args.size_mm[-1] for d in args.distance_mm],
        })
        return 0
    size = " x ".join(f"{v:g}" for v in args.size_mm)
    print(f"two coaxial {args.shape} magnets {size} mm, J = {j:g} T, attracting")
    print(f"method {curve.method}, estimated relative error {curve.rel_error_estimate:.1e}")
    print(f"{'distance mm':>12}{'gap mm':>10}{'force N':>14}")
    for d, f in zip(args.distance_mm, curve.force):
        print(f"{d:>12.4g}{d - args.size_mm[-1]:>10.4g}{f:>14.6g}")
    return 0
