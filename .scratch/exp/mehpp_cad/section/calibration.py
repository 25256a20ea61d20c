"""Fit the membrane's modulus to measured (pressure, deflection) points through a section model.

Measure on the magnet-free left section of a built pump (the housing is
clear): raise the chamber pressure in steps, and at each read the upper
wall's inward deflection at mid-span (the channel's centre line) against the
housing, e.g. with a depth gauge through the stop surface or a camera. Every
section model here is exactly proportional to the modulus E at fixed
Poisson ratio (linear elasticity, and neo-Hookean with mu and the bulk modulus
both proportional to E), so with q_i = p_model(w_i) at a reference modulus
E_ref, the fitted modulus minimising sum (E q_i / (E_ref p_i) - 1)^2 is

    E = E_ref sum(u) / sum(u^2),   u_i = q_i / p_i,

the same relative least squares as `membrane.calibrated_stiffness`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import BadInput
from .geometry import SectionGeometry
from .models import SectionModel, section_pressures

__all__ = ["ModulusFit", "fit_modulus"]


@dataclass(frozen=True)
class ModulusFit:
    """E (Pa) fitted through `model`; max_rel_residual: max |p_fit / p_measured - 1|."""

    youngs_modulus: float
    model: SectionModel
    points: int
    max_rel_residual: float


def fit_modulus(model: SectionModel, left: SectionGeometry, pressures: Sequence[float],
                deflections: Sequence[float]) -> ModulusFit:
    """E from measured chamber pressures (Pa) and inward mid-span deflections (m) of the left section."""
    p = np.asarray(pressures, float).reshape(-1)
    w = np.asarray(deflections, float).reshape(-1)
    if p.shape != w.shape or p.size == 0:
        raise BadInput("stiffness.calibration_deflection_mm", (w * 1e3).tolist(),
                       f"needs one deflection per calibration pressure ({p.size})")
    if not (np.all(np.isfinite(p)) and np.all(p > 0)):
        raise BadInput("stiffness.calibration_pressure_kpa", (p / 1e3).tolist(), "must be positive")
    travel = left.z0 - left.z_in
    # a linear spring has no contact range to respect; the nonlinear models are only defined up to
    # lumen closure
    limit = np.inf if model is SectionModel.LINEAR else travel
    if not (np.all(np.isfinite(w)) and np.all(w > 0) and np.all(w < limit)):
        raise BadInput("stiffness.calibration_deflection_mm", (w * 1e3).tolist(),
                       f"must lie between 0 and the closing travel {travel * 1e3:.4g} mm "
                       "(beyond it the lumen is closed)")
    q = section_pressures(model, [left], (left.z0 - w)[None, :])[0]
    if not np.all(q > 0):  # pragma: no cover - a section model that does not resist
        raise BadInput("section.model", model.value, "gives no positive pressure at the calibration deflections")
    u = q / p
    factor = float(np.sum(u) / np.sum(u * u))
    return ModulusFit(youngs_modulus=left.youngs_modulus * factor, model=model, points=int(p.size),
                      max_rel_residual=float(np.max(np.abs(factor * u - 1.0))))
