"""The ladder of section models behind one call: linear, frame (1-D large deflection), fe.

`section_pressures(model, geoms, z, f)` gives the equilibrium chamber
pressures (D, P) in Pa of D sections at tracked heights z (D, P) under net
magnet forces per unit length f (D, P), whatever the model; the FE runs one
design at a time and is cached in memory by its exact inputs (a design's FE
runs once per process).

`auto` resolves to `DEFAULT_MODEL`, meant to be the cheapest model that
`mehpp bench --suite section` finds within 5 % of the FE on the switching
pressures of the shipped and random designs. Today no fast model is (README:
section mechanics, the bench table): the frame is the default because the FE
costs about 40 s per design, and its measured error bar is reported.
"""

from __future__ import annotations

import contextlib
import contextvars
import enum
import functools
import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..errors import BadInput
from ..lru import BoundedCache
from .geometry import SectionGeometry, Support

__all__ = ["SectionModel", "DEFAULT_MODEL", "RUN_MODEL", "resolve_model", "section_pressures", "section_reach",
           "model_errors",
           "section_reach_folds", "section_prefix_reach", "fe_cache_info", "fe_curve", "fe_mesh", "fe_path_notes",
           "deformed_outlines", "lumen_areas", "lumen_area_rate", "lumen_conductances", "lumen_face",
           "polygon_area",
           "model_error", "ErrorBar", "describe_error_bar", "domain_label"]


class SectionModel(enum.Enum):
    LINEAR = "linear"   #: small-deflection plate / ring (membrane.py)
    FRAME = "frame"     #: geometrically exact 1-D wall (section/frame.py)
    FE = "fe"           #: plane-strain large-deformation finite elements (section/fe.py)


#: what `auto` means in screens, sweeps and simulations (see the module docstring and the
#: README's bench table)
DEFAULT_MODEL = SectionModel.FRAME
#: what `auto` means for `mehpp run`, the one design a user builds from: the reference itself
#: (about a minute per design on 2 cores, once: its curves are stored on disk), since the bench
#: finds no fast model within 5 % of it
RUN_MODEL = SectionModel.FE

_FE_CACHE = BoundedCache(256)
#: FE compute seconds behind the curves served: wall clock, CPU, and the count of curves served
#: whose CPU time was not recorded (stored by an earlier version; fe_cache_info)
_FE_SECONDS = [0.0, 0.0, 0]
#: the FE mesh `fe_curve` uses when none is given (None: fe.DEFAULT_MESH); set by `fe_mesh`
_FE_MESH: contextvars.ContextVar = contextvars.ContextVar("fe_mesh", default=None)


@contextlib.contextmanager
def fe_mesh(mesh):
    """Within the block, every FE section curve (verdicts, screens) uses `mesh` (an `fe.FEMesh`).

    What the bench's mesh study runs the whole verdict under, so the refined FE's switching
    pressures come from the same code path as the default's.
    """
    token = _FE_MESH.set(mesh)
    try:
        yield
    finally:
        _FE_MESH.reset(token)

#: each model's error bar: the relative error of the switching pressures against the FE (near-zero
#: pressures relative to the magnet-free section's closing pressure), as `mehpp bench --suite
#: section` measured it over its set (max, median, and per design by content hash; written into
#: bench_errors.json by that bench; the FE's own entry is its mesh error)
_ERRORS_FILE = "bench_errors.json"


@dataclass(frozen=True)
class ErrorBar:
    """A section model's measured relative error of the switching pressures against the FE.

    Each pressure's error relative to the FE's, or to the FE's left closing pressure where that
    is larger (an opening pressure near 0 kPa).

    max / median: over the bench's designs (count `designs`) of the design's domain
    (`frame.FrameDomain`: whether a beam model of its walls holds) where the bench measured that
    domain, else over all its designs (domain None); this_design: the design's own error where
    the bench measured that exact design (same content hash), else None.
    """

    max: float
    median: float
    designs: int
    this_design: float | None
    domain: str | None = None

    @property
    def estimate(self) -> float:
        """The design's own measured error if known, else the worst over its domain's bench designs."""
        return self.this_design if self.this_design is not None else self.max

    def to_dict(self) -> dict[str, float | int | str | None]:
        return {"max": self.max, "median": self.median, "designs": self.designs,
                "this_design": self.this_design, "domain": self.domain}


@functools.lru_cache(maxsize=1)
def _error_table() -> dict | None:
    """bench_errors.json, read once per process (None if missing or unreadable)."""
    import json
    from pathlib import Path

    try:
        data = json.loads(Path(__file__).with_name(_ERRORS_FILE).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def domain_label(domain: str) -> str:
    """What a `frame.FrameDomain` value is called in error bars."""
    from .frame import SHORT_WALL, FrameDomain

    return {FrameDomain.BEAM.value: f"whose wall beside the magnet is at least {SHORT_WALL:g} thicknesses wide",
            FrameDomain.SHORT_WALL.value: f"whose wall beside the magnet is under {SHORT_WALL:g} thicknesses "
                                          "wide"}.get(domain, domain)


def model_error(model: SectionModel, content_hash: str | None = None,
                domain: str | None = None) -> ErrorBar | None:
    """The bench's error bar for a model (None if the bench has not measured it); domain (a
    `frame.FrameDomain` value): the spread over the bench's designs of that domain, if measured."""
    data = _error_table()
    try:
        entry = data["errors"][model.value]  # type: ignore[index]
        own = entry.get("by_design", {}).get(content_hash) if content_hash is not None else None
        part = entry.get("domains", {}).get(domain) if domain is not None else None
        spread = part if part else entry
        return ErrorBar(max=float(spread["max"]), median=float(spread["median"]),
                        designs=int(spread.get("designs", data["designs"])),  # type: ignore[index]
                        this_design=None if own is None else float(own["switch_rel_error"]),
                        domain=domain if part else None)
    except (KeyError, TypeError, ValueError, AttributeError):
        return None


def model_errors(models: Sequence[SectionModel], content_hashes: Sequence[str | None],
                 domains: Sequence[str | None]) -> list[ErrorBar | None]:
    """`model_error` of each (model, content hash, domain): a design the bench did not measure
    itself (most of a sweep's) gets its domain's bar, looked up once per (model, domain)."""
    data = _error_table()
    measured: dict = {}
    for m in set(models):
        try:
            measured[m] = data["errors"][m.value].get("by_design", {})  # type: ignore[index]
        except (KeyError, TypeError, AttributeError):
            measured[m] = None
    spread: dict = {}
    out: list[ErrorBar | None] = []
    for m, h, dom in zip(models, content_hashes, domains):
        own = measured[m]
        if isinstance(own, dict) and h is not None and h in own:
            out.append(model_error(m, h, dom))
            continue
        key = (m, dom)
        if key not in spread:
            spread[key] = model_error(m, None, dom)
        out.append(spread[key])
    return out


def describe_error_bar(bar: dict | None, model: str) -> str:
    """One line for a model's error bar (`ErrorBar.to_dict()` or None).

    The FE's entry is its own mesh error (default against a refined mesh, on the shipped designs).
    """
    if bar is None:
        return "not measured (run `mehpp bench --suite section`)"
    if model == SectionModel.FE.value:
        own = ("" if bar["this_design"] is None
               else f"this design {100 * bar['this_design']:.2g} %, ")
        return (f"it is the reference; its mesh error (default against a refined mesh, switching "
                f"pressures): {own}max {100 * bar['max']:.2g} % over the {bar['designs']} designs "
                "of the bench's mesh study")
    within = "" if bar.get("domain") is None else f" {domain_label(bar['domain'])}"
    spread = (f"over the bench's {bar['designs']} designs{within} median {100 * bar['median']:.3g} %, "
              f"max {100 * bar['max']:.3g} %")
    own = ("not measured for this design" if bar['this_design'] is None
           else f"this design {100 * bar['this_design']:.3g} %")
    return (f"{own}; {spread} (switching pressures relative to the FE's; near 0 kPa relative to "
            "the left section's closing pressure)")


def resolve_model(name: str | SectionModel) -> SectionModel:
    """A model from its name; 'auto' is DEFAULT_MODEL."""
    if isinstance(name, SectionModel):
        return name
    if name == "auto":
        return DEFAULT_MODEL
    try:
        return SectionModel(name)
    except ValueError:
        choices = ", ".join(["auto"] + [m.value for m in SectionModel])
        raise BadInput("section.model", name, f"must be one of {choices}") from None


def _key(geom: SectionGeometry, z: np.ndarray, f: np.ndarray, lumen_pressure: float) -> tuple:
    return (geom, z.tobytes(), f.tobytes(), float(lumen_pressure))


def fe_cache_info() -> dict[str, float]:
    """Hits, misses and size of the in-memory FE curve cache, and `fe_seconds` (wall clock) and
    `fe_cpu_seconds`: the FE's compute time behind every curve served so far (a stored curve
    counts the time it took when it was computed, so a benchmark reading the store still reports
    the FE's cost; `fe_cpu_untimed` counts the curves served whose CPU time an earlier version did
    not record)."""
    return {**_FE_CACHE.info(), "fe_seconds": _FE_SECONDS[0], "fe_cpu_seconds": _FE_SECONDS[1],
            "fe_cpu_untimed": _FE_SECONDS[2]}


def section_pressures(model: SectionModel, geoms: Sequence[SectionGeometry], z: np.ndarray,
                      magnet_force_per_length: np.ndarray | None = None,
                      lumen_pressure: float = 0.0, k_e: np.ndarray | None = None) -> np.ndarray:
    """Chamber pressures (D, P), Pa, of each section at heights z (D, P), m.

    f (D, P), N/m outward positive (None: no magnet force); k_e (D,) replaces
    the linear model's plate stiffness (overrides) and is only accepted by the
    linear model. Raises InternalError where a model finds no equilibrium at a
    requested height (see `section_reach`).
    """
    p, reached = section_reach(model, geoms, z, magnet_force_per_length, lumen_pressure, k_e)
    if not np.all(reached):
        from ..errors import InternalError

        d, k = np.argwhere(~reached)[0]
        raise InternalError(f"section model {model.value}: no equilibrium at z = "
                            f"{float(np.atleast_2d(z)[d, k]) * 1e3:.4g} mm (the branch folds before it)")
    return p


def section_reach(model: SectionModel, geoms: Sequence[SectionGeometry], z: np.ndarray,
                  magnet_force_per_length: np.ndarray | None = None,
                  lumen_pressure: float = 0.0, k_e: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(p, reached), both (D, P): `section_pressures` where a branch may end early.

    reached is False beyond the first height (counted from z0 outward or
    inward) at which the model could not continue the equilibrium path (a
    fold: e.g. the tube collapsing around a magnet held by its wall magnet);
    p is 0 there. The FE labels its path ends: one that is a Newton failure
    and not a shown fold raises BadInput (the model cannot screen it).
    """
    p, reached, _ = section_reach_folds(model, geoms, z, magnet_force_per_length, lumen_pressure, k_e)
    return p, reached


def section_reach_folds(model: SectionModel, geoms: Sequence[SectionGeometry], z: np.ndarray,
                        magnet_force_per_length: np.ndarray | None = None,
                        lumen_pressure: float = 0.0, k_e: np.ndarray | None = None,
                        locate: Callable[[np.ndarray], np.ndarray] | None = None
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`section_reach` and folds (D, 2, 2): where each section's outward (row 0) and inward
    (row 1) path ends at a fold, its turning point (z m, p Pa); NaN where it does not or the
    model does not locate it.

    The FE locates its folds by its arc-length probe (the turning point), the frame by
    re-tracing the gap between its last reached height and the first it missed
    (`frame.frame_section_folds`, to 1e-5 wall thicknesses in z); the linear model has none. The
    verdict ends a folding loop there instead of at the last height reached, so a fold's
    pressure does not depend on where the height grid happens to fall (too_strong's outward
    fold lies 0.1 um past a grid height at 4 elements through t: at that height p = 52.9 kPa,
    at the one before 41.9 kPa).

    locate (the frame's): a function of reached (D, P) that returns the (D,) sections whose
    folds are wanted, so that the frame re-traces only theirs (the others NaN); the other
    models ignore it (the FE's folds come with its curves).
    """
    z = np.atleast_2d(np.asarray(z, float))
    f = (np.zeros_like(z) if magnet_force_per_length is None
         else np.atleast_2d(np.asarray(magnet_force_per_length, float)))
    if z.shape != f.shape or z.shape[0] != len(geoms):
        raise BadInput("z", f"shape {z.shape}", f"z and f must be (D, P) with D = {len(geoms)}")
    folds = np.full((len(geoms), 2, 2), np.nan)
    if model is SectionModel.LINEAR:
        from .linear import linear_section_curves

        return linear_section_curves(geoms, z, f, k_e=k_e), np.ones(z.shape, bool), folds
    if k_e is not None:
        raise BadInput("stiffness.k_e_kpa_per_mm", "given", f"applies to the linear section model only, "
                       f"not '{model.value}' (choose section.model = \"linear\")")
    if model is SectionModel.FRAME:
        from .frame import frame_section_folds

        # a frame path that stops without a fold's signature (a Newton failure) keeps NaN: its
        # loop ends at the last height reached, which the verdict's note calls a bound
        fr = frame_section_folds(list(geoms), z, f, lumen_pressure=lumen_pressure, locate=locate)
        return fr.p, fr.reached, fr.folds
    out = np.empty_like(z)
    reached = np.empty(z.shape, bool)
    for i, g in enumerate(geoms):
        curve = fe_curve(g, z[i], f[i], lumen_pressure)
        if curve.failure:
            # an unreached height past a Newton failure is not a fold: the loop would read it as one
            raise BadInput("section.model", model.value, f"{curve.failure}: it cannot screen this section")
        out[i], reached[i], folds[i] = curve.p, curve.reached, curve.folds
    return out, reached, folds


def section_prefix_reach(model: SectionModel, geoms: Sequence[SectionGeometry], z: np.ndarray,
                         magnet_force_per_length: np.ndarray | None = None, lumen_pressure: float = 0.0,
                         steps: int = 2) -> np.ndarray | None:
    """What `section_reach` reaches (D, P) of the first `steps` heights of each section's path
    outward and inward from rest (False at the heights not traced), for the price of those steps;
    None where the model cannot trace part of a path (the FE: only its whole path is known).
    The linear model reaches every height."""
    z = np.atleast_2d(np.asarray(z, float))
    if model is SectionModel.LINEAR:
        return np.ones(z.shape, bool)
    if model is SectionModel.FRAME:
        from .frame import frame_section_prefix

        return frame_section_prefix(list(geoms), z, magnet_force_per_length, lumen_pressure, steps=steps)
    return None


def fe_curve(geom: SectionGeometry, z: np.ndarray, f: np.ndarray | None = None,
             lumen_pressure: float = 0.0, mesh=None):
    """The FE's `StoredCurve` at one section's heights z (m) under forces f (N/m; None: 0).

    mesh: an `fe.FEMesh` (None: the one `fe_mesh` set, else the default). From memory, else from the disk store
    (`fe_store`), else computed and kept in both. `failure` names a branch that ended by a
    Newton failure (not a shown fold), "" if none.
    """
    import time

    from . import fe_store
    from .fe import DEFAULT_MESH, PathEnd, fe_section_trace

    z = np.asarray(z, float)
    f = np.zeros_like(z) if f is None else np.asarray(f, float)
    mesh = mesh if mesh is not None else (_FE_MESH.get() or DEFAULT_MESH)
    key = (*_key(geom, z, f, lumen_pressure), mesh)
    hit = _FE_CACHE.get(key)
    if hit is not None:
        _count_seconds(hit)
        return hit
    name = fe_store.curve_key(geom, z, f, lumen_pressure, mesh)
    stored = fe_store.load_curve(name)
    if stored is None or stored.p.shape != z.shape:
        t0, c0 = time.perf_counter(), time.process_time()
        tr = fe_section_trace(geom, z, f, lumen_pressure=lumen_pressure, mesh=mesh)
        failed = [e for e in tr.ends if e.kind is PathEnd.NEWTON_FAILURE]
        failure = "" if not failed else (
            f"the FE's {failed[0].branch} path stops at z = {failed[0].z * 1e3:.4g} mm by a Newton "
            f"failure, not a shown fold ({failed[0].evidence})")
        folds = np.full((2, 2), np.nan)
        for row, branch in enumerate(("outward", "inward")):
            e = tr.end(branch)
            if e is not None and e.kind is PathEnd.FOLD and math.isfinite(e.p):
                folds[row] = (e.z, e.p)
        stored = fe_store.StoredCurve(p=np.asarray(tr.p, float), reached=np.asarray(tr.reached, bool),
                                      notes=tuple(tr.notes), failure=failure,
                                      seconds=time.perf_counter() - t0, folds=folds,
                                      cpu_seconds=time.process_time() - c0)
        fe_store.save_curve(name, stored)
    _count_seconds(stored)
    return _FE_CACHE.put(key, stored)


def _count_seconds(curve) -> None:
    """Add a served curve's compute time to fe_cache_info's totals."""
    _FE_SECONDS[0] += curve.seconds
    if math.isfinite(curve.cpu_seconds):
        _FE_SECONDS[1] += curve.cpu_seconds
    else:
        _FE_SECONDS[2] += 1


def fe_path_notes(geom: SectionGeometry, z: np.ndarray, f: np.ndarray | None = None,
                  lumen_pressure: float = 0.0) -> tuple[str, ...]:
    """The FE curve's notes on its path (`fe_curve`, so from its cache): how each branch ended
    and, for the circular lumen, where the magnet's height snaps back or the path turns back in z
    (the notes that start with "inward path" / "outward path")."""
    curve = fe_curve(geom, z, f, lumen_pressure)
    return tuple(n for n in curve.notes if n.startswith(("inward path", "outward path")))


def deformed_outlines(model: SectionModel, geom: SectionGeometry, heights: Sequence[float],
                      forces: Sequence[float]) -> list[list[np.ndarray]]:
    """For each tracked height (m) with its net magnet force (N/m): polylines (n, 2) of (y, z), m.

    The quarter y >= 0 of the upper half; the caller mirrors it. linear: the
    clamped strip's mode shape w (1 - (2y/b)^2)^2 on the upper wall's faces;
    frame: the deformed mid-surface with its two faces; fe: the deformed
    boundary of the mesh.
    """
    out = []
    for h, f in zip(heights, forces):
        if model is SectionModel.LINEAR:
            y = np.linspace(0.0, geom.lumen_width / 2, 60)
            w = (geom.z0 - h) * (1 - (2 * y / geom.lumen_width) ** 2) ** 2
            inner = geom.half_opening - w
            out.append([np.c_[y, inner], np.c_[y, inner + geom.thickness]])
        elif model is SectionModel.FRAME:
            from .frame import frame_deformed_midline

            out.append(_frame_faces(frame_deformed_midline(geom, h, f), geom.thickness))
        else:
            from .fe import fe_deformed_shape

            shape = fe_deformed_shape(geom, h, f)
            out.append([np.asarray(line, float) for line in shape.silicone]
                       + ([] if shape.magnet is None else [np.asarray(shape.magnet, float)]))
    return out


def polygon_area(pts: np.ndarray) -> float:
    """The area (m^2) of the closed polygon through the rows (n, 2) of pts (shoelace)."""
    y, z = pts[:, 0], pts[:, 1]
    return 0.5 * abs(float(np.dot(y, np.roll(z, -1)) - np.dot(z, np.roll(y, -1))))


def lumen_areas(geom: SectionGeometry, z: np.ndarray, f: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The whole lumen's cross-section area (m^2) at tracked heights z (m) under net magnet forces
    f (N/m, the right section's) on the frame's deformed shape, traced from rest as its section
    curves are: the printed 2 b h plus four times the change of the area the wall's mid-line
    encloses with the mid-span line y = 0 and the mirror plane z = 0 (the wall's material is
    incompressible, so the material between its mid-line and the lumen keeps its area; rectangular
    lumen, either support). Returns (areas, reached): 0 where the frame's path does not reach a
    height."""
    from .frame import frame_deformed_midlines

    def enclosed(line) -> float:        # 4 x the quarter the mid-line closes with y = 0 and z = 0
        return 4.0 * polygon_area(np.c_[np.r_[0.0, line[0], line[0][-1]], np.r_[0.0, line[1], 0.0]])

    z = np.asarray(z, float).ravel()
    rest = enclosed(frame_deformed_midlines(geom, np.array([geom.z0]))[0])
    areas, reached = np.zeros(z.size), np.zeros(z.size, bool)
    for k, line in enumerate(frame_deformed_midlines(geom, z, f)):
        if line is not None:
            areas[k] = 2.0 * geom.lumen_width * geom.half_opening + enclosed(line) - rest
            reached[k] = True
    return areas, reached


def lumen_area_rate(geom: SectionGeometry, z: np.ndarray, f: np.ndarray | None = None) -> float:
    """dA/dz (m) of a section over heights z (m, increasing; f its magnet forces, N/m): the secant
    of `lumen_areas` between the lowest and the highest of them the frame reaches, so a full
    swing between those displaces the deformed shape's volume (a height past a fold of the
    frame's path, which another model's path may reach, is left out)."""
    z = np.asarray(z, float).ravel()
    areas, reached = lumen_areas(geom, z, f)
    k = np.flatnonzero(reached)
    if k.size < 2:
        raise BadInput("z", round(float(z[-1]) * 1e3, 6), "the frame's path from rest reaches fewer than 2 of "
                       "the section's heights (mm): no lumen area rate")
    lo, hi = k[0], k[-1]
    return float((areas[hi] - areas[lo]) / (z[hi] - z[lo]))


def _offset(mid: np.ndarray, distance: float) -> np.ndarray:
    """The polyline mid (n, 2) offset by `distance` to the right of its direction (mitred joints:
    the offset segments meet where their lines cross, so a right-angled corner's inner face
    keeps its corner)."""
    d = np.diff(mid, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    keep = np.r_[True, length > 1e-12 * max(float(length.max()), 1e-300)]
    mid = mid[keep]
    d = np.diff(mid, axis=0)
    t = d / np.hypot(d[:, 0], d[:, 1])[:, None]
    n = np.c_[t[:, 1], -t[:, 0]]                    # right of the direction
    na, nb = np.r_[n[:1], n], np.r_[n, n[-1:]]     # the normals either side of each node
    return mid + distance * (na + nb) / (1.0 + np.sum(na * nb, axis=1))[:, None]


def _frame_faces(midline, thickness: float) -> list[np.ndarray]:
    """The mid-surface polyline and its two faces at +-t/2 along the normal."""
    mid = np.c_[tuple(np.asarray(a, float) for a in midline)]
    return [mid, _offset(mid, -0.5 * thickness), _offset(mid, 0.5 * thickness)]


def lumen_face(geom: SectionGeometry, midline) -> np.ndarray:
    """The lumen face (n, 2) in m of the frame's deformed quarter mid-line (`frame_deformed_midlines`):
    the mid-line offset t/2 toward the lumen (under a magnet too: the pocket floor's inner face is
    the wall's), from the mid-span to the mirror plane; a clamped strip's face closes down its
    rigid side wall (y = b/2) to the mirror plane."""
    face = _offset(np.c_[tuple(np.asarray(a, float) for a in midline)], 0.5 * geom.thickness)
    face[0, 0] = 0.0
    if geom.support is Support.CLAMPED:
        return np.vstack([face, [face[-1, 0], 0.0]])
    face[-1, 1] = 0.0
    return face


def lumen_conductances(geom: SectionGeometry, z: np.ndarray, f: np.ndarray | None = None
                       ) -> tuple[np.ndarray, np.ndarray]:
    """The lumen's exact laminar conductance times the viscosity, G mu (m^4), at tracked heights z
    (m) under net magnet forces f (N/m), on the frame's deformed shape traced from rest
    (`lumen_face`, `flow.lumen_poiseuille`); rectangular lumen. Returns (G mu, reached): 0
    where the frame's path does not reach a height. Kept per process (about 8 ms a height)."""
    from ..flow.lumen_poiseuille import quarter_face_conductance
    from .frame import frame_deformed_midlines

    z = np.asarray(z, float).ravel()
    ff = None if f is None else np.asarray(f, float).ravel()
    key = (repr(geom), z.tobytes(), None if ff is None else ff.tobytes())
    hit = _CONDUCTANCES.get(key)
    if hit is not None:
        return hit[0].copy(), hit[1].copy()
    g, reached = np.zeros(z.size), np.zeros(z.size, bool)
    for k, line in enumerate(frame_deformed_midlines(geom, z, ff)):
        if line is not None:
            g[k], reached[k] = quarter_face_conductance(lumen_face(geom, line)), True
    _CONDUCTANCES.put(key, (g.copy(), reached.copy()))
    return g, reached


_CONDUCTANCES = BoundedCache(512)
