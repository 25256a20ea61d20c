"""The quasi-static limit: sections on their hysteresis branches, strokes split by the resistances.

Assumptions (the limit f -> 0 of the lumped tier with rigid contacts and no
inertance effects): the fluid pressure is negligible against the section
pressures, so each section's height follows the chamber pressure on its
hysteresis path (`follow_branch`: moving inward while p exceeds the law,
outward while the law exceeds p, stopping at the first equilibrium or stop);
a snap-through happens at the loop's switching pressure. Every volume change
dV_k of a cell is a flow source at its node that the instantaneous resistive
network of `network` (the same upwind face rule) splits between the inlet and
outlet reservoirs; for one moving section k in the series chain the share
reaching the outlet is

    s_k = R_up,k / (R_up,k + R_down,k),

R_up,k the resistance from node k to the inlet reservoir and R_down,k to the
outlet (each face's conductance that of the cell the flow leaves). The net
outlet volume per cycle is then the closed form

    V_net = - sum_k  oint s_k(z) dV_k,

a line integral along the quasi-static path (evaluated here by the midpoint
rule on the finely sampled path; the ideal-section test integrates it
analytically). Zero back-pressure only: with one, the steady leak through the
chain depends on time, not just the path. Transient re-distribution during a snap (compliance of the
other section, line inertance) is outside this limit; the dynamic tiers
contain it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .network import PumpModel
from .wall import SectionLaw

__all__ = ["follow_branch", "QuasiStaticCycle", "quasi_static_cycle", "outlet_volumes"]



def follow_branch(law: SectionLaw, z_start: float, p: float) -> float:
    """The equilibrium reached from z_start when the transmural pressure is set to p (m)."""
    zs, ps = law.fine_table()
    i = int(np.clip(np.searchsorted(zs, z_start), 0, zs.size - 1))
    p_here = float(np.interp(z_start, zs, ps))
    if p > p_here:       # pushed inward: first z' <= z_start with P(z') >= p
        below = np.nonzero(ps[:i + 1] >= p)[0]
        if below.size == 0:
            return law.z_in
        j = below[-1]
        if j + 1 <= i and ps[j] != ps[j + 1]:
            return float(zs[j] + (p - ps[j]) * (zs[j + 1] - zs[j]) / (ps[j + 1] - ps[j]))
        return float(zs[j])
    if p < p_here:       # pulled outward: first z' >= z_start with P(z') <= p
        above = np.nonzero(ps[i:] <= p)[0]
        if above.size == 0:
            return law.z_out
        j = i + above[0]
        if j - 1 >= i and ps[j] != ps[j - 1]:
            return float(zs[j - 1] + (p - ps[j - 1]) * (zs[j] - zs[j - 1]) / (ps[j] - ps[j - 1]))
        return float(zs[j])
    return float(z_start)


def _face_resistances(model: PumpModel, g: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """(M, N+1) face resistances for potentials phi (M, N) with the upwind rule of `network`."""
    m = phi.shape[0]
    zero = np.zeros((m, 1))
    ext = np.concatenate([zero, phi, zero], axis=1)          # reservoirs at 0
    dp = ext[:, :-1] - ext[:, 1:]                            # (M, N+1), + = flow left to right
    mid = 0.5 * (model.dx[:-1] + model.dx[1:])
    g_int = np.where(dp[:, 1:-1] >= 0.0, g[:, :-1], g[:, 1:])
    r = np.empty((m, model.n_cells + 1))
    r[:, 1:-1] = mid / g_int
    r[:, 0] = model.inlet.resistance + np.where(dp[:, 0] < 0.0, 0.5 * model.dx[0] / g[:, 0], 0.0)
    r[:, -1] = model.outlet.resistance + np.where(dp[:, -1] > 0.0, 0.5 * model.dx[-1] / g[:, -1], 0.0)
    return r


def outlet_volumes(model: PumpModel, z: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """Outlet volume (M,) of the resistive network with sources -dv (M, N) at heights z (M, N).

    The upwind directions are found by fixed-point iteration from the
    all-downstream guess (a few passes; a source pattern fixes them).
    """
    g = model.conductance(z)
    n = model.n_cells
    src = -dv
    phi = np.zeros_like(src)
    phi = phi + src  # any guess with the sources' signs
    for _ in range(6):
        r = _face_resistances(model, g, phi)
        c = 1.0 / r
        a = np.zeros((src.shape[0], n, n))
        idx = np.arange(n)
        a[:, idx, idx] = c[:, :-1] + c[:, 1:]
        a[:, idx[:-1], idx[1:]] = -c[:, 1:-1]
        a[:, idx[1:], idx[:-1]] = -c[:, 1:-1]
        new = np.linalg.solve(a, src[..., None])[..., 0]
        if np.array_equal(np.sign(np.diff(np.concatenate([np.zeros((len(new), 1)), new, np.zeros((len(new), 1))], axis=1), axis=1)),
                          np.sign(np.diff(np.concatenate([np.zeros((len(phi), 1)), phi, np.zeros((len(phi), 1))], axis=1), axis=1))):
            phi = new
            break
        phi = new
    return phi[:, -1] / r[:, -1]


@dataclass(frozen=True)
class QuasiStaticCycle:
    """The quasi-static cycle of a pump model (SI): path samples and the volumes."""

    p: np.ndarray           #: chamber pressure along the path (Pa): up, then down
    z: np.ndarray           #: (N, M) heights along the path
    strokes: np.ndarray     #: (N,) max - min cell volume (m^3)
    net_out: float          #: net outlet volume per cycle (m^3), + = towards the outlet
    fwd_out: float          #: forward outlet volume per cycle (m^3)
    fwd_in: float           #: forward inlet volume per cycle (m^3)


def quasi_static_cycle(model: PumpModel, samples: int = 401) -> QuasiStaticCycle:
    """The closed-form quasi-static cycle between the drive's levels (see the module docstring).

    Snaps are resolved as dense straight segments of z at the switching pressure.
    """
    from .branch_kernel import walk_branches

    n = model.n_cells
    lo, hi = model.drive.p_low - model.p_in, model.drive.p_high - model.p_in
    up = np.linspace(lo, hi, samples)
    path_p = np.concatenate([up, up[::-1][1:]])
    z = np.empty(n)
    for i in range(n):
        z[i] = follow_branch(model.laws[model.cell_law[i]], model.laws[model.cell_law[i]].z_out, lo)
    tables = [law.fine_table() for law in model.laws]
    zt, pt = np.array([t[0] for t in tables]), np.array([t[1] for t in tables])
    z_in = np.array([law.z_in for law in model.laws], float)
    z_out = np.array([law.z_out for law in model.laws], float)
    law_of = np.asarray(model.cell_law, np.int64)
    # two cycles: the first settles the state reached from rest
    for _ in range(2):
        eq = walk_branches(zt, pt, z_in, z_out, law_of, z, path_p)
        z = eq[:, -1].copy()
    # a snap: intermediate points along it, so the share is integrated along the jump
    jumps = np.minimum(400, np.ceil(np.max(np.abs(np.diff(eq, axis=1)), axis=0) / 2e-6)).astype(int)
    cols, pcols, last = [], [], 0
    for k in np.nonzero(jumps >= 2)[0] + 1:          # the step eq[:, k - 1] -> eq[:, k]
        cols.append(eq[:, last:k])
        pcols.append(path_p[last:k])
        f = np.linspace(0.0, 1.0, jumps[k - 1] + 1)[1:-1]
        cols.append((1.0 - f)[None, :] * eq[:, k - 1, None] + f[None, :] * eq[:, k, None])
        pcols.append(np.full(f.size, path_p[k]))
        last = k
    cols.append(eq[:, last:])
    pcols.append(path_p[last:])
    zs, ps = np.concatenate(cols, axis=1), np.concatenate(pcols)
    Z = zs
    V = model.volumes(Z)
    dV = np.diff(V, axis=1)
    z_mid = 0.5 * (Z[:, 1:] + Z[:, :-1])     # midpoint rule along the path
    q_out = outlet_volumes(model, z_mid.T, dV.T)
    q_in = q_out + dV.sum(axis=0)           # continuity per path step
    return QuasiStaticCycle(p=np.array(ps), z=Z, strokes=V.max(axis=1) - V.min(axis=1),
                            net_out=float(q_out.sum()), fwd_out=float(q_out[q_out > 0].sum()),
                            fwd_in=float(q_in[q_in > 0].sum()))
