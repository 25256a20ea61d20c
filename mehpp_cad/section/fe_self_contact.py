"""The FE's self-contact: the rectangular tube's lumen face against itself (units of t and mu).

Past touchdown the side wall, compressed by the chamber pressure, folds into the
corner lobe and meets the upper wall's lumen face. Without this contact the FE lets
it pass through that wall, and the lumen's measures (area, conductance) read a
self-crossing face.

Node-to-segment penalty, two-pass: every node of the lumen face's chain (mid-span,
along the upper wall's inner face, round the corner, down the side wall's inner face
to the foot on the mirror plane; Q2 mid-side nodes included, so the segments are the
chords between consecutive nodes) against every segment of the same chain farther
than EXCLUDED_ARC along it. For a node x_s over a segment x_a -> x_b (unit tangent
tau, normal n into the lumen, projection xi in [0, 1]) the gap is
g = n . (x_s - x_a), and its first variation is exactly
dg = n . (dx_s - (1 - xi) dx_a - xi dx_b). A penetration -g > 0, no deeper than
CAPTURE_DEPTH (nodes farther behind a segment face the wall's other side), is
pushed back by the section FE's node penalty through the same C1 switch-on
(`fe._ramp`). The tangent keeps the N N^T term only (the curvature terms scale with
the penetration, ~1e-4 t here): Newton still converges, a little slower at onset.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["NAME", "EXCLUDED_ARC", "CAPTURE_DEPTH", "LumenChain", "lumen_chain", "chain_positions",
           "self_contact", "deepest_penetration"]

NAME = "lumen face against itself"
EXCLUDED_ARC = 0.5       #: a node is not paired with segments nearer along the face (units of t)
CAPTURE_DEPTH = 1.0      #: deepest penetration read as contact (units of t)


@dataclass(frozen=True)
class LumenChain:
    """The lumen face's nodes in order: their y and z dofs and reference arc length (t)."""

    y_dofs: np.ndarray
    z_dofs: np.ndarray
    arc: np.ndarray


def lumen_chain(doflocs: np.ndarray, y_dofs: np.ndarray, z_dofs: np.ndarray, half_b: float,
                h: float, tol: float = 1e-9) -> LumenChain:
    """The chain of a rectangular lumen's face (z = h for y <= b/2, then y = b/2 down to 0),
    from the nodes' y and z dof sets (each node's pair matched by location)."""
    zy = {(round(float(doflocs[0, d]), 9), round(float(doflocs[1, d]), 9)): int(d) for d in z_dofs}
    upper, side = [], []
    for d in y_dofs:
        y, z = float(doflocs[0, d]), float(doflocs[1, d])
        if abs(z - h) < tol and y <= half_b + tol:
            upper.append((y, int(d)))
        elif abs(y - half_b) < tol and z < h - tol:
            side.append((z, int(d)))
    upper.sort()
    side.sort(reverse=True)
    yd = [d for _, d in upper] + [d for _, d in side]
    zd = [zy[(round(float(doflocs[0, d]), 9), round(float(doflocs[1, d]), 9))] for d in yd]
    arc = np.array([y for y, _ in upper] + [half_b + (h - z) for z, _ in side])
    return LumenChain(np.array(yd, dtype=int), np.array(zd, dtype=int), arc)


def chain_positions(chain: LumenChain, doflocs: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The chain's current node positions (2, n), reference plus displacement u (units of t)."""
    return np.stack([doflocs[0, chain.y_dofs] + u[chain.y_dofs], doflocs[1, chain.z_dofs] + u[chain.z_dofs]])


def _pairs(chain: LumenChain, x: np.ndarray):
    """The captured (node, segment) pairs of positions x (2, n): their indices, xi, gap g (< 0)
    and the segments' normals into the lumen."""
    a, b = x[:, :-1], x[:, 1:]
    seg = b - a
    length = np.hypot(seg[0], seg[1])
    safe = np.where(length > 0, length, 1.0)
    tau = seg / safe
    normal = np.array([tau[1], -tau[0]])          # into the lumen: the chain runs with it on the right
    d = x[:, :, None] - a[:, None, :]             # (2, node, segment)
    xi = np.einsum("in,isn->sn", tau, d) / safe
    g = np.einsum("in,isn->sn", normal, d)
    seg_arc = 0.5 * (chain.arc[:-1] + chain.arc[1:])
    far = np.abs(chain.arc[:, None] - seg_arc[None, :]) > EXCLUDED_ARC + 0.5 * np.diff(chain.arc)[None, :]
    hit = far & (xi >= 0.0) & (xi <= 1.0) & (g < 0.0) & (g > -CAPTURE_DEPTH) & (length > 0)[None, :]
    s_idx, k_idx = np.nonzero(hit)
    return s_idx, k_idx, xi[s_idx, k_idx], g[s_idx, k_idx], normal[:, k_idx]


def deepest_penetration(chain: LumenChain, x: np.ndarray) -> float:
    """The largest penetration -g of a node into another part of the face (units of x; 0 if none)."""
    g = _pairs(chain, x)[3]
    return float(-g.min()) if g.size else 0.0


def self_contact(chain: LumenChain, x: np.ndarray, width: float, penalty: float):
    """(residual dofs, residual values, tangent rows, cols, values, active) of the contact.

    x: current positions (2, n) of the chain's nodes (units of t); width: the switch-on width
    (units of t); penalty: per node (units of mu). The residual is to be added at the dofs."""
    from .fe import _ramp

    s_idx, k_idx, xi, g, nrm = _pairs(chain, x)
    empty = np.zeros(0, int)
    if s_idx.size == 0:
        return empty, np.zeros(0), empty, empty, np.zeros(0), False
    force, stiff = _ramp(-g, width)
    w = np.stack([np.ones_like(force), -(1.0 - xi), -xi])   # (3, m)
    nodes = np.stack([s_idx, k_idx, k_idx + 1])  # (3, m)
    dofs = np.stack([chain.y_dofs[nodes], chain.z_dofs[nodes]], axis=1)   # (3, 2, m)
    grad = w[:, None, :] * nrm[None, :, :]        # dg/dx at those dofs (3, 2, m)
    # energy penalty * R(pen), pen = -g: the residual is dE/dx = -penalty * R'(pen) dg/dx
    r_dofs = dofs.reshape(6, -1)
    r_vals = (-penalty * force[None, :] * grad.reshape(6, -1))
    gg = grad.reshape(6, -1)
    k_vals = penalty * stiff[None, None, :] * gg[:, None, :] * gg[None, :, :]
    rows = np.broadcast_to(r_dofs[:, None, :], (6, 6, r_dofs.shape[1]))
    cols = np.broadcast_to(r_dofs[None, :, :], (6, 6, r_dofs.shape[1]))
    return r_dofs.ravel(), r_vals.ravel(), rows.ravel(), cols.ravel(), k_vals.ravel(), True
