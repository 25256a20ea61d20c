"""The user's TOML files (designs, sweep specs): reading with one clear error, and writing."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from .errors import BadInput

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["read_toml", "parse_toml", "dump_toml"]


def parse_toml(text: str) -> dict[str, Any]:
    """Parse TOML text (raises tomllib.TOMLDecodeError)."""
    return tomllib.loads(text)


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """The file's content; BadInput(what, path, ...) if it is missing or not TOML."""
    path = Path(path)
    if path.is_dir():
        raise BadInput(what, str(path), "is a folder, not a .toml file")
    if not path.exists():
        raise BadInput(what, str(path), "file does not exist")
    if not path.is_file():
        raise BadInput(what, str(path), "is not a regular file")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise BadInput(what, str(path), f"not valid TOML ({exc})") from None
    except OSError as exc:
        raise BadInput(what, str(path), f"cannot be read ({exc.strerror or exc})") from None


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, int):
        return str(v)
    raise TypeError(f"no TOML form for {type(v).__name__}")


def _toml_key(k: str) -> str:
    """A bare key where TOML allows one, else a quoted one ("magnets.*.size_mm[2]" stays one key)."""
    import re

    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else _toml_value(k)


def dump_toml(data: dict[str, Any]) -> str:
    """TOML text of nested dicts of strings, numbers, booleans and lists; None values are left out
    (a design's optional keys: absent means the default)."""
    lines: list[str] = []

    def emit(table: dict[str, Any], prefix: str) -> None:
        scalars = {k: v for k, v in table.items() if not isinstance(v, dict) and v is not None}
        subs = {k: v for k, v in table.items() if isinstance(v, dict)}
        if prefix and scalars:
            lines.append(f"\n[{prefix}]")
        for k, v in scalars.items():
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
        for k, v in subs.items():
            emit(v, f"{prefix}.{_toml_key(k)}" if prefix else _toml_key(k))

    emit(data, "")
    return "\n".join(lines).lstrip("\n") + "\n"
