"""Length conversion at the user boundary, in one place.

Inside the code everything is SI (m, Pa, N, T). Design files and CAD are in
millimetres; `design.py` converts the file on loading and the CAD package
converts back when it builds solids, both through these helpers.
"""

from __future__ import annotations

__all__ = ["MM", "mm_to_m", "m_to_mm"]

MM = 1e-3  #: one millimetre in metres


def mm_to_m(value_mm):
    """Millimetres to metres (works on floats and numpy arrays)."""
    return value_mm * MM


def m_to_mm(value_m):
    """Metres to millimetres."""
    return value_m / MM
