"""The FE symmetry check: the stability of the traced path against the modes the mirror planes exclude.

Independent references: the even-even block (the quarter model's own) under pressure control must be
unstable exactly where the displacement-controlled path has dp/dz > 0; a rigid motion has no strain
energy, so at rest each odd block's unheld lowest eigenvalue is zero to rounding and the held one is not.
Small meshes (2 elements through t), few heights: seconds each.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DESIGNS

from mehpp_cad.design import load_design
from mehpp_cad.screen import magnet_curves
from mehpp_cad.section.geometry import section_geometry

pytest.importorskip("skfem")


@pytest.fixture(scope="module")
def baseline():
    d = load_design(DESIGNS / "baseline.toml")
    return d, magnet_curves(d)


def test_the_symmetric_block_is_unstable_exactly_where_the_path_rises(baseline):
    """Weakened magnets (0.4 of the baseline's forces) give the right section's inward path both
    signs of dp/dz: stable near z0, unstable near z_in where the magnets' pull grows. The
    pressure-controlled tangent's lowest eigenvalue, with the magnet force's height derivative in
    it, changes sign with -dp/dz (measured: every height agrees, the two nearest a sign change have
    dp/dz = -0.01 and +0.02 MPa/m and eigenvalues +0.04 and -0.6 of the one at z0)."""
    from mehpp_cad.section.fe import FEMesh
    from mehpp_cad.section.fe_symmetry import SYMMETRIC, fe_symmetry_check

    d, c = baseline
    g = section_geometry(d, with_magnet=True)
    sel = np.flatnonzero(c.z <= g.z0 + 1e-12)[::3]
    chk = fe_symmetry_check(g, c.z[sel], 0.4 * c.opening[sel] / d.inner.pitch,
                            0.4 * c.closing[sel] / d.inner.pitch, mesh=FEMesh(2), modes=(SYMMETRIC,))
    slope = np.gradient(chk.p, chk.z)
    clear = np.abs(slope) > 0.05 * np.abs(slope).max()
    assert (slope[clear] > 0).any() and (slope[clear] < 0).any()      # both kinds present
    assert np.array_equal(chk.unstable(SYMMETRIC)[clear], slope[clear] > 0)


def test_odd_blocks_admit_exactly_their_rigid_motion_at_rest(baseline):
    """Unloaded, undeformed: the odd blocks' lowest eigenvalue is a rigid motion's (zero energy:
    0 to rounding, measured <= 9.6e-7 of the next, the rotation's; the translations' 8e-8) unless
    it is held, which leaves the next one (to 2e-6); the even-even block has none."""
    from scipy.linalg import eigh

    from mehpp_cad.section import fe
    from mehpp_cad.section import fe_symmetry as fs

    d, _ = baseline
    g = section_geometry(d, with_magnet=True)
    m = fe._build_model(g, fe.FEMesh(2))
    u = np.zeros(m.n_u)
    s = fe._State(g.z0 / g.thickness, u, np.zeros(m.n_q), 0.0, {})
    _, k, _, _ = fe._Solver(m, 0.0, True)._residual(s, 0.0)
    cy, cz = fs._components(m)
    for mode in fs.MODES:
        free, q, kind = fs._block_dofs(m, mode, cy, cz)
        kk = k.toarray()
        qi = q + m.n_u
        schur = kk[np.ix_(free, free)] - kk[np.ix_(free, qi)] @ np.linalg.solve(kk[np.ix_(qi, qi)], kk[np.ix_(qi, free)])
        w = eigh(0.5 * (schur + schur.T), eigvals_only=True, subset_by_index=[0, 1])
        held = fs._lowest(k, m.n_u, free, q, None if kind is None else fs._rigid_motion(m, kind, u, cy, cz))
        if mode is fs.SYMMETRIC:
            assert kind is None and w[0] > 1e-6 and held == pytest.approx(w[0], rel=1e-6)
        else:
            assert kind is not None and abs(w[0]) < 1e-5 * w[1]
            assert held == pytest.approx(w[1], rel=2e-5)      # holding it leaves the next one
