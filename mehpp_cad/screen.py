"""The design screen: forces -> fitted k_mi, k_mo -> a_mi, a_mo -> a vs a_crit -> loop.

Pipeline for one design (SI inside; kPa and mm only in `ScreenResult.to_dict`):

1. Magnet forces over the operating range z in [z_in, z_out] (41 heights),
   from the full right-section array (`magnets.scenes.array_forces`): the mean
   z-force on the upper membrane magnets from the other membrane's magnets
   (closing, -> k_mi) and from the wall magnets (opening, -> k_mo), so
   neighbours count.
2. Magnetic pressures: force per magnet divided by the membrane area assigned
   to one magnet, pitch x lumen width. The model is per unit membrane area,
   and each magnet carries the membrane strip of one pitch along the channel
   across the whole free width; it is the area over which the same pressure
   would give the same total load on the right section.
3. Fits p_mi = k_mi/(2z)^3 and p_mo = k_mo/(z1 - z)^3 by least squares on
   relative error (`fit.fit_power_law`), and free-exponent fits k/d^n.
4. k_e from the membrane (`membrane.membrane_stiffness`);
   a_mi = k_mi/(k_e z0^4), a_mo = k_mo/(k_e z0^4).
5. a_crit for the fitted ratio a_mo/a_mi and z1/z0; margin = a_crit/a_mi;
   passes = a_mi < a_crit (the design card's criterion).
6. The hysteresis loop of the right section (fitted power law) and of the
   left section (no magnets, a = 0), both with pressure scale k_e z0, and the
   two-section sequence verdict with the controller's levels.
7. Optional high fidelity: the same loop on the computed pressure curve itself
   (cubic spline through the force samples) instead of the power law.
"""

from __future__ import annotations


from dataclasses import dataclass
from typing import Any

import numpy as np

from . import model
from .design import Design
from .fit import PowerLawFit, fit_free_exponent, fit_power_law
from .hysteresis import Loop, PowerLawCurve, SampledCurve, SequenceVerdict, hysteresis_loop, two_section_sequence
from .membrane import MembraneStiffness, membrane_stiffness

__all__ = ["screen_warnings", "summary_dict", "ForceFit", "HiFiComparison", "MagnetCurves", "ScreenResult", "magnet_curves", "screen",
           "screen_from_curves", "Z_SAMPLES", "ControllerLevels"]

#: heights sampled over [z_in, z_out] for the force curves
Z_SAMPLES = 41
#: the free exponent is reported as far from the paper's law when |n - 3| exceeds this
EXPONENT_WARNING = 0.25


@dataclass(frozen=True)
class ForceFit:
    """One magnetic pressure curve and its fits.

    z: heights (m); distance: the pair's centre distance at each z (m);
    force: mean force per membrane magnet (N, attraction > 0);
    pressure: force / area (Pa); cube: fit with n = 3; free: fit with free n;
    method / rel_error_estimate: how the forces were computed.
    """

    z: np.ndarray
    distance: np.ndarray
    force: np.ndarray
    pressure: np.ndarray
    cube: PowerLawFit
    free: PowerLawFit
    method: str
    rel_error_estimate: float


@dataclass(frozen=True)
class HiFiComparison:
    """The loop on the computed pressure curve against the fitted power law's loop."""

    loop: Loop
    left_sequence: SequenceVerdict
    p_close_kpa: float | None
    p_open_kpa: float | None
    classification: str
    differences: list[str]


@dataclass(frozen=True)
class ControllerLevels:
    """The controller's two chamber pressures (kPa; None where undefined) and their source."""

    p_high_kpa: float | None
    p_low_kpa: float | None
    safety_factor: float
    source: str        # "hifi" or "fitted"
    label: str         # the source in words
    peristaltic: bool
    direction: str


@dataclass(frozen=True)
class ScreenResult:
    """Everything the screen found for one design (SI units; see `to_dict`)."""

    design: Design
    stiffness: MembraneStiffness
    area: float  # m^2 of membrane per magnet
    mi: ForceFit
    mo: ForceFit
    k_mi: float  # Pa m^3
    k_mo: float  # Pa m^3
    a_mi: float
    a_mo: float
    a_crit: float
    margin: float
    passes: bool
    right: Loop
    left: Loop
    sequence: SequenceVerdict
    pressure_scale: float  # k_e z0, Pa: multiplies p* to give pressure
    hifi: HiFiComparison | None
    warnings: list[str]

    @property
    def classification(self) -> str:
        return self.right.classification

    def kpa(self, p_star: float | None) -> float | None:
        """A non-dimensional pressure in kPa."""
        return None if p_star is None else p_star * self.pressure_scale / 1e3

    def controller_levels(self) -> ControllerLevels:
        """The two pressures a controller alternates, from the verdict the screen trusts.

        The one place that decides which verdict that is (the report takes its
        levels from here): the loop on the computed force curves when the
        screen ran it (hi-fi: the 1/d^3 fit misses the real forces by up to
        ~130 %), otherwise the fitted power law's loop.
        """
        if self.hifi is not None:
            seq, source = self.hifi.left_sequence, "hifi"
            label = "the loop on the computed force curves (hi-fi)"
        else:
            seq, source, label = self.sequence, "fitted", "the fitted 1/d^3 law's loop"
        kpa = (lambda v: None if v is None else v / 1e3)
        return ControllerLevels(p_high_kpa=kpa(seq.p_high), p_low_kpa=kpa(seq.p_low),
                                safety_factor=seq.safety_factor, source=source, label=label,
                                peristaltic=seq.peristaltic, direction=seq.direction)

    def to_dict(self) -> dict[str, Any]:
        """Stable, documented JSON keys (README: 'mehpp screen JSON')."""
        seq = self.sequence
        out = summary_dict(
            self.design, self.stiffness, self.area,
            fits={"mi": (self.mi.cube, self.mi.free), "mo": (self.mo.cube, self.mo.free)},
            a_mi=self.a_mi, a_mo=self.a_mo, a_crit=self.a_crit,
            right=(self.right.p_close, self.right.p_open, self.right.loop_area),
            left=(self.left.p_close, self.left.p_open),
            classification=self.right.classification,
            zero_pressure_state=self.right.zero_pressure_state,
            pressure_scale=self.pressure_scale,
            sequence={"peristaltic": seq.peristaltic, "direction": seq.direction,
                      "closing_order": seq.closing_order, "opening_order": seq.opening_order,
                      "reason": seq.reason, "p_high": seq.p_high, "p_low": seq.p_low},
            safety_factor=seq.safety_factor,
            force_method=self.mi.method if self.mi.method == self.mo.method
            else f"{self.mi.method}; {self.mo.method}",
            force_rel_error_estimate=max(self.mi.rel_error_estimate, self.mo.rel_error_estimate),
            warnings=self.warnings,
        )
        if self.hifi is not None:
            h = self.hifi
            out["hifi"] = {"p_close_kpa": h.p_close_kpa, "p_open_kpa": h.p_open_kpa,
                           "classification": h.classification,
                           "peristaltic": h.left_sequence.peristaltic,
                           "direction": h.left_sequence.direction,
                           "differences": h.differences}
        return out


def summary_dict(design: Design, stiffness: MembraneStiffness, area: float, *,
                 fits: dict[str, tuple[PowerLawFit, PowerLawFit]], a_mi: float, a_mo: float,
                 a_crit: float, right: tuple, left: tuple, classification: str,
                 zero_pressure_state: str, pressure_scale: float, sequence: dict[str, Any],
                 safety_factor: float, force_method: str, force_rel_error_estimate: float,
                 warnings: list[str]) -> dict[str, Any]:
    """The screen's JSON for one design, from its numbers (SI in, mm/kPa out).

    The one definition of the keys, shared by `ScreenResult.to_dict` and the
    sweep's vectorised batch. right = (p_close, p_open, loop_area), left =
    (p_close, p_open) in units of k_e z0 (None: never); sequence carries
    peristaltic, direction, closing_order, opening_order, reason and p_high /
    p_low in Pa (None where undefined); fits maps "mi"/"mo" to (1/d^3 fit, free fit).
    """
    g = design.geometry

    def kpa(p_star):
        return None if p_star is None else p_star * pressure_scale / 1e3

    return {
        "design": design.name,
        "content_hash": design.content_hash,
        "z0_mm": g.z0 * 1e3,
        "z_in": g.z_in / g.z0,
        "z_out": g.z_out / g.z0,
        "z1": g.z1 / g.z0,
        "k_e_kpa_per_mm": stiffness.k_e / 1e6,
        "k_e_source": stiffness.source,
        "k_e_note": stiffness.note,
        "area_mm2": area * 1e6,
        "k_mi_pa_m3": fits["mi"][0].k,
        "k_mo_pa_m3": fits["mo"][0].k,
        "a_mi": a_mi,
        "a_mo": a_mo,
        "ratio": a_mo / a_mi if a_mi > 0 else None,
        "a_crit": a_crit,
        "margin": a_crit / a_mi,
        "passes": bool(a_mi < a_crit),
        "classification": classification,
        "zero_pressure_state": zero_pressure_state,
        "pressure_scale_kpa": pressure_scale / 1e3,
        "right": {"p_close_kpa": kpa(right[0]), "p_open_kpa": kpa(right[1]), "loop_area": right[2]},
        "left": {"p_close_kpa": kpa(left[0]), "p_open_kpa": kpa(left[1])},
        "sequence": {k: sequence[k] for k in ("peristaltic", "direction", "closing_order",
                                              "opening_order", "reason")},
        "controller": {"p_high_kpa": None if sequence["p_high"] is None else sequence["p_high"] / 1e3,
                       "p_low_kpa": None if sequence["p_low"] is None else sequence["p_low"] / 1e3,
                       "safety_factor": safety_factor},
        "fit": {name: {"k_pa_m3": cube.k, "max_rel_error": cube.max_rel_error,
                       "r_squared": cube.r_squared, "free_n": free.n, "free_k": free.k,
                       "free_max_rel_error": free.max_rel_error,
                       "d_min_mm": cube.d_min * 1e3, "d_max_mm": cube.d_max * 1e3}
                for name, (cube, free) in fits.items()},
        "force_method": force_method,
        "force_rel_error_estimate": force_rel_error_estimate,
        "warnings": warnings,
    }


def _force_fit(z, distance, force, area, method, est) -> ForceFit:
    pressure = np.asarray(force, float) / area
    return ForceFit(z=np.asarray(z), distance=distance, force=np.asarray(force), pressure=pressure,
                    cube=fit_power_law(distance, pressure, 3.0),
                    free=fit_free_exponent(distance, pressure), method=method, rel_error_estimate=est)


@dataclass(frozen=True)
class MagnetCurves:
    """Mean force per upper membrane magnet over heights z (m), attraction > 0 (N).

    closing: from the other membrane's magnets (-> k_mi); opening: from the
    wall magnets (-> k_mo); method / rel_error_estimate as recorded by the engine.
    """

    z: np.ndarray
    closing: np.ndarray
    opening: np.ndarray
    method: str
    rel_error_estimate: float


def magnet_curves(design: Design, method: str = "auto", rtol: float = 1e-3) -> MagnetCurves:
    """The array's force curves over Z_SAMPLES heights in [z_in, z_out]."""
    from .magnets.scenes import array_forces

    g = design.geometry
    z = np.linspace(g.z_in, g.z_out, Z_SAMPLES)
    forces = array_forces(design, z, method=method, rtol=rtol)
    mem, wall = forces.mean_membrane, forces.mean_wall
    used = mem.method if mem.method == wall.method else f"{mem.method}; {wall.method}"
    return MagnetCurves(z=z, closing=np.asarray(mem.force), opening=np.asarray(wall.force), method=used,
                        rel_error_estimate=max(mem.rel_error_estimate, wall.rel_error_estimate))


def screen(design: Design, method: str = "auto", rtol: float = 1e-3, hifi: bool = False,
           safety_factor: float = 1.2) -> ScreenResult:
    """Screen one design; see the module docstring. method/rtol: the force engine's."""
    return screen_from_curves(design, magnet_curves(design, method, rtol), hifi, safety_factor)


def screen_from_curves(design: Design, curves: MagnetCurves, hifi: bool = False,
                       safety_factor: float = 1.2) -> ScreenResult:
    """Steps 2-7 of the screen on given force curves (computed, or synthetic in tests)."""
    g = design.geometry
    z = curves.z
    area = design.inner.pitch * g.lumen_width
    mi = _force_fit(z, 2 * z, curves.closing, area, curves.method, curves.rel_error_estimate)
    mo = _force_fit(z, g.z1 - z, curves.opening, area, curves.method, curves.rel_error_estimate)
    stiff = membrane_stiffness(design)
    k_e, z0 = stiff.k_e, g.z0
    a_mi, a_mo = mi.cube.k / (k_e * z0**4), mo.cube.k / (k_e * z0**4)
    nd = g.nondimensional
    a_crit = float(model.a_crit(a_mo / a_mi, nd["z1"]))
    right = hysteresis_loop(PowerLawCurve(a_mi, a_mo, nd["z1"]), nd["z_in"], nd["z_out"])
    left = hysteresis_loop(PowerLawCurve(0.0, 0.0, nd["z1"]), nd["z_in"], nd["z_out"])
    scale = k_e * z0
    sequence = two_section_sequence(right, left, scale, scale, safety_factor)
    warnings = screen_warnings(mi, mo, stiff)
    hifi_result = _hifi(design, mi, mo, k_e, right, left, sequence, scale, safety_factor) if hifi else None
    return ScreenResult(design=design, stiffness=stiff, area=area, mi=mi, mo=mo, k_mi=mi.cube.k,
                        k_mo=mo.cube.k, a_mi=a_mi, a_mo=a_mo, a_crit=a_crit, margin=a_crit / a_mi,
                        passes=a_mi < a_crit, right=right, left=left, sequence=sequence,
                        pressure_scale=scale, hifi=hifi_result, warnings=warnings)


def screen_warnings(mi: ForceFit, mo: ForceFit, stiff: MembraneStiffness) -> list[str]:
    """Plain-language warnings: force law far from 1/d^3, k_e beyond small deflection."""
    out = []
    for name, f in (("inner pair (k_mi)", mi), ("inner-outer pair (k_mo)", mo)):
        if abs(f.free.n - 3.0) > EXPONENT_WARNING or f.cube.max_rel_error > 0.1:
            out.append(
                f"{name}: the real force falls as 1/d^{f.free.n:.2f} over "
                f"{f.cube.d_min * 1e3:.2f}-{f.cube.d_max * 1e3:.2f} mm, not 1/d^3; the paper's law "
                f"misses it by up to {100 * f.cube.max_rel_error:.0f} % -- compare with --hifi")
    if stiff.deflection_ratio > 0.4 and stiff.source in ("plate_strip", "ring"):
        out.append(f"k_e: {stiff.note}")
    return out


def _hifi(design: Design, mi: ForceFit, mo: ForceFit, k_e: float, right: Loop, left: Loop,
          fitted_sequence: SequenceVerdict, scale: float, safety_factor: float) -> HiFiComparison:
    """Loop on the computed curve p*(z) = 1 - z + (p_mo(z) - p_mi(z)) / (k_e z0)."""
    g = design.geometry
    zs = mi.z / g.z0
    p = 1.0 - zs + (mo.pressure - mi.pressure) / (k_e * g.z0)
    curve = SampledCurve(zs, p)
    loop = hysteresis_loop(curve, float(zs[0]), float(zs[-1]))
    seq = two_section_sequence(loop, left, scale, scale, safety_factor)
    kpa = (lambda v: None if v is None else v * scale / 1e3)
    diffs = []
    for name, a, b in (("closing pressure", right.p_close, loop.p_close),
                       ("opening pressure", right.p_open, loop.p_open)):
        if a is None or b is None:
            if (a is None) != (b is None):
                diffs.append(f"{name}: fitted {kpa(a)} kPa, hi-fi {kpa(b)} kPa (one never switches)")
            continue
        rel = abs(b - a) / max(abs(a), abs(b), 1e-12)
        if rel > 0.05:
            diffs.append(f"{name}: fitted {kpa(a):.3g} kPa vs hi-fi {kpa(b):.3g} kPa ({100 * rel:.0f} % apart)")
    if loop.classification != right.classification:
        diffs.append(f"classification: fitted '{right.classification}' vs hi-fi '{loop.classification}'")
    if seq.peristaltic != fitted_sequence.peristaltic:
        diffs.append(f"sequence: hi-fi peristaltic={seq.peristaltic} ({seq.reason})")
    return HiFiComparison(loop=loop, left_sequence=seq, p_close_kpa=kpa(loop.p_close),
                          p_open_kpa=kpa(loop.p_open), classification=loop.classification,
                          differences=diffs)



