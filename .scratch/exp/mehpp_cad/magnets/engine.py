"""The force engine: one entry point for every force method, with caching.

Methods (the `method` string, recorded in every result):

- "analytic": a closed form; cuboid-cuboid at any parallel offset
  (analytic_cuboid.cuboid_force_with_error) and coaxial cylinder-cylinder
  (analytic_cylinder.cylinder_axial_force_with_error), with their own
  rounding / far-field error estimates. BadInput when none applies.
- "surface:N": the surface-charge integral with an N x N Gauss rule per face,
  split into panels at source edges crossing it (surface_charge.py), error
  estimate from N // 2.
- "mesh:N": magpylib.getFT with N cells (mesh_ft.py), estimate from N // 8.
- "auto": per curve, the fastest method that meets rtol: the closed form
  where the geometry allows it (exact to rounding; measured 2e5-6e5 (cuboid,
  the compiled kernel) to 1e6 (cylinder) points/s on large batches, against
  ~3e3 points/s for the surface rule at 1e-3, see `mehpp bench --suite
  forces`), else "surface:N" with N = 4, 8, ..., 128 until the
  estimate is below rtol (if even N = 128 does not meet it, that result is
  returned with its estimate > rtol: callers compare rel_error_estimate).

Geometry: both magnets unrotated and polarised along z (J > 0: +z, J < 0: -z);
`offset` is the target's centre minus the source's centre. SI units inside:
lengths m, polarization T, force N.

Sign convention of ForceCurve.force: the ATTRACTION, the component of the
force on the target directed towards the source side (positive: the magnets
pull together). For a coaxial pair with the target above the source that is
-F_z on the target; ForceCurve.fz keeps the signed z-component as well.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..errors import BadInput
from ..lru import BoundedCache

__all__ = [
    "ForceCurve",
    "METHOD_HELP",
    "parse_method",
    "analytic_applies",
    "offset_forces",
    "offset_forces_batch",
    "offset_forces_rows",
    "refine_surface",
    "pair_force",
    "clear_cache",
    "cache_info",
]

METHOD_HELP = ("auto (closed form where it exists, else surface quadrature refined until "
               "the estimate meets rtol), analytic, surface:N (N x N Gauss nodes per face), "
               "mesh:N (magpylib getFT with N cells)")

#: surface orders tried by "auto" when no closed form applies
AUTO_ORDERS = (4, 8, 16, 32, 64, 128)

#: the bounded cache: key -> (forces (P, 3) read-only, method, estimate)
_CACHE_SIZE = 256
_CACHE = BoundedCache(_CACHE_SIZE)


@dataclass(frozen=True)
class ForceCurve:
    """A force curve; arrays are read-only (they may be shared with the cache).

    x: (P,) m, the curve's abscissa: centre distances (pair_force) or the
       membrane magnet's height z (scenes); `kind` says which.
    force: (P,) N, the attraction (positive: the target is pulled towards the
       source(s)); see the module docstring.
    fz: (P,) N, the signed z-component of the force on the target.
    method: the method actually used, e.g. "analytic" or "surface:16".
    rel_error_estimate: estimated max relative error over the curve (for a
       closed form its rounding estimate, or the far-field bound where the
       closed form switches to the far-field expansion far away).
    """

    x: np.ndarray
    force: np.ndarray
    fz: np.ndarray
    method: str
    rel_error_estimate: float
    kind: str = "distance"


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.setflags(write=False)
    return a


def parse_method(method: str) -> tuple[str, int | None]:
    """'auto' | 'analytic' | 'surface:N' | 'mesh:N' -> (name, N); BadInput otherwise."""
    if method in ("auto", "analytic"):
        return method, None
    m = re.fullmatch(r"(surface|mesh):(\d+)", method or "")
    if not m or int(m.group(2)) < 1:
        raise BadInput("method", method, f"must be one of {METHOD_HELP}, with N >= 1")
    n = int(m.group(2))
    if m.group(1) == "surface" and n > 256:
        raise BadInput("method", method, "surface order N must be at most 256")
    if m.group(1) == "mesh" and n > 200_000:
        raise BadInput("method", method, "mesh cells N must be at most 200000")
    return m.group(1), n


def _check_shape(shape: str, dims: Sequence[float], key: str) -> tuple[float, ...]:
    want = {"cuboid": 3, "cylinder": 2}.get(shape)
    if want is None:
        raise BadInput(key, shape, "shape must be 'cuboid' or 'cylinder'")
    dims = tuple(float(v) for v in dims)
    if len(dims) != want or not all(math.isfinite(v) and v > 0 for v in dims):
        raise BadInput(key, dims, f"a {shape} needs {want} positive finite sizes (m)")
    return dims


def _check_shape_rows(shape: str, dims, key: str) -> np.ndarray:
    """`_check_shape` of every row of dims (D, k): the validated sizes as an array (D, k)."""
    want = {"cuboid": 3, "cylinder": 2}.get(shape)
    if want is None:
        raise BadInput(key, shape, "shape must be 'cuboid' or 'cylinder'")
    d = np.asarray(dims, dtype=float)
    if d.ndim != 2 or d.shape[1] != want or not np.all(np.isfinite(d)) or not np.all(d > 0):
        bad = d.reshape(-1).tolist() if d.ndim != 2 or d.shape[1] != want else \
            d[np.argmax(~(np.isfinite(d) & (d > 0)).all(axis=1))].tolist()
        raise BadInput(key, bad, f"a {shape} needs {want} positive finite sizes (m) per row")
    return d


def _row(dims: np.ndarray, d: int) -> tuple[float, ...]:
    return tuple(float(v) for v in dims[d])


def _half_extents_rows(shape: str, dims: np.ndarray) -> np.ndarray:
    """Half extents (D, 3) along x, y, z of rows of sizes (D, k)."""
    dims = np.asarray(dims, dtype=float)
    if shape == "cuboid":
        return dims / 2
    return np.stack([dims[:, 0] / 2, dims[:, 0] / 2, dims[:, 1] / 2], axis=1)


def _check_no_overlap_rows(shape_s, dims_s, shape_t, dims_t, offsets: np.ndarray) -> None:
    """offsets (D, P, 3) of rows with their own magnets dims_s[d], dims_t[d] (or one row of dims
    for all)."""
    hs = _half_extents_rows(shape_s, dims_s)[:, None, :]
    ht = _half_extents_rows(shape_t, dims_t)[:, None, :]
    sep = np.abs(offsets) - (hs + ht)
    # the bodies' bounding boxes overlap iff no axis separates them; a tolerance
    # of 1e-12 m admits touching faces (contact)
    overlap = np.all(sep < -1e-12, axis=2)
    if shape_s == shape_t == "cylinder":
        radial = np.hypot(offsets[..., 0], offsets[..., 1]) - (hs[..., 0] + ht[..., 0])
        overlap &= radial < -1e-12
    if np.any(overlap):
        bad = offsets.reshape(-1, 3)[np.argmax(overlap.reshape(-1))]
        raise BadInput("offsets", [float(v) for v in bad], "the target overlaps the source "
                       "(magnets cannot interpenetrate; contact is allowed)")


def analytic_applies(shape_s: str, shape_t: str, offsets: np.ndarray) -> bool:
    """True when a closed form covers this pair at all offsets."""
    if shape_s == shape_t == "cuboid":
        return True
    if shape_s == shape_t == "cylinder":
        return bool(np.all(np.abs(offsets[:, :2]) <= 1e-15))
    return False


def _analytic(shape_s, dims_s, shape_t, dims_t, j_s, j_t, offsets):
    """Closed form: forces (P, 3) and the closed form's own relative error estimate (P,)."""
    f, err = _analytic_rows(shape_s, np.asarray(dims_s, float)[None], shape_t, np.asarray(dims_t, float)[None],
                            np.array([j_s], float), np.array([j_t], float), offsets[None])
    return f[0], err[0]


def _analytic_rows(shape_s, dims_s, shape_t, dims_t, j_s, j_t, offsets):
    """Closed forms of D rows, each its own magnets: dims (D, k) m, J (D,) T, offsets (D, P, 3) m.
    Returns forces (D, P, 3) and the closed form's relative error estimate (D, P)."""
    if shape_s == shape_t == "cuboid":
        from .analytic_cuboid import cuboid_force_rows

        return cuboid_force_rows(dims_s, dims_t, j_s, j_t, offsets)
    from .analytic_cylinder import cylinder_axial_force_with_error

    out = np.zeros(offsets.shape)
    err = np.empty(offsets.shape[:2])
    for d in range(len(offsets)):
        fz, e = cylinder_axial_force_with_error(dims_s[d][0], dims_s[d][1], dims_t[d][0], dims_t[d][1],
                                                float(j_s[d]), float(j_t[d]), offsets[d, :, 2])
        out[d, :, 2] = np.asarray(fz, dtype=float).reshape(-1)
        err[d] = np.asarray(e, dtype=float).reshape(-1)
    return out, err


def _analytic_estimate(f: np.ndarray, err: np.ndarray, scale: np.ndarray | None) -> np.ndarray:
    """Per row, max over points of err |F| / max(|F|, scale): the closed form's estimate,
    relative to the scale where the force itself is smaller (see offset_forces).
    f (..., P, 3), err and scale (..., P); returns (...)."""
    if scale is not None:
        norm = np.sqrt(np.sum(f * f, axis=-1))
        with np.errstate(invalid="ignore"):
            err = np.where(norm > 0, err * norm / np.maximum(norm, scale), err)
    return np.maximum(np.max(err, axis=-1, initial=0.0), 1e-16)


def _compute(shape_s, dims_s, shape_t, dims_t, j_s, j_t, offsets, method, rtol, scale):
    name, n = parse_method(method)
    applies = analytic_applies(shape_s, shape_t, offsets)
    if name == "analytic" or (name == "auto" and applies):
        if not applies:
            raise BadInput("method", method, f"no closed form for a {shape_s} source and a "
                           f"{shape_t} target at these offsets (closed forms: cuboid pairs at any "
                           "parallel offset, coaxial cylinder pairs); use auto or surface:N")
        f, err = _analytic(shape_s, dims_s, shape_t, dims_t, j_s, j_t, offsets)
        return f, "analytic", float(_analytic_estimate(f, err, scale))
    from .mesh_ft import make_target, mesh_force_estimate
    from .surface_charge import surface_force_estimate

    src = make_target(shape_s, dims_s, j_s)
    if name == "surface":
        f, est = surface_force_estimate(src, shape_t, dims_t, j_t, offsets, n, scale=scale)
        return f, method, est
    if name == "mesh":
        f, est = mesh_force_estimate(src, shape_t, dims_t, j_t, offsets, n, scale=scale)
        return f, method, est
    return refine_surface(src, shape_t, dims_t, j_t, offsets, rtol, scale)


def refine_surface(sources, shape_t: str, dims_t: Sequence[float], j_t: float, offsets: np.ndarray,
                   rtol: float, scale: np.ndarray | None = None) -> tuple[np.ndarray, str, float]:
    """auto's fallback: surface:N for N in AUTO_ORDERS until the estimate < rtol.

    sources: magpylib source(s); the target as in surface_charge.surface_force
    at the positions `offsets` (m). Returns (forces (P, 3), "surface:N", estimate);
    if even the last order misses rtol, its result and estimate are returned.
    """
    from .surface_charge import surface_force_estimate

    for order in AUTO_ORDERS:
        f, est = surface_force_estimate(sources, shape_t, dims_t, j_t, offsets, order, scale=scale)
        if est < rtol:
            break
    return f, f"surface:{order}", est


def _key(*parts) -> tuple:
    """An exact cache key: arrays by shape and bytes, everything else as given (no rounding:
    two geometries that differ in the last bit are two entries, never one's result for both)."""
    return tuple((p.shape, p.tobytes()) if isinstance(p, np.ndarray) else p for p in parts)


def offset_forces(shape_source: str, dims_source: Sequence[float], shape_target: str,
                  dims_target: Sequence[float], j_source: float, j_target: float,
                  offsets: np.ndarray, method: str = "auto", rtol: float = 1e-3,
                  scale: np.ndarray | None = None) -> tuple[np.ndarray, str, float]:
    """Force (N) on a target magnet at each offset from a source magnet, cached.

    shape_*: "cuboid" (dims lx, ly, lz) or "cylinder" (dims d, h), m; both
    unrotated, polarised along z by j_* (T). offsets: (P, 3) target centre
    minus source centre, m; overlapping bodies raise BadInput (contact is
    fine). scale: optional (P,) N, a force magnitude the error estimate is
    taken relative to where |F| is smaller (for terms of a sum whose own
    force passes through zero). Returns (forces (P, 3) read-only, method used,
    relative error estimate). Identical inputs (exactly) return the identical
    cached array. One row of `offset_forces_batch`.
    """
    offs = np.atleast_2d(np.asarray(offsets, dtype=float))
    if offs.ndim != 2 or offs.shape[1] != 3:
        raise BadInput("offsets", offsets, "must be finite, shape (P, 3), in m")
    sc = None if scale is None else np.broadcast_to(np.asarray(scale, float), (len(offs),))[None, :]
    dims_s, dims_t, offs3, sc = _checked(shape_source, dims_source, shape_target, dims_target, offs[None],
                                         rtol, method, sc)
    return _cached_rows(shape_source, dims_s, shape_target, dims_t, j_source, j_target, offs3, method,
                        rtol, sc)[0]


def offset_forces_batch(shape_source: str, dims_source: Sequence[float], shape_target: str,
                        dims_target: Sequence[float], j_source: float, j_target: float,
                        offsets: np.ndarray, method: str = "auto", rtol: float = 1e-3,
                        scale: np.ndarray | None = None
                        ) -> tuple[np.ndarray, list[str], np.ndarray]:
    """`offset_forces` for D rows of offsets at once, each row its own curve.

    offsets: (D, P, 3) m; scale: optional (D, P) N. Returns (forces (D, P, 3)
    read-only, the method used per row, the error estimate per row (D,)).
    A row's result does not depend on the rows it is computed with. Closed
    forms evaluate all rows in one vectorised call; the quadrature methods
    (and auto's refinement) run row by row, each choosing its own order. A
    single row goes through the cache (exact keys); larger batches (a sweep's
    new geometries, cached by the screen per geometry) bypass it rather than
    churn it. `offset_forces_rows` with the same magnets in every row.
    """
    offs = np.asarray(offsets, dtype=float)
    D = offs.shape[0] if offs.ndim == 3 else 1
    tile = (lambda dims: np.broadcast_to(np.asarray(dims, float), (D, len(dims))))
    return offset_forces_rows(shape_source, tile(_check_shape(shape_source, dims_source, "dims_source")),
                              shape_target, tile(_check_shape(shape_target, dims_target, "dims_target")),
                              np.full(D, float(j_source)), np.full(D, float(j_target)), offs, method, rtol,
                              scale)


def offset_forces_rows(shape_source: str, dims_source: np.ndarray, shape_target: str,
                       dims_target: np.ndarray, j_source: np.ndarray, j_target: np.ndarray,
                       offsets: np.ndarray, method: str = "auto", rtol: float = 1e-3,
                       scale: np.ndarray | None = None
                       ) -> tuple[np.ndarray, list[str], np.ndarray]:
    """`offset_forces_batch` with each row its own pair of magnets (of the two shapes).

    dims_source, dims_target: (D, k) sizes (m) per row; j_source, j_target:
    (D,) T; offsets (D, P, 3) m; scale optional (D, P) N. Returns (forces
    (D, P, 3) read-only, method per row, estimate per row (D,)); row d equals
    `offset_forces` of its own magnets, bit for bit. Closed forms: one
    vectorised call for all rows (a chunk's tolerance samples, every one a new
    geometry); a single row goes through the cache.
    """
    dims_s = _check_shape_rows(shape_source, dims_source, "dims_source")
    dims_t = _check_shape_rows(shape_target, dims_target, "dims_target")
    D = len(dims_s)
    js, jt = np.asarray(j_source, float).reshape(-1), np.asarray(j_target, float).reshape(-1)
    if len(dims_t) != D or js.shape != (D,) or jt.shape != (D,):
        raise BadInput("dims_target", f"{len(dims_t)} rows", f"dims and polarizations need one row per "
                       f"offsets row ({D})")
    offs, sc = _checked_rows(shape_source, dims_s, shape_target, dims_t, offsets, rtol, method, scale)
    P = offs.shape[1]
    if D == 1:
        out = _cached_rows(shape_source, _row(dims_s, 0), shape_target, _row(dims_t, 0), js[0], jt[0], offs,
                           method, rtol, sc)
    elif _uses_closed_form(method, shape_source, shape_target, offs):
        f, err = _analytic_rows(shape_source, dims_s, shape_target, dims_t, js, jt, offs)
        f.setflags(write=False)
        return f, ["analytic"] * D, _analytic_estimate(f, err, sc)
    else:
        out = [_compute(shape_source, _row(dims_s, d), shape_target, _row(dims_t, d), float(js[d]),
                        float(jt[d]), offs[d], method, float(rtol), None if sc is None else sc[d])
               for d in range(D)]
    forces = np.stack([o[0] for o in out]) if out else np.zeros((0, P, 3))
    forces.setflags(write=False)
    return forces, [o[1] for o in out], np.array([o[2] for o in out], dtype=float)


def _uses_closed_form(method: str, shape_source: str, shape_target: str, offs: np.ndarray) -> bool:
    return parse_method(method)[0] in ("auto", "analytic") and \
        analytic_applies(shape_source, shape_target, offs.reshape(-1, 3))


def _checked(shape_source, dims_source, shape_target, dims_target, offsets, rtol, method, scale):
    """Validated (dims_s, dims_t, offsets (D, P, 3), |scale| (D, P) or None)."""
    dims_s = _check_shape(shape_source, dims_source, "dims_source")
    dims_t = _check_shape(shape_target, dims_target, "dims_target")
    offs, sc = _checked_rows(shape_source, np.array([dims_s]), shape_target, np.array([dims_t]), offsets,
                             rtol, method, scale)
    return dims_s, dims_t, offs, sc


def _checked_rows(shape_source, dims_s, shape_target, dims_t, offsets, rtol, method, scale):
    """Validated (offsets (D, P, 3), |scale| (D, P) or None) for checked dims of one row or one per row."""
    offs = np.asarray(offsets, dtype=float)
    if offs.ndim != 3 or offs.shape[2] != 3 or not np.all(np.isfinite(offs)):
        raise BadInput("offsets", "shape " + str(offs.shape), "must be finite, shape (D, P, 3), in m")
    if not (rtol > 0 and math.isfinite(rtol)):
        raise BadInput("rtol", rtol, "must be a finite number > 0")
    parse_method(method)
    if len(dims_s) not in (1, offs.shape[0]):
        raise BadInput("offsets", "shape " + str(offs.shape), f"needs one row per magnet pair ({len(dims_s)})")
    _check_no_overlap_rows(shape_source, dims_s, shape_target, dims_t, offs)
    sc = None if scale is None else np.abs(np.broadcast_to(np.asarray(scale, float), offs.shape[:2]))
    return offs, sc


def _cached_rows(shape_source, dims_s, shape_target, dims_t, j_source, j_target, offs, method, rtol,
                 sc) -> list[tuple[np.ndarray, str, float]]:
    """(forces (P, 3) read-only, method, estimate) per row of checked offsets (D, P, 3), cached per row."""
    D, P = offs.shape[:2]
    head = (shape_source, dims_s, shape_target, dims_t, float(j_source), float(j_target), method,
            float(rtol))
    keys = [_key(*head, np.ascontiguousarray(offs[d]), None if sc is None else np.ascontiguousarray(sc[d]))
            for d in range(D)]
    out: list = [_CACHE.get(k) for k in keys]
    for d in range(D):
        if out[d] is None:
            f, used, est = _compute(shape_source, dims_s, shape_target, dims_t, float(j_source),
                                    float(j_target), offs[d], method, float(rtol),
                                    None if sc is None else sc[d])
            out[d] = _CACHE.put(keys[d], (_readonly(f), used, float(est)))
    return out


def clear_cache() -> None:
    """Empty the force cache and reset its counters."""
    _CACHE.clear()


def cache_info() -> dict[str, int]:
    """{'hits', 'misses', 'size', 'maxsize'} of the force cache."""
    return _CACHE.info()


def pair_force(shape: str, dims_source: Sequence[float], dims_target: Sequence[float],
               j_source: float, j_target: float, distances: Sequence[float] | np.ndarray,
               method: str = "auto", rtol: float = 1e-3) -> ForceCurve:
    """Axial force between two coaxial magnets of one shape at centre distances.

    shape "cuboid" (dims lx, ly, lz) or "cylinder" (d, h), m; the target sits
    above the source on their common z-axis at each distance (m) in
    `distances`, both polarised along z (J in T; equal signs attract).
    Distances below (h_source + h_target)/2 overlap: BadInput("distances").
    Returns a ForceCurve with x = distances, force = attraction = -F_z on the
    target, the method used and its error estimate.
    """
    d = np.atleast_1d(np.asarray(distances, dtype=float)).ravel()
    dims_s = _check_shape(shape, dims_source, "dims_source")
    dims_t = _check_shape(shape, dims_target, "dims_target")
    if d.size == 0 or not np.all(np.isfinite(d)):
        raise BadInput("distances", d.tolist(), "must be one or more finite numbers (m)")
    touch = (dims_s[-1] + dims_t[-1]) / 2
    if np.any(d < touch * (1 - 1e-12)):
        raise BadInput("distances", d.tolist(), f"every centre distance must be at least "
                       f"(h_source + h_target)/2 = {touch:g} m (smaller distances overlap)")
    offsets = np.zeros((d.size, 3))
    offsets[:, 2] = np.maximum(d, touch)
    f, used, est = offset_forces(shape, dims_s, shape, dims_t, j_source, j_target, offsets,
                                 method, rtol)
    fz = _readonly(f[:, 2])
    return ForceCurve(x=_readonly(d), force=_readonly(-fz), fz=fz, method=used,
                      rel_error_estimate=est, kind="distance")
