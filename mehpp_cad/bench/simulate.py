"""Benchmark suite "simulate": each flow tier's time against its error in net volume per cycle.

Design: the baseline under its default section model (the frame, as
`mehpp simulate` uses it), water, 1 Hz, default tubing. Rows:
- quasi-static tier at several path resolutions (samples per pressure
  leg), error against the finest (3201 samples);
- the lumped dynamic tier (one cell per section) to its periodic state at
  several solver tolerances, error against the tightest tolerance's
  periodic net volume; time = median of repeats (after a warm-up, so the
  compiled kernel's load is not counted);
- the N-cell tier (cells in left + right) to its periodic state at rtol
  1e-4 at increasing cell counts, the spread against the finest count.
"""

from __future__ import annotations

import time
from pathlib import Path

from . import SuiteResult, median_time, readme_summary

NAME = "simulate"
README_BLOCK = True
COLUMNS = ["tier", "setting", "time_s", "cycles", "net_ul", "rel_error", "notes"]

ROOT = Path(__file__).resolve().parents[2]


def run(quick: bool) -> SuiteResult:
    from ..design import load_design
    from ..flow.api import design_verdict
    from ..flow.integrate import integrate_cycles
    from ..flow.quasistatic import quasi_static_cycle
    from ..flow.setup import FlowSettings, pump_model

    design = load_design(ROOT / "designs" / "baseline.toml")
    verdict = design_verdict(design)
    lumped = pump_model(design, verdict, FlowSettings())
    rows = []
    ref = quasi_static_cycle(lumped, 3201).net_out
    for samples in ((101, 401) if quick else (101, 201, 401, 801, 1601)):
        t = median_time(lambda s=samples: quasi_static_cycle(lumped, s), 1 if quick else 3, warmup=0)
        net = quasi_static_cycle(lumped, samples).net_out
        rows.append({"tier": "quasi-static", "setting": f"{samples} samples", "time_s": t, "cycles": 1,
                     "net_ul": net * 1e9, "rel_error": abs(net / ref - 1), "notes": "ref: 3201 samples"})
    runs = {}
    for rtol in ((1e-3, 1e-4) if quick else (1e-3, 1e-4, 1e-5, 1e-6)):
        fn = lambda r=rtol: integrate_cycles(lumped, max_cycles=60, rtol=r, periodic_tol=10 * r)
        t = median_time(fn, 1 if quick else 3, warmup=1)
        runs[rtol] = (t, fn())
    tight = min(runs)
    ref_l = runs[tight][1].cycles[-1].net_out
    for rtol, (t, r) in sorted(runs.items(), reverse=True):
        net = r.cycles[-1].net_out
        rows.append({"tier": "lumped", "setting": f"rtol {rtol:g}", "time_s": t, "cycles": len(r.cycles),
                     "net_ul": net * 1e9, "rel_error": abs(net / ref_l - 1) if rtol != tight else 0.0,
                     "notes": f"{r.periodicity.value}; {r.steps / len(r.cycles):.0f} steps/cycle; "
                              f"{len(r.cycles) / t:.1f} cycles/s; ref rtol {tight:g}"})
    cell_runs = []
    for cl, cr in (((1, 2), (2, 3)) if quick else ((1, 2), (2, 3), (4, 6), (8, 12))):
        model = pump_model(design, verdict, FlowSettings(cells_left=cl, cells_right=cr))
        integrate_cycles(model, max_cycles=1, rtol=1e-4, fixed=True)        # warm-up
        t0 = time.perf_counter()
        r = integrate_cycles(model, max_cycles=40, rtol=1e-4, periodic_tol=1e-3)
        cell_runs.append(((cl, cr), time.perf_counter() - t0, r))
    ref_c = cell_runs[-1][2].cycles[-1].net_out
    for (cl, cr), t, r in cell_runs:
        net = r.cycles[-1].net_out
        rows.append({"tier": "cells", "setting": f"{cl}+{cr} cells, rtol 1e-4", "time_s": t,
                     "cycles": len(r.cycles), "net_ul": net * 1e9, "rel_error": abs(net / ref_c - 1),
                     "notes": f"{r.periodicity.value}; {r.steps / len(r.cycles):.0f} steps/cycle; "
                              f"ref {cell_runs[-1][0][0]}+{cell_runs[-1][0][1]} cells (single runs)"})
    notes = ["The dynamic tiers are far from the issue's targets (1000 cycles/s lumped, 2 s to the "
             "periodic state): the steps go to resolving the line columns ringing against the contacts "
             "(tens to hundreds of Hz, lightly damped) and the snaps; see the README's simulate section.",
             "The quasi-static tier is the one for sweeps; it has no frequency dependence."]
    return SuiteResult(name=NAME, columns=COLUMNS, rows=rows, notes=notes,
                       readme=readme_summary(NAME, quick, COLUMNS, rows, notes))
