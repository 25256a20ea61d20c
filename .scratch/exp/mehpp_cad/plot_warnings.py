"""Matplotlib's missing-glyph warnings, silenced where user text (a design name) is drawn.

A design may be named in any script (泵设计); the bundled DejaVu font lacks CJK
glyphs, which then show as boxes in the PNG. That is cosmetic, not the user's
concern, so the warning must not leak to stderr on a successful run.
"""

from __future__ import annotations

import warnings
from contextlib import contextmanager
from typing import Iterator

__all__ = ["quiet_glyphs"]


@contextmanager
def quiet_glyphs() -> Iterator[None]:
    """Ignore 'Glyph N (...) missing from font(s) ...' UserWarnings inside the block."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"Glyph \d+ .*missing from", category=UserWarning)
        yield
