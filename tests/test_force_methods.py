"""General force methods (surface charge, getFT mesh) and the engine's method choice.

References are the exact closed forms (analytic_cuboid, analytic_cylinder).
Tolerances are stated per test and were set from measured errors with a
margin of ~3-10x (measured values in the comments), so that a regression in
a rule's convergence fails.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mehpp_cad.errors import BadInput
from mehpp_cad.magnets import engine
from mehpp_cad.magnets.analytic_cuboid import cuboid_force
from mehpp_cad.magnets.analytic_cylinder import cylinder_axial_force
from mehpp_cad.magnets.engine import ForceCurve, offset_forces, pair_force
from mehpp_cad.magnets.mesh_ft import make_target, mesh_force
from mehpp_cad.magnets.surface_charge import face_rule, rule_1d, surface_force

J = 1.455  # N52
CUBOID = (5e-3, 5e-3, 2e-3)
CYLINDER = (5e-3, 2e-3)
#: gaps 0 (contact) and 0.1 ... 20 mm
GAPS = np.r_[0.0, np.logspace(np.log10(1e-4), np.log10(20e-3), 9)]


def _exact(shape, dist):
    if shape == "cuboid":
        off = np.c_[np.zeros_like(dist), np.zeros_like(dist), dist]
        return -cuboid_force(CUBOID, CUBOID, J, J, off)[:, 2]
    return -cylinder_axial_force(*CYLINDER, *CYLINDER, J, J, dist)


def _dims(shape):
    return CUBOID if shape == "cuboid" else CYLINDER


@pytest.fixture(autouse=True)
def _fresh_cache():
    engine.clear_cache()
    yield
    engine.clear_cache()


# ---------------------------------------------------------------- quadrature rules

@pytest.mark.parametrize("grading", ["gauss", "graded"])
@pytest.mark.parametrize("order", [1, 2, 4, 8, 12, 16])
def test_rule_1d_integrates_polynomials(order, grading):
    x, w = rule_1d(order, grading)
    assert np.all(np.abs(x) < 1) and np.all(w > 0)
    assert w.sum() == pytest.approx(2.0, rel=1e-13)
    # Gauss with n nodes is exact to degree 2n - 1; the graded rule per panel
    deg = 2 * order - 1 if grading == "gauss" else 2 * max(1, order // 4) - 1
    for k in range(0, deg + 1, 2):
        assert (w * x**k).sum() == pytest.approx(2 / (k + 1), rel=1e-12)


@pytest.mark.parametrize("shape,dims,area", [("cuboid", (3e-3, 2e-3, 1e-3), 6e-6),
                                             ("cylinder", (4e-3, 1e-3), np.pi * 4e-6)])
def test_face_rule_areas_and_signs(shape, dims, area):
    nodes, w = face_rule(shape, dims, 6)
    top, bottom = nodes[:, 2] > 0, nodes[:, 2] < 0
    assert w[top].sum() == pytest.approx(area, rel=1e-12)
    assert w[bottom].sum() == pytest.approx(-area, rel=1e-12)
    assert np.allclose(np.abs(nodes[:, 2]), dims[-1] / 2)


def test_bad_order_and_grading_raise():
    with pytest.raises(ValueError):
        rule_1d(0)
    with pytest.raises(ValueError):
        rule_1d(4, "simpson")


# ---------------------------------------------------------------- surface method

@pytest.mark.parametrize("shape", ["cuboid", "cylinder"])
def test_surface_high_order_matches_closed_form_to_1e_6(shape):
    # measured: surface:48 agrees to 2e-11 (cuboid), 1e-12 (cylinder)
    dims = _dims(shape)
    dist = dims[-1] + GAPS
    curve = pair_force(shape, dims, dims, J, J, dist, method="surface:48")
    np.testing.assert_allclose(curve.force, _exact(shape, dist), rtol=1e-6)
    assert curve.method == "surface:48"
    # the estimate is the error of surface:24 (measured 1.2e-6 cuboid)
    assert curve.rel_error_estimate < 1e-5


@pytest.mark.parametrize("shape", ["cuboid", "cylinder"])
def test_surface_converges_and_estimate_is_conservative(shape):
    dims = _dims(shape)
    dist = dims[-1] + GAPS
    exact = _exact(shape, dist)
    errors = []
    for n in (2, 4, 8, 16, 32):
        c = pair_force(shape, dims, dims, J, J, dist, method=f"surface:{n}")
        err = float(np.max(np.abs(c.force / exact - 1)))
        errors.append(err)
        # the N vs N/2 estimate over-estimates the error of the order-N result
        assert c.rel_error_estimate >= err
    # strictly decreasing, and fast: each doubling gains at least a factor 4
    # (measured factors 4-1500)
    for coarse, fine in zip(errors, errors[1:]):
        assert fine < coarse / 4
    assert errors[-1] < 1e-7  # measured 3.4e-8 (cuboid), 2.5e-10 (cylinder)


def test_surface_off_axis_cuboid_matches_closed_form():
    # any parallel offset, including lateral ones where F_x != 0
    off = np.array([[3e-3, 1e-3, 2.5e-3], [6e-3, 0.0, 0.0], [-4e-3, 2e-3, -3e-3], [5e-3, 5e-3, 2e-3]])
    src = make_target("cuboid", CUBOID, J)
    f = surface_force(src, "cuboid", CUBOID, J, off, order=40)
    ref = cuboid_force(CUBOID, CUBOID, J, J, off)
    scale = np.linalg.norm(ref, axis=1)[:, None]
    assert np.all(np.abs(f - ref) <= 1e-6 * scale)


def test_split_panels_at_crossing_source_edges():
    # a target offset by half its length: the source's edge crosses the
    # target's face. Measured at order 32 (gauss / split): contact 4.5e-2 /
    # 8.1e-4, 0.1 mm gap 5.7e-3 / 2.0e-9.
    off = np.array([[2.5e-3, 0.0, 2e-3], [2.5e-3, 1.5e-3, 2.1e-3]])
    src = make_target("cuboid", CUBOID, J)
    ref = cuboid_force(CUBOID, CUBOID, J, J, off)
    err = {}
    for g in ("gauss", "split"):
        f = surface_force(src, "cuboid", CUBOID, J, off, order=32, grading=g)
        err[g] = np.linalg.norm(f - ref, axis=1) / np.linalg.norm(ref, axis=1)
    assert np.all(err["split"] < err["gauss"] / 10)
    assert err["split"][0] < 3e-3 and err["split"][1] < 1e-7
    # where no source edge crosses the faces (coaxial), split == gauss exactly
    coax = np.array([[0.0, 0.0, 2e-3], [0.0, 0.0, 5e-3]])
    np.testing.assert_array_equal(surface_force(src, "cuboid", CUBOID, J, coax, 12, "split"),
                                  surface_force(src, "cuboid", CUBOID, J, coax, 12, "gauss"))


@pytest.mark.parametrize("offset", [(1e-13, 0.0, 2e-3), (5e-3, 0.0, 0.0), (5e-3, 5e-3, 2e-3),
                                    (5e-3 + 1e-13, 0.0, 0.0), (2.5e-3, 2.5e-3, 2e-3)])
def test_touching_and_edge_aligned_offsets_stay_finite(offset):
    # edges a hair apart must not put split-panel nodes on a source edge
    # (found by hypothesis: dx = 1e-13 at contact gave NaN fields)
    for method in ("surface:8", "surface:64", "mesh:64", "auto"):
        f, _, est = offset_forces("cuboid", CUBOID, "cuboid", CUBOID, J, J, [offset], method)
        assert np.all(np.isfinite(f)) and np.isfinite(est)


def test_surface_sources_superpose():
    # two sources at once == the sum of each alone (one getB call, sumup)
    a = make_target("cuboid", CUBOID, J, (0.0, 0.0, 0.0))
    b = make_target("cylinder", CYLINDER, -J, (7e-3, 0.0, 0.0))
    pos = np.array([[0.0, 0.0, 4e-3], [3e-3, 1e-3, 5e-3]])
    both = surface_force([a, b], "cuboid", CUBOID, J, pos, order=8)
    single = surface_force(a, "cuboid", CUBOID, J, pos, 8) + surface_force(b, "cuboid", CUBOID, J, pos, 8)
    np.testing.assert_allclose(both, single, rtol=1e-12, atol=1e-15)


# ---------------------------------------------------------------- mesh method

@pytest.mark.parametrize("shape", ["cuboid", "cylinder"])
def test_mesh_fine_within_expected_error_and_converges(shape):
    # getFT is the slow baseline: measured max errors over gaps 0-20 mm at
    # 8 / 64 / 512 / 4096 cells: cuboid 0.16 / 0.064 / 0.038 / 0.014,
    # cylinder 0.13 / 0.083 / 0.023 / 0.015 (largest at contact). Away from
    # contact (gap >= 1 mm) 512 cells are within 1e-3 (measured 3e-4).
    dims = _dims(shape)
    dist = dims[-1] + GAPS
    exact = _exact(shape, dist)
    err = {}
    for n in (8, 512, 4096):
        c = pair_force(shape, dims, dims, J, J, dist, method=f"mesh:{n}")
        assert c.method == f"mesh:{n}"
        err[n] = np.abs(c.force / exact - 1)
    assert err[4096].max() < 0.03
    assert err[4096].max() < err[512].max() < err[8].max()
    far = GAPS >= 1e-3
    assert err[512][far].max() < 1e-3


def test_mesh_uses_one_path_call_like_single_positions():
    # the path version (all positions at once) equals position-by-position
    src = make_target("cuboid", CUBOID, J)
    pos = np.array([[0.0, 0.0, 3e-3], [1e-3, 0.0, 4e-3], [0.0, 2e-3, 6e-3]])
    together = mesh_force(src, "cuboid", CUBOID, J, pos, 64)
    for p, f in zip(pos, together):
        np.testing.assert_allclose(mesh_force(src, "cuboid", CUBOID, J, p[None, :], 64)[0], f,
                                   rtol=1e-9, atol=1e-12)


# ---------------------------------------------------------------- engine: auto

@pytest.mark.parametrize("shape", ["cuboid", "cylinder"])
def test_auto_meets_rtol_at_all_gaps_and_contact(shape):
    dims = _dims(shape)
    dist = dims[-1] + GAPS
    c = pair_force(shape, dims, dims, J, J, dist)  # method="auto", rtol=1e-3
    assert c.method == "analytic"
    assert c.rel_error_estimate < 1e-3
    np.testing.assert_allclose(c.force, _exact(shape, dist), rtol=1e-3)
    assert np.all(c.force > 0)  # attraction
    np.testing.assert_array_equal(c.fz, -c.force)


def test_auto_without_closed_form_refines_surface_until_rtol():
    # off-axis cylinders have no closed form: auto refines the surface rule.
    # The first offset is the hard case: the source's rim crosses the target's
    # face 0.2 mm away (measured: needs N = 128 for 1e-5)
    off = np.array([[4e-3, 0.0, 2.2e-3], [8e-3, 0.0, 3e-3], [5e-3, 0.0, 12e-3]])
    for rtol in (1e-2, 1e-5):
        f, used, est = offset_forces("cylinder", CYLINDER, "cylinder", CYLINDER, J, J, off,
                                     method="auto", rtol=rtol)
        assert used.startswith("surface:")
        assert est < rtol
        ref, _, _ = offset_forces("cylinder", CYLINDER, "cylinder", CYLINDER, J, J, off,
                                  method="surface:64")
        assert np.max(np.linalg.norm(f - ref, axis=1) / np.linalg.norm(ref, axis=1)) < rtol
    coarse = offset_forces("cylinder", CYLINDER, "cylinder", CYLINDER, J, J, off, "auto", 1e-2)[1]
    fine = offset_forces("cylinder", CYLINDER, "cylinder", CYLINDER, J, J, off, "auto", 1e-5)[1]
    assert int(fine.split(":")[1]) > int(coarse.split(":")[1])


def test_analytic_refused_where_no_closed_form():
    off = np.array([[4e-3, 0.0, 3e-3]])
    with pytest.raises(BadInput, match="no closed form"):
        offset_forces("cylinder", CYLINDER, "cylinder", CYLINDER, J, J, off, method="analytic")
    with pytest.raises(BadInput, match="no closed form"):
        offset_forces("cuboid", CUBOID, "cylinder", CYLINDER, J, J, off, method="analytic")


@pytest.mark.parametrize("method", ["", "surface", "surface:0", "mesh:x", "exact", "surface:999"])
def test_bad_method_strings(method):
    with pytest.raises(BadInput) as exc:
        pair_force("cuboid", CUBOID, CUBOID, J, J, [3e-3], method=method)
    assert exc.value.key == "method"


def test_overlap_refused_contact_allowed():
    with pytest.raises(BadInput) as exc:
        pair_force("cuboid", CUBOID, CUBOID, J, J, [1.9e-3])
    assert exc.value.key == "distances"
    assert pair_force("cuboid", CUBOID, CUBOID, J, J, [2e-3]).force[0] > 0
    with pytest.raises(BadInput) as exc:
        offset_forces("cuboid", CUBOID, "cuboid", CUBOID, J, J, [[1e-3, 0.0, 1e-3]])
    assert exc.value.key == "offsets"


def test_result_records_method_and_estimate_for_every_method():
    dist = np.array([2.5e-3, 4e-3])
    for method in ("auto", "analytic", "surface:8", "mesh:64"):
        c = pair_force("cylinder", CYLINDER, CYLINDER, J, J, dist, method=method)
        assert isinstance(c, ForceCurve)
        assert c.method == ("analytic" if method == "auto" else method)
        assert np.isfinite(c.rel_error_estimate) and c.rel_error_estimate > 0
        np.testing.assert_array_equal(c.x, dist)


def test_newton_third_law_general_methods():
    # force on target from source == -(force on source from target), swapped roles
    off = np.array([[1e-3, 2e-3, 3e-3], [4e-3, 0.0, 2.5e-3]])
    for method in ("surface:24", "analytic"):
        f_ts, _, _ = offset_forces("cuboid", CUBOID, "cuboid", (3e-3, 4e-3, 1e-3), J, 1.2, off, method)
        f_st, _, _ = offset_forces("cuboid", (3e-3, 4e-3, 1e-3), "cuboid", CUBOID, 1.2, J, -off, method)
        np.testing.assert_allclose(f_ts, -f_st, rtol=1e-6, atol=1e-9)


# ---------------------------------------------------------------- cache

def test_cache_returns_identical_read_only_arrays():
    dist = np.linspace(2.2e-3, 8e-3, 7)
    a = pair_force("cuboid", CUBOID, CUBOID, J, J, dist, method="surface:8")
    b = pair_force("cuboid", CUBOID, CUBOID, J, J, dist.copy(), method="surface:8")
    info = engine.cache_info()
    assert info["hits"] == 1 and info["misses"] == 1
    np.testing.assert_array_equal(a.force, b.force)
    f1 = offset_forces("cuboid", CUBOID, "cuboid", CUBOID, J, J, np.c_[0 * dist, 0 * dist, dist],
                       "surface:8")[0]
    f2 = offset_forces("cuboid", CUBOID, "cuboid", CUBOID, J, J, np.c_[0 * dist, 0 * dist, dist],
                       "surface:8")[0]
    assert f1 is f2
    with pytest.raises(ValueError):
        f1[0, 0] = 1.0  # read-only: callers cannot corrupt the cache
    # keys are exact: a distance one ulp away is a different entry, never a neighbour's result
    pair_force("cuboid", CUBOID, CUBOID, J, J, np.nextafter(dist, 1.0), method="surface:8")
    assert engine.cache_info()["misses"] == 2


def test_cache_is_bounded():
    for i in range(engine._CACHE_SIZE + 20):
        pair_force("cylinder", CYLINDER, CYLINDER, J, J, [3e-3 + i * 1e-6], method="analytic")
    assert engine.cache_info()["size"] == engine._CACHE_SIZE


# ---------------------------------------------------------------- robustness

sizes = st.floats(0.5e-3, 20e-3)


@settings(max_examples=25, deadline=None)
@given(lx=sizes, ly=sizes, lz=sizes, gap=st.floats(0.0, 30e-3), dx=st.floats(-20e-3, 20e-3),
       shape=st.sampled_from(["cuboid", "cylinder"]))
def test_no_nan_or_inf(lx, ly, lz, gap, dx, shape):
    dims = (lx, ly, lz) if shape == "cuboid" else (lx, lz)
    off = np.array([[dx, 0.0, lz + gap]])
    for method in ("auto", "surface:4"):
        f, used, est = offset_forces(shape, dims, shape, dims, J, J, off, method, rtol=1e-2)
        assert np.all(np.isfinite(f)), (used, f)
        assert np.isfinite(est)
        # parallel z-magnets stacked along z (no lateral overlap beyond the
        # face) attract: F_z < 0 on the upper one when directly above
        if dx == 0.0:
            assert f[0, 2] < 0


# ---------------------------------------------------------------- bench suite

def test_bench_suite_quick_rows_notes_and_plot(tmp_path):
    from mehpp_cad.bench import forces

    result = forces.run(quick=True)
    assert result.name == "forces"
    need = {"shape", "method", "setting", "time_per_point_s", "points_per_s", "max_rel_error",
            "error_at_contact"}
    assert need <= set(result.columns)
    methods = {(r["shape"], r["method"]) for r in result.rows}
    for shape in ("cuboid", "cylinder"):
        for m in ("analytic", "auto", "surface", "mesh"):
            assert (shape, m) in methods
    for r in result.rows:
        if r["method"] == "auto":
            assert r["max_rel_error"] < 1e-3 and r["error_at_contact"] < 1e-3
        assert r["time_per_point_s"] > 0
    assert any("auto" in n and "meets 1e-3" in n for n in result.notes)
    assert any("points/s" in n for n in result.notes)
    paths = result.plot(str(tmp_path))
    from pathlib import Path

    assert paths and Path(paths[0]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
