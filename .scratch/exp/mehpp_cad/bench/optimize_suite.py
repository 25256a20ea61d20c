"""Benchmark suite "optimize": differential evolution against a brute-force sweep, and the FE's word.

Rows: the spec designs/optimize/five_keys.toml (five free keys around the
baseline, objective separation, controller within 30 kPa) searched by
`mehpp optimize` (its time, evaluations, best value) and by a full grid of
the same space (GRID points per key, the same pipeline); the search's error
is its shortfall against the grid's best (negative: it found better). Then
the base design and the search's best screened with the FE (`mehpp run`'s
section model), so the gain is not the fast model's alone. --quick: the
three-key spec designs/optimize/separation.toml, a coarser grid, no FE.
"""

from __future__ import annotations

import itertools
import tempfile
import time
from pathlib import Path

import numpy as np

from . import SuiteResult

NAME = "optimize"
README_BLOCK = True
COLUMNS = ["method", "spec", "evaluations", "time_s", "best_separation_kpa", "shortfall_vs_grid",
           "fe_separation_kpa"]
_SPECS = Path(__file__).resolve().parents[2] / "designs" / "optimize"


def _fe_separation(design) -> float | None:
    from ..errors import BadInput
    from ..robust.sensitivity import verdict_separation
    from ..screen import screen

    try:
        sep = verdict_separation(screen(design, section_model="fe").section)
    except BadInput:
        return None
    return None if sep is None else sep / 1e3


def run(quick: bool) -> SuiteResult:
    from ..design import design_from_dict
    from ..robust.optimize import _evaluate, load_optimize_spec, optimize
    from ..screen import screen

    path = _SPECS / ("separation.toml" if quick else "five_keys.toml")
    spec = load_optimize_spec(path)
    grid_n = 3 if quick else 4
    base = design_from_dict({**spec.base_raw, "name": "base"})
    direction = screen(base).section.sequence.direction   # also loads the kernels before the timing
    axes = [np.linspace(f.low, f.high, grid_n) for f in spec.free]
    points = np.array(list(itertools.product(*axes)))
    t0 = time.perf_counter()
    evals = []
    for start in range(0, len(points), 256):
        evals += _evaluate(spec, points[start:start + 256], direction)
    t_grid = time.perf_counter() - t0
    grid_best = max((e for e in evals if e.feasible), key=lambda e: e.value)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = optimize(spec, tmp)
        t_de = time.perf_counter() - t0
    best = res.best[0]
    rows = [{"method": f"grid {grid_n}^{len(spec.free)}", "spec": path.name, "evaluations": len(points),
             "time_s": t_grid, "best_separation_kpa": grid_best.value, "shortfall_vs_grid": 0.0,
             "fe_separation_kpa": None},
            {"method": "differential evolution", "spec": path.name, "evaluations": res.computed,
             "time_s": t_de, "best_separation_kpa": best.value,
             "shortfall_vs_grid": (grid_best.value - best.value) / grid_best.value,
             "fe_separation_kpa": None},
            {"method": "base design", "spec": path.name, "evaluations": 1, "time_s": None,
             "best_separation_kpa": res.base.value, "shortfall_vs_grid": None, "fe_separation_kpa": None}]
    if not quick:
        rows[1]["fe_separation_kpa"] = _fe_separation(
            design_from_dict(spec.design_raw(np.array(best.x), f"{spec.name}-best1")))
        rows[2]["fe_separation_kpa"] = _fe_separation(base)
    keys = ", ".join(f"{f.key} = {v:.4g}" for f, v in zip(spec.free, best.x))
    notes = [f"objective: {spec.objective.value} (the smaller of the closing and the opening margins "
             f"between the sections, kPa) under the frame section model; the search's best at {keys}",
             "fe_separation_kpa: the same design screened with the FE (mehpp run's model); empty: "
             "not computed (--quick) or the FE does not find it pumping"]
    return SuiteResult(name=NAME, columns=COLUMNS, rows=rows, notes=notes, readme=_readme(rows, notes))


def _readme(rows, notes) -> str:
    f = (lambda v, fmt, unit: "—" if v is None else format(v, fmt) + unit)
    lines = [f"`mehpp bench --suite optimize` ({rows[0]['spec']}):", "",
             "| method | evaluations | time | best separation (frame) | shortfall vs grid | same design by the FE |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        short = "—" if r["shortfall_vs_grid"] is None else f"{100 * r['shortfall_vs_grid']:.2g} %"
        lines.append(f"| {r['method']} | {r['evaluations']} | {f(r['time_s'], '.3g', ' s')} "
                     f"| {f(r['best_separation_kpa'], '.4g', ' kPa')} | {short} "
                     f"| {f(r['fe_separation_kpa'], '.4g', ' kPa')} |")
    lines += [""] + [f"- {x}" for x in notes]
    return "\n".join(lines) + "\n"
