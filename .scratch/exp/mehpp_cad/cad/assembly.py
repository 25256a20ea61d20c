"""The assembled pump (STEP only): the printed pieces and the magnets in place.

Assembly order (the geometry is built for it):

1. Inner magnets into the membrane's pockets (upper and lower walls of the
   right section, the 2 x count recesses), bonded with a drop of Silpoxy.
2. Slide the membrane into the housing body from either end, its magnet
   section (right section) under the body's outer pockets and the plain left
   section next to the pneumatic port; the collars end flush with the body's
   end faces. Bond the collars' outer faces to the chamber walls (joint J1,
   Silpoxy): this seals the chamber.
3. Bond the inlet cap on the left end (x < 0) and the outlet cap on the right
   end (x > 0): Silpoxy on the collar end face (J2), Loctite 401 on the body
   end inside the cap socket (J3). The socket aligns the cap.
4. Outer magnets into the body's outer pockets, which open to the outside
   (so this is done last, once the membrane's magnets are inside), Loctite 401.
5. Hoses: pneumatic (4 mm ID urethane) on the port barb, fluid lines on the
   inlet and outlet barbs. Flow runs inlet (left) to outlet (right).

Polarity: every magnet with its north pole towards +z (the body's top, the
face whose port is on the right when you look along the flow). Then the
column outer-lower, inner-lower, inner-upper, outer-upper at each x is one
stack of aligned dipoles: the two inner magnets attract each other across the
lumen (k_mi, closing) and each inner magnet attracts its outer magnet across
the stop gap (k_mo, opening) - the signs the model p*(z) assumes. Practical
check: each magnet must pull, not push, the next one of its column.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..design import Design
from .magnet_solids import magnet_placements, magnet_solid

if TYPE_CHECKING:  # pragma: no cover
    import cadquery as cq

__all__ = ["assembly", "PART_COLORS", "ASSEMBLY_STEPS", "POLARITY"]

#: the assembly order in short (see the module docstring), copied into manifest.json
ASSEMBLY_STEPS = (
    "1 inner magnets into the membrane pockets (Silpoxy)",
    "2 slide the membrane into housing_body, magnet section under the outer pockets, collars "
    "flush with the body ends; bond collars to the chamber walls (J1, Silpoxy)",
    "3 cap_inlet on the x < 0 end, cap_outlet on the x > 0 end: collar end face (J2, Silpoxy), "
    "body end in the cap socket (J3, Loctite 401)",
    "4 outer magnets into the body's outer pockets (Loctite 401)",
    "5 hoses: pneumatic on the port barb, fluid on the inlet and outlet barbs (flow inlet -> outlet)",
)
#: magnet polarity as the model needs it
POLARITY = ("every magnet north pole towards +z: each column outer-lower, inner-lower, "
            "inner-upper, outer-upper is one aligned stack; every magnet attracts its neighbours")

#: RGBA colours of the assembly bodies
PART_COLORS = {
    "membrane": (0.85, 0.35, 0.30, 0.8),
    "housing_body": (0.70, 0.85, 0.95, 0.4),
    "cap_inlet": (0.55, 0.75, 0.90, 0.6),
    "cap_outlet": (0.55, 0.75, 0.90, 0.6),
    "magnet": (0.35, 0.35, 0.40, 1.0),
}


def assembly(design: Design, parts: dict[str, "cq.Shape"], colors: bool = False) -> "cq.Assembly":
    """A cq.Assembly of the given printed parts (already in place) and all magnets.

    Colours are off by default: OCC writes the STEP colour entities in a
    memory-address order, so a coloured assembly is not byte-reproducible.
    Magnets are named magnet_<inner|outer>_<upper|lower>_<i>_N_up.
    """
    import cadquery as cq

    def color(key: str):
        return cq.Color(*PART_COLORS[key]) if colors else None

    assy = cq.Assembly(name=f"mehpp_{design.name}")
    for name, shape in parts.items():
        assy.add(shape, name=name, color=color(name))
    for m in magnet_placements(design):
        assy.add(magnet_solid(m), name=f"magnet_{m.name}_N_up", color=color("magnet"))
    return assy
