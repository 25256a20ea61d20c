"""The FE section curves on disk: a design's FE runs once per machine, not once per process.

One file per curve, named by the sha256 of everything the curve depends on:
the cross-section (`SectionGeometry`'s repr: every field, floats exactly),
the tracked heights and magnet forces (their bytes), the lumen pressure, the
mesh, and the FE's own code (the source of fe.py and geometry.py, so a
changed FE never reads an old curve). Each file also keeps the seconds the
FE took, so a benchmark that reads a stored curve can still report the FE's
cost. Location: $MEHPP_CACHE_DIR, else $XDG_CACHE_HOME/mehpp-cad, else
~/.cache/mehpp-cad; the curves live in its `fe/` folder. A store that cannot be
read or written (read-only home, full disk) is skipped: the FE then simply runs.
"""

from __future__ import annotations

import functools
import hashlib
import io
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..atomic import atomic_write_bytes

__all__ = ["StoredCurve", "store_dir", "curve_key", "load_curve", "save_curve"]


@dataclass(frozen=True)
class StoredCurve:
    """p (Pa) and reached at the requested heights, the FE's notes, a Newton failure's
    description ("" if every branch ended complete or at a shown fold), its compute time (s, wall
    clock), folds (2, 2): the turning point (z m, p Pa) where the outward (row 0) or inward (row 1)
    branch ends at a FOLD, NaN where it does not, and its CPU time (s; NaN in a curve stored
    before it was recorded): on a shared machine the wall clock says more about the other jobs."""

    p: np.ndarray
    reached: np.ndarray
    notes: tuple[str, ...]
    failure: str
    seconds: float
    folds: np.ndarray = field(default_factory=lambda: np.full((2, 2), np.nan))
    cpu_seconds: float = math.nan


def store_dir() -> Path:
    """The folder of the stored FE curves (not created here)."""
    root = os.environ.get("MEHPP_CACHE_DIR")
    if not root:
        xdg = os.environ.get("XDG_CACHE_HOME")
        root = str(Path(xdg) / "mehpp-cad") if xdg else str(Path.home() / ".cache" / "mehpp-cad")
    return Path(root) / "fe"


@functools.lru_cache(maxsize=1)
def _code_fingerprint() -> bytes:
    here = Path(__file__).parent
    h = hashlib.sha256()
    for name in ("fe.py", "geometry.py"):      # fe_self_contact.py: never in a stored curve's model
        h.update((here / name).read_bytes())
    return h.digest()


#: significant digits of the heights and forces in a curve's name: a force computed another way
#: (a compiled kernel, another summation order) differs in the last bits, not in what the FE sees
KEY_DIGITS = 12


def _rounded(a: np.ndarray) -> np.ndarray:
    """a rounded to KEY_DIGITS significant digits (exactly representable in the key)."""
    a = np.ascontiguousarray(a, float)
    return np.array([float(f"{x:.{KEY_DIGITS - 1}e}") for x in a.ravel()]).reshape(a.shape)


def curve_key(geom, z: np.ndarray, f: np.ndarray, lumen_pressure: float, mesh) -> str:
    """The hex name of a curve: every input (heights and forces to KEY_DIGITS) and the FE's code."""
    h = hashlib.sha256(_code_fingerprint())
    h.update(repr(geom).encode())
    h.update(_rounded(z).tobytes())
    h.update(_rounded(f).tobytes())
    h.update(repr((float(lumen_pressure), mesh)).encode())
    return h.hexdigest()


def load_curve(key: str) -> StoredCurve | None:
    """The stored curve, or None (absent, unreadable or damaged: then the FE runs)."""
    path = store_dir() / f"{key}.npz"
    try:
        with np.load(path, allow_pickle=False) as data:
            p, reached, seconds = data["p"], data["reached"], float(data["seconds"])
            notes = tuple(str(n) for n in data["notes"])
            failure = str(data["failure"])
            folds = np.asarray(data["folds"], float)
            cpu = float(data["cpu_seconds"]) if "cpu_seconds" in data.files else math.nan
    except (OSError, ValueError, KeyError, EOFError):
        return None
    if p.shape != reached.shape or not np.all(np.isfinite(p)) or not np.isfinite(seconds) \
            or folds.shape != (2, 2):
        return None
    return StoredCurve(p=p.astype(float), reached=reached.astype(bool), notes=notes, failure=failure,
                       seconds=seconds, folds=folds, cpu_seconds=cpu)


def save_curve(key: str, curve: StoredCurve) -> bool:
    """Store a curve atomically; False (and nothing written) where the store is not writable."""
    buf = io.BytesIO()
    np.savez(buf, p=np.asarray(curve.p, float), reached=np.asarray(curve.reached, bool),
             notes=np.array(curve.notes, dtype=str), failure=np.array(curve.failure),
             seconds=np.float64(curve.seconds), folds=np.asarray(curve.folds, float),
             cpu_seconds=np.float64(curve.cpu_seconds))
    try:
        atomic_write_bytes(store_dir() / f"{key}.npz", buf.getvalue())
    except OSError:
        return False
    return True
