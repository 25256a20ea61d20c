"""Where a result came from: the tool version and a content hash of the code that computed it.

`code_hash()` is the sha256 of every Python source file of the package (sorted
by path, each as its relative path and bytes): any change to the code that
screens a design changes it, whatever the version number says. Computed once
per process.
"""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path

from . import __version__

__all__ = ["code_hash", "tool_version"]

_PACKAGE = Path(__file__).resolve().parent


def tool_version() -> str:
    """The package version (mehpp_cad.__version__)."""
    return __version__


@lru_cache(maxsize=1)
def code_hash() -> str:
    """sha256 (hex) of the package's Python sources; see the module docstring."""
    h = hashlib.sha256()
    for path in sorted(_PACKAGE.rglob("*.py")):
        h.update(path.relative_to(_PACKAGE).as_posix().encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()
