"""`mehpp bench`: run time against error, as medians of repeated runs.

Each suite is a module in this package with

    NAME: str
    def run(quick: bool) -> SuiteResult

and is listed in SUITES. A suite returns rows (dicts of plain numbers and
strings) and, optionally, a function that draws its plot into a folder.
"""

from __future__ import annotations

import importlib
import statistics
import time
from dataclasses import dataclass, field
from typing import Any, Callable

__all__ = ["SUITES", "SuiteResult", "median_time", "load_suite", "replace_readme_block", "rows_markdown",
           "readme_summary"]

#: suite name -> module under mehpp_cad.bench
SUITES = {
    "forces": "forces",
    "screen": "screen",
    "build": "build",
    "sweep": "sweep",
    "section": "section",
    "symmetry": "symmetry",
    "magnet_length": "magnet_length",
    "simulate": "simulate",
    "flow_tiers": "flow_tiers",
    "yield": "yield_suite",
    "optimize": "optimize_suite",
}


@dataclass
class SuiteResult:
    """One suite's measurements."""

    name: str
    columns: list[str]
    rows: list[dict[str, Any]]
    notes: list[str] = field(default_factory=list)
    plot: Callable[[str], list[str]] | None = None  # draws into a folder, returns file paths
    extra: dict[str, Any] = field(default_factory=dict)  # further tables, kept in bench.json
    readme: str | None = None  # Markdown for README.md between <!-- bench:NAME:start/end --> markers


def median_time(fn: Callable[[], Any], repeats: int, warmup: int = 1) -> float:
    """Median wall time (s) of fn() over `repeats` runs after `warmup` runs."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def load_suite(name: str):
    """Import a suite module, or None when that suite has not been written yet."""
    module = SUITES[name]
    try:
        return importlib.import_module(f"{__name__}.{module}")
    except ModuleNotFoundError as exc:
        if exc.name != f"{__name__}.{module}":
            raise
        return None


def replace_readme_block(text: str, name: str, block: str) -> str:
    """README text with the block between <!-- bench:NAME:start --> and <!-- bench:NAME:end --> replaced.

    Raises KeyError when the markers are missing (nothing is replaced then).
    """
    start, end = f"<!-- bench:{name}:start -->", f"<!-- bench:{name}:end -->"
    i, j = text.find(start), text.find(end)
    if i < 0 or j < i:
        raise KeyError(f"README has no {start} ... {end} block")
    return text[:i + len(start)] + "\n" + block.rstrip("\n") + "\n" + text[j:]


def rows_markdown(columns: list[str], rows: list[dict[str, Any]]) -> str:
    """A Markdown table of a suite's rows (floats to 3 significant digits)."""
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for row in rows:
        cells = []
        for c in columns:
            v = row.get(c, "")
            cells.append(f"{v:.3g}" if isinstance(v, float) else str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def readme_summary(name: str, quick: bool, columns: list[str], rows: list[dict[str, Any]],
                   notes: list[str]) -> str:
    """A suite's README block: the command that measured it, its rows and notes (wall clock:
    rewritten by `mehpp bench --readme`, never held by a test)."""
    head = f"`mehpp bench --suite {name}{' --quick' if quick else ''}`:\n\n"
    return head + rows_markdown(columns, rows) + "".join(f"\n- {n}" for n in notes) + ("\n" if notes else "")
