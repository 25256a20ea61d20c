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
`rest_departures_batch` asks of the same inputs only whether each section path
leaves its rest height (the tolerance yield's cheap test, `robust.yield_surrogate`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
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
from .verdict import SectionVerdict, VerdictTable, rest_departures, section_verdict_table

__all__ = ["screen_warnings", "screen_columns", "screen_columns_or_errors", "screen_columns_verdicts_or_errors", "ScreenColumns", "ForceFit", "HiFiComparison", "MagnetCurves", "ScreenResult",
           "magnet_curves", "magnet_curves_batch", "screen", "screen_batch", "screen_from_curves",
           "screen_batch_from_curves", "clear_caches", "curve_cache_info", "Z_SAMPLES", "ControllerLevels",
           "rest_departures_batch"]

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
    #: the screen's outputs of the batch this result came from, and its row there (`to_dict`)
    columns: "ScreenColumns" = field(repr=False, compare=False, kw_only=True)
    row: int = field(default=0, repr=False, compare=False, kw_only=True)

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
        """Stable, documented JSON keys (README: 'mehpp screen JSON'): row `row` of the batch's
        columns (`ScreenColumns.nested`), the numbers a sweep stores for this design."""
        return self.columns.nested(self.row)


@dataclass(frozen=True)
class ScreenColumns:
    """The screen's outputs of D designs as columns: the JSON of `ScreenResult.to_dict` with its
    nested keys joined by dots ("right.p_close_kpa"), in its order, each a list of D values as
    the JSON has them (lists for lists; "section.error_bar" a dict or None).

    The one definition of the keys (`screen_columns`): a sweep writes these columns into its
    table as they are (`store_rows`), a scalar screen's `to_dict` is one row of them.
    """

    names: tuple[str, ...]
    values: tuple[list, ...]

    def __len__(self) -> int:
        return len(self.values[0]) if self.values else 0

    def nested(self, i: int) -> dict[str, Any]:
        """Row i as the nested JSON dict (fresh lists and dicts: the caller may change them)."""
        out: dict[str, Any] = {}
        for name, col in zip(self.names, self.values):
            v = col[i]
            if type(v) is list:
                v = list(v)
            elif type(v) is dict:
                v = dict(v)
            *path, leaf = name.split(".")
            d = out
            for k in path:
                d = d.setdefault(k, {})
            d[leaf] = v
        return out

    def flat(self, i: int) -> dict[str, Any]:
        """Row i flattened as `sweep.batch.flatten` flattens `nested(i)` (lists as JSON text)."""
        names, cells = self.store_rows([i])[0]
        return dict(zip(names, cells))

    def store_rows(self, rows: Sequence[int] | None = None) -> list[tuple[tuple[str, ...], tuple[Any, ...]]]:
        """(column names, cells) of each row (all rows by default) as the sweep's table takes
        them: a dict value (the error bar) spread over its own keys, lists as JSON text (empty:
        "[]"), booleans 0/1. Rows whose dict columns are None in the same places share one
        names tuple."""
        idx = range(len(self)) if rows is None else rows
        names: list[str] = []
        cols: list[list] = []
        mixed = []   # columns of dicts and None: spread row by row
        for name, col in zip(self.names, self.values):
            col = col if rows is None else [col[i] for i in idx]
            kinds = set(map(type, col))
            if dict not in kinds:
                names.append(name)
                cols.append(_store_column(col))
                continue
            keys = {tuple(v) for v in col if type(v) is dict}
            if kinds == {dict} and len(keys) == 1:   # every row has the dict, with the same keys
                for k in next(iter(keys)):
                    names.append(f"{name}.{k}")
                    cols.append(_store_column([v[k] for v in col]))
                continue
            mixed.append(len(cols))
            names.append(name)
            cols.append(col)
        if not mixed:
            head = tuple(names)
            return [(head, cells) for cells in zip(*cols)]
        out = []
        names_of: dict[tuple, tuple[str, ...]] = {}
        for cells in zip(*cols):
            key = tuple(None if type(cells[j]) is not dict else tuple(cells[j]) for j in mixed)
            row_names = names_of.get(key)
            if row_names is None:
                spread: list[str] = []
                for name, v in zip(names, cells):
                    spread.extend([f"{name}.{k}" for k in v] if type(v) is dict else [name])
                row_names = names_of[key] = tuple(spread)
            flat: list[Any] = []
            for v in cells:
                if type(v) is dict:
                    flat.extend(_store_cell(x) for x in v.values())
                else:
                    flat.append(_store_cell(v))
            out.append((row_names, tuple(flat)))
        return out


#: cell types a table takes as they are
_PLAIN = frozenset({float, int, str, type(None)})
_dumps = __import__("json").JSONEncoder().encode   # json.dumps' default encoder without its argument checks


def _store_cell(v: Any) -> Any:
    t = type(v)
    if t in _PLAIN:
        return v
    if t is bool:
        return int(v)
    if t is list or t is tuple:
        return _dumps(list(v)) if v else "[]"
    return v


def _store_column(col: list) -> list:
    """One column's cells as the table takes them (`_store_cell`); dicts are left for spreading.

    A list of strings (orders, notes, warnings) or of nonzero floats (reached ranges) is encoded
    once per distinct value in the column: a chunk's rows share most of them. Other lists are
    encoded row by row (0.0 and -0.0, 1 and 1.0 would be one key but two texts)."""
    kinds = set(map(type, col))
    if kinds <= _PLAIN:
        return col
    if kinds == {bool}:
        return list(map(int, col))
    memo: dict[tuple, str] = {}
    out = []
    for v in col:
        t = type(v)
        if (t is list or t is tuple) and v and (all(type(x) is str for x in v) or
                                                 (all(type(x) is float for x in v) and 0.0 not in v)):
            key = tuple(v)
            text = memo.get(key)
            if text is None:
                text = memo[key] = _dumps(list(v))
            out.append(text)
        elif t is dict:
            out.append(v)
        else:
            out.append(_store_cell(v))
    return out


def screen_columns(b: "_Batch") -> ScreenColumns:
    """The columns of a screened batch (the one definition of the screen's JSON keys; SI in,
    mm/kPa out).

    The headline keys right, left, classification, zero_pressure_state,
    sequence and controller come from the section verdict; the same keys of
    the paper's fitted 1/d^3 model (its loops in units of k_e z0) sit under
    "paper"; fit.mi / fit.mo: the 1/d^3 and free-exponent fits.
    """
    D = len(b.designs)
    sv = b.verdicts
    kpa = 1e3
    cols: dict[str, list] = {}
    cols["design"] = [d.name for d in b.designs]
    cols["content_hash"] = [d.content_hash for d in b.designs]
    cols["z0_mm"] = (b.z0 * 1e3).tolist()
    cols["z_in"], cols["z_out"], cols["z1"] = b.zi_nd.tolist(), b.zo_nd.tolist(), b.z1_nd.tolist()
    cols["k_e_kpa_per_mm"] = (b.k_e / 1e6).tolist()
    cols["k_e_source"] = [s.source for s in b.stiff]
    cols["k_e_note"] = [s.note for s in b.stiff]
    cols["area_mm2"] = (b.area * 1e6).tolist()
    k = b.cube.k
    cols["k_mi_pa_m3"], cols["k_mo_pa_m3"] = k[:D].tolist(), k[D:].tolist()
    a_mi, a_mo, a_crit = b.a_mi.tolist(), b.a_mo.tolist(), b.a_crit.tolist()
    cols["a_mi"], cols["a_mo"] = a_mi, a_mo
    cols["ratio"] = [mo / mi if mi > 0 else None for mi, mo in zip(a_mi, a_mo)]
    cols["a_crit"] = a_crit
    cols["margin"] = (b.a_crit / b.a_mi).tolist()
    cols["passes"] = (b.a_mi < b.a_crit).tolist()
    right, left, seq_s, scale_s = sv.right, sv.left, sv.sequence, sv.pressure_scale
    cols["classification"], cols["zero_pressure_state"] = right.class_names(), right.zero_state_names()
    cols["pressure_scale_kpa"] = (b.scale / 1e3).tolist()
    cols["right.p_close_kpa"] = (right.p_close * scale_s / 1e3).tolist()
    cols["right.p_open_kpa"] = (right.p_open * scale_s / 1e3).tolist()
    cols["right.loop_area"] = right.loop_area.tolist()
    cols["left.p_close_kpa"] = (left.p_close * scale_s / 1e3).tolist()
    cols["left.p_open_kpa"] = (left.p_open * scale_s / 1e3).tolist()
    (cols["sequence.peristaltic"], cols["sequence.direction"], cols["sequence.closing_order"],
     cols["sequence.opening_order"], cols["sequence.reason"]) = seq_s.text_columns()
    sf = [b.seq.safety_factor] * D
    cols["controller.p_high_kpa"] = (seq_s.p_high / kpa).tolist()
    cols["controller.p_low_kpa"] = (seq_s.p_low / kpa).tolist()
    cols["controller.safety_factor"] = sf
    from .section.frame import design_domains
    from .section.models import model_errors

    # each design's error bar is spread over the bench designs of its frame domain
    bars = model_errors(sv.models, [d.content_hash for d in b.designs],
                        [dom.value for dom in design_domains(b.designs)])
    cols["section.model"] = [m.value for m in sv.models]
    cols["section.support"] = [v.value for v in sv.supports]
    cols["section.k_secant_kpa_per_mm"] = (sv.k_secant / 1e6).tolist()
    cols["section.rel_error_estimate"] = [None if e is None else e.estimate for e in bars]
    cols["section.error_bar"] = [None if e is None else e.to_dict() for e in bars]
    cols["section.right_range_mm"] = [[x * 1e3 for x in r] for r in sv.right_range]
    cols["section.left_range_mm"] = [[x * 1e3 for x in r] for r in sv.left_range]
    cols["section.notes"] = [list(n) for n in sv.notes]
    loops = b.both
    cls, zero = loops.class_names(), loops.zero_state_names()
    cols["paper.classification"], cols["paper.zero_pressure_state"] = cls[:D], zero[:D]
    cols["paper.right.p_close_kpa"] = (loops.p_close[:D] * b.scale / 1e3).tolist()
    cols["paper.right.p_open_kpa"] = (loops.p_open[:D] * b.scale / 1e3).tolist()
    cols["paper.right.loop_area"] = loops.loop_area[:D].tolist()
    cols["paper.left.p_close_kpa"] = (loops.p_close[D:] * b.scale / 1e3).tolist()
    cols["paper.left.p_open_kpa"] = (loops.p_open[D:] * b.scale / 1e3).tolist()
    (cols["paper.sequence.peristaltic"], cols["paper.sequence.direction"], cols["paper.sequence.closing_order"],
     cols["paper.sequence.opening_order"], cols["paper.sequence.reason"]) = b.seq.text_columns()
    cols["paper.controller.p_high_kpa"] = (b.seq.p_high / kpa).tolist()
    cols["paper.controller.p_low_kpa"] = (b.seq.p_low / kpa).tolist()
    cols["paper.controller.safety_factor"] = sf
    for name, rows in (("mi", slice(0, D)), ("mo", slice(D, 2 * D))):
        cube, free = b.cube, b.free
        cols[f"fit.{name}.k_pa_m3"] = cube.k[rows].tolist()
        cols[f"fit.{name}.max_rel_error"] = cube.max_rel_error[rows].tolist()
        cols[f"fit.{name}.r_squared"] = cube.r_squared[rows].tolist()
        cols[f"fit.{name}.free_n"] = free.n[rows].tolist()
        cols[f"fit.{name}.free_k"] = free.k[rows].tolist()
        cols[f"fit.{name}.free_max_rel_error"] = free.max_rel_error[rows].tolist()
        cols[f"fit.{name}.d_min_mm"] = (cube.d_min[rows] * 1e3).tolist()
        cols[f"fit.{name}.d_max_mm"] = (cube.d_max[rows] * 1e3).tolist()
    cols["force_method"] = [c.method for c in b.curves]
    cols["force_rel_error_estimate"] = [c.rel_error_estimate for c in b.curves]
    cols["warnings"] = b.warnings
    if b.hifi is not None:
        hs = b.hifi
        cols["hifi.p_close_kpa"] = [h.p_close_kpa for h in hs]
        cols["hifi.p_open_kpa"] = [h.p_open_kpa for h in hs]
        cols["hifi.classification"] = [str(h.classification) for h in hs]
        cols["hifi.peristaltic"] = [h.left_sequence.peristaltic for h in hs]
        cols["hifi.direction"] = [h.left_sequence.direction for h in hs]
        cols["hifi.differences"] = [h.differences for h in hs]
    return ScreenColumns(tuple(cols), tuple(cols.values()))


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
    batch, outcome = _screen_arrays(designs, curves, hifi, safety_factor, section_model)
    if batch is None:
        return outcome   # type: ignore[return-value]
    results = _results(batch)
    return [results[o] if isinstance(o, int) else o for o in outcome]


def screen_columns_or_errors(designs: Sequence[Design], method: str = "auto", rtol: float = 1e-3,
                             hifi: bool = False, safety_factor: float = 1.2, section_model: str | None = None
                             ) -> tuple[ScreenColumns | None, list[int | Exception]]:
    """The columns of `screen_batch_or_errors` without the result objects (a sweep's chunk):
    (columns of the screened designs or None, each design's row there or its error)."""
    cols, _, outcome = screen_columns_verdicts_or_errors(designs, method, rtol, hifi, safety_factor, section_model)
    return cols, outcome


def screen_columns_verdicts_or_errors(designs: Sequence[Design], method: str = "auto", rtol: float = 1e-3,
                                      hifi: bool = False, safety_factor: float = 1.2,
                                      section_model: str | None = None
                                      ) -> tuple[ScreenColumns | None, VerdictTable | None, list[int | Exception]]:
    """`screen_columns_or_errors` with the batch's section verdicts (`VerdictTable`, row j the
    design at row j of the columns): what a sweep's flow columns take, without recomputing the
    section curves."""
    designs = list(designs)
    if not designs:
        return None, None, []
    batch, outcome = _screen_arrays(designs, magnet_curves_batch(designs, method, rtol), hifi, safety_factor,
                                    section_model)
    if batch is None:
        return None, None, outcome
    return batch.columns, batch.verdicts, outcome


def rest_departures_batch(designs: Sequence[Design], method: str = "auto", rtol: float = 1e-3,
                          section_model: str | None = None) -> np.ndarray:
    """(D,) `verdict.rest_departures` of the designs on the force curves their screen uses: True
    where every section path of their screen leaves the grid height nearest rest both ways. Only
    the first two steps of each path are traced (about 1 ms a design against a screen's 6-7)."""
    designs = list(designs)
    if not designs:
        return np.zeros(0, bool)
    curves = magnet_curves_batch(designs, method, rtol)
    z = np.stack([np.asarray(c.z, float) for c in curves])
    closing = np.stack([np.asarray(c.closing, float) for c in curves])
    opening = np.stack([np.asarray(c.opening, float) for c in curves])
    return rest_departures(designs, z, closing, opening, model=section_model)


@dataclass(frozen=True, eq=False)
class _Batch:
    """Steps 2-7 of the screen for designs whose section verdicts are known, as arrays (D,) or
    (D, P) (fits and loops: rows 0..D-1 the closing curve / right section, D..2D-1 the opening
    curve / left section). `columns` is what the screen reports; `_results` its objects."""

    designs: list[Design]
    curves: list[MagnetCurves]
    verdicts: VerdictTable
    z: np.ndarray
    closing: np.ndarray
    opening: np.ndarray
    area: np.ndarray
    z0: np.ndarray
    zi_nd: np.ndarray
    zo_nd: np.ndarray
    z1_nd: np.ndarray
    p_mi: np.ndarray
    p_mo: np.ndarray
    d_mi: np.ndarray
    d_mo: np.ndarray
    cube: Any
    free: Any
    stiff: list[MembraneStiffness]
    k_e: np.ndarray
    a_mi: np.ndarray
    a_mo: np.ndarray
    a_crit: np.ndarray
    both: Any
    seq: Any
    scale: np.ndarray
    warnings: list[list[str]]
    hifi: list[HiFiComparison] | None

    @cached_property
    def columns(self) -> ScreenColumns:
        return screen_columns(self)


def _screen_arrays(designs: Sequence[Design], curves: Sequence[MagnetCurves], hifi: bool, safety_factor: float,
                   section_model: str | None) -> tuple[_Batch | None, list[int | Exception]]:
    """The section verdicts (step 4, the headline) and steps 2-3, 5-7 of the designs it screens:
    (their batch or None, each design's row in it or its error)."""
    z = np.stack([np.asarray(c.z, float) for c in curves])
    closing = np.stack([np.asarray(c.closing, float) for c in curves])
    opening = np.stack([np.asarray(c.opening, float) for c in curves])
    # step 4 first: the section mechanics' verdict (the headline), and its secant k_e
    table, outcome = section_verdict_table(designs, z, closing, opening, model=section_model,
                                           safety_factor=safety_factor)
    if table is None:
        return None, outcome
    good = [i for i, o in enumerate(outcome) if not isinstance(o, Exception)]   # rows 0, 1, .. of the table
    if len(good) < len(designs):
        sel = np.array(good)
        z, closing, opening = z[sel], closing[sel], opening[sel]
    batch = _arrays([designs[i] for i in good], [curves[i] for i in good], table, z, closing, opening, hifi,
                    safety_factor)
    return batch, outcome


def _arrays(designs: list[Design], curves: list[MagnetCurves], verdicts: VerdictTable, z: np.ndarray,
            closing: np.ndarray, opening: np.ndarray, hifi: bool, safety_factor: float) -> _Batch:
    """Steps 2-3 and 5-7 for designs whose section verdicts are known."""
    D = len(designs)
    geo = [d.geometry for d in designs]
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
    stiff = [secant_stiffness(d, k, m.value) for d, k, m in zip(designs, verdicts.k_secant.tolist(), verdicts.models)]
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
    warnings = _warnings_rows(cube, free, stiff, verdicts.notes)
    hifi_results = None
    # step 7: the loop on the computed curve p*(z) = 1 - z + (p_mo(z) - p_mi(z)) / (k_e z0)
    if hifi:
        zs = z / z0[:, None]
        p_hifi = 1.0 - zs + (p_mo - p_mi) / scale[:, None]
        hl = sampled_loops(zs, p_hifi)
        hseq = sequence_arrays(hl.p_close, hl.p_open, both.p_close[D:], both.p_open[D:], scale, scale,
                               safety_factor)
        hifi_results = [_hifi_comparison(zs[i], p_hifi[i], hl.row(i), hseq.verdict(i), both.row(i), seq.verdict(i),
                                         float(scale[i])) for i in range(D)]
    return _Batch(designs=designs, curves=curves, verdicts=verdicts, z=z, closing=closing, opening=opening,
                  area=area, z0=z0, zi_nd=zi_nd, zo_nd=zo_nd, z1_nd=z1_nd, p_mi=p_mi, p_mo=p_mo, d_mi=d_mi,
                  d_mo=d_mo, cube=cube, free=free, stiff=stiff, k_e=k_e, a_mi=a_mi, a_mo=a_mo, a_crit=a_crit,
                  both=both, seq=seq, scale=scale, warnings=warnings, hifi=hifi_results)


def _results(b: _Batch) -> list[ScreenResult]:
    """The result objects of a batch, row by row (their `to_dict` is the batch's columns)."""
    D = len(b.designs)
    out = []
    for i, d in enumerate(b.designs):
        c = b.curves[i]
        mi = ForceFit(z=b.z[i], distance=b.d_mi[i], force=b.closing[i], pressure=b.p_mi[i], cube=b.cube.row(i),
                      free=b.free.row(i), method=c.method, rel_error_estimate=c.rel_error_estimate)
        mo = ForceFit(z=b.z[i], distance=b.d_mo[i], force=b.opening[i], pressure=b.p_mo[i], cube=b.cube.row(D + i),
                      free=b.free.row(D + i), method=c.method, rel_error_estimate=c.rel_error_estimate)
        out.append(ScreenResult(
            design=d, stiffness=b.stiff[i], area=float(b.area[i]), mi=mi, mo=mo, k_mi=mi.cube.k, k_mo=mo.cube.k,
            a_mi=float(b.a_mi[i]), a_mo=float(b.a_mo[i]), a_crit=float(b.a_crit[i]),
            margin=float(b.a_crit[i] / b.a_mi[i]), passes=bool(b.a_mi[i] < b.a_crit[i]), right=b.both.row(i),
            left=b.both.row(D + i), sequence=b.seq.verdict(i), pressure_scale=float(b.scale[i]),
            hifi=None if b.hifi is None else b.hifi[i], warnings=list(b.warnings[i]), section=b.verdicts.verdict(i),
            columns=b.columns, row=i))
    return out


def _warnings_rows(cube, free, stiff: list[MembraneStiffness], notes: list[tuple[str, ...]]) -> list[list[str]]:
    """`screen_warnings` of each row of the batch's fits (rows 0..D-1 mi, D..2D-1 mo) with the
    section verdict's notes; the fits' texts are made only where a fit warns."""
    D = len(stiff)
    bad = ((np.abs(free.n - 3.0) > EXPONENT_WARNING) | (cube.max_rel_error > 0.1)).tolist()
    n_free = free._lists[1]
    _, _, rel, _, d_min, d_max = cube._lists
    texts: dict[tuple, str] = {}   # a chunk's curves share few fits: each text once
    out = []
    for i in range(D):
        w = []
        for name, j in (_FIT_NAMES[0], i), (_FIT_NAMES[1], D + i):
            if bad[j]:
                key = (name, n_free[j], d_min[j], d_max[j], rel[j])
                text = texts.get(key)
                if text is None:
                    text = texts[key] = _fit_warning_text(*key)
                w.append(text)
        w += _stiffness_warning(stiff[i])
        w += notes[i]
        out.append(w)
    return out


_FIT_NAMES = ("inner pair (k_mi)", "inner-outer pair (k_mo)")


def _fit_warning(name: str, cube: PowerLawFit, free: PowerLawFit) -> str:
    return _fit_warning_text(name, free.n, cube.d_min, cube.d_max, cube.max_rel_error)


def _fit_warning_text(name: str, n: float, d_min: float, d_max: float, max_rel_error: float) -> str:
    """The warning of a fit whose free exponent is n over d_min..d_max (m), the 1/d^3 law's
    largest relative error max_rel_error."""
    return (f"{name}: the real force falls as 1/d^{n:.2f} over "
            f"{d_min * 1e3:.2f}-{d_max * 1e3:.2f} mm, not 1/d^3; the paper's law "
            f"misses it by up to {100 * max_rel_error:.0f} % -- compare with --hifi")


def _stiffness_warning(stiff: MembraneStiffness) -> list[str]:
    if stiff.deflection_ratio > 0.4 and stiff.source in ("plate_strip", "ring"):
        return [f"k_e: {stiff.note}"]
    return []


def screen_warnings(mi: ForceFit, mo: ForceFit, stiff: MembraneStiffness) -> list[str]:
    """Plain-language warnings: force law far from 1/d^3, k_e beyond small deflection."""
    out = []
    for name, f in zip(_FIT_NAMES, (mi, mo)):
        if abs(f.free.n - 3.0) > EXPONENT_WARNING or f.cube.max_rel_error > 0.1:
            out.append(_fit_warning(name, f.cube, f.free))
    return out + _stiffness_warning(stiff)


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
