"""Unit conversion at the user boundary, in one place.

Inside the code everything is SI (m, Pa, N, T). Users read and write
millimetres and kilopascals; these helpers are the only place that converts.
"""

from __future__ import annotations

__all__ = ["MM", "KPA", "mm_to_m", "m_to_mm", "pa_to_kpa", "kpa_to_pa"]

MM = 1e-3  #: one millimetre in metres
KPA = 1e3  #: one kilopascal in pascals


def mm_to_m(value_mm):
    """Millimetres to metres (works on floats and numpy arrays)."""
    return value_mm * MM


def m_to_mm(value_m):
    """Metres to millimetres."""
    return value_m / MM


def kpa_to_pa(value_kpa):
    """Kilopascals to pascals."""
    return value_kpa * KPA


def pa_to_kpa(value_pa):
    """Pascals to kilopascals."""
    return value_pa / KPA
