"""`mehpp yield DESIGN`: the fraction of printed pumps that pump, and the controller window for most."""

from __future__ import annotations

import argparse

from ._common import SECTION_CHOICES, add_workers_option, number_type, workers_from


_count = number_type(1, 1_000_000, integer=True)
_fraction = number_type(0.0, 1.0, low_open=True)


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "yield",
        help="tolerance yield: what fraction of printed pumps pump, at which controller pressures",
        description="Draw the design's printing and magnet tolerances (the design's [tolerances] "
        "table, documented defaults) by randomised quasi-Monte Carlo, screen every sample with "
        "the screen's section model and report the fraction that pumps in the nominal direction "
        "(with a 95 % interval), each section's switching pressures over the samples, and the "
        "controller window that works for a fraction of the built pumps; --sensitivity adds "
        "Sobol indices of the switching separation per tolerance. Never builds geometry.",
    )
    p.add_argument("design", help="path to a design .toml file")
    p.add_argument("--samples", type=_count, default=256, help="tolerance samples (default 256)")
    p.add_argument("--replicates", type=_count, default=8,
                   help="independent scramblings the interval comes from (default 8)")
    p.add_argument("--seed", type=int, default=2026, help="random seed (default 2026)")
    p.add_argument("--fraction", type=_fraction, default=0.95,
                   help="fraction of built pumps the controller window must serve (default 0.95)")
    p.add_argument("--section", default=None, choices=SECTION_CHOICES,
                   help="section model (default: the design's section.model; auto is the frame)")
    p.add_argument("--sensitivity", type=_count, metavar="N", default=None,
                   help="also Sobol indices with base sample N (a power of 2; N x 7 screens)")
    p.add_argument("--method", default="auto", choices=("auto", "surrogate", "exact"),
                   help="auto (default): from 2048 samples a quadratic response surface fitted to "
                   "192 exact screens (and the cube's centre and face points) predicts the samples, "
                   "and every sample whose verdict it could get wrong is screened exactly; below "
                   "that every sample is screened exactly")
    p.add_argument("--exact", action="store_const", const="exact", dest="method",
                   help="screen every sample exactly (the same as --method exact)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="FILE.png", help="write the switching pressures' histograms "
                   "and the window (and the sensitivities' bars)")
    add_workers_option(p)
    return p


def _kpa(v) -> str:
    return "none" if v is None else f"{v / 1e3:.3g} kPa"


def run(args: argparse.Namespace) -> int:
    from ..design import load_design
    from ..errors import BadInput
    from ..robust.yield_mc import tolerance_yield
    from ._common import check_plot, print_json

    check_plot(args.plot)
    if args.samples < 2 * args.replicates:
        raise BadInput("--samples", args.samples, f"must be at least 2 x --replicates ({2 * args.replicates})")
    workers = workers_from(args)
    design = load_design(args.design)
    model = None if args.section in (None, "auto") else args.section
    if model is None and design.section.model != "auto":
        model = design.section.model
    res = tolerance_yield(design, samples=args.samples, replicates=args.replicates, seed=args.seed,
                          fraction=args.fraction, section_model=model, workers=workers,
                          method=args.method)
    indices = None
    if args.sensitivity is not None:
        from ..robust.sensitivity import tolerance_sensitivity

        indices = tolerance_sensitivity(design, n=args.sensitivity, seed=args.seed, section_model=model)
    if args.plot:
        from ..robust.plots import write_yield_plot

        write_yield_plot(res, indices, args.plot)
    data = res.to_dict()
    if indices is not None:
        data["sensitivity"] = indices.to_dict()
    if args.json:
        print_json(data)
        return 0
    lo, hi = res.interval
    print(f"design {design.name}: {res.samples} tolerance samples ({res.replicates} scrambled Sobol "
          f"replicates, seed {res.seed}), section model {res.section_model}")
    print(f"  pumps in the nominal direction: {100 * res.yield_fraction:.1f} % "
          f"(95 % interval {100 * lo:.1f}-{100 * hi:.1f} %)")
    for reason, n in sorted(res.failures.items(), key=lambda kv: -kv[1]):
        print(f"    fails: {reason} ({n})")
    sc = res.screening
    if sc is not None and sc.method == "surrogate":
        err = sc.errors or {}
        print(f"  method: response surface; {sc.exact_screens} of {res.samples} samples screened exactly "
              f"({sc.training} training, {sc.rest_exact} of the {sc.rest_band} near a grid height whose path "
              f"may stop at rest, {sc.uncertain} near the "
              f"pumping boundary, {sc.outside} outside the training box, {sc.validated} trusted predictions "
              f"checked; + {sc.extra} face points); "
              + ("" if not sc.validation_error else
                 "the checks' worst margin errors "
                 + ", ".join(f"{k.replace('_', ' ')} {v / 1e3:.2g} kPa" for k, v in sc.validation_error.items())
                 + "; ")
              + "its leave-one-out error (RMS / max): "
              + ", ".join(f"{k} {err[k]['rms'] / 1e3:.2g} / {err[k]['max'] / 1e3:.2g} kPa"
                          for k in ("p_high", "p_low") if k in err))
    elif sc is not None:
        print("  method: every sample screened exactly" + (f" ({sc.reason})" if sc.reason else ""))
    if sc is not None and sc.stuck:
        o = res.outcome
        fails = int((o.stuck & ~o.works).sum()) if o.stuck is not None else 0
        print(f"  note: {sc.stuck} exactly screened samples' section path stops at its rest height on "
              f"one side, {fails} of the {int((~o.works).sum())} that fail among them (the section "
              "model's continuation fails where a grid height lies within ~1 % of a step of z0; "
              "their verdicts are the screen's)")
    nom = res.nominal_window
    print(f"  nominal design's switching window: close at {_kpa(nom and nom[0])}, reopen at "
          f"{_kpa(nom and nom[1])}")
    if res.window is None:
        print(f"  no controller window serves {100 * res.fraction_target:.0f} % of built pumps "
              f"(only {100 * res.yield_fraction:.1f} % pump at all)")
    else:
        print(f"  controller for {100 * res.fraction_target:.0f} % of built pumps: high {_kpa(res.window[0])}, "
              f"low {_kpa(res.window[1])} (the smallest swing that serves them)")
    for key, label in (("right_close", "right closes"), ("right_open", "right reopens"),
                       ("left_close", "left closes")):
        q = res.quantiles[key]
        if q:
            print(f"  {label:14s} 5 / 50 / 95 %: {q['q05']:.3g} / {q['q50']:.3g} / {q['q95']:.3g} kPa")
    print("  tolerances (half widths): " + "; ".join(f"{t.name} +-{t.half_width:.3g}" for t in res.tolerances))
    if indices is not None:
        print(f"  sensitivity of the switching separation ({indices.runs} screens; first order / total):")
        for n, s1, st in sorted(zip(indices.names, indices.first, indices.total), key=lambda x: -x[2]):
            print(f"    {n:42s} {s1:6.2f} / {st:6.2f}")
    if args.plot:
        print(f"wrote {args.plot}")
    return 0
