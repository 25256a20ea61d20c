"""Benchmark suite "yield": the tolerance yield of the baseline, its cost and its convergence.

Rows: for each sample count, the yield with its 95 % interval, the
controller window for 95 % of built pumps, and the time per sample (median
of repeats, on one worker, every sample screened exactly; the screens
dominate: the frame, the magnet forces, the loops), then issue 12's speed
case itself: 10,000 samples on 2 workers (the sweeps' local pool), timed end
to end, by the response surface (`robust.yield_surrogate`) and every sample
screened exactly, on the same samples: time against error (verdicts that
differ, the window's and the quantiles' differences, the surrogate's own
leave-one-out error). The error of an estimate is its distance from the
largest run's. Notes: the Sobol indices of the switching separation per
tolerance group, the README's sensitivity table.
"""

from __future__ import annotations

import time
from pathlib import Path
from statistics import median

from . import SuiteResult

NAME = "yield"
README_BLOCK = True
COLUMNS = ["design", "modulus", "samples", "workers", "method", "exact_screens", "repeats", "time_s",
           "cpu_s", "time_per_sample_s", "yield", "interval_low", "interval_high", "error_vs_reference",
           "p_high_kpa", "p_low_kpa", "stuck_at_rest"]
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
    # the case (a smaller one with --quick), once per method on the same samples: its time
    # includes forking the workers; CPU: this process and its workers (what 2 idle cores would take)
    n_big = 512 if quick else TARGET_SAMPLES
    big, loads = {}, {}
    for method, reps in (("surrogate", repeats), ("exact", 1)):
        walls, cpus = [], []
        for _ in range(reps):          # the same samples each time: the same result
            c0, t0 = _cpu(), time.perf_counter()
            r = tolerance_yield(design, samples=n_big, replicates=8, seed=2026, workers=TARGET_WORKERS,
                                method=method)
            walls.append(time.perf_counter() - t0)
            cpus.append(_cpu() - c0)
        big[method] = (r, median(walls), median(cpus))
        loads[method] = _load()
    ref = big["exact"][0]
    rows = []
    for (n, workers), (r, t, reps) in results.items():
        rows.append(_row(design.name, "Shore +-3 (default)", n, workers, reps, n * t, None, r, ref))
    for method, (r, t, cpu) in big.items():
        rows.append(_row(design.name, "Shore +-3 (default)", n_big, TARGET_WORKERS,
                         repeats if method == "surrogate" else 1, t, cpu, r, ref))
    comparison = _comparison(big)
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
        rows.append(_row("paper", label, n_cal, 1, 1, t, None, r, None))
    n_sobol = 8 if quick else 128
    t0 = time.perf_counter()
    s = tolerance_sensitivity(design, n=n_sobol)
    t_sobol = time.perf_counter() - t0
    one = rows[len(counts) - 1]
    sur, ex = big["surrogate"], big["exact"]
    notes = [f"section model {ref.section_model}; tolerances: the design's defaults "
             "(README: tolerance model)",
             f"{n_big:,} samples on {TARGET_WORKERS} workers (issue 12's target: 10,000 in 10 s on 2 cores): "
             f"response surface {sur[1]:.1f} s end to end ({sur[2]:.1f} s of CPU; median of {repeats}, "
             f"1-minute load average {_fmt_load(loads['surrogate'])} after them), every sample exact "
             f"{ex[1]:.0f} s ({ex[2]:.0f} s of CPU; load {_fmt_load(loads['exact'])}); at the one-worker rate "
             f"of {one['samples']} samples screened exactly, 10,000 would take "
             f"{10_000 * one['time_per_sample_s']:.0f} s on one core",
             _load_note(),
             f"Sobol indices: {s.runs} screens in {t_sobol:.0f} s"
             + (f", {s.filled} not screenable set to the worst separation" if s.filled else "")]
    return SuiteResult(name=NAME, columns=COLUMNS, rows=rows, notes=notes,
                       extra={"sensitivity": s.to_dict(), "comparison": comparison,
                              "screening": sur[0].screening.to_dict()},
                       readme=_readme(design.name, rows, s, notes, comparison, sur[0].screening, n_big))


def _cpu() -> float:
    """CPU seconds of this process and its reaped children (the pool's workers)."""
    import resource

    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime


def _row(name, modulus, n, workers, reps, t, cpu, r, ref) -> dict:
    sc = r.screening
    return {"design": name, "modulus": modulus, "samples": n, "workers": workers,
            "method": "exact" if sc is None else sc.method,
            "exact_screens": n if sc is None else sc.exact_screens, "repeats": reps, "time_s": t,
            "cpu_s": cpu, "time_per_sample_s": t / n, "yield": r.yield_fraction,
            "interval_low": r.interval[0], "interval_high": r.interval[1],
            "error_vs_reference": None if ref is None else abs(r.yield_fraction - ref.yield_fraction),
            "p_high_kpa": None if r.window is None else r.window[0] / 1e3,
            "p_low_kpa": None if r.window is None else r.window[1] / 1e3,
            "stuck_at_rest": None if sc is None else sc.stuck}


def _comparison(big: dict) -> dict:
    """The surrogate's numbers against every sample screened exactly (the same samples)."""
    import numpy as np

    a, b = big["surrogate"][0], big["exact"][0]
    q = {k: {p: a.quantiles[k][p] - b.quantiles[k][p] for p in ("q05", "q50", "q95")}
         for k in ("right_close", "right_open", "left_close") if a.quantiles[k] and b.quantiles[k]}
    both = a.outcome.works & b.outcome.works
    per = {k: float(np.max(np.abs(getattr(a.outcome, k)[both] - getattr(b.outcome, k)[both])) / 1e3)
           if both.any() else None for k in ("p_high", "p_low")}
    fails = ~b.outcome.works
    return {"verdicts_differing": int(np.sum(a.outcome.works != b.outcome.works)),
            "yield_difference": a.yield_fraction - b.yield_fraction,
            "window_difference_kpa": (None if a.window is None or b.window is None else
                                      [(a.window[k] - b.window[k]) / 1e3 for k in (0, 1)]),
            "quantile_difference_kpa": q, "max_sample_error_kpa": per,
            "exact_failures_stuck_at_rest": int(np.sum(fails & b.outcome.stuck)),
            "exact_failures": int(fails.sum()), "stuck_at_rest": int(b.outcome.stuck.sum())}


def _load() -> float | None:
    """The 1-minute load average (None where unknown)."""
    import os

    try:
        return os.getloadavg()[0]
    except OSError:
        return None


def _fmt_load(load: float | None) -> str:
    return "unknown" if load is None else f"{load:.1f}"


def _load_note() -> str:
    import os

    try:
        load = os.getloadavg()[0]
    except OSError:
        return "load average unknown"
    return (f"1-minute load average {load:.1f} at the end on {os.cpu_count()} cores (a shared machine: "
            "other jobs' load slows every row)")


def _readme(name, rows, s, notes, comparison, screening, n_big) -> str:
    lines = ["`mehpp bench --suite yield`: yield of the built pumps (pumping in the nominal "
             "direction) against the sample count for the baseline, and for the paper's design with "
             "the modulus spread of an uncalibrated and of a calibrated membrane; 95 % intervals from "
             "8 scrambled Sobol replicates; time: wall clock on one worker (median of 3 seeds for the "
             "baseline), and issue 12's case, 10,000 samples on 2 workers, end to end once by each "
             "method on the same samples (`surrogate`: a quadratic response surface, every sample "
             "whose verdict it could get wrong screened exactly; `exact`: every sample screened).", "",
             "| design | modulus spread | samples | workers | method | exact screens | time | time per sample "
             "| yield | 95 % interval | controller for 95 % of pumps |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        window = ("none" if r["p_high_kpa"] is None
                  else f"{r['p_high_kpa']:.4g} / {r['p_low_kpa']:.3g} kPa")
        lines.append(f"| {r['design']} | {r['modulus']} | {r['samples']} | {r['workers']} | {r['method']} "
                     f"| {r['exact_screens']} | {r['time_s']:.3g} s"
                     + ("" if r["cpu_s"] is None else f" ({r['cpu_s']:.3g} s CPU)")
                     + f" | {r['time_per_sample_s'] * 1e3:.3g} ms "
                     f"| {100 * r['yield']:.2f} % | {100 * r['interval_low']:.1f}-{100 * r['interval_high']:.1f} % "
                     f"| {window} |")
    c, sc = comparison, screening
    err = sc.errors or {}
    fmt = (lambda v: "—" if v is None else f"{v * 1e3:+.0f} Pa")
    lines += ["", f"Time against error, {n_big:,} samples (the surrogate against every sample screened "
              "exactly):", "",
              "| | surrogate's leave-one-out RMS / max | largest sample error | "
              "window difference | q05 / q50 / q95 difference |", "|---|---|---|---|---|"]
    win = c["window_difference_kpa"]
    for k, level, label in (("right_close", "p_high", "closing (p_high, the right section)"),
                            ("right_open", "p_low", "reopening (p_low, the right section)")):
        e = err.get(level, {})
        qd = c["quantile_difference_kpa"].get(k, {})
        lines.append(f"| {label} | {e.get('rms', float('nan')):.3g} / {e.get('max', float('nan')):.3g} Pa "
                     f"| {c['max_sample_error_kpa'][level] * 1e3:.3g} Pa "
                     f"| {fmt(None if win is None else win[0 if level == 'p_high' else 1])} "
                     f"| {' / '.join(fmt(qd.get(p)) for p in ('q05', 'q50', 'q95'))} |")
    lines += ["", f"- verdicts that differ: {c['verdicts_differing']} of {n_big:,}; yield difference "
              f"{100 * c['yield_difference']:+.2f} points",
              f"- surrogate: {sc.exact_screens} samples screened exactly ({sc.training} training, "
              f"{sc.rest_exact} of the {sc.rest_band} in the rest band of {sc.rest_width:.3g} grid steps "
              f"whose path the rest test finds may stop at rest, {sc.uncertain} near the "
              f"pumping boundary, {sc.outside} outside the training box) and {sc.extra} face points; "
              "margin bands (not trusted within): closing "
              f"{(sc.band or {}).get('closing_margin', float('nan')) / 1e3:.3g} kPa, opening "
              f"{(sc.band or {}).get('opening_margin', float('nan')) / 1e3:.3g} kPa",
              f"- the frame's path stops at the rest height on one side in {c['stuck_at_rest']} of the "
              f"{n_big:,} exact screens, {c['exact_failures_stuck_at_rest']} of the {c['exact_failures']} "
              "that do not pump (README: yield speed and method)"]
    lines += ["", f"Sensitivity of the {name}'s switching separation (the smaller of the closing and the "
              "opening margins between the sections) to each tolerance group, Sobol indices:", "",
              "| tolerance | first order S1 | total ST |", "|---|---|---|"]
    for n, a, ca, b, cb in sorted(zip(s.names, s.first, s.first_conf, s.total, s.total_conf),
                                  key=lambda x: -x[3]):
        lines.append(f"| {n} | {a:.2f} ± {ca:.2f} | {b:.2f} ± {cb:.2f} |")
    lines += [""] + [f"- {x}" for x in notes]
    return "\n".join(lines) + "\n"
