"""The magnet-free section past touchdown (`section.fe_touchdown`): the same equilibria as the
section FE before touchdown, and the lumen still open after it (coarse mesh: seconds)."""

from __future__ import annotations

import numpy as np
import pytest

from mehpp_cad.design import load_design
from mehpp_cad.errors import BadInput
from mehpp_cad.flow.duct import rect_duct_conductance
from mehpp_cad.section.fe import FEMesh, fe_section_curve
from mehpp_cad.section.fe_touchdown import touchdown_path
from mehpp_cad.section.geometry import section_geometry

from conftest import DESIGNS

MESH = FEMesh(2, 2.0)


@pytest.fixture(scope="module")
def baseline_path():
    g = section_geometry(load_design(DESIGNS / "baseline.toml"), with_magnet=False)
    return g, touchdown_path(g, np.array([2.99, 2.10, 1.80, 1.56]) * 1e-3, MESH)


def test_before_touchdown_it_is_the_section_fes_equilibrium(baseline_path):
    g, r = baseline_path
    free = ~r.touching
    assert free.sum() >= 2
    # the same model driven by the mid-span instead: the same states (measured 3e-15 relative)
    p_fe = fe_section_curve(g, r.mid_height[free], mesh=MESH, error_estimate=False).p
    assert r.p[free] == pytest.approx(p_fe, rel=1e-9)


def test_the_lumen_is_not_sealed_at_touchdown(baseline_path):
    g, r = baseline_path
    rest = 2 * g.lumen_width * g.half_opening
    assert np.all(np.diff(r.p) > 0) and np.all(np.diff(r.area) < 0)     # squeezed as p rises
    assert r.touching[-1] and not r.touching[0]
    # past touchdown, at about 3 and 6 times the touchdown pressure (1.9 kPa), the corners are
    # still open: measured 29.8 % and 23.5 % of the rest area on this mesh (28.2 / 21.6 % at the
    # default mesh), conducting 4.9 % and 3.0 % of the open lumen (exact Poiseuille)
    after = r.touching
    assert np.all(r.area[after] > 0.15 * rest)
    assert np.all(r.p[after] > 2.5 * 1.9e3)
    open_g = float(rect_duct_conductance(g.lumen_width, 2 * g.half_opening, 1.0))
    assert np.all(r.conductance[after] > 0.01 * open_g) and np.all(np.diff(r.conductance) < 0)


def test_refuses_a_section_with_a_magnet_and_heights_outside_the_lumen():
    d = load_design(DESIGNS / "baseline.toml")
    with pytest.raises(BadInput, match="magnet-free"):
        touchdown_path(section_geometry(d, with_magnet=True), np.array([1e-3]), MESH)
    g = section_geometry(d, with_magnet=False)
    with pytest.raises(BadInput, match="node_heights"):
        touchdown_path(g, np.array([2 * g.half_opening]), MESH)


def test_deformed_lumen_refuses_a_height_past_the_fes_fold():
    """too_strong's magnet section folds on its way out, before its stop (a KeyError leaked here)."""
    from mehpp_cad.flow.setup import _magnet_force
    from mehpp_cad.section.fe_touchdown import deformed_lumen

    d = load_design(DESIGNS / "too_strong.toml")
    g = section_geometry(d, with_magnet=True)
    with pytest.raises(BadInput, match="does not reach"):
        deformed_lumen(g, g.z_out, float(_magnet_force(d, np.array([g.z_out]))[0]), MESH)
