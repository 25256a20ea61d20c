"""Benchmark suite "simulate": each flow tier's time against its error in net volume per cycle.

Design: the baseline under its default section model (the frame, as
`mehpp simulate` uses it), water, 1 Hz, default tubing. The convergence rows
run the sealed lumen (`LumenLaw.SEALED`), whose baseline settles to a periodic
state, so the time-step and cell-count errors are measurable; on the default
deformed lumen the baseline's leaky valves never settle (its cycles wander),
so its rows give the cost and the mean and spread of the last half of the
cycles in units of the stroke. Rows:
- quasi-static tier at several path resolutions (samples per pressure
  leg), error against the finest (3201 samples);
- the lumped dynamic tier (one cell per section) to its periodic state at
  several solver tolerances, error against the tightest tolerance's
  periodic net volume; time = median of repeats (after a warm-up, so the
  compiled kernel's load is not counted);
- the N-cell tier (cells in left + right) to its periodic state at rtol
  1e-4 at increasing cell counts, each against the finest count, and the
  default (`flow.setup.default_cells` at `flow.api.CELLS_RTOL` after its
  warm-up cycle, as `mehpp simulate --tier cells` runs it; median of 3)
  with the spread of it and every count at least as fine;
- a 20-point frequency sweep (0.25-5 Hz) of the lumped tier at the default
  tolerance (`flow.api.DEFAULT_RTOL`).
cpu_s is the process's CPU time over the same runs: on a shared machine
wall time also counts the other processes' share of the cores.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from . import SuiteResult, readme_summary

NAME = "simulate"
README_BLOCK = True
COLUMNS = ["tier", "setting", "time_s", "cpu_s", "cycles", "net_ul", "rel_error", "notes"]

ROOT = Path(__file__).resolve().parents[2]


def _timed(fn, repeats: int, warmup: int = 1):
    """(median wall s, median CPU s, the last result) of fn() over repeats after warmup runs."""
    for _ in range(warmup):
        fn()
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return statistics.median(wall), statistics.median(cpu), out


def run(quick: bool) -> SuiteResult:
    import numpy as np

    from ..design import load_design
    from ..flow.api import (CELLS_RTOL, CELLS_WARMUP_CYCLES, CELLS_WARMUP_RTOL_FACTOR, DEFAULT_RTOL, Tier,
                            design_verdict)
    from ..flow.curves import frequency_sweep
    from ..flow.integrate import integrate_cycles
    from ..flow.quasistatic import quasi_static_cycle
    from ..flow.api import simulate_model
    from ..flow.metrics import valve_ratio_text
    from ..flow.setup import FlowSettings, LumenLaw, default_cells, pump_model

    design = load_design(ROOT / "designs" / "baseline.toml")
    verdict = design_verdict(design)
    sealed = LumenLaw.SEALED
    lumped = pump_model(design, verdict, FlowSettings(cells_left=1, cells_right=1, lumen=sealed))
    rows = []
    ref = quasi_static_cycle(lumped, 3201).net_out
    for samples in ((101, 401) if quick else (101, 201, 401, 801, 1601)):
        t, c, qs = _timed(lambda s=samples: quasi_static_cycle(lumped, s), 1 if quick else 3, warmup=0)
        net = qs.net_out
        rows.append({"tier": "quasi-static", "setting": f"{samples} samples", "time_s": t, "cpu_s": c,
                     "cycles": 1, "net_ul": net * 1e9, "rel_error": abs(net / ref - 1),
                     "notes": "ref: 3201 samples"})
    runs = {}
    for rtol in ((1e-3, 1e-4) if quick else (1e-2, 3e-3, 1e-3, 1e-4, 1e-5, 1e-6)):
        fn = lambda r=rtol: integrate_cycles(lumped, max_cycles=60, rtol=r, periodic_tol=10 * r)
        runs[rtol] = _timed(fn, 1 if quick else 3, warmup=1)
    tight = min(runs)
    ref_l = runs[tight][2].cycles[-1].net_out
    for rtol, (t, c, r) in sorted(runs.items(), reverse=True):
        net = r.cycles[-1].net_out
        rows.append({"tier": "lumped", "setting": f"rtol {rtol:g}", "time_s": t, "cpu_s": c,
                     "cycles": len(r.cycles), "net_ul": net * 1e9,
                     "rel_error": abs(net / ref_l - 1) if rtol != tight else 0.0,
                     "notes": f"{r.periodicity.value}; {r.steps / len(r.cycles):.0f} steps/cycle "
                              f"({r.rejected} rejected, {r.newton_failures} Newton failures); "
                              f"{c / r.steps * 1e6:.1f} us CPU/step; {len(r.cycles) / c:.0f} cycles/s CPU; "
                              f"ref rtol {tight:g}"})
    # cell-count convergence at rtol 1e-4 (time-converged: 1e-5 moves 16 + 24 and 32 + 48 by < 1e-3),
    # the spread against the finest; then the default (cells of DEFAULT_CELL_LENGTH at CELLS_RTOL)
    cell_runs = []
    counts = ((2, 3), (4, 6), (8, 12)) if quick else ((2, 3), (4, 6), (8, 12), (16, 24), (24, 36), (32, 48),
                                                       (48, 72), (64, 96))
    for cl, cr in counts:
        model = pump_model(design, verdict, FlowSettings(cells_left=cl, cells_right=cr, lumen=sealed))
        t, c, r = _timed(lambda m=model: integrate_cycles(m, max_cycles=40, rtol=1e-4, periodic_tol=1e-3),
                         1, warmup=0)
        cell_runs.append(((cl, cr), t, c, r))
    ref_c = cell_runs[-1][3].cycles[-1].net_out
    finest = f"{cell_runs[-1][0][0]}+{cell_runs[-1][0][1]}"
    for (cl, cr), t, c, r in cell_runs:
        net = r.cycles[-1].net_out
        rows.append({"tier": "cells", "setting": f"{cl}+{cr} cells, rtol 1e-4", "time_s": t, "cpu_s": c,
                     "cycles": len(r.cycles), "net_ul": net * 1e9, "rel_error": abs(net / ref_c - 1),
                     "notes": f"{r.periodicity.value}; {r.steps / len(r.cycles):.0f} steps/cycle; "
                              f"{c / r.steps * 1e6:.0f} us CPU/step; ref {finest} cells (single runs)"})
    dl, dr = default_cells(design)
    default_model = pump_model(design, verdict, FlowSettings(cells_left=dl, cells_right=dr, lumen=sealed))
    # as `mehpp simulate --tier cells` runs it: the warm-up cycle, then cycles at CELLS_RTOL
    t, c, r = _timed(lambda: integrate_cycles(default_model, max_cycles=40, rtol=CELLS_RTOL,
                                              periodic_tol=10 * CELLS_RTOL, warmup_cycles=CELLS_WARMUP_CYCLES,
                                              warmup_rtol=CELLS_WARMUP_RTOL_FACTOR * CELLS_RTOL),
                     1 if quick else 3, warmup=0)
    net_default = r.cycles[-1].net_out
    rows.append({"tier": "cells (default)", "setting": f"{dl}+{dr} cells, rtol {CELLS_RTOL:g}", "time_s": t,
                 "cpu_s": c, "cycles": len(r.cycles), "net_ul": net_default * 1e9,
                 "rel_error": abs(net_default / ref_c - 1),
                 "notes": f"{r.periodicity.value} ({r.warmup_cycles} warm-up cycle at rtol "
                          f"{CELLS_WARMUP_RTOL_FACTOR * CELLS_RTOL:g}); {r.steps / len(r.cycles):.0f} steps/cycle; median of "
                          f"{1 if quick else 3}; ref {finest} cells at rtol 1e-4"})
    at_or_finer = [x for x in cell_runs if x[0][1] >= dr]
    nets = [x[3].cycles[-1].net_out for x in at_or_finer] + [net_default]
    spread = (max(nets) - min(nets)) / ref_c
    default_cpu = c
    freqs = [1.0, 2.0] if quick else list(np.linspace(0.25, 5.0, 20))
    t, c, sw = _timed(lambda: frequency_sweep(design, FlowSettings(lumen=sealed), freqs, Tier.LUMPED,
                                              verdict=verdict),
                      1, warmup=0)
    not_periodic = [f"{p.frequency:.3g} Hz ({p.periodicity}, {p.cycles} cycles)" for p in sw.points
                    if p.periodicity != "periodic"]
    rows.append({"tier": "lumped sweep", "setting": f"{len(freqs)} frequencies {freqs[0]:g}-{freqs[-1]:g} Hz, "
                 f"rtol {DEFAULT_RTOL:g}", "time_s": t, "cpu_s": c,
                 "cycles": sum(p.cycles for p in sw.points), "net_ul": "", "rel_error": "",
                 "notes": f"optimum {'none' if sw.optimum_frequency is None else f'{sw.optimum_frequency:.3g} Hz'}; not periodic: "
                          f"{', '.join(not_periodic) or 'none'}"})
    # the default deformed lumen: cost, and the unsettled cycles' mean and spread (units of the stroke)
    deformed = {}
    for tier, cells, rtol in ((Tier.LUMPED, (1, 1), DEFAULT_RTOL), (Tier.CELLS, (dl, dr), CELLS_RTOL)):
        model = pump_model(design, verdict, FlowSettings(cells_left=cells[0], cells_right=cells[1]))
        td, cd, res = _timed(lambda m=model, tr=tier: simulate_model(m, tr, design.name), 1 if quick else 3,
                             warmup=1 if tier is Tier.LUMPED else 0)
        stroke = sum(res.displaced.values())
        span = "" if res.net_range is None else (
            f"; the last {res.averaged_cycles} cycles' nets span {res.net_range[0] * 1e9:.0f} to "
            f"{res.net_range[1] * 1e9:.0f} uL ({(res.net_range[1] - res.net_range[0]) / stroke:.2g} of the stroke)")
        deformed[tier] = (res.cycles / cd, res)
        rows.append({"tier": f"{tier.value} (deformed lumen, default)", "setting": f"{cells[0]}+{cells[1]} cells, "
                     f"rtol {rtol:g}", "time_s": td, "cpu_s": cd, "cycles": res.cycles, "net_ul": res.net_out * 1e9,
                     "rel_error": "", "notes": f"{res.periodicity}{span}; valve ratios "
                     + valve_ratio_text(res.valve_ratios, digits=2)
                     + f"; {res.cycles / cd:.0f} cycles/s CPU; median of {1 if quick else 3}"})
    lum = runs[1e-3] if 1e-3 in runs else runs[min(runs)]
    notes = [f"Targets of issue 11, CPU time: lumped tier {len(lum[2].cycles) / lum[1]:.0f} cycles/s at "
             f"rtol 1e-3 on the sealed lumen, {deformed[Tier.LUMPED][0]:.0f} at rtol {DEFAULT_RTOL:g} on the "
             f"default deformed one (target 1000: not met; the steps resolve the line columns ringing "
             f"against the contacts and the snaps, see the README's simulate section); the cells tier's "
             f"{dl}+{dr} default to its periodic state in {default_cpu:.2f} s on the sealed lumen (target "
             f"2 s), its {deformed[Tier.CELLS][1].cycles} cycles on the deformed lumen (which does not "
             f"settle) in {deformed[Tier.CELLS][1].cycles / deformed[Tier.CELLS][0]:.1f} s; a "
             f"{len(freqs)}-point lumped sweep in {c:.1f} s (target 20 s).",
             (f"Cell count: the net volume per cycle of the default and of every count at least as fine "
              f"({', '.join(f'{x[0][0]}+{x[0][1]}' for x in at_or_finer)}) spread by {100 * spread:.2g} % of "
              f"the finest's on the sealed lumen (issue 11: below 2 %)." if at_or_finer else
              "Cell count: no count as fine as the default in this (quick) run: no spread measured."),
             "The quasi-static tier has no frequency dependence."]
    return SuiteResult(name=NAME, columns=COLUMNS, rows=rows, notes=notes,
                       readme=readme_summary(NAME, quick, COLUMNS, rows, notes))
