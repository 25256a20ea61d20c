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
stiffness of the magnet-free wall (the left section) over the closing travel,
k_s = p_L(z_in) / (z0 - z_in): the linear spring that agrees with the section
model at lumen closure (and the quantity a calibration measures). It also
defines the paper's a = k/(k_s z0^4) when the screen compares the paper's
criterion with the section model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .design import Design
from .hysteresis import Loop, SampledCurve, SequenceVerdict, hysteresis_loop, two_section_sequence
from .section.geometry import SectionGeometry, Support, section_geometry
from .section.models import SectionModel, resolve_model, section_reach

__all__ = ["SectionVerdict", "section_verdicts", "section_verdict", "net_force_per_length"]


@dataclass(frozen=True)
class SectionVerdict:
    """One design's verdict from its section curves (SI: m, Pa).

    z: tracked heights; p_right, p_left: equilibrium chamber pressures;
    right, left: loops in units of z0 and pressure_scale = k_secant z0;
    sequence: the two-section verdict with the controller levels (Pa);
    right_range, left_range: the heights (m) the model's equilibrium path
    reached (the whole [z_in, z_out] unless the branch folds); notes: what a
    user must know (a fold and what it means for the switching pressures).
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
    right_range: tuple[float, float]
    left_range: tuple[float, float]
    notes: tuple[str, ...]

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
    reach_right = np.ones(z.shape, bool)
    reach_left = np.ones(z.shape, bool)
    for m in set(models):
        idx = [i for i, mi in enumerate(models) if mi is m]
        k = None
        if m is SectionModel.LINEAR and any(overrides[i] is not None for i in idx):
            from .section.linear import linear_stiffness

            k = np.array([overrides[i] if overrides[i] is not None else linear_stiffness(right_geo[i])
                          for i in idx])
        zi = z[idx]
        # one batched call: the right sections with their magnet forces and the left sections
        geos = [right_geo[i] for i in idx] + [left_geo[i] for i in idx]
        kk = None if k is None else np.concatenate([k, k])
        p, ok = section_reach(m, geos, np.concatenate([zi, zi]),
                              np.concatenate([f[idx], np.zeros_like(zi)]), k_e=kk)
        n = len(idx)
        p_right[idx], p_left[idx] = p[:n], p[n:]
        reach_right[idx], reach_left[idx] = ok[:n], ok[n:]
        k_in = np.argmin(np.abs(zi - np.array([[right_geo[i].z_in] for i in idx])), axis=1)
        p_el_in[idx] = np.where(ok[n:][np.arange(n), k_in], p[n:][np.arange(n), k_in], np.nan)
    out = []
    for i, d in enumerate(designs):
        g = right_geo[i]
        k_s = float(p_el_in[i] / (g.z0 - g.z_in))   # the left section's secant (nan: not reached)
        if not (np.isfinite(k_s) and k_s > 0):
            from .errors import InternalError

            raise InternalError(f"section model {models[i].value} gave a non-positive wall "
                                f"stiffness {k_s} Pa/m for design {d.name}")
        scale = k_s * g.z0
        notes: list[str] = []
        right, right_range = _loop(z[i], p_right[i], reach_right[i], g, scale, "right", notes)
        left, left_range = _loop(z[i], p_left[i], reach_left[i], g, scale, "left", notes)
        seq = two_section_sequence(right, left, scale, scale, safety_factor)
        out.append(SectionVerdict(model=models[i], support=g.support, z=z[i], p_right=p_right[i],
                                  p_left=p_left[i], k_secant=k_s, pressure_scale=scale,
                                  right=right, left=left, sequence=seq, right_range=right_range,
                                  left_range=left_range, notes=tuple(notes)))
    return out


def _loop(z: np.ndarray, p: np.ndarray, reached: np.ndarray, g: SectionGeometry, scale: float,
          name: str, notes: list[str]) -> tuple[Loop, tuple[float, float]]:
    """The loop of one section on the part of its curve the model reached (contiguous about z0).

    Where the path folds before a contact, the last reached height acts as
    that end of the range: the loop's switching pressure there is the
    pressure at the last reached height, a bound on the true one (the
    section snaps at the fold, which lies between that height and the next
    sample), and a note says so.
    """
    from .errors import BadInput

    k0 = int(np.argmin(np.abs(z - g.z0)))
    lo = k0
    while lo > 0 and reached[lo - 1]:
        lo -= 1
    hi = k0
    while hi < len(z) - 1 and reached[hi + 1]:
        hi += 1
    if hi - lo + 1 < 4 or not reached[k0]:
        raise BadInput("section.model", name, "the section model's equilibrium path ends within a few "
                       "samples of the rest height: this wall cannot be screened by it (try section.model "
                       "= \"fe\" or a stiffer wall)")
    zs, ps = z[lo:hi + 1] / g.z0, p[lo:hi + 1] / scale
    loop = hysteresis_loop(SampledCurve(zs, ps), float(zs[0]), float(zs[-1]))
    for end, k, what in ((hi < len(z) - 1, hi, "outer stop"), (lo > 0, lo, "lumen closure")):
        if end:
            notes.append(f"{name} section: the wall's equilibrium path folds between z = "
                         f"{z[k] * 1e3:.3g} and {z[k + (1 if k == hi else -1)] * 1e3:.3g} mm, before the "
                         f"{what} (the tube collapses around the magnet there); the loop ends at "
                         f"z = {z[k] * 1e3:.3g} mm, p = {p[k] / 1e3:.3g} kPa, so a switching pressure "
                         f"there is a bound ({'at least' if k == hi else 'at most'} that value)")
    return loop, (float(z[lo]), float(z[hi]))


def section_verdict(design: Design, z: np.ndarray, closing: np.ndarray, opening: np.ndarray,
                    model: str | SectionModel | None = None,
                    safety_factor: float = 1.2) -> SectionVerdict:
    """The verdict of one design: `section_verdicts` with a batch of one."""
    return section_verdicts([design], z, closing, opening, model, safety_factor)[0]
