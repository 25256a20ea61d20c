"""The lumen's area law the flow model takes from the section model (`section.models.lumen_areas`,
`lumen_area_rate`, `flow.setup.section_laws`): checked against the printed rectangle, the
Timoshenko clamped strip's deflection shape and the FE's deformed lumen."""

from __future__ import annotations

import numpy as np
import pytest

from mehpp_cad.design import load_design
from mehpp_cad.flow.api import design_verdict
from mehpp_cad.flow.setup import _magnet_force, section_laws
from mehpp_cad.flow.wall import SHAPE_MEAN
from mehpp_cad.membrane import bending_stiffness
from mehpp_cad.section.fe import FEMesh
from mehpp_cad.section.fe_touchdown import deformed_lumen
from mehpp_cad.section.geometry import Support, section_geometry
from mehpp_cad.section.models import fe_mesh, lumen_area_rate, lumen_areas

from conftest import DESIGNS
from test_section_frame import E, NU, shear_stiffness, strip

FE_MESH = FEMesh(2, 2.0)     # a test-sized mesh (seconds); its areas are within 0.3 % of the default's


def fe_lumen_area(geom, z: float, f: float) -> float:
    """The whole lumen's area (m^2) from the FE's deformed boundary (`fe_touchdown.deformed_lumen`:
    the silicone's lumen face, y = 0 and z = 0), a measure independent of the frame's."""
    return deformed_lumen(geom, z, f, FE_MESH)[0]


@pytest.mark.parametrize("support", [Support.FREE_TUBE, Support.CLAMPED])
def test_rest_area_is_the_printed_rectangle(support):
    g = section_geometry(load_design(DESIGNS / "baseline.toml"), with_magnet=False, support=support)
    areas, reached = lumen_areas(g, np.array([g.z0]))
    assert reached[0] and areas[0] == pytest.approx(2 * g.lumen_width * g.half_opening, rel=1e-12)


@pytest.mark.parametrize("b_over_t", [13.3, 40.0])
def test_clamped_strip_area_rate_is_the_timoshenko_shape_mean(b_over_t):
    """Small deflection of a clamped strip: w = q b^4/(384 D) (8/15 of it on average: the shape
    (1 - (2y/b)^2)^2) plus the shear part q b^2/(8 kGt) (2/3 on average: a parabola), so
    dA/dz = 2 b phi with phi their deflection-weighted mean."""
    b = 16e-3
    g = strip(b=b, t=b / b_over_t)
    t = g.thickness
    w_bend = b**4 / (384 * bending_stiffness(E, t, NU))
    w_shear = b**2 / (8 * shear_stiffness(t))
    phi = (SHAPE_MEAN * w_bend + 2.0 / 3.0 * w_shear) / (w_bend + w_shear)
    dz = 1e-4 * t
    areas, reached = lumen_areas(g, np.array([g.z0 - dz, g.z0 + dz]))
    assert reached.all()
    # measured: -4.0e-4 at b/t = 13.3 (-2.5e-5 at 96 elements: the h^2 discretisation error)
    assert (areas[1] - areas[0]) / (2 * dz) / (2 * b) == pytest.approx(phi, rel=2e-3)


@pytest.fixture(scope="module")
def baseline_paths():
    d = load_design(DESIGNS / "baseline.toml")
    v = design_verdict(d, "frame")
    return d, {side: v.path(side) for side in ("left", "right")}


# measured at FE_MESH (default mesh in brackets): the frame's lumen areas at z_in, mid-travel and the
# path's last grid height off the FE's by 0.9, 0.3, 0.7 % (0.7, 0.2, 0.5 %) of the rest area on the
# left, 0.0, 0.5, 3.2 % (0.0, 0.4, 2.9 %) on the right; the secant the flow takes off the FE's by
# +1.3 % (+1.0 %) on the left, -3.9 % (-3.5 %) on the right; the clamped strip's 8/15 by -12.0 %
# and -8.6 %
@pytest.mark.parametrize("side, area_tol, rate_tol", [("left", 0.03, 0.05), ("right", 0.10, 0.12)])
def test_frame_lumen_areas_match_the_fe_deformed_lumen(baseline_paths, side, area_tol, rate_tol):
    d, paths = baseline_paths
    g = section_geometry(d, with_magnet=side == "right")
    z = paths[side][0]
    heights = np.array([z[0], 0.5 * (z[0] + z[-2]), z[-2]])
    f = _magnet_force(d, heights) if side == "right" else np.zeros(3)
    frame, reached = lumen_areas(g, heights, f if side == "right" else None)
    fe = np.array([fe_lumen_area(g, h, fh) for h, fh in zip(heights, f)])
    assert reached.all()
    assert np.max(np.abs(frame - fe)) / (2 * g.lumen_width * g.half_opening) < area_tol
    rate_fe = (fe[-1] - fe[0]) / (heights[-1] - heights[0])
    rate = lumen_area_rate(g, z, _magnet_force(d, z) if side == "right" else None)
    assert rate == pytest.approx(rate_fe, rel=rate_tol)
    if side == "left":      # the clamped strip's shape is outside that bar
        assert abs(2 * g.lumen_width * SHAPE_MEAN / rate_fe - 1) > 2 * rate_tol


@pytest.mark.parametrize("model", ["frame", "fe"])
def test_section_laws_take_the_section_models_area_rate(baseline_paths, model):
    """Over the reached grid heights (not to the located fold that ends the right section's path,
    near which the area changes steeply): the same rate on the frame's and the FE's laws."""
    d, paths = baseline_paths
    with fe_mesh(FE_MESH):          # the FE's verdict at the test mesh (seconds)
        v = design_verdict(d, model)
        left, right = section_laws(d, v)
    for law, side in ((left, "left"), (right, "right")):
        g = section_geometry(d, with_magnet=side == "right")
        lo, hi = v.right_range if side == "right" else v.left_range
        z = v.z[(v.z >= lo) & (v.z <= hi)]
        expected = lumen_area_rate(g, z, _magnet_force(d, z) if side == "right" else None)
        assert law.area_rate == pytest.approx(expected, rel=1e-12)
        assert law.gap(np.array([law.z_in + 1e-4]))[0] == pytest.approx(expected / law.b * 1e-4, rel=1e-12)
    # the linear model keeps its own clamped-strip shape
    lin_left, lin_right = section_laws(d, design_verdict(d, "linear"))
    assert lin_left.area_per_height is None and lin_left.area_rate == pytest.approx(2 * lin_left.b * SHAPE_MEAN)
