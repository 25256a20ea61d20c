"""The membrane tube (Silicone 40A) and the solid primitives the parts share.

All functions take and return millimetres (the part frame of
`mehpp_cad.cad`); cadquery is imported inside them.

The tube: a rectangular (or circular) lumen of opening 2 h and width
lumen_width, walls of the membrane thickness t, over the left section
x in [-left, 0] and the right section x in [0, right]. A bonding collar of
flange_length at each end fills the housing chamber's cross-section less
the bond gap, so the collar's outer faces bond to the chamber walls and seal
the chamber. The inner magnet pockets are cut into the outer faces of the
upper and lower walls of the right section only, one pocket per magnet, the
pocket floor at outer - pocket_depth, so a magnet on the floor has its
centre at +-z0. On a circular tube the pockets sit in a flat-topped land
(top at the outer face height, 1.5 minimum walls around the pockets), since
pockets cut into the round crown would leave knife-edge rims.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Iterable

from ..design import Design
from ..errors import InternalError

if TYPE_CHECKING:  # pragma: no cover
    import cadquery as cq

    from . import Layout, MagnetLayout

__all__ = ["membrane", "membrane_from_layout", "magnet_land", "box", "cylinder", "pocket_tools",
           "fillet_or_fail", "cut_all"]


def box(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float) -> "cq.Solid":
    """Axis-aligned box between two corners (mm)."""
    import cadquery as cq

    return cq.Solid.makeBox(x1 - x0, y1 - y0, z1 - z0, pnt=cq.Vector(x0, y0, z0))


def cylinder(radius: float, start: tuple[float, float, float], direction: tuple[float, float, float],
             length: float) -> "cq.Solid":
    """Cylinder of a radius from a start point along a unit direction (mm)."""
    import cadquery as cq

    return cq.Solid.makeCylinder(radius, length, pnt=cq.Vector(*start), dir=cq.Vector(*direction))


def cut_all(shape: "cq.Shape", tools: Iterable["cq.Shape"]) -> "cq.Shape":
    """Cut every tool from shape in ONE boolean against a compound of tools.

    The tools must be disjoint: OCC does not intersect the members of a
    compound with each other, and where two overlap the overlap is left as
    material (a bore overlapping the chamber tool came out plugged).
    """
    import cadquery as cq

    tools = list(tools)
    if not tools:
        return shape
    return shape.cut(cq.Compound.makeCompound(tools)).clean()


def single_solid(shape: "cq.Shape", part: str) -> "cq.Solid":
    """The one solid of a boolean result; InternalError if it fell apart."""
    solids = shape.Solids()
    if len(solids) != 1:
        raise InternalError(f"{part}: the CAD boolean gave {len(solids)} solids, expected 1")
    return solids[0]


def fillet_or_fail(shape: "cq.Shape", edges: list, radius: float, feature: str) -> "cq.Shape":
    """Fillet edges; a failure raises InternalError naming the feature and radius."""
    if not edges:
        raise InternalError(f"fillet of {feature} (r = {radius:g} mm): no edges selected")
    try:
        out = shape.fillet(radius, edges)
    except Exception as exc:  # OCC raises StdFail_NotDone and friends
        raise InternalError(f"fillet of {feature} (r = {radius:g} mm) failed: {exc}") from None
    if not out.isValid():
        raise InternalError(f"fillet of {feature} (r = {radius:g} mm) gave an invalid solid")
    return out


def pocket_tools(mag: "MagnetLayout", face_z: float, extra: float = 1.0) -> list:
    """Pocket cutting tools for a magnet family, upper and lower (mm).

    The upper pocket runs from face_z - depth up to face_z + extra (through the
    outer face), the lower one is its mirror image in z.
    """
    tools = []
    for sign in (1.0, -1.0):
        floor = sign * (face_z - mag.depth)
        z_lo, z_hi = sorted((floor, sign * (face_z + extra)))
        for x in mag.xs:
            if mag.shape == "cuboid":
                fx, fy = mag.pocket
                tools.append(box(x - fx / 2, x + fx / 2, -fy / 2, fy / 2, z_lo, z_hi))
            else:
                tools.append(cylinder(mag.pocket[0] / 2, (x, 0.0, z_lo), (0, 0, 1), z_hi - z_lo))
    return tools


def magnet_land(lay: "Layout") -> tuple[float, float, float]:
    """x range and half width (mm) of the flat land over a circular tube's magnets.

    The land is 1.5 soft minimum walls wider than the pockets on every side
    (within the right section, and never wider than the tube).
    """
    m = lay.inner
    margin = 1.5 * lay.soft_min_wall
    x0 = max(0.0, min(m.xs) - m.pocket[0] / 2 - margin)
    x1 = min(lay.right, max(m.xs) + m.pocket[0] / 2 + margin)
    a = min(m.pocket[1] / 2 + margin, lay.tube_half_width)
    return x0, x1, a


def membrane_from_layout(lay: "Layout") -> "cq.Solid":
    """The membrane tube as one solid (mm)."""
    if lay.cross_section == "rectangular":
        tube = box(-lay.left, lay.right, -lay.tube_half_width, lay.tube_half_width,
                   -lay.outer, lay.outer)
    else:
        tube = cylinder(lay.tube_half_width, (-lay.left, 0, 0), (1, 0, 0), lay.left + lay.right)
    cw, chh = lay.collar_half_width, lay.collar_half_height
    extra = [box(lay.x_min, -lay.left, -cw, cw, -chh, chh),
             box(lay.right, lay.x_max, -cw, cw, -chh, chh)]
    if lay.cross_section == "circular":
        # Pockets cut into a round crown would leave knife-edge rims: over the
        # magnets the crown is a flat-topped land at the outer face height.
        x0, x1, a = magnet_land(lay)
        extra.append(box(x0, x1, -a, a, -lay.outer, lay.outer))
    body = tube.fuse(*extra).clean()
    span = lay.x_max - lay.x_min + 2.0
    if lay.cross_section == "rectangular":
        lumen = box(lay.x_min - 1, lay.x_max + 1, -lay.lumen_width / 2, lay.lumen_width / 2,
                    -lay.h, lay.h)
    else:
        lumen = cylinder(lay.h, (lay.x_min - 1, 0, 0), (1, 0, 0), span)
    # the lumen, then every pocket in one boolean
    out = cut_all(body.cut(lumen).clean(), pocket_tools(lay.inner, lay.outer))
    return single_solid(out, "membrane")


def membrane(design: Design) -> "cq.Solid":
    """The Silicone 40A membrane tube of a design, mm, in the assembled frame."""
    from . import layout

    return membrane_from_layout(layout(design))
