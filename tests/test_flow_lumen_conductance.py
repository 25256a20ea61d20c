"""The lumen conductance the flow takes from the section model (`section.models.lumen_face`,
`lumen_conductances`, `flow.setup.section_laws`): the frame's deformed lumen against the FE's
(an independent deformed boundary, `fe_touchdown.deformed_lumen`), both by the exact
Poiseuille solve, and the shape of the law: open at touchdown, the open printed lumen at rest."""

from __future__ import annotations

import numpy as np
import pytest

from mehpp_cad.design import load_design
from mehpp_cad.flow.api import design_verdict
from mehpp_cad.flow.duct import rect_duct_conductance
from mehpp_cad.flow.setup import _magnet_force, section_laws
from mehpp_cad.section.fe import FEMesh
from mehpp_cad.section.fe_touchdown import deformed_lumen
from mehpp_cad.section.geometry import Support, section_geometry
from mehpp_cad.section.models import lumen_conductances

from conftest import DESIGNS

FE_MESH = FEMesh(2, 2.0)     # a test-sized mesh (seconds)


@pytest.fixture(scope="module")
def baseline():
    return load_design(DESIGNS / "baseline.toml")


@pytest.mark.parametrize("support", [Support.FREE_TUBE, Support.CLAMPED])
def test_rest_lumen_is_the_printed_rectangle_duct(baseline, support):
    g = section_geometry(baseline, with_magnet=False, support=support)
    got, reached = lumen_conductances(g, np.array([g.z0]))
    ref = float(rect_duct_conductance(g.lumen_width, 2 * g.half_opening, 1.0))
    # the frame's rest mid-line offset back to the lumen face is the printed rectangle (measured 2e-5)
    assert reached[0] and got[0] == pytest.approx(ref, rel=2e-4)


# measured at FE_MESH: frame / FE conductance at z_in, 1.5, 2.2, 3.0 mm and rest 0.971, 0.974, 0.982,
# 0.991, 1.000 on the left; 1.024, 0.993, 0.989, 0.998, 0.992 on the right (under the magnet forces)
@pytest.mark.parametrize("side", ["left", "right"])
def test_frame_lumen_conductance_matches_the_fe_deformed_lumen(baseline, side):
    g = section_geometry(baseline, with_magnet=side == "right")
    z = np.array([g.z_in, 1.5e-3, 2.2e-3, 3.0e-3, g.z0])
    f = _magnet_force(baseline, z) if side == "right" else np.zeros(z.size)
    frame, reached = lumen_conductances(g, z, f if side == "right" else None)
    fe = np.array([deformed_lumen(g, zk, fk, FE_MESH)[1] for zk, fk in zip(z, f)])
    assert reached.all()
    assert frame == pytest.approx(fe, rel=0.09)


def test_the_free_tube_is_open_at_touchdown(baseline):
    """The corner lobes: at z_in the baseline's sections still conduct 7 % (no magnet) and 4.6 %
    (magnet) of the open lumen (the FE: 7.3 and 4.5 %), where an equivalent duct closes."""
    g = section_geometry(baseline, with_magnet=False)
    ref = float(rect_duct_conductance(g.lumen_width, 2 * g.half_opening, 1.0))
    assert 0.04 < lumen_conductances(g, np.array([g.z_in]))[0][0] / ref < 0.12


@pytest.mark.parametrize("model", ["frame", "fe"])
def test_section_laws_carry_the_frame_lumen_conductance(baseline, model):
    from mehpp_cad.section.models import fe_mesh

    with fe_mesh(FE_MESH):
        v = design_verdict(baseline, model)
        laws = section_laws(baseline, v)
    for law, side in zip(laws, ("left", "right")):
        g = section_geometry(baseline, with_magnet=side == "right")
        lo, hi = v.right_range if side == "right" else v.left_range
        z = v.z[(v.z >= lo) & (v.z <= hi)]
        expected, _ = lumen_conductances(g, z, _magnet_force(baseline, z) if side == "right" else None)
        assert law.tabulated_conductance
        # at its knots the table is the conductance (PCHIP interpolates); held beyond its ends
        assert law.conductance(z, 1.0) == pytest.approx(expected, rel=1e-12)
        assert float(law.conductance(np.array(law.z_in - 1e-4), 1.0)) == pytest.approx(expected[0], rel=1e-12)


def test_the_linear_model_keeps_the_equivalent_duct(baseline):
    laws = section_laws(baseline, design_verdict(baseline, "linear"))
    assert not any(law.tabulated_conductance for law in laws)
    assert float(laws[0].conductance(np.array(laws[0].z_in), 1.0)) == 0.0
