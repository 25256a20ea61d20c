"""The cells tier's rest state: the coupled chain's stable equilibrium at the drive's low level."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from mehpp_cad.flow.integrate import consistent_pressures, rest_state
from mehpp_cad.flow.wall import SectionLaw

from test_flow_volume import B, H, Z0, Z_IN, Z_OUT, chain


def _heights(m):
    return m.heights(rest_state(m)[:m.n_cells])


def test_rest_state_of_a_linear_chain_is_the_direct_solve():
    """Linear walls: P(z) = k (z0 - z) + P0, so the coupled equilibrium solves one linear system
    (brute force, numpy) that the relaxation must land on."""
    z = np.linspace(Z_IN, Z_OUT, 41)
    k, p0 = 1.9e6, 600.0
    law = SectionLaw(z, k * (Z0 - z) + p0, Z0, Z_IN, Z_OUT, B, H)
    m = replace(chain(20, 30, True), laws=(law, law), _cache={})
    zr = _heights(m)
    kmat = m.coupling_matrix().toarray()
    p = m.drive.p_low - m.p_in
    w = np.linalg.solve(-k * np.eye(m.n_cells) + kmat, np.full(m.n_cells, p - p0))
    # measured 6e-16 m against deflections of 2e-4 m (the relaxation ends with plain Newton steps)
    np.testing.assert_allclose(zr - Z0, w, rtol=0, atol=5e-15)
    # the collars hold the ends at the printed height: the end cells lag the middle
    assert abs(w[0]) < 0.5 * abs(w[m.n_cells // 2])


def test_rest_state_of_a_bistable_chain_is_stable_and_at_the_inlet_pressure():
    m = chain(16, 24, True)
    y = rest_state(m)
    n = m.n_cells
    z = m.heights(y[:n])
    # the fluid rests at the inlet's pressure everywhere (measured 3.6e-8 Pa; uncoupled heights
    # gave end cells of tens of MPa in fine chains)
    p = consistent_pressures(m, y)
    assert np.max(np.abs(p - m.p_in)) < 3e-7
    # a stable equilibrium: the wall's stiffness diag(dP/dz) + K is negative definite
    slope = np.concatenate([m.laws[k].slope(z[m.cell_law == k]) for k in range(2)])
    eig = np.linalg.eigvalsh(0.5 * ((np.diag(slope) + m.coupling_matrix().toarray())
                                    + (np.diag(slope) + m.coupling_matrix().toarray()).T))
    assert eig.max() < 0
    # and without the coupling each cell rests at its own equilibrium, as before
    m0 = chain(16, 24, False)
    z0 = m0.heights(rest_state(m0)[:n])
    assert np.ptp(z0[m0.cell_law == 1]) == 0.0
