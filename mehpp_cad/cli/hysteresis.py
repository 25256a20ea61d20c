"""`mehpp hysteresis`: the non-dimensional p*(z) model, its hysteresis loop and the two-section verdict."""

from __future__ import annotations

import argparse
import math
from typing import Any

from ..errors import BadInput
from ._common import check_plot, number_type, print_json

#: library parameter name -> the command-line option a user typed
_OPTION = {"a_mi": "--a-mi", "a_mo": "--a-mo", "z1": "--z1", "z_in": "--z-in", "z_out": "--z-out",
           "p_max": "--p-max", "p_min": "--p-min", "z": "--z-in"}

_DESCRIPTION = """\
The paper's quasi-static model of one membrane section, without units:

  p*(z) = 1 - z + a_mo/(z1 - z)^3 - a_mi/(8 z^3)

z is the height of an inner magnet (units of the natural height z0), p* the
chamber pressure that holds the membrane there (units of k_e z0). The lumen is
closed at the inner contact z_in and fully open at the outer stop z_out; the
outer magnets sit at z1. a_mi and a_mo measure the inner-pair and the
inner-outer magnet forces against the membrane's stiffness.

The command prints the critical a (above it p* is monotonic: no extrema), the
margin a_crit/a_mi, the extrema of p*, and one pneumatic cycle 0 -> p_max ->
p_min -> 0 with the paper's points 1-5: the closing pressure p_close (inner
contact reached), the opening pressure p_open (inner contact released), the
loop area and a classification (latching, hysteresis_interior_branch,
no_hysteresis). It then checks the two-section sequence of the paper: a
magnet-free left section and this design on the right, same chamber pressure;
'peristaltic' means the left closes first and opens first (net flow left to
right), and gives the two controller pressure levels.

Example:  mehpp hysteresis --a 0.1 --json
          mehpp hysteresis --a-mi 0.08 --a-mo 0.12 --z1 1.6 --plot loop.png
Exit code 2 with one line naming the option on bad input; nothing is written.
"""


_nonneg_float = number_type(0.0)
_finite_float = number_type()


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "hysteresis",
        help="the p*(z) model: critical a, extrema, hysteresis loop, two-section sequence",
        description=_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--a", type=_nonneg_float, default=0.1, metavar="A",
                   help="magnet coefficient, sets a_mi = a_mo = A (default 0.1, the paper's Fig. 3)")
    p.add_argument("--a-mi", type=_nonneg_float, default=None, metavar="X",
                   help="inner-pair coefficient k_mi/(k_e z0^4); overrides --a")
    p.add_argument("--a-mo", type=_nonneg_float, default=None, metavar="Y",
                   help="inner-outer coefficient k_mo/(k_e z0^4); overrides --a")
    p.add_argument("--z1", type=_finite_float, default=1.5, help="outer magnet height / z0 (default 1.5)")
    p.add_argument("--z-in", type=_finite_float, default=0.25,
                   help="inner contact (lumen closed) / z0 (default 0.25)")
    p.add_argument("--z-out", type=_finite_float, default=1.25,
                   help="outer stop (lumen open) / z0 (default 1.25)")
    p.add_argument("--p-max", type=_finite_float, default=None, metavar="P",
                   help="highest cycle pressure / (k_e z0), >= 0 (default: beyond every switching pressure)")
    p.add_argument("--p-min", type=_finite_float, default=None, metavar="P",
                   help="lowest cycle pressure / (k_e z0), <= 0 (default: beyond every switching pressure)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.add_argument("--plot", metavar="FILE.png", default=None,
                   help="also write the profiles and the loop as a PNG figure")
    return p


#: physical ranges of the non-dimensional inputs (beyond them the loop is a pure
#: snap switch or the pressures overflow); see README "The model"
MAX_A = 1e4
MAX_Z = 100.0
MAX_P = 1e9
MIN_Z_IN = 1e-3


def _rename(exc: BadInput) -> BadInput:
    return BadInput(_OPTION.get(exc.key, exc.key), exc.value, exc.rule)


def compute(args: argparse.Namespace) -> dict[str, Any]:
    """Everything the command reports, as plain data (the loop object under '_loop')."""
    from .. import model
    from ..hysteresis import PowerLawCurve, hysteresis_loop, two_section_sequence

    a_mi = args.a if args.a_mi is None else args.a_mi
    a_mo = args.a if args.a_mo is None else args.a_mo
    for opt, v in (("--a", args.a), ("--a-mi", args.a_mi), ("--a-mo", args.a_mo)):
        if v is not None and v > MAX_A:
            raise BadInput(opt, v, f"must be at most {MAX_A:g} (the command's range; real pumps "
                           "have a of order 0.01-1)")
    for opt, v in (("--z1", args.z1), ("--z-in", args.z_in), ("--z-out", args.z_out)):
        if abs(v) > MAX_Z:
            raise BadInput(opt, v, f"must lie within +-{MAX_Z:g} (units of z0)")
    for opt, v in (("--p-max", args.p_max), ("--p-min", args.p_min)):
        if v is not None and abs(v) > MAX_P:
            raise BadInput(opt, v, f"must lie within +-{MAX_P:g} (units of k_e z0)")
    if args.z_in < MIN_Z_IN:
        raise BadInput("--z-in", args.z_in, f"must be at least {MIN_Z_IN:g} (the inner pair's "
                       "1/(8 z^3) term diverges at the mid-plane)")
    if args.z_in >= args.z_out:
        raise BadInput("--z-in", args.z_in, f"must be < --z-out = {args.z_out}")
    if args.z_out >= args.z1:
        raise BadInput("--z-out", args.z_out, f"must be < --z1 = {args.z1} (outer magnets beyond the stop)")
    try:
        model.validate_bounds(args.z1, args.z_in, args.z_out)
        if args.p_max is not None and args.p_max < 0:
            raise BadInput("p_max", args.p_max, "must be >= 0 (the cycle first raises p from 0)")
        if args.p_min is not None and args.p_min > 0:
            raise BadInput("p_min", args.p_min, "must be <= 0 (the cycle then lowers p below 0)")
        curve = PowerLawCurve(a_mi, a_mo, args.z1)
        left_curve = PowerLawCurve(0.0, 0.0, args.z1)
        from ..hysteresis import default_pressure_range

        r_max, r_min = default_pressure_range(curve, args.z_in, args.z_out)
        l_max, l_min = default_pressure_range(left_curve, args.z_in, args.z_out)
        # both sections see one chamber pressure: one cycle range for both
        p_max = max(r_max, l_max) if args.p_max is None else args.p_max
        p_min = min(r_min, l_min) if args.p_min is None else args.p_min
        if not (math.isfinite(p_max) and math.isfinite(p_min)):
            raise BadInput("--z-in", args.z_in, "gives pressures that overflow with these "
                           "coefficients; choose a larger --z-in or smaller --a")
        loop = hysteresis_loop(curve, args.z_in, args.z_out, p_max, p_min)
        left = hysteresis_loop(left_curve, args.z_in, args.z_out, p_max, p_min)
    except BadInput as exc:
        raise _rename(exc) from None
    ratio = a_mo / a_mi if a_mi > 0 else None
    ac = float(model.a_crit(ratio, args.z1)) if ratio is not None else None
    ext = model.extrema(a_mi, a_mo, args.z1).as_list()
    for e in ext:
        e["in_contact_range"] = bool(args.z_in <= e["z"] <= args.z_out)
    seq = two_section_sequence(loop, left)
    return {
        "a_mi": a_mi, "a_mo": a_mo, "z1": args.z1, "z_in": args.z_in, "z_out": args.z_out,
        "ratio": ratio,
        "a_crit": ac,
        "a_mo_crit_outer_only": float(model.a_mo_crit_outer_only(args.z1)) if a_mi == 0 else None,
        "margin": float(model.margin(a_mi, ratio, args.z1)) if ratio is not None else None,
        "passes": bool(ac is not None and a_mi < ac),
        "classification": loop.classification,
        "zero_pressure_state": loop.zero_pressure_state,
        "latches_closed": loop.latches_closed,
        "extrema": ext,
        "p_close": loop.p_close, "p_open": loop.p_open,
        "p_outer_release": loop.p_outer_release, "p_outer_reached": loop.p_outer_reached,
        "loop_area": loop.loop_area,
        "p_max": loop.p_max, "p_min": loop.p_min,
        "path": [{"point": pt.point, "event": pt.event, "z": pt.z, "p": pt.p} for pt in loop.path],
        "sequence": {
            "left": {"a_mi": 0.0, "a_mo": 0.0, "p_close": left.p_close, "p_open": left.p_open},
            "events": [{"section": e.section, "event": e.event, "p": e.pressure} for e in seq.events],
            "closing_order": seq.closing_order, "opening_order": seq.opening_order,
            "peristaltic": seq.peristaltic, "direction": seq.direction,
            "p_high": seq.p_high, "p_low": seq.p_low, "safety_factor": seq.safety_factor,
            "reason": seq.reason,
        },
        "_loop": loop,
    }


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def run(args: argparse.Namespace) -> int:
    check_plot(args.plot)
    res = compute(args)
    loop = res.pop("_loop")
    if args.plot is not None:
        from ..model_plots import write_model_figure

        write_model_figure(args.plot, loop, res["a_mi"], res["a_mo"], res["z1"])
    if args.json:
        print_json(res)
        return 0
    print(f"p*(z) = 1 - z + a_mo/(z1 - z)^3 - a_mi/(8 z^3);  a_mi = {_fmt(res['a_mi'])}, "
          f"a_mo = {_fmt(res['a_mo'])}, z1 = {_fmt(res['z1'])}, contacts [{_fmt(res['z_in'])}, "
          f"{_fmt(res['z_out'])}]")
    if res["a_crit"] is None:
        verdict = "criterion a_mi < a_crit undefined (a_mi = 0)"
    else:
        verdict = "PASS (a_mi < a_crit)" if res["passes"] else "FAIL (a_mi >= a_crit: no extrema)"
    print(f"a_crit = {_fmt(res['a_crit'])}   margin a_crit/a_mi = {_fmt(res['margin'])}   {verdict}")
    if res["extrema"]:
        print("extrema:")
        for e in res["extrema"]:
            where = "inside" if e["in_contact_range"] else "outside"
            print(f"  {e['kind']:<10} z = {e['z']:.6f}   p* = {e['p']:.6f}   ({where} the contact range)")
    else:
        print("extrema: none (p* monotonic on (0, z1))")
    print(f"cycle 0 -> {_fmt(res['p_max'])} -> {_fmt(res['p_min'])} -> 0: {res['classification']}, "
          f"at p = 0 {res['zero_pressure_state']}")
    print(f"  p_close = {_fmt(res['p_close'])}   p_open = {_fmt(res['p_open'])}   "
          f"loop area = {_fmt(res['loop_area'])}")
    print(f"  {'point':<6}{'event':<24}{'z':>10}{'p*':>12}")
    for pt in res["path"]:
        print(f"  {pt['point'] or '.':<6}{pt['event']:<24}{pt['z']:>10.5f}{pt['p']:>12.6g}")
    s = res["sequence"]
    print(f"two sections (left a = 0, right = this design): closing {' -> '.join(s['closing_order']) or '-'}, "
          f"opening {' -> '.join(s['opening_order']) or '-'}")
    print(f"  peristaltic: {'yes, ' + s['direction'] if s['peristaltic'] else 'no'} -- {s['reason']}")
    if s["p_high"] is not None:
        print(f"  controller levels (safety factor {s['safety_factor']:g}): high {s['p_high']:.6g}, "
              f"low {s['p_low']:.6g} (units k_e z0)")
    if args.plot is not None:
        print(f"wrote {args.plot}")
    return 0
