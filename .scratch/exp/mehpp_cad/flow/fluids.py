"""Newtonian fluids for the flow model: viscosity (Pa s) and density (kg/m^3).

Presets at 20-37 C: water at 20 C (mu = 1.002 mPa s, rho = 998 kg/m^3; CRC
Handbook); a blood-like Newtonian analogue at 37 C (mu = 3.5 mPa s, rho =
1060 kg/m^3; the usual high-shear asymptote, e.g. Pedley, The Fluid Mechanics
of Large Blood Vessels, 1980); 50 % w/w glycerol-water at 20 C (mu = 6.0 mPa s,
rho = 1126 kg/m^3; Cheng, Ind. Eng. Chem. Res. 47:3285, 2008). Blood's shear
thinning is not modelled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import BadInput

__all__ = ["Fluid", "FLUIDS", "fluid"]


@dataclass(frozen=True)
class Fluid:
    """A Newtonian fluid: viscosity (Pa s), density (kg/m^3)."""

    name: str
    viscosity: float
    density: float

    def __post_init__(self) -> None:
        for key, v in (("viscosity", self.viscosity), ("density", self.density)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise BadInput(f"fluid.{key}", v, "must be a finite number > 0")


FLUIDS = {
    "water": Fluid("water", 1.002e-3, 998.0),
    "blood": Fluid("blood", 3.5e-3, 1060.0),
    "glycerol50": Fluid("glycerol50", 6.0e-3, 1126.0),
}


def fluid(name: str, viscosity: float | None = None, density: float | None = None) -> Fluid:
    """A preset by name, with its viscosity and/or density optionally replaced."""
    if name not in FLUIDS:
        raise BadInput("fluid", name, f"must be one of {', '.join(FLUIDS)}")
    base = FLUIDS[name]
    if viscosity is None and density is None:
        return base
    return Fluid(f"{base.name} (modified)", base.viscosity if viscosity is None else viscosity,
                 base.density if density is None else density)
