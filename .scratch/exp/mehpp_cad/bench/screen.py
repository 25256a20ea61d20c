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

import dataclasses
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


def _with_model(design, model: str):
    """The design with another section.model (the screen's section verdict)."""
    return dataclasses.replace(design, section=dataclasses.replace(design.section, model=model))


def run(quick: bool) -> SuiteResult:
    from ..design import load_design
    from ..screen import clear_caches, screen

    repeats = 3 if quick else 10
    warm_repeats = 5 if quick else 50   # a few ms each: more repeats steady the median on a shared machine
    rows = []
    names = ("baseline",) if quick else ("baseline", "paper", "too_strong")
    for name in names:
        design = load_design(DESIGNS / f"{name}.toml")

        def cold(design=design):
            clear_caches()
            return screen(design)

        rows.append({"what": "screen() in-process, cold cache", "design": name, "setting": "auto",
                     "median_s": median_time(cold, repeats), "a_mi": cold().a_mi})
        # warm: the design's own section model (the default) and the paper's pipeline (linear)
        default = screen(design).section.model.value
        rows.append({"what": "screen() in-process, warm cache", "design": name,
                     "setting": f"auto, section {default} (default)",
                     "median_s": median_time(lambda design=design: screen(design), warm_repeats)})
        linear = _with_model(design, "linear")
        rows.append({"what": "screen() in-process, warm cache", "design": name,
                     "setting": "auto, section linear",
                     "median_s": median_time(lambda design=linear: screen(design), warm_repeats)})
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
    warm = {r["setting"]: r["median_s"] for r in rows
            if r["what"] == "screen() in-process, warm cache" and r["design"] == "baseline"}
    warm_linear = warm["auto, section linear"]
    warm_default = next(v for k, v in warm.items() if k.endswith("(default)"))
    proc = next(r["median_s"] for r in rows if r["what"] == "process: mehpp screen")
    notes = [
        f"in-process screen of the baseline, cold cache: {1e3 * cold_row:.1f} ms (target < 50 ms)",
        f"warm (the force curves cached): {1e3 * warm_linear:.1f} ms with section.model linear, the "
        f"paper's pipeline (issue 9's line: < 5 ms); {1e3 * warm_default:.1f} ms with the default "
        f"section model (median of {warm_repeats})",
        f"whole `mehpp screen designs/baseline.toml` process: {proc:.2f} s (target < 2 s); "
        "it never imports cadquery",
        f"medians of {repeats} in-process and {proc_repeats} process repeats",
    ]
    return SuiteResult(name=NAME, columns=COLUMNS, rows=rows, notes=notes,
                       readme=readme_summary(NAME, quick, COLUMNS, rows, notes))
