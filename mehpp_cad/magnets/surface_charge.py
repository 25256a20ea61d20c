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

Near contact the source's field varies on the length scale of the gap at the
source's edges, which lie on (or over) the target face's edges for coaxial
equal magnets. A composite rule graded towards the edges ("graded") was
measured against plain Gauss-Legendre ("gauss") at equal node counts; plain
Gauss won or tied at every gap (see `rule_1d`), so it is the default.
Measured in `mehpp bench --suite forces`.

SI units throughout: lengths m, polarization T, force N.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any, Sequence

import numpy as np
from scipy.constants import mu_0 as _scipy_mu0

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
MU0 = float(_scipy_mu0)

#: 1D rules available for the face quadrature
GRADINGS = ("gauss", "graded")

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
    bounded, so "gauss" is the default of the public methods; "graded" is
    kept for the benchmark's record.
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
        raise ValueError(f"grading must be one of {GRADINGS}; instead received {grading!r}")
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
    F = (J/mu0) * sum_k w_k B(node_k).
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


def surface_force(sources: Any, shape: str, dims: Sequence[float], polarization: float,
                  positions: np.ndarray, order: int = 8, grading: str = "gauss") -> np.ndarray:
    """Force (N) on a z-magnetised target at each of P positions.

    sources: a magpylib source, list of sources or Collection (static).
    shape, dims: the target ("cuboid" (lx, ly, lz) or "cylinder" (d, h)), m,
    unrotated, its polarization `polarization` (T) along +z (negative: -z).
    positions: (P, 3) target centres, m. Returns (P, 3) forces, N.
    All P * K quadrature nodes go to magpylib in one getB call.
    """
    pos = np.atleast_2d(np.asarray(positions, dtype=float))
    nodes, weights = face_rule(shape, dims, order, grading)
    pts = (pos[:, None, :] + nodes[None, :, :]).reshape(-1, 3)
    B = _field(sources, pts).reshape(len(pos), len(nodes), 3)
    return (polarization / MU0) * np.einsum("pkc,k->pc", B, weights)


def surface_force_estimate(sources: Any, shape: str, dims: Sequence[float], polarization: float,
                           positions: np.ndarray, order: int = 8,
                           grading: str = "gauss",
                           scale: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """surface_force at `order` and a relative error estimate for it.

    The estimate compares the result with the one at order // 2 (at least 1):
    max over positions of |F_N - F_{N/2}| / |F_N|, floored at 1e-15. For a
    convergent rule this over-estimates the error of F_N (it is the error of
    the coarser result) at 1/4 to 1/2 of the extra cost of a 2N comparison.
    Both orders' nodes share one getB call.
    """
    pos = np.atleast_2d(np.asarray(positions, dtype=float))
    n_hi, w_hi = face_rule(shape, dims, order, grading)
    n_lo, w_lo = face_rule(shape, dims, max(1, order // 2), grading)
    nodes = np.concatenate([n_hi, n_lo])
    pts = (pos[:, None, :] + nodes[None, :, :]).reshape(-1, 3)
    B = _field(sources, pts).reshape(len(pos), len(nodes), 3)
    k = len(n_hi)
    f_hi = (polarization / MU0) * np.einsum("pkc,k->pc", B[:, :k], w_hi)
    f_lo = (polarization / MU0) * np.einsum("pkc,k->pc", B[:, k:], w_lo)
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
