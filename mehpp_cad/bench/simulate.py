"""Benchmark suite "simulate": each flow tier's time against its error in net volume per cycle.

Design: the baseline under the linear section model, water, 1 Hz, default
tubing. Rows:
- quasi-static tier at several path resolutions (samples per pressure
  leg), error against the finest (3201 samples);
- the lumped dynamic tier (one cell per section) at several solver
  tolerances over a fixed number of cycles from rest, error against the
  tightest tolerance's last-cycle net volume (a tolerance study, not
  the periodic state: reaching it takes tens of cycles);
- the N-cell tier (cells in left + right) over one cycle at rtol 1e-3, to
  show the cell count's cost (not converged: see the notes).
Times are medians of repeats for the quasi-static tier and single runs for
the dynamic tiers.
"""

from __future__ import annotations

import time
from pathlib import Path

from . import SuiteResult, median_time

NAME = "simulate"
COLUMNS = ["tier", "setting", "time_s", "cycles", "net_ul", "rel_error", "notes"]

ROOT = Path(__file__).resolve().parents[2]


def run(quick: bool) -> SuiteResult:
    from ..design import load_design
    from ..flow.api import design_verdict
    from ..flow.integrate import integrate_cycles
    from ..flow.quasistatic import quasi_static_cycle
    from ..flow.setup import FlowSettings, pump_model

    design = load_design(ROOT / "designs" / "baseline.toml")
    verdict = design_verdict(design, "linear")
    lumped = pump_model(design, verdict, FlowSettings())
    rows = []
    ref = quasi_static_cycle(lumped, 3201).net_out
    for samples in ((101, 401) if quick else (101, 201, 401, 801, 1601)):
        t = median_time(lambda s=samples: quasi_static_cycle(lumped, s), 1 if quick else 3, warmup=0)
        net = quasi_static_cycle(lumped, samples).net_out
        rows.append({"tier": "quasi-static", "setting": f"{samples} samples", "time_s": t, "cycles": 1,
                     "net_ul": net * 1e9, "rel_error": abs(net / ref - 1), "notes": "ref: 3201 samples"})
    cycles = 1 if quick else 3
    runs = {}
    for rtol in ((1e-3, 1e-4) if quick else (1e-3, 1e-4, 1e-5)):
        t0 = time.perf_counter()
        r = integrate_cycles(lumped, max_cycles=cycles, rtol=rtol, fixed=True)
        runs[rtol] = (time.perf_counter() - t0, r)
    tight = min(runs)
    for rtol, (t, r) in sorted(runs.items(), reverse=True):
        net = r.cycles[-1].net_out
        rows.append({"tier": "lumped", "setting": f"rtol {rtol:g}", "time_s": t, "cycles": cycles,
                     "net_ul": net * 1e9,
                     "rel_error": abs(net / runs[tight][1].cycles[-1].net_out - 1) if rtol != tight else 0.0,
                     "notes": f"{r.steps} steps; ref rtol {tight:g}, cycle {cycles} from rest"})
    for cl, cr in (((2, 3),) if quick else ((2, 3), (4, 6))):
        model = pump_model(design, verdict, FlowSettings(cells_left=cl, cells_right=cr))
        t0 = time.perf_counter()
        r = integrate_cycles(model, max_cycles=1, rtol=1e-3, fixed=True)
        rows.append({"tier": "cells", "setting": f"{cl}+{cr} cells, rtol 1e-3", "time_s": time.perf_counter() - t0,
                     "cycles": 1, "net_ul": r.cycles[-1].net_out * 1e9, "rel_error": None,
                     "notes": f"{r.steps} steps; first cycle from rest, no reference"})
    notes = ["The dynamic tiers are far slower than the issue's targets (2 s to the periodic state, "
             "1000 cycles/s): scipy's BDF with a dense difference Jacobian and a Python right-hand side; "
             "an analytic banded Jacobian and a compiled residual are the known next steps.",
             "The quasi-static tier is the one for sweeps; it has no frequency dependence."]
    return SuiteResult(name=NAME, columns=COLUMNS, rows=rows, notes=notes)
