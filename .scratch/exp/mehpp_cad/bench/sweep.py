"""Benchmark suite "sweep": designs per second of `mehpp sweep`, and its memory against size.

Cases (each a fresh `python -m mehpp_cad sweep ... --no-report` run in a child
process on the local pool, timed around the command itself: pool start-up,
screening, SQLite commits and the CSV export; interpreter start-up excluded):

- throughput.toml: the 240 baseline-like points of designs/sweeps/throughput.toml
  (the default frame model screens them), median of 3 runs: start-up dominated;
- grid N: the large.toml grid (z0 x stop gap x modulus x lumen width) cut to N
  designs; 100 force geometries serve all N designs (the curve cache);
- sobol N: z0 and stop gap quasi-random, so every design has its own force
  geometry (the closed-form array forces dominate);
- screen() per design: the one-by-one path the batch replaces, for reference.

CPU time (cpu_s) is user + system of the command's process and its workers (getrusage of the
child itself and of its waited-for children, the pool's workers; the memory sampler's own
few milliseconds included): on this shared machine it says more than wall time about the
sweep's own cost.

Peak RSS is the largest VmHWM of the command's process and its workers
(sampled every 50 ms from /proc; getrusage would report the bench's own
size, since ru_maxrss is inherited across fork and exec): flat in N
means chunks are streamed (nothing grows with the number of designs but the
database on disk).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from . import SuiteResult, readme_summary

NAME = "sweep"
README_BLOCK = True  # `--readme` writes the rows between <!-- bench:sweep:start/end -->
COLUMNS = ["case", "designs", "workers", "force_geometries", "wall_s", "cpu_s", "designs_per_s",
           "peak_rss_mb"]

_ROOT = Path(__file__).resolve().parents[2]
_BASE = (_ROOT / "designs" / "baseline.toml").as_posix()

_CHILD = r"""
import json, os, resource, sys, threading, time
from mehpp_cad.cli import main

# Peak RSS from /proc VmHWM, not getrusage: ru_maxrss survives fork and exec,
# so a child of a large process (the bench after the CAD suite) would report
# its parent's size. VmHWM belongs to each process's own address space.
def hwm_kb(pid):
    try:
        with open(f"/proc/{pid}/status") as fh:
            return next(int(l.split()[1]) for l in fh if l.startswith("VmHWM:"))
    except (OSError, StopIteration, ValueError):
        return 0

def descendants(pid):
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            for tid in os.listdir(f"/proc/{p}/task"):
                with open(f"/proc/{p}/task/{tid}/children") as fh:
                    kids = [int(k) for k in fh.read().split()]
                out += kids
                todo += kids
        except OSError:
            pass
    return out

peak, done = {}, threading.Event()
def sample():
    while not done.is_set():
        for p in descendants(os.getpid()):
            peak[p] = max(peak.get(p, 0), hwm_kb(p))
        done.wait(0.05)

sampler = threading.Thread(target=sample, daemon=True)
sampler.start()
cpu0 = sum(r.ru_utime + r.ru_stime for r in (resource.getrusage(resource.RUSAGE_SELF),))
t0 = time.perf_counter()
rc = main(sys.argv[1:])
dt = time.perf_counter() - t0
done.set()
sampler.join()
top = max([hwm_kb("self")] + list(peak.values()))
ru = [resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
cpu = sum(r.ru_utime + r.ru_stime for r in ru) - cpu0
print(json.dumps({"rc": rc, "wall_s": dt, "cpu_s": cpu, "peak_rss_mb": top / 1024}))
"""

def _grid_spec(n_modulus: int, n_side: int = 10, section_model: str | None = None) -> str:
    """n_side^3 geometries (z0, stop gap, lumen width) times n_modulus moduli; section_model:
    one value of section.model for every point (None: the base design's, the default)."""
    model = "" if section_model is None else f'"section.model" = ["{section_model}"]\n'
    return f"""name = "bench_grid"
base = "{_BASE}"
[vary]
"channel.z0_mm" = {{linspace = [2.5, 6.0, {n_side}]}}
"housing.stop_gap_mm" = {{linspace = [0.6, 3.0, {n_side}]}}
"stiffness.youngs_modulus_mpa" = {{logspace = [0.3, 6.0, {n_modulus}]}}
"channel.lumen_width_mm" = {{linspace = [8.0, 24.0, {n_side}]}}
{model}[run]
chunk = 500
"""


def _sobol_spec(n: int) -> str:
    return f"""name = "bench_sobol"
base = "{_BASE}"
[sample]
method = "sobol"
n = {n}
seed = 1
bounds = {{ "channel.z0_mm" = [2.5, 6.0], "housing.stop_gap_mm" = [0.6, 3.0] }}
[run]
chunk = 250
"""


def _run_case(spec_text: str | Path, workers: int) -> dict:
    """One `mehpp sweep` child process on a spec's text (or an existing spec file)."""
    with tempfile.TemporaryDirectory(prefix="mehpp-bench-sweep-") as tmp:
        if isinstance(spec_text, Path):
            spec = spec_text
        else:
            spec = Path(tmp) / "spec.toml"
            spec.write_text(spec_text)
        env = {**os.environ, "PYTHONPATH": str(_ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
        out = subprocess.run([sys.executable, "-c", _CHILD, "sweep", str(spec), "--out",
                              str(Path(tmp) / "out"), "--workers", str(workers), "--no-report",
                              "--quiet"], capture_output=True, text=True, env=env, check=True)
        return json.loads(out.stdout.strip().splitlines()[-1])


def _force_geometries(spec_path: Path) -> int:
    """Distinct magnet force geometries (the screen's curve-cache keys) among a spec's valid points."""
    from ..design import design_from_dict
    from ..errors import BadInput
    from ..screen import _geometry_key
    from ..sweep.spec import load_spec

    spec = load_spec(spec_path)
    keys = set()
    for i in range(spec.n_points):
        try:
            keys.add(_geometry_key(design_from_dict(spec.point_raw(i)), "auto", 1e-3))
        except BadInput:
            continue
    return len(keys)


def _screen_reference(n: int) -> tuple[float, float]:
    """Seconds per design of screen() one by one (fresh force cache each time): wall, CPU."""
    from ..design import design_from_dict
    from ..errors import BadInput
    from ..screen import clear_caches, screen
    from ..sweep.spec import spec_from_dict

    from ..toml_files import parse_toml

    spec = spec_from_dict(parse_toml(_grid_spec(2)), _ROOT / "designs" / "sweeps" / "bench.toml")
    designs = [design_from_dict(spec.point_raw(i)) for i in range(0, spec.n_points, spec.n_points // n)][:n]
    t0, c0 = time.perf_counter(), time.process_time()
    for d in designs:
        clear_caches()
        try:
            screen(d)
        except BadInput:   # a design the section model cannot screen: timed all the same
            pass
    return (time.perf_counter() - t0) / len(designs), (time.process_time() - c0) / len(designs)


def run(quick: bool) -> SuiteResult:
    from ..sweep.runner import default_workers

    workers = min(2, default_workers())
    load_before = os.getloadavg()[0]
    rows = []
    tp = _ROOT / "designs" / "sweeps" / "throughput.toml"
    runs = sorted((_run_case(tp, workers) for _ in range(1 if quick else 3)), key=lambda r: r["wall_s"])
    r = runs[len(runs) // 2]
    rows.append({"case": "throughput.toml (240 points, median)", "designs": 240, "workers": workers,
                 "force_geometries": _force_geometries(tp), "wall_s": round(r["wall_s"], 3),
                 "cpu_s": round(r["cpu_s"], 2),
                 "designs_per_s": round(240 / r["wall_s"], 1), "peak_rss_mb": round(r["peak_rss_mb"], 1)})
    # quick (the test of the suite's plumbing): 4^3 geometries; full: 10^3, x moduli
    n_side = 4 if quick else 10
    grid_sizes = (1, 2) if quick else (5, 20)
    for n_mod in grid_sizes:
        r = _run_case(_grid_spec(n_mod, n_side), workers)
        n = n_side ** 3 * n_mod
        rows.append({"case": "grid (shared force geometries)", "designs": n, "workers": workers,
                     "force_geometries": n_side ** 2, "wall_s": round(r["wall_s"], 3),
                     "cpu_s": round(r["cpu_s"], 2), "designs_per_s": round(n / r["wall_s"], 1),
                     "peak_rss_mb": round(r["peak_rss_mb"], 1)})
    n_sob = 64 if quick else 20000
    r = _run_case(_sobol_spec(n_sob), workers)
    sobol = {"case": "sobol (every geometry distinct)", "designs": n_sob, "workers": workers,
             "force_geometries": n_sob, "wall_s": round(r["wall_s"], 3), "cpu_s": round(r["cpu_s"], 2),
             "designs_per_s": round(n_sob / r["wall_s"], 1), "peak_rss_mb": round(r["peak_rss_mb"], 1)}
    rows.append(sobol)
    # the paper's pipeline (section.model = "linear"), the issue-9 speed line: 20,000 grid designs
    n_mod = grid_sizes[-1]
    r = _run_case(_grid_spec(n_mod, n_side, "linear"), workers)
    n = n_side ** 3 * n_mod
    linear = {"case": "grid, section.model linear", "designs": n, "workers": workers,
              "force_geometries": n_side ** 2, "wall_s": round(r["wall_s"], 3),
              "cpu_s": round(r["cpu_s"], 2), "designs_per_s": round(n / r["wall_s"], 1),
              "peak_rss_mb": round(r["peak_rss_mb"], 1)}
    rows.append(linear)
    n_ref = 8 if quick else 60
    per, cpu = _screen_reference(n_ref)
    rows.append({"case": "screen() one by one (reference)", "designs": n_ref, "workers": 1,
                 "force_geometries": n_ref, "wall_s": round(per * n_ref, 3), "cpu_s": round(cpu * n_ref, 2),
                 "designs_per_s": round(1.0 / per, 1), "peak_rss_mb": None})
    big = rows[len(grid_sizes)]
    notes = [
        f"1-minute load average {load_before:.1f} at the start, {os.getloadavg()[0]:.1f} at the end "
        f"on {os.cpu_count()} cores (a shared machine: other jobs' load slows every row).",
        f"throughput.toml: {rows[0]['designs_per_s']:.0f} points/s end to end (240 points: process "
        "start-up, imports and loading the compiled frame kernel are most of the wall time).",
        f"{big['designs']} grid designs at {big['designs_per_s']:.0f} designs/s on {workers} workers "
        f"(target >= 1000/s for 20,000 with the default frame section model); peak RSS "
        f"{rows[1]['peak_rss_mb']} MB at {rows[1]['designs']} designs vs {big['peak_rss_mb']} MB at "
        f"{big['designs']}.",
        f"Linear section model (the paper's pipeline): {linear['designs']} grid designs at "
        f"{linear['designs_per_s']:.0f} designs/s on {workers} workers (issue 9's line: >= 3,800/s), "
        f"{linear['cpu_s']:.1f} s of CPU in all ({1e3 * linear['cpu_s'] / linear['designs']:.2f} ms per "
        "design, start-up included; the line's budget is about 0.5 ms).",
        f"Every geometry distinct: {sobol['designs_per_s']:.0f} designs/s; the "
        "closed-form pair forces of all new geometries of a chunk (9 pairs x 41 heights for the "
        "3-magnet baseline array) go in a few vectorised calls, shared geometries are a cache "
        "hit; fits, a_crit, loops and sequence are vectorised across the chunk (screen.screen_batch).",
    ]
    return SuiteResult(name=NAME, columns=COLUMNS, rows=rows, notes=notes,
                       readme=readme_summary(NAME, quick, COLUMNS, rows, notes))
