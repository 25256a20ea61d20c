"""The pump's verdict from the section mechanics: wall law p(z) -> loops -> sequence -> controller.

For each design: the net magnet force per unit channel length on the upper
membrane magnet, f(z) = (opening - closing force per magnet) / pitch (N/m,
outward positive; from the force engine's array curves), enters the chosen
section model (`section.models`) as a load on the magnet inclusion, which
gives the right section's equilibrium chamber pressure p_R(z); the left
section (no magnets, no pockets) gives p_L(z). Each curve's hysteresis loop
(`hysteresis.hysteresis_loop` on a spline through the samples) gives the
closing and opening pressures, and `two_section_sequence` the peristaltic
verdict and the controller's two levels.

Pressure scale. Loops are traced on p / (k_s z0), z / z0 with k_s the secant
stiffness of the right section's magnet-free wall over the closing travel,
k_s = p_el(z_in) / (z0 - z_in): the linear spring that agrees with the
section model at lumen closure. It also defines the paper's a = k/(k_s z0^4)
when the screen compares the paper's criterion with the section model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .design import Design
from .hysteresis import Loop, SampledCurve, SequenceVerdict, hysteresis_loop, two_section_sequence
from .section.geometry import SectionGeometry, Support, section_geometry
from .section.models import SectionModel, resolve_model, section_pressures

__all__ = ["SectionVerdict", "section_verdicts", "section_verdict", "net_force_per_length"]


@dataclass(frozen=True)
class SectionVerdict:
    """One design's verdict from its section curves (SI: m, Pa).

    z: tracked heights; p_right, p_left: equilibrium chamber pressures;
    right, left: loops in units of z0 and pressure_scale = k_secant z0;
    sequence: the two-section verdict with the controller levels (Pa).
    """

    model: SectionModel
    support: Support
    z: np.ndarray
    p_right: np.ndarray
    p_left: np.ndarray
    k_secant: float
    pressure_scale: float
    right: Loop
    left: Loop
    sequence: SequenceVerdict

    def kpa(self, p_star: float | None) -> float | None:
        """A loop pressure (units of pressure_scale) in kPa."""
        return None if p_star is None else p_star * self.pressure_scale / 1e3


def net_force_per_length(design: Design, closing: np.ndarray, opening: np.ndarray) -> np.ndarray:
    """f = (opening - closing) / pitch, N/m, from the mean force per magnet (N, attraction > 0)."""
    return (np.asarray(opening, float) - np.asarray(closing, float)) / design.inner.pitch


def _k_override(design: Design) -> float | None:
    return design.stiffness.k_e


def _geometries(design: Design, model: SectionModel) -> tuple[SectionGeometry, SectionGeometry]:
    """(right, left) sections; with calibration points, at the modulus fitted through the model."""
    st = design.stiffness
    right, left = section_geometry(design, with_magnet=True), section_geometry(design, with_magnet=False)
    if st.calibration_pressure is None or st.calibration_deflection is None:
        return right, left
    from .section.calibration import fit_modulus

    e_fit = fit_modulus(model, left, st.calibration_pressure, st.calibration_deflection).youngs_modulus
    return (section_geometry(design, True, youngs_modulus=e_fit),
            section_geometry(design, False, youngs_modulus=e_fit))


def section_verdicts(designs: Sequence[Design], z: np.ndarray, closing: np.ndarray,
                     opening: np.ndarray, model: str | SectionModel | None = None,
                     safety_factor: float = 1.2) -> list[SectionVerdict]:
    """Verdicts of D designs whose magnet curves (D, P) are sampled at heights z (D, P).

    model None: each design's own `section.model`. Designs are grouped by
    model and each group's section curves come from one batched call.
    """
    z = np.atleast_2d(np.asarray(z, float))
    closing, opening = np.atleast_2d(closing), np.atleast_2d(opening)
    models = [resolve_model(model if model is not None else d.section.model) for d in designs]
    overrides = [_k_override(d) for d in designs]
    # a k_e override only defines a linear spring
    models = [SectionModel.LINEAR if k is not None else m for m, k in zip(models, overrides)]
    geos = [_geometries(d, m) for d, m in zip(designs, models)]
    right_geo = [g[0] for g in geos]
    left_geo = [g[1] for g in geos]
    f = np.stack([net_force_per_length(d, c, o) for d, c, o in zip(designs, closing, opening)])
    p_right = np.empty_like(z)
    p_left = np.empty_like(z)
    p_el_in = np.empty(len(designs))
    for m in set(models):
        idx = [i for i, mi in enumerate(models) if mi is m]
        k = None
        if m is SectionModel.LINEAR and any(overrides[i] is not None for i in idx):
            from .section.linear import linear_stiffness

            k = np.array([overrides[i] if overrides[i] is not None else linear_stiffness(right_geo[i])
                          for i in idx])
        zi = z[idx]
        z_in = np.array([[right_geo[i].z_in] for i in idx])
        # one batched call: right with its magnet force, left, and the right's bare wall at z_in
        geos = [right_geo[i] for i in idx] + [left_geo[i] for i in idx] + [right_geo[i] for i in idx]
        heights = np.concatenate([zi, zi, np.repeat(z_in, zi.shape[1], axis=1)])
        forces = np.concatenate([f[idx], np.zeros_like(zi), np.zeros_like(zi)])
        kk = None if k is None else np.concatenate([k, k, k])
        p = section_pressures(m, geos, heights, forces, k_e=kk)
        n = len(idx)
        p_right[idx], p_left[idx], p_el_in[idx] = p[:n], p[n:2 * n], p[2 * n:, 0]
    out = []
    for i, d in enumerate(designs):
        g = right_geo[i]
        k_s = float(p_el_in[i] / (g.z0 - g.z_in))
        if not (np.isfinite(k_s) and k_s > 0):
            from .errors import InternalError

            raise InternalError(f"section model {models[i].value} gave a non-positive wall "
                                f"stiffness {k_s} Pa/m for design {d.name}")
        scale = k_s * g.z0
        zs = z[i] / g.z0
        right = hysteresis_loop(SampledCurve(zs, p_right[i] / scale), float(zs[0]), float(zs[-1]))
        left = hysteresis_loop(SampledCurve(zs, p_left[i] / scale), float(zs[0]), float(zs[-1]))
        seq = two_section_sequence(right, left, scale, scale, safety_factor)
        out.append(SectionVerdict(model=models[i], support=g.support, z=z[i], p_right=p_right[i],
                                  p_left=p_left[i], k_secant=k_s, pressure_scale=scale,
                                  right=right, left=left, sequence=seq))
    return out


def section_verdict(design: Design, z: np.ndarray, closing: np.ndarray, opening: np.ndarray,
                    model: str | SectionModel | None = None,
                    safety_factor: float = 1.2) -> SectionVerdict:
    """The verdict of one design: `section_verdicts` with a batch of one."""
    return section_verdicts([design], z, closing, opening, model, safety_factor)[0]
