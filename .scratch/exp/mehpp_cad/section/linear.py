"""The small-deflection section law: today's linear plate or ring, p = k_e (z0 - z) + f / b.

The paper's model: a linear membrane spring k_e per unit area and the magnet
force smeared over the membrane area one magnet carries (pitch x lumen
width), so the net magnet force per unit channel length f (N/m, outward
positive) adds f / b to the pressure that holds the wall at z. k_e is the
clamped plate strip 384 D / b^4 for a rectangular lumen and the flattened
ring D / ((pi/4 - 2/pi) R^4) for a circular one (`membrane`), whatever the
support: it is the model the nonlinear ones are measured against. Valid for
travels below about 0.4 t.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..membrane import bending_stiffness, ring_stiffness, strip_stiffness
from .geometry import CrossSection, SectionGeometry

__all__ = ["linear_stiffness", "linear_section_curves"]


def linear_stiffness(geom: SectionGeometry) -> float:
    """k_e (Pa/m) of the linear plate (rectangular) or ring (circular) model."""
    d = bending_stiffness(geom.youngs_modulus, geom.thickness, geom.poisson_ratio)
    if geom.cross_section is CrossSection.RECTANGULAR:
        return strip_stiffness(d, geom.lumen_width)
    return ring_stiffness(d, geom.half_opening + geom.thickness / 2)


def linear_section_curves(geoms: Sequence[SectionGeometry], z: np.ndarray,
                          magnet_force_per_length: np.ndarray | None = None,
                          k_e: np.ndarray | None = None) -> np.ndarray:
    """Chamber pressures (D, P) in Pa at tracked heights z (D, P) in m.

    k_e (D,) overrides the plate value (a design's k_e_kpa_per_mm or its
    calibration); f (D, P) in N/m, outward positive.
    """
    z = np.atleast_2d(np.asarray(z, float))
    k = (np.array([linear_stiffness(g) for g in geoms]) if k_e is None
         else np.asarray(k_e, float).reshape(-1))
    z0 = np.array([g.z0 for g in geoms])
    b = np.array([g.lumen_width for g in geoms])
    p = k[:, None] * (z0[:, None] - z)
    if magnet_force_per_length is not None:
        p = p + np.atleast_2d(np.asarray(magnet_force_per_length, float)) / b[:, None]
    return p
