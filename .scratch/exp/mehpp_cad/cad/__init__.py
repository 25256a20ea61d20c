"""Printable parts of the pump: layout (mm), CadQuery solids, export and checks.

This module is the one place where the design's SI sizes become the
millimetres CadQuery works in (`layout`). It imports no CAD library; the part
modules import cadquery inside their functions, so importing `mehpp_cad.cad`
stays cheap.

Frame (mm, as assembled; every part is modelled and exported in it):

- x along the channel. x = 0 is the boundary between the left section (no
  magnets, x in [-left_length, 0]) and the right section (magnets,
  x in [0, right_length]); the magnets sit at right_length/2 + x_positions.
  The membrane's bonding collars extend flange_length beyond both ends.
  Fluid flows left to right: inlet cap at x < 0, outlet cap at x > 0.
- y across the channel, z normal to the membrane, z = 0 the channel's
  mid-plane; every part is mirror-symmetric about z = 0 and y = 0 except
  the pneumatic port, which leaves the housing body on its +y side.

Pieces: `membrane` (Silicone 40A tube with collars and inner magnet pockets),
`housing_body` (Clear V4 chamber, open at both ends, with the stop surfaces,
the outer magnet pockets and the pneumatic port), `cap_inlet` and
`cap_outlet` (Clear V4 end caps with the fluid hose barbs; mirror images).
See `mehpp_cad.cad.assembly` for the assembly order and magnet polarity.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..design import Design, MagnetSpec
from ..errors import BadInput
from ..units import m_to_mm

__all__ = ["Layout", "MagnetLayout", "layout", "PRINTABLE_PARTS", "PART_MATERIAL_ROLE",
           "part_envelopes", "check_buildable"]

#: printable parts in build order
PRINTABLE_PARTS = ("membrane", "housing_body", "cap_inlet", "cap_outlet")
#: which design material each part is printed in ("channel" or "housing")
PART_MATERIAL_ROLE = {"membrane": "channel", "housing_body": "housing",
                      "cap_inlet": "housing", "cap_outlet": "housing"}


@dataclass(frozen=True)
class MagnetLayout:
    """One magnet family in the part frame (mm).

    shape "cuboid" (size = length x, width y, thickness z) or "cylinder"
    (size = diameter, height; axis z). xs: centres along x; z: centre height
    of the upper magnets (the lower ones sit at -z). pocket: footprint
    (x, y) of the pocket = magnet + 2 clearance; depth: pocket depth.
    """

    shape: str
    size: tuple[float, ...]
    xs: tuple[float, ...]
    z: float
    pocket: tuple[float, float]
    depth: float
    clearance: float
    polarization_t: float

    @property
    def thickness(self) -> float:
        return self.size[-1]


@dataclass(frozen=True)
class Layout:
    """Every dimension of the printable parts, mm, derived from one Design.

    Heights are for the upper half (the parts are mirror-symmetric in z).
    """

    name: str
    cross_section: str        # "rectangular" or "circular"
    h: float                  # lumen half opening (circular: lumen radius)
    lumen_width: float        # rectangular: across y; circular: 2 h
    t: float                  # membrane wall thickness
    outer: float              # membrane outer face (upper wall) height
    tube_half_width: float    # membrane outer half width in y (circular: outer radius)
    left: float
    right: float
    flange: float             # collar length along x
    x_min: float              # membrane / body ends
    x_max: float
    inner: MagnetLayout
    outer_magnets: MagnetLayout
    z_in: float
    z_out: float
    stop: float               # housing stop surface height
    skin: float
    top: float                # housing body outer face height
    chamber_half_width: float
    wall: float
    body_half_width: float
    bond_gap: float
    collar_half_width: float
    collar_half_height: float
    cap_plate: float          # end cap plate thickness along x
    cap_socket: float         # depth of the end cap's socket along x
    cap_half_width: float
    cap_half_height: float
    port_x: float
    port_z: float
    port_bore: float
    port_barb_od: float
    fluid_bore: float
    fluid_barb_od: float
    barb_length: float
    soft_min_wall: float
    rigid_min_wall: float


def _magnets(spec: MagnetSpec, z: float, right: float) -> MagnetLayout:
    size = tuple(m_to_mm(v) for v in spec.dimensions)
    c = m_to_mm(spec.pocket_clearance)
    if spec.shape == "cuboid":
        pocket = (size[0] + 2 * c, size[1] + 2 * c)
    else:
        pocket = (size[0] + 2 * c, size[0] + 2 * c)
    xs = tuple(right / 2 + m_to_mm(x) for x in spec.x_positions)
    return MagnetLayout(shape=spec.shape, size=size, xs=xs, z=z, pocket=pocket,
                        depth=m_to_mm(spec.pocket_depth), clearance=c,
                        polarization_t=spec.polarization)


def layout(design: Design) -> Layout:
    """Derive all part dimensions (mm) from a validated design.

    Raises BadInput, naming the key, for the few rules that only the part
    geometry knows (the pneumatic port must fit on the housing).
    """
    g = design.geometry
    ch, hs = design.channel, design.housing
    h = m_to_mm(g.lumen_half_opening)
    t = m_to_mm(ch.membrane_thickness)
    width = m_to_mm(g.lumen_width)
    outer = m_to_mm(g.membrane_outer_surface)
    tube_hw = (width / 2 + t) if ch.cross_section == "rectangular" else h + t
    left, right, flange = m_to_mm(ch.left_length), m_to_mm(ch.right_length), m_to_mm(ch.flange_length)
    stop = m_to_mm(g.stop_surface)
    skin = m_to_mm(hs.skin_thickness)
    inner = _magnets(design.inner, m_to_mm(g.z0), right)
    outer_m = _magnets(design.outer, m_to_mm(g.z1), right)
    top = stop + skin + outer_m.depth
    chamber_hw = tube_hw + m_to_mm(hs.side_clearance)
    wall = m_to_mm(hs.wall_thickness)
    gap = float(design.source["housing"].get("bond_gap_mm", 0.1))
    body_hw = chamber_hw + wall
    rigid = m_to_mm(hs.material.min_wall)
    soft = m_to_mm(ch.material.min_wall)
    lay = Layout(
        name=design.name, cross_section=ch.cross_section, h=h, lumen_width=width, t=t,
        outer=outer, tube_half_width=tube_hw, left=left, right=right, flange=flange,
        x_min=-left - flange, x_max=right + flange, inner=inner, outer_magnets=outer_m,
        z_in=m_to_mm(g.z_in), z_out=m_to_mm(g.z_out), stop=stop, skin=skin, top=top,
        chamber_half_width=chamber_hw, wall=wall, body_half_width=body_hw, bond_gap=gap,
        collar_half_width=chamber_hw - gap, collar_half_height=stop - gap,
        cap_plate=wall, cap_socket=flange,
        cap_half_width=body_hw + gap + wall, cap_half_height=top + gap + wall,
        port_x=-left / 2, port_z=0.0,
        port_bore=m_to_mm(hs.port_bore), port_barb_od=m_to_mm(hs.port_barb_od),
        fluid_bore=m_to_mm(hs.fluid_bore), fluid_barb_od=m_to_mm(hs.fluid_barb_od),
        barb_length=m_to_mm(hs.barb_length), soft_min_wall=soft, rigid_min_wall=rigid,
    )
    _check_fit(lay)
    return lay


def _check_fit(lay: Layout) -> None:
    """Rules of the part geometry that the design loader does not know."""
    if lay.port_barb_od + 2 * lay.rigid_min_wall > lay.left + 1e-9:
        raise BadInput("channel.left_length_mm", lay.left,
                       f"must be at least the pneumatic port barb {lay.port_barb_od:g} mm + "
                       f"2 x {lay.rigid_min_wall:g} mm (the port sits over the left section)")
    if lay.port_bore > 2 * lay.stop + 1e-9:
        raise BadInput("housing.port_bore_mm", lay.port_bore,
                       f"must not exceed the chamber height 2 x stop surface = {2 * lay.stop:.3g} mm")
    if lay.port_barb_od > 2 * lay.top + 1e-9:
        raise BadInput("housing.port_barb_od_mm", lay.port_barb_od,
                       f"must not exceed the housing body height {2 * lay.top:.3g} mm")
    side = lay.chamber_half_width - lay.tube_half_width
    if lay.bond_gap >= min(lay.stop - lay.outer, side) - 1e-9:
        raise BadInput("housing.bond_gap_mm", lay.bond_gap,
                       f"must be smaller than housing.stop_gap_mm = {lay.stop - lay.outer:g} and "
                       f"housing.side_clearance_mm = {side:g} (the collars locate the membrane)")


def part_envelopes(lay: Layout) -> dict[str, tuple[float, float, float]]:
    """An upper bound of each printable part's bounding box (x, y, z extents, mm).

    Exact for the housing body and the caps (box plus hose barb); the membrane
    sits inside the body's chamber, so the body's box bounds it.
    """
    length = lay.x_max - lay.x_min
    body = (length, 2 * lay.body_half_width + lay.barb_length, 2 * lay.top)
    cap = (lay.cap_plate + lay.cap_socket + lay.barb_length, 2 * lay.cap_half_width,
           2 * lay.cap_half_height)
    return {"membrane": (length, 2 * lay.body_half_width, 2 * lay.top), "housing_body": body,
            "cap_inlet": cap, "cap_outlet": cap}


def check_buildable(design: Design) -> Layout:
    """Every rule `build` applies that needs no CAD: the layout rules and the printer's volume.

    Fast (no CadQuery); `mehpp check` and `mehpp run` call it so that a design
    they accept builds. BadInput names the key (`printer` for the volume).
    """
    lay = layout(design)
    room = sorted(m_to_mm(v) for v in design.printer.build_volume)
    for part, ext in part_envelopes(lay).items():
        if not all(e <= r for e, r in zip(sorted(ext), room)):
            dims = " x ".join(f"{e:.1f}" for e in ext)
            raise BadInput("printer", design.printer.key,
                           f"the {part} is {dims} mm, larger than the {design.printer.name}'s "
                           f"build volume {' x '.join(f'{r:g}' for r in room)} mm in any "
                           "orientation: choose a larger printer or a smaller design")
    return lay
