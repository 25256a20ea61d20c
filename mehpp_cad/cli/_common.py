"""Helpers shared by the sub-commands: JSON output and argument types."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

__all__ = ["print_json", "positive_float", "number_type", "jsonable", "SECTION_CHOICES", "check_plot"]

#: the names --section accepts: auto and each section.models.SectionModel (a test holds them equal;
#: spelled out so that building the parsers imports nothing)
SECTION_CHOICES = ("auto", "linear", "frame", "fe")


def jsonable(value: Any) -> Any:
    """Convert numpy scalars/arrays and dataclasses to plain JSON types."""
    import dataclasses

    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {k: jsonable(v) for k, v in dataclasses.asdict(value).items()}
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if hasattr(value, "tolist"):
        return jsonable(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def print_json(obj: Any) -> None:
    """One JSON object on stdout."""
    json.dump(jsonable(obj), sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def number_type(low: float | None = None, high: float | None = None, *, low_open: bool = False,
                integer: bool = False):
    """An argparse type: a finite number (an integer if `integer`) within [low, high]
    ((low, high] if low_open); the refusal names the value and the rule."""
    def parse(text: str):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not {'an integer' if integer else 'a number'}") from None
        rule = []
        if low is not None:
            rule.append(f"{'>' if low_open else '>='} {low:g}")
        if high is not None:
            rule.append(f"<= {high:g}")
        bad = (not math.isfinite(value)
               or (low is not None and (value <= low if low_open else value < low))
               or (high is not None and value > high))
        if bad:
            what = "an integer" if integer else "a finite number"
            raise argparse.ArgumentTypeError(f"{text!r} must be {what}" + (f" {' and '.join(rule)}"
                                                                            if rule else ""))
        return value

    return parse


#: argparse type: a finite number > 0
positive_float = number_type(0.0, low_open=True)


def add_workers_option(p) -> None:
    """The `--workers N` option of the batch commands (sweep, yield, optimize)."""
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: the available cores)")


def workers_from(args) -> int:
    """--workers, or the available cores; BadInput below 1."""
    from ..errors import BadInput
    from ..sweep.runner import default_workers

    if args.workers is None:
        return default_workers()
    if args.workers < 1:
        raise BadInput("--workers", args.workers, "must be at least 1")
    return args.workers


def check_plot(path: str | None, key: str = "--plot") -> None:
    """A --plot FILE.png, checked before the work: a .png name whose folder takes a new file
    (paths.preflight_file); BadInput naming the option, the path and the reason."""
    from ..errors import BadInput
    from ..paths import preflight_file

    if path is None:
        return
    if not path.lower().endswith(".png"):
        raise BadInput(key, path, "must name a .png file")
    preflight_file(path, key)
