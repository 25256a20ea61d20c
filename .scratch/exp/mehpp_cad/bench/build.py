"""Benchmark suite "build": CAD build time of the baseline design.

Rows: the import of cadquery in a fresh interpreter (measured apart, it is
a one-off cost of every `mehpp build`); after import, all four printable
parts built and exported to STL + STEP (the target: well under 10 s); the
same with the mesh checks; the full `build` (STL + STEP + SVG, assembly STEP,
checks, manifest). Medians of repeats. "Error" here is the worst relative
difference between a part's STL volume and its CAD volume (the tessellation
error at the tolerance used).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from . import SuiteResult, median_time, readme_summary

NAME = "build"
README_BLOCK = True  # `--readme` writes the rows between <!-- bench:build:start/end -->

COLUMNS = ["task", "tolerance_mm", "repeats", "median_s", "target_s", "max_volume_error_pct"]
_DESIGN = Path(__file__).resolve().parents[2] / "designs" / "baseline.toml"


def _import_time(repeats: int) -> float:
    code = ("import time; t = time.perf_counter(); import cadquery; "
            "print(time.perf_counter() - t)")
    times = []
    for _ in range(repeats):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
        times.append(float(out.stdout.strip().splitlines()[-1]))
    times.sort()
    return times[len(times) // 2]


def run(quick: bool) -> SuiteResult:
    from ..cad import PRINTABLE_PARTS, layout
    from ..cad.build import build, part_solids, part_spec
    from ..cad.checks import load_mesh, run_checks
    from ..cad.export import step_bytes, stl_bytes
    from ..design import load_design

    import cadquery  # noqa: F401  - the timings below are after import

    repeats = 2 if quick else 5
    design = load_design(_DESIGN)
    lay = layout(design)
    rows = []
    tolerances = (0.01,) if quick else (0.05, 0.01, 0.002)
    rows.append({"task": "import cadquery (fresh process)", "tolerance_mm": "",
                 "repeats": repeats, "median_s": _import_time(repeats), "target_s": "",
                 "max_volume_error_pct": ""})
    for tol in tolerances:
        errors = []

        def parts_stl_step(check: bool = False) -> None:
            errors.clear()
            for name, solid in part_solids(design, PRINTABLE_PARTS).items():
                stl = stl_bytes(solid, tol)
                step_bytes(solid, name)
                mesh = load_mesh(stl)
                errors.append(abs(mesh.volume / solid.Volume() - 1) * 100)
                if check:
                    run_checks(mesh, part_spec(design, lay, name, solid.Volume(), tol))

        t = median_time(parts_stl_step, repeats)
        rows.append({"task": "4 parts: CAD + STL + STEP", "tolerance_mm": tol, "repeats": repeats,
                     "median_s": t, "target_s": 10.0, "max_volume_error_pct": max(errors)})
        t = median_time(lambda: parts_stl_step(True), repeats, warmup=0)
        rows.append({"task": "4 parts: CAD + STL + STEP + mesh checks", "tolerance_mm": tol,
                     "repeats": repeats, "median_s": t, "target_s": "",
                     "max_volume_error_pct": max(errors)})
    t = median_time(lambda: build(design), repeats, warmup=0)
    rows.append({"task": "mehpp build (all files, checks, manifest; no writing)",
                 "tolerance_mm": 0.01, "repeats": repeats, "median_s": t, "target_s": "",
                 "max_volume_error_pct": ""})
    notes = [f"design {design.name} ({_DESIGN.name}); times are wall-clock medians on a shared machine",
             "max_volume_error_pct: worst |STL volume / CAD volume - 1| over the four parts"]
    return SuiteResult(NAME, COLUMNS, rows, notes, readme=readme_summary(NAME, quick, COLUMNS, rows, notes))
