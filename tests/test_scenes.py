"""Design scenes: pair curves and the full array, checked against brute force.

The array's symmetry shortcuts (co-planar magnets skipped, lower half by
mirror symmetry, offsets +-k p folded, far sources dropped) are checked
against a brute-force sum over the magpylib scene of `build_scene`.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mehpp_cad.design import load_design
from mehpp_cad.errors import BadInput
from mehpp_cad.magnets import engine, scenes
from mehpp_cad.magnets.engine import pair_force
from mehpp_cad.magnets.surface_charge import surface_force

from conftest import DESIGNS


@pytest.fixture(scope="module")
def baseline():
    return load_design(DESIGNS / "baseline.toml")


def _variant(design, count=None, pitch=None, shape=None, dims=None):
    """The design with both magnet families changed (bypasses file validation)."""
    changes = {k: v for k, v in (("count", count), ("pitch", pitch), ("shape", shape),
                                 ("dimensions", dims)) if v is not None}
    return dataclasses.replace(design, inner=dataclasses.replace(design.inner, **changes),
                               outer=dataclasses.replace(design.outer, **changes))


def _brute(design, z, part, order=24):
    """z-force on every upper membrane magnet from the magpylib scene, (n,) N."""
    spec = design.inner
    scene = scenes.build_scene(design, z)
    names = {"membrane": ["upper_membrane", "lower_membrane"],
             "wall": ["upper_wall", "lower_wall"]}[part]
    out = []
    for i, x in enumerate(spec.x_positions):
        srcs = [m for nm in names for j, m in enumerate(scene[nm].children)
                if not (nm == "upper_membrane" and j == i)]  # not on itself
        f = surface_force(srcs, spec.shape, spec.dimensions, spec.polarization,
                          np.array([[x, 0.0, z]]), order)
        out.append(f[0, 2])
    return np.array(out)


def test_scene_objects_and_polarity(baseline):
    g = baseline.geometry
    scene = scenes.build_scene(baseline, g.z0)
    assert set(scene) == {"upper_membrane", "lower_membrane", "upper_wall", "lower_wall"}
    for name, height in (("upper_membrane", g.z0), ("lower_membrane", -g.z0),
                         ("upper_wall", g.z1), ("lower_wall", -g.z1)):
        mags = scene[name].children
        assert len(mags) == baseline.inner.count
        for m, x in zip(mags, baseline.inner.x_positions):
            np.testing.assert_allclose(m.position, [x, 0.0, height], atol=1e-15)
            assert m.polarization[2] > 0 and abs(m.polarization[0]) == 0  # all +z


def test_pairs_attract_with_documented_signs(baseline):
    z = scenes.z_grid(baseline, 9)
    inner = scenes.inner_pair(baseline, z)
    outer = scenes.inner_outer_pair(baseline, z)
    assert inner.kind == outer.kind == "z"
    assert np.all(inner.force > 0) and np.all(inner.fz < 0)  # pulled down, towards -z
    assert np.all(outer.force > 0) and np.all(outer.fz > 0)  # pulled up, towards the wall
    # the inner pair is the coaxial pair at 2z, the inner-outer one at z1 - z
    mi = baseline.inner
    ref = pair_force(mi.shape, mi.dimensions, mi.dimensions, mi.polarization, mi.polarization, 2 * z)
    np.testing.assert_allclose(inner.force, ref.force, rtol=1e-12)
    ref = pair_force(mi.shape, mi.dimensions, mi.dimensions, mi.polarization, mi.polarization,
                     baseline.geometry.z1 - z)
    np.testing.assert_allclose(outer.force, ref.force, rtol=1e-12)
    # closer is stronger: the inner pull falls with z, the outer one rises
    assert np.all(np.diff(inner.force) < 0) and np.all(np.diff(outer.force) > 0)


def test_newton_third_law_in_the_scene(baseline):
    # total force on the upper membrane magnets from the lower ones equals
    # minus the total force on the lower ones from the upper ones (tolerance:
    # the surface rule's, order 24: measured agreement 1e-10)
    mi = baseline.inner
    z = 0.5 * (baseline.geometry.z_in + baseline.geometry.z0)
    scene = scenes.build_scene(baseline, z)
    xs = np.array(mi.x_positions)
    up = np.c_[xs, 0 * xs, 0 * xs + z]
    on_upper = surface_force(scene["lower_membrane"], mi.shape, mi.dimensions, mi.polarization, up, 24)
    down = up * [1, 1, -1]
    on_lower = surface_force(scene["upper_membrane"], mi.shape, mi.dimensions, mi.polarization, down, 24)
    np.testing.assert_allclose(on_upper.sum(axis=0), -on_lower.sum(axis=0), rtol=1e-8, atol=1e-12)
    # and the mirror symmetry the array uses: F_z(lower) = -F_z(upper) per magnet
    np.testing.assert_allclose(on_lower[:, 2], -on_upper[:, 2], rtol=1e-8)


@pytest.mark.parametrize("part", ["membrane", "wall"])
def test_array_matches_brute_force_scene(baseline, part):
    # every shortcut of array_forces against the plain sum over all magnets;
    # tolerance 1e-6: brute force uses surface:24 (error < 1e-8 at these gaps)
    z = np.array([baseline.geometry.z_in, baseline.geometry.z0, baseline.geometry.z_out])
    arr = scenes.array_forces(baseline, z, drop_tol=0.0)
    assert arr.dropped == ()
    central = getattr(arr, f"central_{part}")
    mean = getattr(arr, f"mean_{part}")
    for k, zz in enumerate(z):
        fz = _brute(baseline, zz, part)
        assert central.fz[k] == pytest.approx(fz[arr.central_index], rel=1e-6)
        assert mean.fz[k] == pytest.approx(fz.mean(), rel=1e-6)
    sign = -1 if part == "membrane" else 1
    np.testing.assert_array_equal(central.force, sign * central.fz)


def test_array_tends_to_pairs_as_pitch_grows(baseline):
    z = scenes.z_grid(baseline, 7)
    far = _variant(baseline, count=3, pitch=0.1)
    arr = scenes.array_forces(far, z)
    inner = scenes.inner_pair(baseline, z)
    outer = scenes.inner_outer_pair(baseline, z)
    mi = baseline.inner
    # the array also holds the lower wall magnet below, at distance z + z1,
    # which the inner-outer pair leaves out (it pulls the membrane magnet down)
    lower_wall = pair_force(mi.shape, mi.dimensions, mi.dimensions, mi.polarization,
                            mi.polarization, z + baseline.geometry.z1).force
    for c in (arr.central_membrane, arr.mean_membrane):
        np.testing.assert_allclose(c.force, inner.force, rtol=1e-3)
    for c in (arr.central_wall, arr.mean_wall):
        np.testing.assert_allclose(c.force, outer.force - lower_wall, rtol=1e-3)
    # and at a pitch of 7 mm (the baseline) the neighbours matter by more than that
    near = scenes.array_forces(baseline, z)
    assert np.max(np.abs(near.central_wall.force / (outer.force - lower_wall) - 1)) > 1e-2


def test_single_magnet_array_equals_pairs(baseline):
    z = scenes.z_grid(baseline, 5)
    one = _variant(baseline, count=1, pitch=7e-3)
    arr = scenes.array_forces(one, z, drop_tol=0.0)
    inner = scenes.inner_pair(baseline, z)
    outer = scenes.inner_outer_pair(baseline, z)
    mi = baseline.inner
    lower_wall = pair_force(mi.shape, mi.dimensions, mi.dimensions, mi.polarization,
                            mi.polarization, z + baseline.geometry.z1).force
    assert arr.central_index == 0
    np.testing.assert_allclose(arr.mean_membrane.force, inner.force, rtol=1e-12)
    np.testing.assert_allclose(arr.central_membrane.force, inner.force, rtol=1e-12)
    np.testing.assert_allclose(arr.mean_wall.force, outer.force - lower_wall, rtol=1e-12)
    np.testing.assert_allclose(arr.central_wall.force, arr.mean_wall.force, rtol=1e-12)


def test_dropping_far_sources_stays_within_its_bound(baseline):
    # sparse array: the far neighbours' terms are tiny and get dropped
    z = scenes.z_grid(baseline, 5)
    sparse = _variant(baseline, count=5, pitch=40e-3)
    full = scenes.array_forces(sparse, z, drop_tol=0.0)
    for drop_tol in (1e-4, 1e-2):
        cut = scenes.array_forces(sparse, z, drop_tol=drop_tol)
        assert cut.dropped, "expected far terms to be dropped"
        assert cut.drop_bound <= drop_tol
        ref = {"membrane": np.abs(scenes.inner_pair(sparse, z).fz),
               "wall": np.abs(scenes.inner_outer_pair(sparse, z).fz)}
        for part in ("membrane", "wall"):
            for kind in ("central", "mean"):
                a = getattr(full, f"{kind}_{part}").fz
                b = getattr(cut, f"{kind}_{part}").fz
                # the stated bound: dropped terms sum to <= drop_bound x nearest pair's force
                assert np.all(np.abs(a - b) <= cut.drop_bound * ref[part] * (1 + 1e-9) + 1e-18)
                # and the estimate covers the dropping
                assert getattr(cut, f"{kind}_{part}").rel_error_estimate >= np.max(np.abs(a / b - 1))
    # nothing is dropped when every source matters
    dense = scenes.array_forces(baseline, z)
    assert dense.drop_bound <= 1e-4


@pytest.mark.parametrize("shape, dims", [("cuboid", (6e-3, 6e-3, 0.5e-3)), ("cuboid", (3e-3, 5e-3, 2e-3)),
                                         ("cylinder", (4e-3, 1e-3)), ("cylinder", (3e-3, 3e-3))])
def test_far_bound_is_an_upper_bound_on_axis(baseline, shape, dims):
    """The drop rule's bound where it is tightest: coaxial neighbours (the dipole force is
    largest on the axis), from contact to 40 circumscribed radii, against the exact closed form."""
    m = dataclasses.replace(baseline.inner, shape=shape, dimensions=dims)
    radius = scenes._radius(m)[0]
    dist = np.geomspace(dims[-1] * 1.001, 40 * radius, 120)
    off = np.zeros((dist.size, 3))
    off[:, 2] = dist
    f, used, _ = engine.offset_forces(shape, dims, shape, dims, m.polarization, m.polarization, off, "analytic")
    exact = np.abs(f[:, 2])
    bound = scenes.far_bound(m, m, dist)
    assert np.all(bound >= exact)
    # and tight: bound / exact measured 1.014-1.021 at 40 radii (1.59-1.87 at 10); a bound
    # without its far-field error term (the pure dipole 6 C / R^4) falls below the tall
    # cylinder's force
    assert bound[-1] / exact[-1] < 1.1
    from scipy.constants import mu_0

    dipole = 6 * mu_0 * (m.polarization * m.volume / mu_0) ** 2 / (4 * np.pi) / dist**4
    if shape == "cylinder" and dims[1] == dims[0]:
        assert np.any(dipole < exact)


def test_scene_curves_are_cached(baseline):
    z = scenes.z_grid(baseline, 11)
    engine.clear_cache()
    a = scenes.array_forces(baseline, z)
    misses = engine.cache_info()["misses"]
    b = scenes.array_forces(baseline, z)
    assert engine.cache_info()["misses"] == misses  # all from the cache
    for name in ("central_membrane", "mean_membrane", "central_wall", "mean_wall"):
        np.testing.assert_array_equal(getattr(a, name).force, getattr(b, name).force)
    p1, p2 = scenes.inner_pair(baseline, z), scenes.inner_pair(baseline, z)
    np.testing.assert_array_equal(p1.force, p2.force)
    assert not p1.force.flags.writeable


def test_cylinder_array_mixes_closed_form_and_surface(baseline):
    # off-axis cylinders have no closed form: auto uses the surface rule there
    cyl = _variant(baseline, shape="cylinder", dims=(3e-3, 1e-3))
    z = scenes.z_grid(cyl, 5)
    arr = scenes.array_forces(cyl, z, rtol=1e-4)
    assert "analytic" in arr.central_membrane.method and "surface:" in arr.central_membrane.method
    assert arr.central_membrane.rel_error_estimate < 1e-4
    for k, zz in enumerate(z[[0, -1]]):
        fz = _brute(cyl, zz, "membrane", order=32)
        assert arr.central_membrane.fz[[0, -1][k]] == pytest.approx(fz[arr.central_index], rel=1e-4)


@pytest.mark.parametrize("rtol", [1e-3, 1e-5])
def test_auto_array_meets_rtol_on_the_sums(baseline, rtol):
    # cuboid membrane magnets, cylinder wall magnets: no closed form for the
    # wall terms; auto tightens the per-term tolerance until the summed
    # (net) wall force meets rtol. Reference: surface:48 (converged to 1e-10).
    mix = dataclasses.replace(baseline, outer=dataclasses.replace(
        baseline.outer, shape="cylinder", dimensions=(3e-3, 1e-3)))
    z = scenes.z_grid(mix, 9)
    arr = scenes.array_forces(mix, z, rtol=rtol)
    ref = scenes.array_forces(mix, z, method="surface:48", drop_tol=0.0)
    for name in ("central_membrane", "mean_membrane", "central_wall", "mean_wall"):
        got, want = getattr(arr, name), getattr(ref, name)
        assert got.rel_error_estimate < rtol
        assert np.max(np.abs(got.force / want.force - 1)) < rtol
    assert "surface:" in arr.mean_wall.method


def test_bad_heights_refused(baseline):
    with pytest.raises(BadInput):
        scenes.inner_pair(baseline, [-1e-3])
    with pytest.raises(BadInput):
        scenes.array_forces(baseline, [np.nan])


@settings(max_examples=15, deadline=None)
@given(t=st.floats(0.0, 1.0), count=st.integers(1, 6), pitch_extra=st.floats(0.0, 30e-3),
       side=st.floats(1e-3, 5e-3))
def test_array_forces_finite(baseline, t, count, pitch_extra, side):
    d = _variant(baseline, count=count, pitch=side + 1e-3 + pitch_extra, dims=(side, side, 1e-3))
    g = d.geometry
    z = np.array([g.z_in + t * (g.z_out - g.z_in)])
    arr = scenes.array_forces(d, z)
    for name in ("central_membrane", "mean_membrane", "central_wall", "mean_wall"):
        c = getattr(arr, name)
        assert np.all(np.isfinite(c.force)) and np.isfinite(c.rel_error_estimate)
    assert arr.central_membrane.force[0] > 0  # the lumen is pulled shut


def test_batch_of_different_magnets_equals_one_by_one(baseline):
    """Rows with their own magnet sizes, polarizations and pitch share the engine calls (a
    chunk of tolerance samples): each row's curves equal its own array_forces, bit for bit;
    a cylinder design in the same batch goes its own way."""
    z = scenes.z_grid(baseline, 9)
    designs = [baseline,
               _variant(baseline, dims=(6.04e-3, 5.97e-3, 0.53e-3)),
               _variant(baseline, dims=(3e-3, 5e-3, 0.4e-3), pitch=9e-3),
               dataclasses.replace(baseline, inner=dataclasses.replace(baseline.inner, polarization=1.2)),
               _variant(baseline, shape="cylinder", dims=(3e-3, 1e-3))]
    batch = scenes.array_forces_batch(designs, np.tile(z, (len(designs), 1)))
    for d, b in zip(designs, batch):
        engine.clear_cache()
        one = scenes.array_forces(d, z)
        for name in ("central_membrane", "mean_membrane", "central_wall", "mean_wall"):
            np.testing.assert_array_equal(getattr(b, name).fz, getattr(one, name).fz)
            assert getattr(b, name).rel_error_estimate == getattr(one, name).rel_error_estimate
        assert b.dropped == one.dropped and b.drop_bound == one.drop_bound
