"""Benchmark suite "yield": the tolerance yield of the baseline, its cost and its convergence.

Rows: for each sample count, the yield with its 95 % interval, the
controller window for 95 % of built pumps, and the time per sample (median
of repeats, on one worker; the screens dominate: the frame, the magnet
forces, the loops), then issue 12's speed case itself: 10,000 samples on 2
workers (the sweeps' local pool), timed end to end. The error of an
estimate is its distance from the largest run's (the reference, reported
with its own interval). Notes: the Sobol indices of the switching
separation per tolerance group, the README's sensitivity table.
"""

from __future__ import annotations

import time
from pathlib import Path
from statistics import median

from . import SuiteResult

NAME = "yield"
README_BLOCK = True
COLUMNS = ["design", "modulus", "samples", "workers", "repeats", "time_s", "time_per_sample_s", "yield",
           "interval_low", "interval_high", "error_vs_reference", "p_high_kpa", "p_low_kpa"]
#: issue 12's speed case: this many samples of the baseline on this many workers
TARGET_SAMPLES, TARGET_WORKERS = 10_000, 2
_DESIGNS = Path(__file__).resolve().parents[2] / "designs"
_DESIGN = _DESIGNS / "baseline.toml"


def run(quick: bool) -> SuiteResult:
    from ..design import load_design
    from ..robust.sensitivity import tolerance_sensitivity
    from ..robust.yield_mc import tolerance_yield
    from ..screen import screen

    design = load_design(_DESIGN)
    screen(design)                                   # compile and load once, outside the timing
    counts = (32, 128) if quick else (64, 256, 1024)
    repeats = 1 if quick else 3
    results = {}
    for n in counts:
        times, res = [], None
        for k in range(repeats):
            t0 = time.perf_counter()
            res = tolerance_yield(design, samples=n, replicates=8, seed=2026 + k, workers=1)
            times.append((time.perf_counter() - t0) / n)
        results[(n, 1)] = (res, median(times), repeats)
    # the case (a smaller one with --quick), once: its time includes forking the workers
    n_big = 512 if quick else TARGET_SAMPLES
    t0 = time.perf_counter()
    big = tolerance_yield(design, samples=n_big, replicates=8, seed=2026, workers=TARGET_WORKERS)
    results[(n_big, TARGET_WORKERS)] = (big, (time.perf_counter() - t0) / n_big, 1)
    ref = big
    rows = []
    for (n, workers), (r, t, reps) in results.items():
        rows.append({"design": design.name, "modulus": "Shore +-3 (default)", "samples": n, "workers": workers,
                     "repeats": reps, "time_s": n * t, "time_per_sample_s": t, "yield": r.yield_fraction,
                     "interval_low": r.interval[0], "interval_high": r.interval[1],
                     "error_vs_reference": abs(r.yield_fraction - ref.yield_fraction),
                     "p_high_kpa": None if r.window is None else r.window[0] / 1e3,
                     "p_low_kpa": None if r.window is None else r.window[1] / 1e3})
    # what a calibration does: the paper's design (near the edge) with the modulus spread of an
    # uncalibrated print (Shore +-3 through Gent) and of a calibrated one
    from ..robust.tolerances import CALIBRATED_MODULUS_FRACTION
    from ..design import design_from_dict
    from ..toml_files import read_toml

    n_cal = counts[-2] if len(counts) > 1 else counts[0]
    for label, frac in (("Shore +-3 (default)", None), ("calibrated", CALIBRATED_MODULUS_FRACTION)):
        raw = read_toml(_DESIGNS / "paper.toml", "design")
        raw["tolerances"] = {} if frac is None else {"modulus_fraction": frac}
        t0 = time.perf_counter()
        r = tolerance_yield(design_from_dict(raw), samples=n_cal, replicates=8, seed=2026, workers=1)
        t = time.perf_counter() - t0
        rows.append({"design": "paper", "modulus": label, "samples": n_cal, "workers": 1, "repeats": 1,
                     "time_s": t, "time_per_sample_s": t / n_cal, "yield": r.yield_fraction,
                     "interval_low": r.interval[0], "interval_high": r.interval[1],
                     "error_vs_reference": None,
                     "p_high_kpa": None if r.window is None else r.window[0] / 1e3,
                     "p_low_kpa": None if r.window is None else r.window[1] / 1e3})
    n_sobol = 8 if quick else 128
    t0 = time.perf_counter()
    s = tolerance_sensitivity(design, n=n_sobol)
    t_sobol = time.perf_counter() - t0
    one = rows[len(counts) - 1]
    notes = [f"section model {ref.section_model}; tolerances: the design's defaults "
             "(README: tolerance model)",
             f"{n_big:,} samples on {TARGET_WORKERS} workers: {n_big * results[(n_big, TARGET_WORKERS)][1]:.0f} s "
             f"end to end (issue 12's target: 10,000 in 10 s on 2 cores); at the one-worker rate of "
             f"{one['samples']} samples, 10,000 would take {10_000 * one['time_per_sample_s']:.0f} s on one core",
             _load_note(),
             f"Sobol indices: {s.runs} screens in {t_sobol:.0f} s"
             + (f", {s.filled} not screenable set to the worst separation" if s.filled else "")]
    return SuiteResult(name=NAME, columns=COLUMNS, rows=rows, notes=notes,
                       extra={"sensitivity": s.to_dict()}, readme=_readme(design.name, rows, s, notes))


def _load_note() -> str:
    import os

    try:
        load = os.getloadavg()[0]
    except OSError:
        return "load average unknown"
    return (f"1-minute load average {load:.1f} at the end on {os.cpu_count()} cores (a shared machine: "
            "other jobs' load slows every row)")


def _readme(name, rows, s, notes) -> str:
    lines = ["`mehpp bench --suite yield`: yield of the built pumps (pumping in the nominal "
             "direction) against the sample count for the baseline, and for the paper's design with "
             "the modulus spread of an uncalibrated and of a calibrated membrane; 95 % intervals from "
             "8 scrambled Sobol replicates; time: wall clock on one worker (median of 3 seeds for the "
             "baseline), and issue 12's case, 10,000 samples on 2 workers, end to end once.", "",
             "| design | modulus spread | samples | workers | time | time per sample | yield | 95 % interval "
             "| controller for 95 % of pumps |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        window = ("none" if r["p_high_kpa"] is None
                  else f"{r['p_high_kpa']:.3g} / {r['p_low_kpa']:.3g} kPa")
        lines.append(f"| {r['design']} | {r['modulus']} | {r['samples']} | {r['workers']} "
                     f"| {r['time_s']:.3g} s | {r['time_per_sample_s'] * 1e3:.3g} ms | {100 * r['yield']:.1f} % "
                     f"| {100 * r['interval_low']:.1f}-{100 * r['interval_high']:.1f} % | {window} |")
    lines += ["", f"Sensitivity of the {name}'s switching separation (the smaller of the closing and the "
              "opening margins between the sections) to each tolerance group, Sobol indices:", "",
              "| tolerance | first order S1 | total ST |", "|---|---|---|"]
    for n, a, ca, b, cb in sorted(zip(s.names, s.first, s.first_conf, s.total, s.total_conf),
                                  key=lambda x: -x[3]):
        lines.append(f"| {n} | {a:.2f} ± {ca:.2f} | {b:.2f} ± {cb:.2f} |")
    lines += [""] + [f"- {x}" for x in notes]
    return "\n".join(lines) + "\n"
