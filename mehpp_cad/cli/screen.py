"""`mehpp screen DESIGN`: the verdict from the section mechanics, and the paper's fitted a vs a_crit."""

from __future__ import annotations

import argparse

from ._common import SECTION_CHOICES


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "screen",
        help="screen a design: magnet forces -> k_mi, k_mo -> a vs a_crit -> hysteresis loop",
        description="Compute the magnet forces of a design with magpylib/closed forms, fit the "
        "paper's coefficients k_mi (inner pair, p = k_mi/(2z)^3) and k_mo (inner-outer pair, "
        "p = k_mo/(z1-z)^3), divide by the membrane stiffness k_e z0^4 to get a_mi and a_mo, "
        "and check a_mi < a_crit (the paper's criterion). The verdict -- the switching "
        "pressures of the right (magnet) and left (magnet-free) sections, whether the pump is "
        "peristaltic, and the two pressure levels a controller must alternate between -- comes "
        "from the section model's wall law (large-deflection mechanics of the tube's "
        "cross-section) under the computed magnet forces. Never builds geometry.",
    )
    p.add_argument("design", help="path to a design .toml file")
    p.add_argument("--json", action="store_true", help="print one JSON object (keys in README.md)")
    p.add_argument("--hifi", action="store_true",
                   help="also run the loop on the computed force curves and report where the "
                   "paper's 1/d^3 law misleads")
    p.add_argument("--plot", metavar="FILE.png", help="write force fits, residuals and the loop in kPa")
    p.add_argument("--method", default="auto",
                   help="force method: auto | analytic | surface:N | mesh:N (default auto)")
    p.add_argument("--rtol", type=float, default=1e-3, help="force tolerance for auto (default 1e-3)")
    p.add_argument("--section", default=None, choices=SECTION_CHOICES,
                   help="section model for the verdict (default: the design's section.model, auto)")
    return p


def _row(label: str, value: str) -> str:
    return f"  {label:<34}{value}"


def _kpa(v) -> str:
    return "never" if v is None else f"{v:.4g} kPa"


def print_report(r) -> None:
    x = r.to_dict()
    print(f"design {x['design']} ({x['content_hash'][:12]})")
    print(_row("z0", f"{x['z0_mm']:.4g} mm;  z_in {x['z_in']:.4g}, z_out {x['z_out']:.4g}, "
                     f"z1 {x['z1']:.4g} (units of z0)"))
    print(_row("k_e", f"{x['k_e_kpa_per_mm']:.4g} kPa/mm ({x['k_e_source']})"))
    print(_row("k_mi, k_mo", f"{x['k_mi_pa_m3']:.4g}, {x['k_mo_pa_m3']:.4g} Pa m^3 "
                             f"(force per magnet / {x['area_mm2']:.4g} mm^2)"))
    for name, f in x["fit"].items():
        print(_row(f"fit {name} (1/d^3)", f"max rel. error {100 * f['max_rel_error']:.1f} %, "
                                          f"R^2 {f['r_squared']:.4f}; free fit 1/d^{f['free_n']:.2f}"))
    print(_row("force method", f"{x['force_method']} (rel. error <= {x['force_rel_error_estimate']:.1e})"))
    print(_row("a_mi, a_mo", f"{x['a_mi']:.4g}, {x['a_mo']:.4g}"))
    print(_row("a_crit, margin", f"{x['a_crit']:.4g}, {x['margin']:.3g} (a_crit / a_mi)"))
    verdict = "PASS" if x["passes"] else "FAIL"
    pp = x["paper"]
    print(_row("paper's criterion a_mi < a_crit", f"{verdict}; fitted 1/d^3 loop {pp['classification']}: "
                                                  f"right closes {_kpa(pp['right']['p_close_kpa'])}, "
                                                  f"opens {_kpa(pp['right']['p_open_kpa'])}"))
    sec = x["section"]
    print(_row("verdict from", f"the {sec['model']} section model ({sec['support']}), magnet forces on "
                               "the magnet"))
    from ..section.models import describe_error_bar

    print(_row("its error vs the FE", describe_error_bar(sec["error_bar"], sec["model"])))
    print(_row("right section", f"closes at {_kpa(x['right']['p_close_kpa'])}, "
                                f"opens at {_kpa(x['right']['p_open_kpa'])}; {x['classification']}, "
                                f"at p = 0 {x['zero_pressure_state']}"))
    print(_row("left section (no magnets)", f"closes at {_kpa(x['left']['p_close_kpa'])}, "
                                            f"opens at {_kpa(x['left']['p_open_kpa'])}"))
    s = x["sequence"]
    print(_row("sequence", ("peristaltic, " + s["direction"].replace("_", " ")) if s["peristaltic"]
               else "not peristaltic"))
    print(_row("", s["reason"]))
    c = x["controller"]
    if c["p_high_kpa"] is not None:
        print(_row("controller levels", f"alternate {c['p_high_kpa']:.4g} kPa and {c['p_low_kpa']:.4g} kPa "
                                        f"(safety factor {c['safety_factor']:g})"))
    if "hifi" in x:
        h = x["hifi"]
        print(_row("hi-fi (computed curves)", f"closes at {_kpa(h['p_close_kpa'])}, opens at "
                                              f"{_kpa(h['p_open_kpa'])}, {h['classification']}"))
        for d in h["differences"] or ["agrees with the fitted model within 5 %"]:
            print(_row("", d))
    for w in x["warnings"]:
        print(f"  warning: {w}")


def run(args: argparse.Namespace) -> int:
    from ..design import load_design
    from ..errors import BadInput
    from ..magnets.engine import parse_method
    from ..screen import screen
    from ._common import check_plot, print_json

    if not (args.rtol > 0 and args.rtol < 1):
        raise BadInput("--rtol", args.rtol, "must lie in (0, 1)")
    check_plot(args.plot)
    parse_method(args.method)
    design = load_design(args.design)
    result = screen(design, method=args.method, rtol=args.rtol, hifi=args.hifi, section_model=args.section)
    if args.plot:
        from ..screen_plots import write_screen_plot

        write_screen_plot(result, args.plot)
    if args.json:
        print_json(result.to_dict())
    else:
        print_report(result)
        if args.plot:
            print(f"wrote {args.plot}")
    return 0
