"""Magnets as solids (mm), for the assembly only; they are bought, not printed.

Every magnet is magnetised along +z (MagnetSpec). The inner magnets sit on
the floors of the membrane's pockets, centred at (x_i, 0, +-z0); the outer
magnets on the floors of the housing body's pockets, centred at
(x_i, 0, +-z1), x_i = right_length/2 + x_positions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..design import Design

if TYPE_CHECKING:  # pragma: no cover
    import cadquery as cq

__all__ = ["PlacedMagnet", "magnet_placements", "magnet_solid"]


@dataclass(frozen=True)
class PlacedMagnet:
    """One magnet in the assembled frame (mm); north pole towards +z."""

    name: str          # e.g. "inner_upper_1"
    role: str          # "inner" or "outer"
    side: str          # "upper" (z > 0) or "lower"
    shape: str
    size: tuple[float, ...]
    centre: tuple[float, float, float]


def magnet_placements(design: Design) -> list[PlacedMagnet]:
    """All magnets of a design, placed (no CAD needed)."""
    from . import layout

    lay = layout(design)
    out = []
    for role, mag in (("inner", lay.inner), ("outer", lay.outer_magnets)):
        for side, sign in (("upper", 1.0), ("lower", -1.0)):
            for i, x in enumerate(mag.xs, start=1):
                out.append(PlacedMagnet(f"{role}_{side}_{i}", role, side, mag.shape, mag.size,
                                        (x, 0.0, sign * mag.z)))
    return out


def magnet_solid(m: PlacedMagnet) -> "cq.Solid":
    """The solid of one placed magnet (mm)."""
    from .membrane import box, cylinder

    x, y, z = m.centre
    if m.shape == "cuboid":
        a, b, c = m.size
        return box(x - a / 2, x + a / 2, y - b / 2, y + b / 2, z - c / 2, z + c / 2)
    d, hgt = m.size
    return cylinder(d / 2, (x, y, z - hgt / 2), (0, 0, 1), hgt)
