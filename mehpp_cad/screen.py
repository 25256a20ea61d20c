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

One pipeline: `screen_batch(designs)` runs every step with a leading design
axis D (force curves per magnet family in shared engine calls, fits row-wise,
a_crit, the loops of `loops.power_law_loops` / `loops.sampled_loops`, the
sequence of `hysteresis.sequence_arrays`); `screen(design)` is a batch of one
and the sweep calls the same function with a chunk. The full traced path of a
loop (plots, the CLI table) is computed on demand: `ScreenResult.right_loop`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Sequence

import numpy as np

from . import model
from .design import Design
from .errors import raise_first_error
from .fit import PowerLawFit, fit_free_exponent_rows, fit_power_law_rows
from .hysteresis import (Classification, Loop, PowerLawCurve, SampledCurve, SequenceVerdict,
                         hysteresis_loop, sequence_arrays)
from .loops import LoopSummary, power_law_loops, sampled_loops
from .lru import BoundedCache
from .membrane import MembraneStiffness, secant_stiffness
from .verdict import SectionVerdict, section_verdicts_or_errors

__all__ = ["screen_warnings", "summary_dict", "ForceFit", "HiFiComparison", "MagnetCurves", "ScreenResult",
           "magnet_curves", "magnet_curves_batch", "screen", "screen_batch", "screen_from_curves",
           "screen_batch_from_curves", "clear_caches", "curve_cache_info", "Z_SAMPLES", "ControllerLevels"]

#: heights sampled over [z_in, z_out] for the force curves
Z_SAMPLES = 41
#: the free exponent is reported as far from the paper's law when |n - 3| exceeds this
EXPONENT_WARNING = 0.25
#: relative difference between the fitted and the hi-fi switching pressures reported
HIFI_DIFFERENCE = 0.05

#: unit-polarization force curves per exact magnet geometry: (z, closing, opening, method, estimate)
_CURVES = BoundedCache(4096)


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
    """The loop on the computed pressure curve against the fitted power law's loop.

    z, p: the computed curve (units z0 and k_e z0) the loop runs on; summary:
    its loop's numbers (`loops.sampled_loops`); `loop`: the traced path, on demand.
    """

    z: np.ndarray
    p: np.ndarray
    summary: LoopSummary
    left_sequence: SequenceVerdict
    p_close_kpa: float | None
    p_open_kpa: float | None
    classification: Classification
    differences: list[str]

    @cached_property
    def loop(self) -> Loop:
        """The traced cycle on the sampled curve (for plots)."""
        return hysteresis_loop(SampledCurve(self.z, self.p), float(self.z[0]), float(self.z[-1]))


@dataclass(frozen=True)
class ControllerLevels:
    """The controller's two chamber pressures (kPa; None where undefined) and their source."""

    p_high_kpa: float | None
    p_low_kpa: float | None
    safety_factor: float
    source: str        # "section_<model>"
    label: str         # the source in words
    peristaltic: bool
    direction: str


@dataclass(frozen=True)
class ScreenResult:
    """Everything the screen found for one design (SI units; see `to_dict`).

    section: the verdict (switching pressures, sequence, controller levels)
    from the section model's wall law under the computed magnet forces: the
    headline. right / left / sequence: the paper's fitted 1/d^3 model with the
    linear spring k_e = the section model's secant (units k_e z0);
    right_loop / left_loop: their traced paths, computed on first use.
    """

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
    right: LoopSummary
    left: LoopSummary
    sequence: SequenceVerdict
    pressure_scale: float  # k_e z0, Pa: multiplies p* to give pressure
    hifi: HiFiComparison | None
    warnings: list[str]
    section: SectionVerdict

    @property
    def classification(self) -> Classification:
        return self.right.classification

    @cached_property
    def right_loop(self) -> Loop:
        """The traced cycle of the right section on the fitted power law (for plots)."""
        nd = self.design.geometry.nondimensional
        return hysteresis_loop(PowerLawCurve(self.a_mi, self.a_mo, nd["z1"]), nd["z_in"], nd["z_out"])

    @cached_property
    def left_loop(self) -> Loop:
        """The traced cycle of the magnet-free left section."""
        nd = self.design.geometry.nondimensional
        return hysteresis_loop(PowerLawCurve(0.0, 0.0, nd["z1"]), nd["z_in"], nd["z_out"])

    def kpa(self, p_star: float | None) -> float | None:
        """A non-dimensional pressure in kPa."""
        return None if p_star is None else p_star * self.pressure_scale / 1e3

    def controller_levels(self) -> ControllerLevels:
        """The two pressures a controller alternates, from the verdict the screen trusts.

        The one place that decides which verdict that is (the report takes its
        levels from here): the section mechanics' loops under the computed
        magnet forces (`section`).
        """
        seq, source = self.section.sequence, f"section_{self.section.model.value}"
        label = (f"the {self.section.model.value} section model's wall law under the computed "
                 "magnet forces")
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
            classification=str(self.right.classification),
            zero_pressure_state=str(self.right.zero_pressure_state),
            pressure_scale=self.pressure_scale,
            sequence={"peristaltic": seq.peristaltic, "direction": seq.direction,
                      "closing_order": seq.closing_order, "opening_order": seq.opening_order,
                      "reason": seq.reason, "p_high": seq.p_high, "p_low": seq.p_low},
            safety_factor=seq.safety_factor,
            force_method=self.mi.method if self.mi.method == self.mo.method
            else f"{self.mi.method}; {self.mo.method}",
            force_rel_error_estimate=max(self.mi.rel_error_estimate, self.mo.rel_error_estimate),
            warnings=self.warnings, section=self.section,
        )
        if self.hifi is not None:
            h = self.hifi
            out["hifi"] = {"p_close_kpa": h.p_close_kpa, "p_open_kpa": h.p_open_kpa,
                           "classification": str(h.classification),
                           "peristaltic": h.left_sequence.peristaltic,
                           "direction": h.left_sequence.direction,
                           "differences": h.differences}
        return out


def summary_dict(design: Design, stiffness: MembraneStiffness, area: float, *,
                 fits: dict[str, tuple[PowerLawFit, PowerLawFit]], a_mi: float, a_mo: float,
                 a_crit: float, right: tuple, left: tuple, classification: str,
                 zero_pressure_state: str, pressure_scale: float, sequence: dict[str, Any],
                 safety_factor: float, force_method: str, force_rel_error_estimate: float,
                 warnings: list[str], section: SectionVerdict) -> dict[str, Any]:
    """The screen's JSON for one design, from its numbers (SI in, mm/kPa out).

    The one definition of the keys (`ScreenResult.to_dict`). right =
    (p_close, p_open, loop_area), left = (p_close, p_open) in units of k_e z0
    (None: never); sequence carries peristaltic, direction, closing_order,
    opening_order, reason and p_high / p_low in Pa (None where undefined);
    fits maps "mi"/"mo" to (1/d^3 fit, free fit). The headline keys right,
    left, classification, zero_pressure_state, sequence and controller come
    from the section verdict; the same keys of the paper's fitted model sit
    under "paper".
    """
    from .section.models import model_error

    g = design.geometry
    error_bar = model_error(section.model, design.content_hash)

    def kpa(p_star):
        return None if p_star is None else p_star * pressure_scale / 1e3

    def levels(p_high, p_low):
        return {"p_high_kpa": None if p_high is None else p_high / 1e3,
                "p_low_kpa": None if p_low is None else p_low / 1e3, "safety_factor": safety_factor}

    sv, ss = section, section.sequence
    paper = {
        "classification": classification,
        "zero_pressure_state": zero_pressure_state,
        "right": {"p_close_kpa": kpa(right[0]), "p_open_kpa": kpa(right[1]), "loop_area": right[2]},
        "left": {"p_close_kpa": kpa(left[0]), "p_open_kpa": kpa(left[1])},
        "sequence": {k: sequence[k] for k in ("peristaltic", "direction", "closing_order",
                                              "opening_order", "reason")},
        "controller": levels(sequence["p_high"], sequence["p_low"]),
    }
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
        "classification": str(sv.right.classification),
        "zero_pressure_state": str(sv.right.zero_pressure_state),
        "pressure_scale_kpa": pressure_scale / 1e3,
        "right": {"p_close_kpa": sv.kpa(sv.right.p_close), "p_open_kpa": sv.kpa(sv.right.p_open),
                  "loop_area": sv.right.loop_area},
        "left": {"p_close_kpa": sv.kpa(sv.left.p_close), "p_open_kpa": sv.kpa(sv.left.p_open)},
        "sequence": {"peristaltic": ss.peristaltic, "direction": ss.direction,
                     "closing_order": ss.closing_order, "opening_order": ss.opening_order,
                     "reason": ss.reason},
        "controller": levels(ss.p_high, ss.p_low),
        "section": {"model": sv.model.value, "support": sv.support.value,
                    "k_secant_kpa_per_mm": sv.k_secant / 1e6,
                    "rel_error_estimate": None if error_bar is None else error_bar.estimate,
                    "error_bar": None if error_bar is None else error_bar.to_dict(),
                    "right_range_mm": [v * 1e3 for v in sv.right_range],
                    "left_range_mm": [v * 1e3 for v in sv.left_range],
                    "notes": list(sv.notes)},
        "paper": paper,
        "fit": {name: {"k_pa_m3": cube.k, "max_rel_error": cube.max_rel_error,
                       "r_squared": cube.r_squared, "free_n": free.n, "free_k": free.k,
                       "free_max_rel_error": free.max_rel_error,
                       "d_min_mm": cube.d_min * 1e3, "d_max_mm": cube.d_max * 1e3}
                for name, (cube, free) in fits.items()},
        "force_method": force_method,
        "force_rel_error_estimate": force_rel_error_estimate,
        "warnings": warnings,
    }


# --------------------------------------------------------------------------- step 1: forces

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


def _geometry_key(design: Design, method: str, rtol: float) -> tuple:
    """What the unit-polarization curves depend on, exactly (no rounding)."""
    g, mi, mo = design.geometry, design.inner, design.outer
    return (mi.shape, mi.dimensions, mo.shape, mo.dimensions, mi.count, mi.pitch,
            float(g.z_in), float(g.z_out), float(g.z1), method, float(rtol))


def _unit(design: Design) -> Design:
    return dataclasses.replace(design, inner=dataclasses.replace(design.inner, polarization=1.0),
                               outer=dataclasses.replace(design.outer, polarization=1.0))


def magnet_curves_batch(designs: Sequence[Design], method: str = "auto",
                        rtol: float = 1e-3) -> list[MagnetCurves]:
    """The arrays' force curves over Z_SAMPLES heights in [z_in, z_out], design by design.

    Every force in the scene is proportional to J_source J_target (closed forms,
    quadratures and the far-field bounds alike, and the far-term drop rule
    compares forces of one part, so its decisions do not depend on J): the
    curves are computed once per magnet geometry at J = 1 T (cached, exact
    keys) and scaled, closing by J_in^2, opening by J_in J_out. Geometries
    not cached go to `magnets.scenes.array_forces_batch` together.
    """
    from .magnets.scenes import array_forces_batch, z_grid

    keys = [_geometry_key(d, method, rtol) for d in designs]
    found: dict[tuple, Any] = {}
    todo: dict[tuple, Design] = {}
    for key, d in zip(keys, designs):
        if key in found or key in todo:
            continue
        hit = _CURVES.get(key)
        if hit is None:
            todo[key] = d
        else:
            found[key] = hit
    if todo:
        reps = [_unit(d) for d in todo.values()]
        z = [z_grid(d, Z_SAMPLES) for d in reps]
        for zi, key, forces in zip(z, todo, array_forces_batch(reps, np.stack(z), method=method, rtol=rtol)):
            mem, wall = forces.mean_membrane, forces.mean_wall
            used = mem.method if mem.method == wall.method else f"{mem.method}; {wall.method}"
            zi.setflags(write=False)
            found[key] = _CURVES.put(key, (zi, np.asarray(mem.force), np.asarray(wall.force), used,
                                           max(mem.rel_error_estimate, wall.rel_error_estimate)))
    out = []
    for key, d in zip(keys, designs):
        z_d, closing, opening, used, est = found[key]   # z depends on the geometry only
        ji, jo = d.inner.polarization, d.outer.polarization
        out.append(MagnetCurves(z=z_d, closing=(ji * ji) * closing, opening=(ji * jo) * opening, method=used,
                                rel_error_estimate=est))
    return out


def magnet_curves(design: Design, method: str = "auto", rtol: float = 1e-3) -> MagnetCurves:
    """The array's force curves of one design (`magnet_curves_batch` of one)."""
    return magnet_curves_batch([design], method, rtol)[0]


def clear_caches() -> None:
    """Empty the screen's force-curve cache and the force engine's (a cold start)."""
    from .magnets.engine import clear_cache

    _CURVES.clear()
    clear_cache()


def curve_cache_info() -> dict[str, int]:
    """Hits, misses and size of the per-process force-curve cache (one miss per new geometry)."""
    return _CURVES.info()


# --------------------------------------------------------------------------- the pipeline

def screen_batch(designs: Sequence[Design], method: str = "auto", rtol: float = 1e-3, hifi: bool = False,
                 safety_factor: float = 1.2, section_model: str | None = None) -> list[ScreenResult]:
    """Screen D designs at once; see the module docstring. method/rtol: the force engine's;
    section_model: a section model's name for every design (None: each design's section.model).

    A design the screen rejects (BadInput, e.g. a non-attracting force curve
    the fit cannot take) raises for the whole batch: screen such designs one
    by one to isolate them.
    """
    designs = list(designs)
    if not designs:
        return []
    return screen_batch_from_curves(designs, magnet_curves_batch(designs, method, rtol), hifi,
                                    safety_factor, section_model)


def screen_batch_or_errors(designs: Sequence[Design], method: str = "auto", rtol: float = 1e-3,
                           hifi: bool = False, safety_factor: float = 1.2,
                           section_model: str | None = None) -> list[ScreenResult | Exception]:
    """`screen_batch` with each design the section model cannot screen as its error in its
    place (other rejections, e.g. by the force fit, still raise for the batch)."""
    designs = list(designs)
    if not designs:
        return []
    return screen_batch_from_curves_or_errors(designs, magnet_curves_batch(designs, method, rtol), hifi,
                                              safety_factor, section_model)


def screen(design: Design, method: str = "auto", rtol: float = 1e-3, hifi: bool = False,
           safety_factor: float = 1.2, section_model: str | None = None) -> ScreenResult:
    """Screen one design: `screen_batch` of one."""
    return screen_batch([design], method, rtol, hifi, safety_factor, section_model)[0]


def screen_from_curves(design: Design, curves: MagnetCurves, hifi: bool = False,
                       safety_factor: float = 1.2, section_model: str | None = None) -> ScreenResult:
    """Steps 2-8 of the screen on given force curves (computed, or synthetic in tests)."""
    return screen_batch_from_curves([design], [curves], hifi, safety_factor, section_model)[0]


def screen_batch_from_curves(designs: Sequence[Design], curves: Sequence[MagnetCurves], hifi: bool = False,
                             safety_factor: float = 1.2,
                             section_model: str | None = None) -> list[ScreenResult]:
    """Steps 2-7 for D designs and their force curves (all curves with the same number of heights);
    the first design the section model cannot screen raises its error."""
    out = screen_batch_from_curves_or_errors(designs, curves, hifi, safety_factor, section_model)
    return raise_first_error(out)


def screen_batch_from_curves_or_errors(designs: Sequence[Design], curves: Sequence[MagnetCurves],
                                       hifi: bool = False, safety_factor: float = 1.2,
                                       section_model: str | None = None) -> list[ScreenResult | Exception]:
    """`screen_batch_from_curves` with each design the section model cannot screen as its
    error in its place (a sweep's chunk keeps the others)."""
    z = np.stack([np.asarray(c.z, float) for c in curves])
    closing = np.stack([np.asarray(c.closing, float) for c in curves])
    opening = np.stack([np.asarray(c.opening, float) for c in curves])
    # step 4 first: the section mechanics' verdict (the headline), and its secant k_e
    verdicts = section_verdicts_or_errors(designs, z, closing, opening, model=section_model,
                                          safety_factor=safety_factor)
    good = [i for i, v in enumerate(verdicts) if not isinstance(v, Exception)]
    out: list[ScreenResult | Exception] = list(verdicts)  # type: ignore[arg-type]
    if good:
        results = _results(designs=[designs[i] for i in good], curves=[curves[i] for i in good],
                           verdicts=[verdicts[i] for i in good], hifi=hifi, safety_factor=safety_factor)
        for i, r in zip(good, results):
            out[i] = r
    return out


def _results(designs: Sequence[Design], curves: Sequence[MagnetCurves], verdicts: Sequence[SectionVerdict],
             hifi: bool, safety_factor: float) -> list[ScreenResult]:
    """Steps 2-3 and 5-7 for designs whose section verdicts are known."""
    D = len(designs)
    geo = [d.geometry for d in designs]
    z = np.stack([np.asarray(c.z, float) for c in curves])
    closing = np.stack([np.asarray(c.closing, float) for c in curves])
    opening = np.stack([np.asarray(c.opening, float) for c in curves])
    area = np.array([d.inner.pitch * g.lumen_width for d, g in zip(designs, geo)])
    z0 = np.array([g.z0 for g in geo])
    z1 = np.array([g.z1 for g in geo])
    zi_nd = np.array([g.z_in for g in geo]) / z0
    zo_nd = np.array([g.z_out for g in geo]) / z0
    z1_nd = z1 / z0

    # steps 2-3: pressures and their fits
    p_mi, p_mo = closing / area[:, None], opening / area[:, None]
    d_mi, d_mo = 2 * z, z1[:, None] - z
    # both curves in one call per fit, rows 0..D-1 closing, D..2D-1 opening (row-wise fits:
    # a row's numbers do not depend on the other rows)
    d_both, p_both = np.concatenate([d_mi, d_mo]), np.concatenate([p_mi, p_mo])
    cube, free = fit_power_law_rows(d_both, p_both, 3.0), fit_free_exponent_rows(d_both, p_both)
    # step 4's secant k_e for the paper's a
    stiff = [secant_stiffness(d, v.k_secant, v.model.value) for d, v in zip(designs, verdicts)]
    # step 5: a_mi, a_mo, a_crit
    k_e = np.array([s.k_e for s in stiff])
    a_mi, a_mo = cube.k[:D] / (k_e * z0**4), cube.k[D:] / (k_e * z0**4)
    a_crit = np.asarray(model.a_crit(a_mo / a_mi, z1_nd), dtype=float)
    # step 6: the right section's loop (fitted law) and the magnet-free left one, in one call
    zeros = np.zeros(D)
    both = power_law_loops(np.concatenate([a_mi, zeros]), np.concatenate([a_mo, zeros]),
                           np.concatenate([z1_nd, z1_nd]), np.concatenate([zi_nd, zi_nd]),
                           np.concatenate([zo_nd, zo_nd]))
    scale = k_e * z0
    seq = sequence_arrays(both.p_close[:D], both.p_open[:D], both.p_close[D:], both.p_open[D:], scale, scale,
                          safety_factor)
    # step 7: the loop on the computed curve p*(z) = 1 - z + (p_mo(z) - p_mi(z)) / (k_e z0)
    if hifi:
        zs = z / z0[:, None]
        p_hifi = 1.0 - zs + (p_mo - p_mi) / scale[:, None]
        hl = sampled_loops(zs, p_hifi)
        hseq = sequence_arrays(hl.p_close, hl.p_open, both.p_close[D:], both.p_open[D:], scale, scale,
                               safety_factor)

    out = []
    for i, d in enumerate(designs):
        c = curves[i]
        mi = ForceFit(z=z[i], distance=d_mi[i], force=closing[i], pressure=p_mi[i], cube=cube.row(i),
                      free=free.row(i), method=c.method, rel_error_estimate=c.rel_error_estimate)
        mo = ForceFit(z=z[i], distance=d_mo[i], force=opening[i], pressure=p_mo[i], cube=cube.row(D + i),
                      free=free.row(D + i), method=c.method, rel_error_estimate=c.rel_error_estimate)
        right, left, sequence = both.row(i), both.row(D + i), seq.verdict(i)
        hifi_result = None
        if hifi:
            hifi_result = _hifi_comparison(zs[i], p_hifi[i], hl.row(i), hseq.verdict(i), right, sequence,
                                           float(scale[i]))
        out.append(ScreenResult(
            design=d, stiffness=stiff[i], area=float(area[i]), mi=mi, mo=mo, k_mi=mi.cube.k, k_mo=mo.cube.k,
            a_mi=float(a_mi[i]), a_mo=float(a_mo[i]), a_crit=float(a_crit[i]),
            margin=float(a_crit[i] / a_mi[i]), passes=bool(a_mi[i] < a_crit[i]), right=right, left=left,
            sequence=sequence, pressure_scale=float(scale[i]), hifi=hifi_result,
            warnings=screen_warnings(mi, mo, stiff[i]) + list(verdicts[i].notes), section=verdicts[i]))
    return out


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


def _hifi_comparison(z: np.ndarray, p: np.ndarray, loop: LoopSummary, seq: SequenceVerdict,
                     right: LoopSummary, fitted_sequence: SequenceVerdict, scale: float) -> HiFiComparison:
    """The hi-fi loop's numbers against the fitted law's, with plain-language differences."""
    kpa = (lambda v: None if v is None else v * scale / 1e3)
    diffs = []
    for name, a, b in (("closing pressure", right.p_close, loop.p_close),
                       ("opening pressure", right.p_open, loop.p_open)):
        rel = abs(b - a) / max(abs(a), abs(b), 1e-12)
        if rel > HIFI_DIFFERENCE:
            diffs.append(f"{name}: fitted {kpa(a):.3g} kPa vs hi-fi {kpa(b):.3g} kPa ({100 * rel:.0f} % apart)")
    if loop.classification != right.classification:
        diffs.append(f"classification: fitted '{right.classification}' vs hi-fi '{loop.classification}'")
    if seq.peristaltic != fitted_sequence.peristaltic:
        diffs.append(f"sequence: hi-fi peristaltic={seq.peristaltic} ({seq.reason})")
    return HiFiComparison(z=z, p=p, summary=loop, left_sequence=seq, p_close_kpa=kpa(loop.p_close),
                          p_open_kpa=kpa(loop.p_open), classification=loop.classification,
                          differences=diffs)
