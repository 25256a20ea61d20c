"""Membrane stiffness k_e: chamber pressure per unit deflection (Pa/m).

The paper's model treats the membrane as a linear spring per unit area,
p = k_e (z0 - z). Two small-deflection plate models give k_e from geometry
and material, in plane strain along the channel (the tube is long compared
with its width), with bending stiffness D = E t^3 / (12 (1 - nu^2)):

- rectangular lumen: the upper wall is a strip of width b (the lumen width)
  clamped at the side walls under uniform pressure; its mid-span deflection is
  w = p b^4 / (384 D) (Timoshenko & Woinowsky-Krieger, Theory of Plates and
  Shells, 2nd ed., sec. 1, clamped edges), so k_e = 384 D / b^4. Side walls
  that rotate make the edges softer: a simply supported strip gives 5x less
  (k_e = 384 D / (5 b^4)); the clamped value is an upper bound.
- circular lumen: a ring of mean radius R flattened by the pressure acting on
  its projected width 2R, idealised as two opposite line loads P = 2 R p;
  the diameter shortens by (pi/4 - 2/pi) P R^3 / D (Roark's Formulas for Stress
  and Strain, 7th ed., table 9.2 case 1), the wall moves by half of it, so
  k_e = D / ((pi/4 - 2/pi) R^4) = 6.72 D / R^4.

Validity: linear plate theory holds while the deflection stays below about
0.4 t. Beyond a deflection of about one thickness, stretching of the mid-
surface stiffens the membrane (the response becomes cubic); `deflection_ratio`
reports the design's travel (z0 - z_in) / t so a user sees how far the linear
model is pushed. Where it matters, calibrate: one measured (pressure,
deflection) pair gives k_e = p / w directly.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .design import Design
from .errors import BadInput

__all__ = ["MembraneStiffness", "bending_stiffness", "strip_stiffness", "ring_stiffness",
           "membrane_stiffness", "calibrated_stiffness", "secant_stiffness"]

RING_FLATTENING = math.pi / 4 - 2 / math.pi  #: Roark: diameter change coefficient, 0.1488


@dataclass(frozen=True)
class MembraneStiffness:
    """k_e (Pa/m) of one section with where it came from."""

    k_e: float
    source: str  # "plate_strip", "ring", "override", "calibration"
    youngs_modulus: float  # Pa
    span: float  # strip width b or ring mean radius R (m)
    deflection_ratio: float  # (z0 - z_in) / t: above ~0.4 the linear model is stretched
    note: str


def bending_stiffness(youngs_modulus: float, thickness: float, poisson_ratio: float) -> float:
    """Plane-strain plate bending stiffness D = E t^3 / (12 (1 - nu^2)), N m."""
    return youngs_modulus * thickness**3 / (12.0 * (1.0 - poisson_ratio**2))


def strip_stiffness(d: float, width: float, clamped: bool = True) -> float:
    """k_e (Pa/m) of a plate strip of width b under uniform pressure, mid-span."""
    return 384.0 * d / width**4 / (1.0 if clamped else 5.0)


def ring_stiffness(d: float, mean_radius: float) -> float:
    """k_e (Pa/m) of a ring flattened by pressure on its projected width."""
    return d / (RING_FLATTENING * mean_radius**4)


def calibrated_stiffness(pressure, deflection) -> float:
    """k_e (Pa/m) from measured points (Pa, m), magnets absent: p = k_e w in relative least squares.

    With u = w / p the residuals of k u - 1 are minimised by k = sum u / sum u^2;
    one point gives k_e = p / w exactly.
    """
    p = np.atleast_1d(np.asarray(pressure, float))
    w = np.atleast_1d(np.asarray(deflection, float))
    if not (np.all(np.isfinite(p)) and np.all(p > 0)):
        raise BadInput("stiffness.calibration_pressure_kpa", (p / 1e3).tolist(), "must be positive")
    if not (np.all(np.isfinite(w)) and np.all(w > 0)):
        raise BadInput("stiffness.calibration_deflection_mm", (w * 1e3).tolist(), "must be positive")
    u = w / p
    return float(np.sum(u) / np.sum(u * u))


def membrane_stiffness(design: Design) -> MembraneStiffness:
    """k_e of the design's membrane (the override or calibration wins if given).

    The same k_e applies to both sections: the left section's wall is the same
    membrane without pockets; pockets thin the wall locally under the magnets,
    where the rigid magnet stiffens it again, and the model ignores both.
    """
    ch, st = design.channel, design.stiffness
    g = design.geometry
    e_mod = st.youngs_modulus if st.youngs_modulus is not None else ch.material.youngs_modulus
    t = ch.membrane_thickness
    ratio = (g.z0 - g.z_in) / t
    d = bending_stiffness(e_mod, t, ch.material.poisson_ratio)
    if ch.cross_section == "rectangular":
        span, k, source = g.lumen_width, strip_stiffness(d, g.lumen_width), "plate_strip"
    else:
        span = g.lumen_half_opening + t / 2
        k, source = ring_stiffness(d, span), "ring"
    note = ("linear small-deflection model" if ratio <= 0.4 else
            f"travel is {ratio:.2g} membrane thicknesses: beyond the small-deflection range "
            "(0.4 t), membrane stretching stiffens the real membrane; calibrate k_e")
    if st.k_e is not None:
        k, source, note = st.k_e, "override", "k_e given in the design file"
    elif st.calibration_pressure is not None:
        k = calibrated_stiffness(st.calibration_pressure, st.calibration_deflection)  # type: ignore[arg-type]
        source, note = "calibration", "k_e fitted to the measured (pressure, deflection) points"
    return MembraneStiffness(k_e=k, source=source, youngs_modulus=e_mod, span=span,
                             deflection_ratio=ratio, note=note)


def secant_stiffness(design: Design, k_secant: float, model: str) -> MembraneStiffness:
    """The k_e the paper's criterion uses when a section model gives the wall law.

    k_secant (Pa/m): the magnet-free wall's secant over the closing travel,
    p_L(z_in) / (z0 - z_in), from section model `model` (its name). With the
    linear model this is the plate (or ring) value itself; an override is kept.
    """
    plate = membrane_stiffness(design)
    if plate.source in ("override", "calibration") and model == "linear":
        return dataclasses.replace(plate, k_e=k_secant)
    if plate.source == "override":
        return plate
    if model == "linear":
        return dataclasses.replace(plate, k_e=k_secant)
    source = "calibration" if plate.source == "calibration" else f"section_{model}"
    note = (f"secant of the {model} section model's magnet-free wall over the closing travel, "
            "p_L(z_in) / (z0 - z_in)"
            + ("; modulus fitted to the calibration points through that model"
               if plate.source == "calibration" else ""))
    return dataclasses.replace(plate, k_e=k_secant, source=source, note=note)
