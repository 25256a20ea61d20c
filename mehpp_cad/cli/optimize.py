"""`mehpp optimize SPEC`: the best designs for an objective, with constraints, resumable."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "optimize",
        help="differential evolution (or NSGA-II for a Pareto front) over free design keys: the best "
        "designs for an objective",
        description="Search the free keys of an optimisation spec (a TOML file beside a base design: "
        "[free] keys with bounds, objective separation | swing | net_volume or a list of 2-3 of them "
        "for a Pareto front, optional [constraints] max_chamber_kpa, min_yield) by differential "
        "evolution (several objectives: NSGA-II) through the screen, "
        "keep every evaluation in OUT/evaluations.sqlite (a killed run resumes where it stopped), "
        "and write the best designs as design files, report.json, convergence.png (and pareto.png) "
        "into OUT. "
        "See mehpp_cad/robust/optimize.py for the spec's keys.",
    )
    p.add_argument("spec", help="path to an optimisation spec .toml file")
    p.add_argument("--out", default=None, help="output folder (default exports/optimize/<name>)")
    p.add_argument("--top", type=int, default=3, help="how many best designs to write (default 3)")
    p.add_argument("--build", action="store_true",
                   help="also build the best design's printable parts into OUT/best1/ (as mehpp build)")
    p.add_argument("--check-fe", action="store_true",
                   help="screen the best designs again on the FE section model (about a minute each the first "
                   "time, stored after): both verdicts, the switching pressures, the objectives and constraints "
                   "on the FE, into report.json's best[k].fe_check")
    p.add_argument("--json", action="store_true", help="print report.json's content")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    from ._common import add_workers_option

    add_workers_option(p)
    return p


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..errors import BadInput
    from ..robust.optimize import load_optimize_spec, optimize, write_results
    from ._common import print_json, workers_from

    workers = workers_from(args)
    if not 1 <= args.top <= 100:
        raise BadInput("--top", args.top, "must be between 1 and 100")
    spec = load_optimize_spec(args.spec)
    out = Path(args.out) if args.out else Path("exports") / "optimize" / spec.name
    from ..paths import preflight_folder

    preflight_folder(out, "--out")
    res = optimize(spec, out, top=args.top, progress=not args.no_progress, workers=workers)
    if not res.best:
        raise BadInput("spec", spec.path, "no candidate met the constraints (see report: widen the bounds "
                       "or relax [constraints])")
    if args.check_fe:
        import sys

        from ..robust.optimize import check_best_on_fe

        def progress(k: int, n: int, label: str) -> None:
            sys.stderr.write(f"mehpp optimize: checking {label} on the FE ({k + 1} of {n}; about a minute "
                             "each the first time) ...\n")

        check_best_on_fe(res, progress)
    write_results(res, out)
    if args.build:
        from ..atomic import atomic_dir
        from ..design import load_design
        from ._export import write_export
        from .build import checked_build

        best = load_design(out / "best1.toml")
        built, code = checked_build(best, "optimize")
        if built is None:
            return code
        with atomic_dir(out / "best1") as stage:
            res.files += [str(out / "best1" / Path(f).name) for f in write_export(stage, build_result=built)]
    data = res.to_dict()
    if args.json:
        print_json(data)
        return 0
    def scores(e) -> str:
        return ", ".join(f"{o.value} {v:.4g} {o.unit}" for o, v in zip(spec.objectives, e.values))

    base = res.base
    print(f"optimize {spec.name}: {', '.join(o.value for o in spec.objectives)}, {len(spec.free)} free "
          f"keys, {res.computed} evaluations computed, {res.cached} read back; {res.message}")
    print(f"  base design: {'infeasible (' + base.reason + ')' if base.values is None else scores(base)}")
    if spec.pareto:
        print(f"  Pareto front: {len(res.pareto)} designs that no other evaluated design beats in every "
              f"objective; {len(res.best)} spread along it:")
    for k, e in enumerate(res.best, start=1):
        vals = ", ".join(f"{f.key} = {v:.4g}" for f, v in zip(spec.free, e.x))
        print(f"  best {k}: {scores(e)} at {vals}; controller {e.p_high / 1e3:.3g} / "
              f"{e.p_low / 1e3:.3g} kPa")
        if k <= len(res.fe_checks):
            print(f"    {_fe_line(res.fe_checks[k - 1], spec)}")
    print(f"  wrote {len(res.files)} files to {out}")
    return 0


def _fe_line(check: dict, spec) -> str:
    """One best design's FE check (`robust.optimize.check_best_on_fe`) in a line."""
    err = check["switch_rel_error"]
    err_text = "a section switches on one model only" if err is None else f"switching pressures off by {100 * err:.3g} %"
    if not check["feasible_on_fe"]:
        return f"on the FE: INFEASIBLE ({check['reason_on_fe']}); {err_text}"
    fe = check["fe"]
    vals = ", ".join(f"{o.value} {check['objectives_on_fe'][o.value]:.4g} {o.unit}" for o in spec.objectives)
    return (f"on the FE: {vals}; controller {fe['p_high_kpa']:.3g} / {fe['p_low_kpa']:.3g} kPa; {err_text} "
            f"(domain {check['domain']})")
