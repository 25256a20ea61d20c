"""Force on a uniformly magnetised target by its surface magnetic charges.

A target magnet with uniform polarization J along z carries no volume charge;
its magnetic surface charge is sigma = M.n = +-J/mu0 on its top and bottom
faces (zero on the sides). The force on it in the field B of the sources is

    F = integral over the charged faces of sigma * B dA.

B is taken from magpylib (any sources: magnets, currents, collections) at the
nodes of a quadrature rule on the two faces: a tensor Gauss-Legendre rule on a
cuboid's rectangles, a polar rule (Gauss-Legendre in r, trapezoid in phi) on a
cylinder's discs. The nodes of every target position are stacked into ONE
getB call, so a whole force curve costs one field evaluation.

Near contact the source's field is near-singular along the source's edges
(B_x, B_y grow like log(1/distance) and B_z has a step of width ~ the gap).
Two remedies were measured (5 x 5 x 2 mm N52 cuboids, max relative error of
the force vector):

- crowding nodes towards the target face's own edges ("graded", a composite
  rule at equal node count): no better than plain Gauss-Legendre at any gap,
  for coaxial pairs the source's edges lie over the target's edges, where
  Gauss nodes already crowd (spacing ~ 1/order^2) -- so not the default;
- splitting the target face into panels at the source's edge lines that cross
  it ("split", the default; cuboid sources and targets): where a source edge
  runs across the face, e.g. a target offset by half its length, Gauss on
  the whole face converges like 1/order (order 32: 4.5e-2 at contact,
  5.7e-3 at a 0.1 mm gap); split panels give 8.1e-4 at contact and 2.0e-9
  at 0.1 mm. Where no edge crosses a face (coaxial pairs, the array's
  neighbours) "split" is exactly "gauss".

What stays slow: an edge lying exactly in the face plane at contact (a
touching pair offset sideways) gives a log singularity at a panel end, and
the error falls only like 1/order^2 (order 32: ~1e-3); the N vs N/2 estimate
reports it. Measured in `mehpp bench --suite forces` and tests.

SI units throughout: lengths m, polarization T, force N.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any, Sequence

import numpy as np
from mehpp_cad.magnets.constants import MU_0 as _MU_0

__all__ = [
    "MU0",
    "GRADINGS",
    "rule_1d",
    "face_rule",
    "surface_force",
    "surface_force_estimate",
    "relative_difference",
]

#: vacuum permeability (T m / A): scipy's CODATA value, the one the closed
#: forms use (magpylib's own differs in the 10th digit; the field B of a
#: magnet given by its polarization does not depend on it)
MU0 = float(_MU_0)

#: rules available for the face quadrature (see rule_1d and surface_force)
GRADINGS = ("gauss", "graded", "split")

#: width of the graded rule's edge panel, as a fraction of the half side
EDGE_PANEL = 0.2

#: node budget per chunk of getB (points); keeps memory below ~100 MB
_CHUNK = 2_000_000


@lru_cache(maxsize=64)
def _gauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return x, w


@lru_cache(maxsize=64)
def rule_1d(order: int, grading: str = "gauss") -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights on [-1, 1] for a face side; read-only arrays.

    "gauss": the order-point Gauss-Legendre rule.
    "graded": a composite rule with the same node count (for order a
    multiple of 4): each half side is cut into an edge panel (EDGE_PANEL of
    the half side) and the rest, each with order // 4 Gauss points, so that
    nodes crowd towards the edges where the source's field has its edge layer.

    Measured (5x5x2 mm N52 cuboid pair, gaps 0..20 mm, same node count):
    plain Gauss is as good or better at every gap -- its nodes already crowd
    towards the ends (spacing ~1/order^2) and at contact the z-field is
    bounded; "graded" is kept for the benchmark's record. The default of
    surface_force is "split" (module docstring), which is "gauss" per panel.
    """
    if order < 1:
        raise ValueError(f"quadrature order must be at least 1; instead received {order}")
    if grading == "gauss":
        x, w = _gauss(order)
    elif grading == "graded":
        # per half side: panels [edge, EDGE_PANEL) and [EDGE_PANEL, centre]
        npp = max(1, order // 4)
        g, gw = _gauss(npp)
        breaks = np.array([0.0, EDGE_PANEL, 1.0])  # distance from the edge / half side
        t = np.concatenate([lo + (hi - lo) * (g + 1) / 2 for lo, hi in zip(breaks[:-1], breaks[1:])])
        tw = np.concatenate([(hi - lo) / 2 * gw for lo, hi in zip(breaks[:-1], breaks[1:])])
        x = np.concatenate([-(1 - t), 1 - t])
        w = np.concatenate([tw, tw])
        idx = np.argsort(x)
        x, w = x[idx], w[idx]
    else:
        raise ValueError(f"grading must be 'gauss' or 'graded'; instead received {grading!r}")
    x = np.array(x, dtype=float)
    w = np.array(w, dtype=float)
    x.setflags(write=False)
    w.setflags(write=False)
    return x, w


def face_rule(shape: str, dims: Sequence[float], order: int,
              grading: str = "gauss") -> tuple[np.ndarray, np.ndarray]:
    """Quadrature nodes on the target's two charged faces and signed weights.

    shape "cuboid": dims (lx, ly, lz) m; "cylinder": dims (diameter, height) m.
    Returns nodes (K, 3) relative to the target centre (m) and weights (K,)
    in m^2 carrying the outward normal's z-sign (+ top, - bottom), so that
    F = (J/mu0) * sum_k w_k B(node_k). grading: "gauss" or "graded" (the
    source-dependent "split" rule is built in surface_force).
    """
    x1, w1 = rule_1d(order, grading)
    if shape == "cuboid":
        lx, ly, lz = (float(v) for v in dims)
        X, Y = np.meshgrid(x1 * lx / 2, x1 * ly / 2, indexing="ij")
        W = np.outer(w1 * lx / 2, w1 * ly / 2)
        half = lz / 2
    elif shape == "cylinder":
        diameter, height = (float(v) for v in dims)
        radius = diameter / 2
        # r on [0, R]: the 1D rule mapped from [-1, 1]; the graded rule also
        # grades towards r = 0, harmless (the integrand is smooth there).
        r = (x1 + 1) / 2 * radius
        wr = w1 * radius / 2 * r
        nphi = max(4, 2 * order)
        phi = (np.arange(nphi) + 0.5) * 2 * math.pi / nphi
        R, P = np.meshgrid(r, phi, indexing="ij")
        X, Y = R * np.cos(P), R * np.sin(P)
        W = np.repeat(wr[:, None], nphi, axis=1) * (2 * math.pi / nphi)
        half = height / 2
    else:
        raise ValueError(f"shape must be 'cuboid' or 'cylinder'; instead received {shape!r}")
    xy = np.c_[X.ravel(), Y.ravel()]
    k = len(xy)
    nodes = np.empty((2 * k, 3))
    nodes[:k, :2] = xy
    nodes[:k, 2] = half
    nodes[k:, :2] = xy
    nodes[k:, 2] = -half
    weights = np.concatenate([W.ravel(), -W.ravel()])
    return nodes, weights


def _field(sources: Any, points: np.ndarray) -> np.ndarray:
    import magpylib as magpy

    out = np.empty_like(points)
    for s in range(0, len(points), _CHUNK):
        pts = points[s:s + _CHUNK]
        B = magpy.getB(sources, pts, sumup=True, squeeze=True)
        out[s:s + _CHUNK] = np.reshape(B, pts.shape)
    return out


def _cuboid_boxes(sources: Any) -> np.ndarray:
    """(B, 6) centres and half sides (m) of the static, unrotated Cuboid sources."""
    import magpylib as magpy

    items = sources if isinstance(sources, (list, tuple)) else [sources]
    flat = []
    for item in items:
        flat += list(item.sources_all) if isinstance(item, magpy.Collection) else [item]
    boxes = []
    for src in flat:
        if not isinstance(src, magpy.magnet.Cuboid):
            continue
        pos = np.atleast_2d(src.position)
        rot = src.orientation.as_matrix().reshape(-1, 3, 3)
        if len(pos) != 1 or not np.allclose(rot[0], np.eye(3), atol=1e-12):
            continue
        boxes.append(np.r_[pos[0], 0.5 * np.asarray(src.dimension, float)])
    return np.array(boxes).reshape(-1, 6)


#: breaks closer than this (in half sides) to a face edge or to each other
#: are merged: a sliver panel would put nodes right on a source edge, where
#: the field is singular, for a negligible share of the face
_SNAP = 1e-6


def _snap_breaks(r: np.ndarray) -> np.ndarray:
    """Sorted breaks (P, E) clipped to [-1, 1], slivers merged (see _SNAP)."""
    r = np.sort(np.clip(r, -1.0, 1.0), axis=1)
    r = np.where(r < -1 + _SNAP, -1.0, np.where(r > 1 - _SNAP, 1.0, r))
    for j in range(1, r.shape[1]):
        close = r[:, j] - r[:, j - 1] < _SNAP
        r[:, j] = np.where(close, r[:, j - 1], r[:, j])
    return r


def _split_axis(order: int, breaks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Composite Gauss rule on [-1, 1] per position, panels split at `breaks`.

    breaks: (P, E) in [-1, 1] (a break at +-1 makes an empty panel, whose
    nodes get zero weight). Returns nodes and weights, each (P, (E+1) order).
    """
    g, gw = _gauss(order)
    ones = np.ones((len(breaks), 1))
    b = np.sort(np.concatenate([-ones, breaks, ones], axis=1), axis=1)
    lo, hi = b[:, :-1, None], b[:, 1:, None]
    x = lo + (hi - lo) * (g + 1) / 2
    w = (hi - lo) / 2 * gw
    return x.reshape(len(b), -1), w.reshape(len(b), -1)


def _split_nodes(sources: Any, dims: Sequence[float], pos: np.ndarray,
                 order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Per-position nodes on a cuboid target's faces, split at the source edges.

    Every unrotated Cuboid source whose z-extent comes within half the
    target's larger side of the target contributes its x and y edge lines as
    panel breaks on both faces (where they cross the face): the source field
    is near-singular along those lines at small gaps, and Gauss converges
    fast on each smooth piece. Returns (points (M, 3), weights (M,), owner
    position index (M,)) or None when no break falls inside any face.
    """
    lx, ly, lz = (float(v) for v in dims)
    boxes = _cuboid_boxes(sources)
    if len(boxes) == 0:
        return None
    reach = max(lx, ly) / 2
    gap = np.abs(boxes[None, :, 2] - pos[:, None, 2]) - boxes[None, :, 5] - lz / 2  # (P, B)
    near = gap < reach
    bx = np.concatenate([boxes[:, 0] - boxes[:, 3], boxes[:, 0] + boxes[:, 3]])  # (2B,)
    by = np.concatenate([boxes[:, 1] - boxes[:, 4], boxes[:, 1] + boxes[:, 4]])
    near2 = np.concatenate([near, near], axis=1)
    rx = np.where(near2, (bx[None, :] - pos[:, None, 0]) / (lx / 2), 1.0)
    ry = np.where(near2, (by[None, :] - pos[:, None, 1]) / (ly / 2), 1.0)
    rx, ry = _snap_breaks(rx), _snap_breaks(ry)
    if np.all(np.abs(rx) == 1.0) and np.all(np.abs(ry) == 1.0):
        return None
    x, wx = _split_axis(order, rx)
    y, wy = _split_axis(order, ry)
    P, kx, ky = len(pos), x.shape[1], y.shape[1]
    W = (wx[:, :, None] * wy[:, None, :] * (lx * ly / 4)).reshape(P, -1)
    X = np.broadcast_to(x[:, :, None] * (lx / 2), (P, kx, ky)).reshape(P, -1)
    Y = np.broadcast_to(y[:, None, :] * (ly / 2), (P, kx, ky)).reshape(P, -1)
    keep = W > 0
    owner = np.nonzero(keep)[0]
    xy = np.c_[X[keep], Y[keep]] + pos[owner, :2]
    w = W[keep]
    pts = np.concatenate([np.c_[xy, pos[owner, 2] + lz / 2], np.c_[xy, pos[owner, 2] - lz / 2]])
    return pts, np.concatenate([w, -w]), np.concatenate([owner, owner])


def _nodes(sources: Any, shape: str, dims: Sequence[float], pos: np.ndarray, order: int,
           grading: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All quadrature points (M, 3), signed weights (M,) and owner positions (M,)."""
    if grading == "split":
        if shape == "cuboid":
            got = _split_nodes(sources, dims, pos, order)
            if got is not None:
                return got
        grading = "gauss"  # nothing to split at (or a disc target): plain Gauss
    nodes, weights = face_rule(shape, dims, order, grading)
    pts = (pos[:, None, :] + nodes[None, :, :]).reshape(-1, 3)
    owner = np.repeat(np.arange(len(pos)), len(nodes))
    return pts, np.tile(weights, len(pos)), owner


def _integrate(B: np.ndarray, w: np.ndarray, owner: np.ndarray, n_pos: int,
               polarization: float) -> np.ndarray:
    out = np.empty((n_pos, 3))
    for c in range(3):
        out[:, c] = np.bincount(owner, weights=B[:, c] * w, minlength=n_pos)
    return (polarization / MU0) * out


def surface_force(sources: Any, shape: str, dims: Sequence[float], polarization: float,
                  positions: np.ndarray, order: int = 8, grading: str = "split") -> np.ndarray:
    """Force (N) on a z-magnetised target at each of P positions.

    sources: a magpylib source, list of sources or Collection (static).
    shape, dims: the target ("cuboid" (lx, ly, lz) or "cylinder" (d, h)), m,
    unrotated, its polarization `polarization` (T) along +z (negative: -z).
    positions: (P, 3) target centres, m. Returns (P, 3) forces, N.
    grading: "split" (default): order-point Gauss per axis, and for a cuboid
    target the faces are cut into panels at the x and y edge lines of nearby
    unrotated Cuboid sources that cross them, order points per panel (where
    no edge crosses a face this is plain "gauss"); "gauss": order x order
    Gauss per face; "graded": see rule_1d.
    All quadrature points of all P positions go to magpylib in one getB call.
    """
    pos = np.atleast_2d(np.asarray(positions, dtype=float))
    pts, w, owner = _nodes(sources, shape, dims, pos, order, grading)
    return _integrate(_field(sources, pts), w, owner, len(pos), polarization)


def surface_force_estimate(sources: Any, shape: str, dims: Sequence[float], polarization: float,
                           positions: np.ndarray, order: int = 8,
                           grading: str = "split",
                           scale: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """surface_force at `order` and a relative error estimate for it.

    The estimate compares the result with the one at order // 2 (at least 1):
    max over positions of |F_N - F_{N/2}| / |F_N|, floored at 1e-15. For a
    convergent rule this over-estimates the error of F_N (it is the error of
    the coarser result) at 1/4 to 1/2 of the extra cost of a 2N comparison.
    scale: optional (P,) N, a floor for |F_N| in the denominator (for terms
    whose own force passes through zero). Both orders share one getB call.
    """
    pos = np.atleast_2d(np.asarray(positions, dtype=float))
    p_hi, w_hi, o_hi = _nodes(sources, shape, dims, pos, order, grading)
    p_lo, w_lo, o_lo = _nodes(sources, shape, dims, pos, max(1, order // 2), grading)
    B = _field(sources, np.concatenate([p_hi, p_lo]))
    f_hi = _integrate(B[:len(p_hi)], w_hi, o_hi, len(pos), polarization)
    f_lo = _integrate(B[len(p_hi):], w_lo, o_lo, len(pos), polarization)
    return f_hi, relative_difference(f_hi, f_lo, scale)


def relative_difference(f: np.ndarray, g: np.ndarray, scale: np.ndarray | None = None) -> float:
    """max_p |f_p - g_p| / max(|f_p|, scale_p) over positions p (vector norms), >= 1e-15."""
    num = np.linalg.norm(f - g, axis=-1)
    den = np.linalg.norm(f, axis=-1)
    if scale is not None:
        den = np.maximum(den, scale)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(den > 0, num / np.where(den > 0, den, 1.0), np.where(num > 0, np.inf, 0.0))
    return float(max(np.max(rel, initial=0.0), 1e-15))
