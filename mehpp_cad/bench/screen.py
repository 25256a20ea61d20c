"""Benchmark suite "screen": the design screen's time, in-process and as whole commands.

Rows:
- in-process `screen()` of each shipped design with a cold force cache (what a
  first call costs) and warm (what a repeated call costs), median of repeats;
- the screen's a_mi with each force method against the closed form, so the
  cost of a general method shows as time and error;
- whole processes (`mehpp check`, `mehpp hysteresis`, `mehpp screen`) on the
  baseline, median wall time of repeated runs, including interpreter start and
  imports (what a user waits for).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path
from statistics import median

from . import SuiteResult, median_time, readme_summary

NAME = "screen"
README_BLOCK = True  # `--readme` writes the rows between <!-- bench:screen:start/end -->
COLUMNS = ["what", "design", "setting", "median_s", "a_mi", "rel_error_a_mi"]

ROOT = Path(__file__).resolve().parents[2]
DESIGNS = ROOT / "designs"


def _process_time(args: list[str], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "mehpp_cad", *args], check=True, capture_output=True, cwd=ROOT)
        times.append(time.perf_counter() - t0)
    return median(times)


def run(quick: bool) -> SuiteResult:
    from ..design import load_design
    from ..screen import clear_caches, screen

    repeats = 3 if quick else 10
    rows = []
    names = ("baseline",) if quick else ("baseline", "paper", "too_strong")
    for name in names:
        design = load_design(DESIGNS / f"{name}.toml")

        def cold(design=design):
            clear_caches()
            return screen(design)

        rows.append({"what": "screen() in-process, cold cache", "design": name, "setting": "auto",
                     "median_s": median_time(cold, repeats), "a_mi": cold().a_mi})
        rows.append({"what": "screen() in-process, warm cache", "design": name, "setting": "auto",
                     "median_s": median_time(lambda design=design: screen(design), repeats)})
        rows.append({"what": "screen(hifi=True) in-process, cold", "design": name, "setting": "auto",
                     "median_s": median_time(lambda design=design: (clear_caches(),
                                                                    screen(design, hifi=True)), repeats)})

    design = load_design(DESIGNS / "baseline.toml")
    exact = screen(design, method="analytic").a_mi
    methods = ["analytic", "auto", "surface:4", "surface:8"] + ([] if quick else ["surface:16", "mesh:64"])
    for method in methods:
        def one(method=method):
            clear_caches()
            return screen(design, method=method)

        a = one().a_mi
        rows.append({"what": "screen() by force method", "design": "baseline", "setting": method,
                     "median_s": median_time(one, 1 if method.startswith("mesh") else repeats),
                     "a_mi": a, "rel_error_a_mi": abs(a / exact - 1)})

    base = str(DESIGNS / "baseline.toml")
    proc_repeats = 3 if quick else 7
    for label, args in (("process: mehpp check", ["check", base]),
                        ("process: mehpp hysteresis --a 0.1 --json", ["hysteresis", "--a", "0.1", "--json"]),
                        ("process: mehpp screen", ["screen", base]),
                        ("process: mehpp screen --json --hifi", ["screen", base, "--json", "--hifi"])):
        rows.append({"what": label, "design": "baseline", "setting": "",
                     "median_s": _process_time(args, proc_repeats)})
    cold_row = rows[0]["median_s"]
    proc = next(r["median_s"] for r in rows if r["what"] == "process: mehpp screen")
    notes = [
        f"in-process screen of the baseline, cold cache: {1e3 * cold_row:.1f} ms (target < 50 ms)",
        f"whole `mehpp screen designs/baseline.toml` process: {proc:.2f} s (target < 2 s); "
        "it never imports cadquery",
        f"medians of {repeats} in-process and {proc_repeats} process repeats",
    ]
    return SuiteResult(name=NAME, columns=COLUMNS, rows=rows, notes=notes,
                       readme=readme_summary(NAME, quick, COLUMNS, rows, notes))
