"""Exact magnet force references: closed forms against independent methods.

Tolerances are stated at each assertion. Independent references:
magpylib.getFT (cell meshing, converges as n**-2; Richardson-extrapolated
here), a surface-charge Gauss-Legendre quadrature F = (J_t/mu0) sum +-int B_s dA
over the target's top and bottom faces with magpylib.getB, the Bessel
integral for cylinders, magpylib's exact Dipole target, and the dipole limit.
"""

from __future__ import annotations

import magpylib as magpy
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.constants import mu_0

from mehpp_cad.errors import BadInput
from mehpp_cad.magnets import (
    cuboid_force,
    cuboid_force_with_error,
    cylinder_axial_force,
    cylinder_axial_force_bessel,
    dipole_force,
    far_field_error_bound,
    far_field_force,
)
from mehpp_cad.magnets import analytic_cuboid
from mehpp_cad.magnets.analytic_cylinder import cylinder_axial_force_with_error
from mehpp_cad.magnets.dipole import cuboid_moments

from akoun_reference import akoun_sum_80, exact_longdouble

N52 = 1.455  # T
MM = 1e-3


def rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def _panels(lo, hi, cuts, n):
    """Gauss-Legendre nodes and weights on [lo, hi], split at the cuts inside it."""
    edges = np.unique(np.concatenate([[lo, hi], [c for c in cuts if lo < c < hi]]))
    x, w = np.polynomial.legendre.leggauss(n)
    half = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[1:] + edges[:-1])
    return (mid[:, None] + half[:, None] * x).ravel(), (half[:, None] * w).ravel()


def surface_charge_force(dim_s, dim_t, j_s, j_t, offset, n=24):
    """Test-only cross-check: F = (J_t / mu0) (int_top B_s dA - int_bottom B_s dA).

    Panels are split at the source's edge lines so that the field's log
    singularity (close to a face) sits on panel boundaries.
    """
    src = magpy.magnet.Cuboid(dimension=dim_s, polarization=(0, 0, j_s))
    hs = np.asarray(dim_s, float) / 2
    hx, hy, hz = np.asarray(dim_t, float) / 2
    px, wx = _panels(offset[0] - hx, offset[0] + hx, (-hs[0], hs[0]), n)
    py, wy = _panels(offset[1] - hy, offset[1] + hy, (-hs[1], hs[1]), n)
    gx, gy = np.meshgrid(px, py, indexing="ij")
    weights = np.outer(wx, wy).reshape(-1, 1)
    force = np.zeros(3)
    for sign in (1.0, -1.0):
        pts = np.stack([gx, gy, np.full_like(gx, offset[2] + sign * hz)], -1).reshape(-1, 3)
        force += sign * (magpy.getB(src, pts) * weights).sum(axis=0)
    return force * j_t / mu_0


def getft_force(dim_s, dim_t, j_s, j_t, offset, n):
    src = magpy.magnet.Cuboid(dimension=dim_s, polarization=(0, 0, j_s))
    tgt = magpy.magnet.Cuboid(dimension=dim_t, polarization=(0, 0, j_t), position=offset)
    force, _ = magpy.getFT(src, tgt, meshing=(n, n, n))
    return np.asarray(force)


# ----------------------------------------------------------------- sanity number


def test_n52_5x5x2_pair_at_2p5mm_matches_magpylib():
    dim = np.array([5, 5, 2]) * MM
    off = np.array([0, 0, 2.5]) * MM
    f = cuboid_force(dim, dim, N52, N52, off)
    print(f"\nN52 5x5x2 mm pair, centre distance 2.5 mm (gap 0.5 mm): F = {f} N")
    assert f[2] == pytest.approx(-5.95986, rel=1e-5)  # attractive, about 6 N
    assert abs(f[0]) < 1e-12 and abs(f[1]) < 1e-12
    f20 = getft_force(dim, dim, N52, N52, off, 20)
    f40 = getft_force(dim, dim, N52, N52, off, 40)
    # magpylib converges as n^-2: direct value within 1e-3, Richardson within 1e-4
    assert rel(f40, f) < 1e-3
    assert rel((4 * f40 - f20) / 3, f) < 1e-4
    assert rel(surface_charge_force(dim, dim, N52, N52, off), f) < 1e-8


# ----------------------------------------------------------------- cuboid vs magpylib

CASES = [
    # dim_source, dim_target, J_s, J_t, offset (all mm / T)
    ((5, 5, 2), (5, 5, 2), N52, N52, (0, 0, 2.5)),
    ((5, 5, 2), (3, 4, 6), 1.2, -1.3, (1.0, 0.5, 5.0)),
    ((5, 5, 2), (5, 5, 2), N52, N52, (6.0, 1.0, 0.5)),  # side by side, lateral force
    ((8, 2, 3), (2, 6, 1), 1.0, 1.4, (-3.0, 4.5, 2.2)),
]


@pytest.mark.parametrize("dim_s,dim_t,j_s,j_t,off", CASES)
def test_cuboid_closed_form_vs_surface_charge_quadrature(dim_s, dim_t, j_s, j_t, off):
    dim_s, dim_t, off = (np.array(v, float) * MM for v in (dim_s, dim_t, off))
    f = cuboid_force(dim_s, dim_t, j_s, j_t, off)
    # 24x24 Gauss-Legendre per face on magpylib's exact B: 1e-8 relative
    assert rel(surface_charge_force(dim_s, dim_t, j_s, j_t, off), f) < 1e-8


@pytest.mark.parametrize("dim_s,dim_t,j_s,j_t,off", CASES[1:])
def test_cuboid_closed_form_vs_magpylib_getft(dim_s, dim_t, j_s, j_t, off):
    dim_s, dim_t, off = (np.array(v, float) * MM for v in (dim_s, dim_t, off))
    f = cuboid_force(dim_s, dim_t, j_s, j_t, off)
    f16 = getft_force(dim_s, dim_t, j_s, j_t, off, 16)
    f32 = getft_force(dim_s, dim_t, j_s, j_t, off, 32)
    # meshing (32,32,32): within 4e-3; error falls ~4x per doubling; Richardson within 2e-4
    e16, e32 = rel(f16, f), rel(f32, f)
    assert e32 < 4e-3
    assert 2.5 < e16 / e32 < 6.0
    assert rel((4 * f32 - f16) / 3, f) < 2e-4


# ----------------------------------------------------------------- symmetries and scaling


def test_newtons_third_law_cuboid_and_cylinder():
    ds, dt = np.array([5, 3, 2]) * MM, np.array([2, 4, 6]) * MM
    offs = np.array([[1, 2, 5], [6, -1, 0.3], [0, 0, -4.5], [0.2, 0.1, 0.0]]) * MM
    f = cuboid_force(ds, dt, 1.2, -0.9, offs)
    f_swap = cuboid_force(dt, ds, -0.9, 1.2, -offs)
    np.testing.assert_allclose(f_swap, -f, rtol=1e-11, atol=1e-13 * np.abs(f).max())
    dz = np.array([4.1, 5.0, 9.0, -7.0]) * MM
    g = cylinder_axial_force(10 * MM, 5 * MM, 6 * MM, 3 * MM, 1.3, 1.2, dz)
    g_swap = cylinder_axial_force(6 * MM, 3 * MM, 10 * MM, 5 * MM, 1.2, 1.3, -dz)
    np.testing.assert_allclose(g_swap, -g, rtol=1e-12)


def test_force_is_bilinear_in_polarizations():
    ds, dt = np.array([5, 5, 2]) * MM, np.array([3, 4, 6]) * MM
    off = np.array([1, 0.5, 5]) * MM
    f = cuboid_force(ds, dt, 1.0, 1.0, off)
    np.testing.assert_allclose(cuboid_force(ds, dt, 2.0, -3.0, off), -6.0 * f, rtol=1e-13)
    g = cylinder_axial_force(8 * MM, 2 * MM, 8 * MM, 2 * MM, 1.0, 1.0, 3 * MM)
    assert cylinder_axial_force(8 * MM, 2 * MM, 8 * MM, 2 * MM, -0.5, 1.4, 3 * MM) == pytest.approx(
        -0.7 * g, rel=1e-13
    )


@pytest.mark.parametrize("s", [1e-2, 7.0])
def test_scaling_lengths_by_s_scales_force_by_s_squared(s):
    ds, dt = np.array([5, 5, 2]) * MM, np.array([3, 4, 6]) * MM
    off = np.array([[1, 0.5, 5], [6, 1, 0.5]]) * MM
    f = cuboid_force(ds, dt, 1.3, 1.1, off)
    np.testing.assert_allclose(cuboid_force(s * ds, s * dt, 1.3, 1.1, s * off), s * s * f, rtol=1e-10)
    dz = np.array([3.6, 8.0]) * MM
    g = cylinder_axial_force(10 * MM, 5 * MM, 6 * MM, 3 * MM, 1.3, 1.2, dz)
    np.testing.assert_allclose(
        cylinder_axial_force(s * 10 * MM, s * 5 * MM, s * 6 * MM, s * 3 * MM, 1.3, 1.2, s * dz), s * s * g, rtol=1e-11
    )


def test_lateral_mirror_symmetry():
    ds, dt = np.array([5, 5, 2]) * MM, np.array([3, 4, 6]) * MM
    off = np.array([[1.3, 0.7, 4.5], [5.0, 2.0, 1.0], [0.4, 6.0, -3.0]]) * MM
    f = cuboid_force(ds, dt, 1.3, 1.1, off)
    mx = off * [-1, 1, 1]
    fm = cuboid_force(ds, dt, 1.3, 1.1, mx)
    tol = 1e-12 * np.abs(f).max()
    # F_x odd in x; F_y and F_z even in x (and likewise for y)
    np.testing.assert_allclose(fm, f * [-1, 1, 1], rtol=1e-11, atol=tol)
    fm = cuboid_force(ds, dt, 1.3, 1.1, off * [1, -1, 1])
    np.testing.assert_allclose(fm, f * [1, -1, 1], rtol=1e-11, atol=tol)
    # on the axis the lateral force vanishes
    fa = cuboid_force(ds, dt, 1.3, 1.1, [0, 0, 4.5 * MM])
    assert abs(fa[0]) < 1e-12 * abs(fa[2]) and abs(fa[1]) < 1e-12 * abs(fa[2])


# ----------------------------------------------------------------- contact


@pytest.mark.parametrize(
    "base,direction",
    [
        ((0.0, 0.0, 2.0), (0, 0, 1)),  # face on face, coaxial
        ((2.0, 1.5, 2.0), (0, 0, 1)),  # face on face, partial overlap
        ((5.0, 0.0, 2.0), (0, 0, 1)),  # edge on edge (u = 0 and w = 0)
        ((5.0, 1.0, 0.0), (1, 0, 0)),  # side faces touching
        ((5.0, 5.0, 2.0), (1, 1, 1)),  # corner on corner
    ],
)
def test_cuboid_contact_is_finite_and_continuous(base, direction):
    dim = np.array([5, 5, 2]) * MM
    base, direction = np.array(base) * MM, np.array(direction, float)
    gaps = np.array([0.0, 1e-9, 1e-6]) * 5 * MM
    f = cuboid_force(dim, dim, N52, N52, base + gaps[:, None] * direction)
    assert np.all(np.isfinite(f))
    scale = np.abs(f).max() + 1e-3  # N; the corner case is small
    # the force is continuous at contact (its slope is at most logarithmic)
    assert np.abs(f[1] - f[0]).max() < 1e-6 * scale
    assert np.abs(f[2] - f[0]).max() < 1e-3 * scale


def test_cuboid_contact_value_is_the_physical_limit():
    dim = np.array([5, 5, 2]) * MM
    off = np.array([1, 0.5, 2]) * MM  # faces touching, partial overlap
    f0 = cuboid_force(dim, dim, N52, N52, off)
    # the quadrature converges slowly at contact (log singularity at the source edges)
    assert rel(surface_charge_force(dim, dim, N52, N52, off, n=64), f0) < 5e-4
    off_apart = off + [0, 0, 1e-5]
    assert rel(surface_charge_force(dim, dim, N52, N52, off_apart, n=48), cuboid_force(dim, dim, N52, N52, off_apart)) < 1e-5


def test_cylinder_contact_is_finite_and_continuous():
    args = (10 * MM, 5 * MM, 6 * MM, 3 * MM, 1.3, 1.2)
    touch = 4 * MM
    dz = touch + np.array([0.0, 1e-9, 1e-6]) * 10 * MM
    f = cylinder_axial_force(*args, dz)
    assert np.all(np.isfinite(f))
    assert abs(f[1] - f[0]) < 1e-7 * abs(f[0])
    assert abs(f[2] - f[0]) < 1e-4 * abs(f[0])
    # equal radii: the loop kernel is log-singular at contact, the force is not
    eq = cylinder_axial_force(8 * MM, 2 * MM, 8 * MM, 2 * MM, 1.0, 1.0, 2 * MM + np.array([0.0, 1e-12, 1e-9]))
    assert np.all(np.isfinite(eq)) and abs(eq[2] - eq[0]) < 1e-5 * abs(eq[0])
    # touching value against the Bessel form (exact Weber-Schafheitlin value at z = 0)
    assert f[0] == pytest.approx(cylinder_axial_force_bessel(*args, touch), rel=1e-8)


# ----------------------------------------------------------------- cylinder: elliptic vs Bessel

CYLS = [
    (10 * MM, 5 * MM, 6 * MM, 3 * MM, 1.3, 1.2),
    (8 * MM, 8 * MM, 8 * MM, 8 * MM, 1.0, 1.0),  # equal radii
    (20 * MM, 1 * MM, 3 * MM, 6 * MM, 1.0, -1.4),
    (2 * MM, 10 * MM, 30 * MM, 0.5 * MM, 1.2, 1.2),
]


@pytest.mark.parametrize("args", CYLS)
def test_cylinder_elliptic_vs_bessel(args):
    touch = 0.5 * (args[1] + args[3])
    dz = touch + np.array([0.0, 0.1, 0.5, 1.0, 3.0]) * max(args[:4])
    dz = np.concatenate([dz, -dz[1:3]])
    f, err = cylinder_axial_force_with_error(*args, dz, method="exact")
    assert np.all(err < 1e-9)
    b = cylinder_axial_force_bessel(*args, dz)
    np.testing.assert_allclose(f, b, rtol=1e-8)


def test_cylinder_nearly_equal_radii_are_continuous():
    # the R_J term carries 1/(a-b)^2 and is replaced by R_F at a = b: no jump between
    dz = np.array([2.5, 3.0, 10.0]) * MM
    f_eq = cylinder_axial_force(8 * MM, 2 * MM, 8 * MM, 3 * MM, 1.0, 1.0, dz)
    for delta in (1e-15, 1e-12, 1e-8):
        f = cylinder_axial_force(8 * MM, 2 * MM, 8 * MM * (1 - delta), 3 * MM, 1.0, 1.0, dz)
        np.testing.assert_allclose(f, f_eq, rtol=max(10 * delta, 1e-13))


def test_cylinder_overlapping_bodies_elliptic_vs_bessel():
    # not physical, but the same charge-model value from both forms (sgn f(0) terms)
    args = (10 * MM, 5 * MM, 6 * MM, 3 * MM, 1.3, 1.2)
    dz = np.array([0.7, 2.0]) * MM
    np.testing.assert_allclose(
        cylinder_axial_force(*args, dz), cylinder_axial_force_bessel(*args, dz), rtol=1e-8
    )


def test_cylinder_bessel_prefactor_is_the_dipole_limit():
    r, h, d = 1 * MM, 1 * MM, 100 * MM
    m = 1.0 * np.pi * r * r * h / mu_0
    f = cylinder_axial_force_bessel(2 * r, h, 2 * r, h, 1.0, 1.0, d)
    dip = -3 * mu_0 * m * m / (2 * np.pi * d**4)
    # relative correction 10 (S_z - S_x) / d^2 = 10 (h^2/6 - r^2/2) / d^2 = -3.3e-4
    assert f / dip - 1 == pytest.approx(10 * (h * h / 6 - r * r / 2) / d**2, rel=1e-2)
    # the elliptic closed form tends to the same limit, checked where it is still accurate
    d2 = 40 * MM
    g, err = cylinder_axial_force_with_error(2 * r, h, 2 * r, h, 1.0, 1.0, d2, method="exact")
    dip2 = -3 * mu_0 * m * m / (2 * np.pi * d2**4)
    assert err < 1e-7
    assert g / dip2 - 1 == pytest.approx(10 * (h * h / 6 - r * r / 2) / d2**2, rel=2e-2)


# ----------------------------------------------------------------- dipole and far field


def test_dipole_force_matches_magpylib_dipole_target():
    m1, m2 = 0.3, -0.7
    off = np.array([0.01, -0.02, 0.015])
    src = magpy.misc.Dipole(moment=(0, 0, m1))
    tgt = magpy.misc.Dipole(moment=(0, 0, m2), position=off)
    f_ref, _ = magpy.getFT(src, tgt, eps=1e-7)
    # magpylib differentiates B numerically: 1e-6
    assert rel(dipole_force(m1, m2, off), f_ref) < 1e-6
    assert dipole_force(1.0, 1.0, [0, 0, 0.01])[2] == pytest.approx(-3 * mu_0 / (2 * np.pi * 1e-8), rel=1e-14)


def test_tiny_cuboid_tends_to_dipole():
    ds, dt = np.array([1e-4, 2e-4, 1.5e-4]), np.array([2e-4, 1e-4, 1e-4])
    off = np.array([3e-3, 2e-3, 5e-3])
    f = cuboid_force(ds, dt, 1.2, 1.3, off, method="exact")
    m_s, m_t = 1.2 * ds.prod() / mu_0, 1.3 * dt.prod() / mu_0
    fd = dipole_force(m_s, m_t, off)
    d = np.linalg.norm(off)
    _, s2, _ = cuboid_moments(ds, dt)
    bound = far_field_error_bound(np.linalg.norm(ds) / 2, np.linalg.norm(dt) / 2, d, s2=s2)
    e = rel(fd, f)
    assert e < bound < 1e-2
    assert e > 1e-5  # it is a real (size/d)^2 effect, not rounding


@pytest.mark.parametrize("shape", ["cube", "flat", "tall"])
def test_far_field_error_bounds_hold_and_orders_are_right(shape):
    dims = {"cube": ([2, 2, 2], [2, 2, 2]), "flat": ([5, 5, 1], [4, 3, 0.5]), "tall": ([1, 1, 4], [2, 1, 3])}
    ds, dt = (np.array(v, float) * MM for v in dims[shape])
    rng = np.random.default_rng(3)
    dirs = rng.normal(size=(40, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    second, s2, s4 = cuboid_moments(ds, dt)
    ms, mt = 1.0 * ds.prod() / mu_0, 1.0 * dt.prod() / mu_0
    ra, rb = np.linalg.norm(ds) / 2, np.linalg.norm(dt) / 2
    errs = {}
    for d in (20 * MM, 40 * MM):
        off = dirs * d
        exact = exact_longdouble(ds, dt, 1.0, 1.0, off)
        norm = np.linalg.norm(exact, axis=1)
        e2 = np.linalg.norm(dipole_force(ms, mt, off) - exact, axis=1) / norm
        e4 = np.linalg.norm(far_field_force(ms, mt, off, second) - exact, axis=1) / norm
        assert np.all(e2 <= far_field_error_bound(ra, rb, d, s2=s2, order=2))
        assert np.all(e4 <= far_field_error_bound(ra, rb, d, s2=s2, s4=s4, order=4))
        errs[d] = (e2.max(), e4.max())
    # doubling the distance: dipole error / 4 (/ 16 for two cubes, whose second
    # moments are isotropic so the (size/d)^2 term vanishes), next order / 16 (+-40 %)
    p_dip = 16.0 if shape == "cube" else 4.0
    assert 0.6 * p_dip < errs[20 * MM][0] / errs[40 * MM][0] < 1.4 * p_dip
    assert 9.6 < errs[20 * MM][1] / errs[40 * MM][1] < 22.4


# ----------------------------------------------------------------- switch-over rule


def test_cuboid_rounding_estimate_is_an_overestimate():
    hs, ht = np.array([0.5, 0.4, 0.3]), np.array([0.35, 0.5, 0.2])
    rng = np.random.default_rng(1)
    dirs = rng.normal(size=(30, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    for d in (5.0, 20.0, 40.0):
        off = dirs * d
        f64 = analytic_cuboid._closed_form(hs[None], ht[None], off[None])[0]
        f80 = akoun_sum_80(hs, ht, off)
        actual = np.linalg.norm(f64 - f80, axis=1) / np.linalg.norm(f80, axis=1)
        _, est = cuboid_force_with_error(2 * hs, 2 * ht, 1.0, 1.0, off, method="exact")
        # documented margin: estimate >= 5 x actual
        assert np.all(est >= 5 * actual)


def test_cuboid_rounding_estimate_covers_very_different_sizes():
    # a 0.1 mm cube near a 50 mm cube: terms scale with the big one, F with the small one
    ds, dt = np.full(3, 50 * MM), np.full(3, 0.1 * MM)
    rng = np.random.default_rng(5)
    off = rng.uniform(-1, 1, size=(50, 3)) * 80 * MM
    off[:, 2] = np.abs(off[:, 2]) + 0.5 * (ds[2] + dt[2])
    f, est = cuboid_force_with_error(ds, dt, 1.0, 1.0, off)
    ref = exact_longdouble(ds, dt, 1.0, 1.0, off)
    actual = np.linalg.norm(f - ref, axis=1) / np.linalg.norm(ref, axis=1)
    assert np.all(est >= 5 * actual)
    assert actual.max() < 1e-4


def test_cuboid_switch_to_far_field_is_continuous():
    dim = np.array([5, 5, 5]) * MM
    direction = np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0])
    d = np.geomspace(10, 80, 400) * 5 * MM
    off = d[:, None] * direction
    auto, err = cuboid_force_with_error(dim, dim, 1.0, 1.0, off)
    cf, e_cf = cuboid_force_with_error(dim, dim, 1.0, 1.0, off, method="exact")
    ff, e_ff = cuboid_force_with_error(dim, dim, 1.0, 1.0, off, method="far")
    far = e_ff < e_cf
    assert not far[0] and far[-1]
    k = int(np.argmax(far))  # first far-field point: one switch along the ray
    assert np.all(far[k:]) and not np.any(far[:k])
    print(f"\ncube 5 mm: switch at d = {d[k] / (5 * MM):.1f} L, tolerance {err[k]:.1e}")
    assert 15 < d[k] / (5 * MM) < 50
    # both branches agree at the switch within the sum of their error estimates
    gap = np.linalg.norm(cf - ff, axis=1) / np.linalg.norm(ff, axis=1)
    assert np.all(gap[k - 3 : k + 3] <= (e_cf + e_ff)[k - 3 : k + 3])
    # the auto result never deviates from the accurate branch by more than its stated error
    assert np.all(rel(auto[k], cf[k]) <= e_cf[k] + err[k])
    assert err[k] < 1e-3
    np.testing.assert_array_equal(auto[far], ff[far])
    np.testing.assert_array_equal(auto[~far], cf[~far])


def test_cylinder_switch_to_far_field_is_continuous_and_accurate():
    args = (8 * MM, 8 * MM, 8 * MM, 8 * MM, 1.0, 1.0)
    dz = np.geomspace(20, 400, 60) * 8 * MM
    auto, err = cylinder_axial_force_with_error(*args, dz)
    cf, e_cf = cylinder_axial_force_with_error(*args, dz, method="exact")
    far = err < e_cf
    k = int(np.argmax(far))
    assert far[-1] and not far[0] and np.all(far[k:])
    print(f"\ncylinder d = h = 8 mm: switch at dz = {dz[k] / (8 * MM):.0f} d, tolerance {err[k]:.1e}")
    assert err[k] < 1e-6
    # against the cancellation-free Bessel kernel: each stated error holds
    pick = [0, k - 1, k, k + 1, len(dz) - 1]
    ref = cylinder_axial_force_bessel(*args, dz[pick])
    assert np.all(np.abs(auto[pick] - ref) <= err[pick] * np.abs(ref) + 1e-11 * np.abs(ref))
    assert np.all(np.abs(cf[pick] - ref) <= e_cf[pick] * np.abs(ref) + 1e-11 * np.abs(ref))


# ----------------------------------------------------------------- properties

lengths = st.floats(1e-4, 5e-2)
pols = st.floats(-1.5, 1.5).filter(lambda j: abs(j) > 1e-3)


@settings(max_examples=60, deadline=None)
@given(
    st.tuples(lengths, lengths, lengths),
    st.tuples(lengths, lengths, lengths),
    pols,
    pols,
    st.tuples(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.floats(-0.2, 0.2)),
)
def test_cuboid_property_finite_everywhere(ds, dt, js, jt, off):
    f, err = cuboid_force_with_error(ds, dt, js, jt, np.array(off))
    assert np.all(np.isfinite(f))
    assert np.isfinite(err) or np.linalg.norm(f) == 0.0


@settings(max_examples=60, deadline=None)
@given(st.tuples(lengths, lengths, lengths), st.tuples(lengths, lengths, lengths), pols, st.floats(0.0, 3.0))
def test_cuboid_property_coaxial_parallel_magnets_attract(ds, dt, j, gap_rel):
    off = np.array([0.0, 0.0, 0.5 * (ds[2] + dt[2]) + gap_rel * max(ds + dt)])
    f, err = cuboid_force_with_error(ds, dt, j, 1.2 * j, off)
    assert np.all(np.isfinite(f)) and f[2] < 0.0
    # lateral components vanish by symmetry, up to the stated rounding error
    assert abs(f[0]) <= max(1e-9, err) * abs(f[2]) and abs(f[1]) <= max(1e-9, err) * abs(f[2])
    assert cuboid_force(ds, dt, j, 1.2 * j, -off)[2] > 0.0


@settings(max_examples=60, deadline=None)
@given(lengths, lengths, lengths, lengths, pols, st.floats(0.0, 30.0))
def test_cylinder_property_coaxial_parallel_magnets_attract(d1, h1, d2, h2, j, gap_rel):
    dz = 0.5 * (h1 + h2) + gap_rel * max(d1, h1, d2, h2)
    f = cylinder_axial_force(d1, h1, d2, h2, j, 0.8 * j, np.array([dz, -dz]))
    assert np.all(np.isfinite(f)) and f[0] < 0.0 < f[1]
    assert f[1] == pytest.approx(-f[0], rel=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    st.tuples(lengths, lengths, lengths),
    st.tuples(lengths, lengths, lengths),
    pols,
    pols,
    st.tuples(st.floats(-0.1, 0.1), st.floats(-0.1, 0.1), st.floats(0.0, 0.2)),
)
def test_cuboid_property_newtons_third_law(ds, dt, js, jt, off):
    off = np.array(off)
    off[2] += 0.5 * (ds[2] + dt[2])  # target above the source: never overlapping
    f, err = cuboid_force_with_error(ds, dt, js, jt, off)
    g, err_g = cuboid_force_with_error(dt, ds, jt, js, -off)
    assert np.linalg.norm(f + g) <= (2 * (err + err_g) + 1e-12) * np.linalg.norm(f)


# ----------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "call",
    [
        lambda: cuboid_force([1, 1], [1, 1, 1], 1, 1, [0, 0, 2]),
        lambda: cuboid_force([1, -1, 1], [1, 1, 1], 1, 1, [0, 0, 2]),
        lambda: cuboid_force([1, 1, 1], [1, 1, 1], 1, 1, [0, 2]),
        lambda: cuboid_force([1, 1, 1], [1, 1, 1], 1, 1, [0, 0, np.nan]),
        lambda: cuboid_force([1, 1, 1], [1, 1, 1], 1, 1, [0, 0, 2], method="fast"),
        lambda: cylinder_axial_force(0.0, 1, 1, 1, 1, 1, 2),
        lambda: cylinder_axial_force(1, 1, 1, 1, 1, 1, [2, np.inf]),
    ],
)
def test_bad_input_raises(call):
    with pytest.raises(BadInput):
        call()
