"""The rigid housing (Clear V4): chamber body and two end caps, mm.

The housing is split into three printable pieces because it cannot be closed
around the tube in one piece:

- `housing_body`: a box with the pneumatic chamber as a rectangular
  through-opening along x (so the membrane slides in from one end). Its top
  and bottom inner faces are the stop surfaces at z = +-stop; the membrane's
  outer face meets them when its magnets are at z_out. Over the right section
  the outer magnet pockets open to the outside, their floors a skin above
  the stop surface, so a magnet on the floor is centred at +-z1. The body's
  outer faces are at +-(stop + skin + outer pocket depth). The pneumatic port
  (bore + hose barb) leaves the +y side wall over the middle of the left
  section at z = 0 and opens into the chamber's side gap, which joins the
  upper and lower halves of the chamber around the tube.
- `cap_inlet` (x < 0) and `cap_outlet` (x > 0): a plate with a socket that
  receives the body's end (the socket is the alignment feature: it centres
  the cap on the body in y and z and its floor sets x) and a hose barb with
  the fluid bore on the channel axis, which meets the membrane collar's lumen.

Bonded joints (the chamber is sealed except for the port and the fluid path):
J1 membrane collar outer faces to the body's chamber walls over the collar
length (Silpoxy, gap = bond gap); J2 collar end face to the cap plate around
the bore (Silpoxy); J3 body end faces and outer faces to the cap socket
(Loctite 401). J1 seals the chamber; J2 and J3 seal the fluid path.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..design import Design
from .membrane import box, cut_all, cylinder, fillet_or_fail, pocket_tools, single_solid

if TYPE_CHECKING:  # pragma: no cover
    import cadquery as cq

    from . import Layout

__all__ = ["housing_body", "end_cap", "hose_barb", "body_from_layout", "cap_from_layout"]


def hose_barb(base: tuple[float, float, float], direction: tuple[float, float, float],
              od: float, bore: float, length: float, min_wall: float) -> "cq.Solid":
    """A two-ridge hose barb (solid, bore not cut), mm.

    From the base: a plain collar of diameter od over the first 20 % of the
    length, then two ridges, each a short land of diameter od followed by a
    cone from od down to the tip diameter towards the free end. The tip
    diameter keeps 1.25 minimum walls around the bore (never more than od);
    the land (>= 1.5 minimum walls) keeps the ridge from being a knife edge.
    """
    import cadquery as cq

    d_tip = min(od, bore + 2.5 * min_wall)
    v = cq.Vector(*direction).normalized()
    b = cq.Vector(*base)
    collar_len = 0.2 * length
    ridge = 0.4 * length
    land = min(max(1.5 * min_wall, 0.1 * length), ridge / 2)
    pieces = [cq.Solid.makeCylinder(od / 2, collar_len, pnt=b, dir=v)]
    for i in range(2):
        start = b + v * (collar_len + i * ridge)
        if d_tip < od - 1e-9:
            pieces.append(cq.Solid.makeCylinder(od / 2, land, pnt=start, dir=v))
            pieces.append(cq.Solid.makeCone(od / 2, d_tip / 2, ridge - land,
                                            pnt=start + v * land, dir=v))
        else:
            pieces.append(cq.Solid.makeCylinder(od / 2, ridge, pnt=start, dir=v))
    return single_solid(pieces[0].fuse(*pieces[1:]).clean(), "hose barb")


def body_from_layout(lay: "Layout") -> "cq.Solid":
    """The housing body (mm)."""
    bw, top = lay.body_half_width, lay.top
    shell = box(lay.x_min, lay.x_max, -bw, bw, -top, top)
    barb = hose_barb((lay.port_x, bw, lay.port_z), (0, 1, 0), lay.port_barb_od, lay.port_bore,
                     lay.barb_length, lay.rigid_min_wall)
    body = shell.fuse(barb).clean()
    cw = lay.chamber_half_width
    chamber = box(lay.x_min - 1, lay.x_max + 1, -cw, cw, -lay.stop, lay.stop)
    # the bore starts inside the chamber's side gap and leaves through the barb tip
    y0 = cw - 0.5 * (cw - lay.tube_half_width)
    bore = cylinder(lay.port_bore / 2, (lay.port_x, y0, lay.port_z), (0, 1, 0),
                    bw - y0 + lay.barb_length + 1.0)
    # the chamber first: the bore overlaps it, and tools of one boolean must be disjoint
    out = cut_all(body.cut(chamber).clean(), [bore, *pocket_tools(lay.outer_magnets, top)])
    return single_solid(out, "housing_body")


def cap_from_layout(lay: "Layout", side: str) -> "cq.Solid":
    """An end cap (mm): side "inlet" (x < 0) or "outlet" (x > 0)."""
    s = -1.0 if side == "inlet" else 1.0
    end = lay.x_min if side == "inlet" else lay.x_max
    hw, hh = lay.cap_half_width, lay.cap_half_height
    x_out = end + s * lay.cap_plate            # the plate's outer face
    x_in = end - s * lay.cap_socket            # the socket's open end
    cap = box(*sorted((x_out, x_in)), -hw, hw, -hh, hh)
    barb = hose_barb((x_out, 0.0, 0.0), (s, 0, 0), lay.fluid_barb_od, lay.fluid_bore,
                     lay.barb_length, lay.rigid_min_wall)
    cap = cap.fuse(barb).clean()
    sw, sh = lay.body_half_width + lay.bond_gap, lay.top + lay.bond_gap
    socket = box(*sorted((end, x_in - s * 1.0)), -sw, sw, -sh, sh)
    bore = cylinder(lay.fluid_bore / 2, (end - s * 0.5, 0.0, 0.0), (s, 0, 0),
                    lay.cap_plate + lay.barb_length + 1.5)
    out = single_solid(cut_all(cap.cut(socket).clean(), [bore]), f"cap_{side}")
    # cosmetic round on the four outer edges along x, last
    edges = [e for e in out.Edges()
             if e.geomType() == "LINE" and abs(abs(e.Center().y) - hw) < 1e-6
             and abs(abs(e.Center().z) - hh) < 1e-6]
    radius = round(0.5 * lay.wall, 3)
    return single_solid(fillet_or_fail(out, edges, radius, f"cap_{side} outer edges"), f"cap_{side}")


def housing_body(design: Design) -> "cq.Solid":
    """The housing body of a design, mm, in the assembled frame."""
    from . import layout

    return body_from_layout(layout(design))


def end_cap(design: Design, side: str) -> "cq.Solid":
    """An end cap of a design ("inlet" or "outlet"), mm, in the assembled frame."""
    from . import layout

    return cap_from_layout(layout(design), side)
