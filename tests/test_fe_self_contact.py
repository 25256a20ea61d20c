"""The FE's self-contact (`section.fe_self_contact`): its residual is the gradient of its penalty
energy (finite differences), it pushes a penetrating node back out of the wall, and it leaves
states without a touch exactly as they were."""

from __future__ import annotations

import numpy as np
import pytest

from mehpp_cad.section import fe
from mehpp_cad.section.fe_self_contact import CAPTURE_DEPTH, LumenChain, lumen_chain, self_contact


def _slit(z_lower, step=0.5):
    """A hairpin chain (units of t) round a slit: the upper strand along z = 2 from y = 0 to 3 (the
    lumen below it), a turn out at y = 4, the lower strand back from y = 3.2 to 0.2 at z_lower (the
    lumen above it), so z_lower > 2 is an overlap of the two walls by z_lower - 2."""
    ys = np.arange(0.0, 3.0 + 1e-9, step)
    up = np.stack([ys, np.full_like(ys, 2.0)])
    turn = np.array([[4.0], [0.5 * (2.0 + z_lower)]])
    low = np.stack([ys[::-1] + 0.2, np.full_like(ys, z_lower)])   # nodes off the other's ends
    x = np.concatenate([up, turn, low], axis=1)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(x, axis=1)))])
    n = x.shape[1]
    return LumenChain(np.arange(n), np.arange(n, 2 * n), arc), x


def _ramp_energy(pen, w):
    """The integral of `fe._ramp`'s force: pen^3 / (6 w) up to w, then pen^2/2 - w pen/2 + w^2/6."""
    if pen <= 0:
        return 0.0
    return pen ** 3 / (6 * w) if pen < w else pen ** 2 / 2 - w * pen / 2 + w ** 2 / 6


def _energy(chain, x, width, penalty):
    """The contact's penalty energy by its definition, pair by pair in plain Python."""
    from mehpp_cad.section.fe_self_contact import EXCLUDED_ARC

    e = 0.0
    for s_ in range(x.shape[1]):
        for k in range(x.shape[1] - 1):
            a, b = x[:, k], x[:, k + 1]
            length = float(np.hypot(*(b - a)))
            mid = 0.5 * (chain.arc[k] + chain.arc[k + 1])
            if abs(chain.arc[s_] - mid) <= EXCLUDED_ARC + 0.5 * (chain.arc[k + 1] - chain.arc[k]):
                continue
            tau = (b - a) / length
            xi = tau @ (x[:, s_] - a) / length
            g = np.array([tau[1], -tau[0]]) @ (x[:, s_] - a)
            if 0 <= xi <= 1 and -CAPTURE_DEPTH < g < 0:
                e += penalty * _ramp_energy(-g, width)
    return e


def test_an_open_slit_has_no_contact():
    chain, x = _slit(1.9)
    r_d, r_v, rows, cols, vals, active = self_contact(chain, x, 0.01, 1e3)
    assert not active and r_d.size == 0 and vals.size == 0


def test_residual_is_the_energy_gradient_and_the_tangent_its_leading_part():
    """Walls overlapping by 0.01 t, the lower strand tilted so the pairs differ: central differences
    of the energy (pair by pair, `_energy`) against the residual; the tangent against differences
    of the residual, to the curvature terms it leaves out (~ force / segment length)."""
    chain, x = _slit(2.01)
    x = x.copy()
    n = x.shape[1]
    x[1, -7:] += 0.002 * np.arange(7)          # the lower strand tilted: overlaps 0.01-0.022 t
    width, pen_k = 0.001, 1e3
    energy = lambda xx: _energy(chain, xx, width, pen_k)    # noqa: E731
    r_d, r_v, rows, cols, vals, active = self_contact(chain, x, width, pen_k)
    assert active
    grad = np.zeros(2 * n)
    np.add.at(grad, r_d, r_v)
    flat = lambda v: np.concatenate([v[0], v[1]])   # noqa: E731  (y dofs then z dofs, as the chain's)
    unflat = lambda f: f.reshape(2, n)              # noqa: E731
    e = 1e-7
    fd = np.zeros(2 * n)
    for i in range(2 * n):
        xp, xm = flat(x).copy(), flat(x).copy()
        xp[i] += e
        xm[i] -= e
        fd[i] = (energy(unflat(xp)) - energy(unflat(xm))) / (2 * e)
    assert np.max(np.abs(fd)) > 1.0
    assert np.max(np.abs(grad - fd)) < 1e-5 * np.max(np.abs(fd))
    # the walls push apart (force = -grad): the upper wall (z > 2) up, the lower one (z < z_lower) down
    assert np.all(grad[n + 1:n + 6] < 0) and np.all(grad[2 * n - 6:2 * n - 1] > 0)
    kmat = np.zeros((2 * n, 2 * n))
    np.add.at(kmat, (rows, cols), vals)
    kfd = np.zeros((2 * n, 2 * n))
    for i in range(2 * n):
        xp, xm = flat(x).copy(), flat(x).copy()
        xp[i] += e
        xm[i] -= e
        gp, gm = np.zeros(2 * n), np.zeros(2 * n)
        d, v, *_ = self_contact(chain, unflat(xp), width, pen_k)
        np.add.at(gp, d, v)
        d, v, *_ = self_contact(chain, unflat(xm), width, pen_k)
        np.add.at(gm, d, v)
        kfd[:, i] = (gp - gm) / (2 * e)
    # measured: the left-out terms ~ 1e3 x 0.02 / 0.5 = 40 against normal stiffnesses ~ 1e3
    assert np.max(np.abs(kmat - kfd)) < 0.1 * np.max(np.abs(kfd))


def test_deep_overlaps_and_neighbours_along_the_face_are_not_paired():
    # walls overlapping by more than the capture depth: each node faces the other wall's far side
    chain, x = _slit(2.0 + 1.5 * CAPTURE_DEPTH)
    assert not self_contact(chain, x, 0.01, 1e3)[5]
    # a corner closing to 45 degrees: nodes within EXCLUDED_ARC of it are not paired with its
    # own segments, so no force appears at a bend
    ys = np.linspace(0.0, 3.0, 7)
    x = np.concatenate([np.stack([ys, np.full_like(ys, 2.0)]),
                        np.stack([3.0 - 0.5 * np.arange(1, 5) / np.sqrt(2), 2.0 - 0.5 * np.arange(1, 5) / np.sqrt(2)])],
                       axis=1)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(x, axis=1)))])
    chain = LumenChain(np.arange(x.shape[1]), np.arange(x.shape[1], 2 * x.shape[1]), arc)
    assert not self_contact(chain, x, 0.01, 1e3)[5]


def test_the_model_chain_runs_from_mid_span_round_the_corner_to_the_foot():
    from mehpp_cad.design import load_design
    from mehpp_cad.section.geometry import section_geometry

    from conftest import DESIGNS

    g = section_geometry(load_design(DESIGNS / "baseline.toml"), with_magnet=True)
    m = fe._build_model(g, fe.FEMesh(2, 2.0), self_contact=True)
    ch = m.self_chain
    loc = m.doflocs
    pos = np.stack([loc[0, ch.y_dofs], loc[1, ch.z_dofs]])
    assert np.allclose(loc[0, ch.y_dofs], loc[0, ch.z_dofs]) and np.allclose(loc[1, ch.y_dofs], loc[1, ch.z_dofs])
    d = m.dims
    assert pos[:, 0] == pytest.approx([0.0, d.h]) and pos[:, -1] == pytest.approx([d.half_b, 0.0], abs=1e-12)
    assert np.all(np.diff(ch.arc) > 0)
    steps = np.hypot(*np.diff(pos, axis=1))
    assert steps == pytest.approx(np.diff(ch.arc))          # consecutive nodes, no gaps
    assert lumen_chain(loc, m.nodal_dofs[0], m.nodal_dofs[1], d.half_b, d.h).y_dofs.size < ch.y_dofs.size
