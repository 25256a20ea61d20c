"""Helpers shared by the sub-commands: JSON output and argument types."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

__all__ = ["print_json", "positive_float", "jsonable", "SECTION_CHOICES"]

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


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return value
