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


def test_refuses_a_force_without_a_magnet_and_heights_outside_the_lumen():
    d = load_design(DESIGNS / "baseline.toml")
    g = section_geometry(d, with_magnet=False)
    for bad in (1.0, float("nan")):
        with pytest.raises(BadInput, match="magnet_force_per_length"):
            touchdown_path(g, np.array([1e-3]), MESH, bad)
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


def test_past_the_side_walls_fold_the_lumen_keeps_a_fraction_of_a_per_cent_open():
    """With the lumen face's self-contact the coarse mesh's path passes the side walls' fold of the
    magnet-free section (its limit point at 20.5 kPa on this mesh, 20.4 kPa at the default mesh;
    the default mesh's path then turns back past the node's rest height and ends as a FOLD): the
    lumen's conductance falls from 2.3 % of the open lumen's at 15.1 kPa to 0.36 % at 36.4 kPa,
    after the snap (measured). Without the contact this mesh's path ends at the fold, and the
    default mesh's passed it with the side wall through the upper wall (stop 25's 0.04 % read a
    self-crossing face). The folded face touches itself but does not cross it: no node lies more
    than 1e-3 t behind another part of the face (the penalty's penetration, measured 3.2e-4 t)."""
    g = section_geometry(load_design(DESIGNS / "baseline.toml"), with_magnet=False)
    r = touchdown_path(g, np.array([1.45, 1.35]) * 1e-3, MESH)
    open_g = float(rect_duct_conductance(g.lumen_width, 2 * g.half_opening, 1.0))
    before, after = r.conductance / open_g
    assert r.touching.all()
    assert 0.015 < before < 0.03 and 0.001 < after < 0.006 and before > 4 * after
    assert r.p[1] > 2 * r.p[0]                   # the snap: the next node height is reached at 2.4x p
    assert np.all(np.isfinite(r.area)) and np.all(r.area > 0)
    assert np.all(r.self_penetration < 1e-3 * g.thickness)
