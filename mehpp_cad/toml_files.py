"""Reading the user's TOML files (designs, sweep specs) with one clear error."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from .errors import BadInput

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["read_toml", "parse_toml"]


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
