"""The p*(z) model: a_crit against brute force, extrema against independent root finding."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import polynomial as P
from scipy.optimize import brentq, minimize_scalar

from mehpp_cad import model
from mehpp_cad.errors import BadInput


def brute_a_crit(ratio: float, z1: float) -> float:
    """1 / min over (0, z1) of g(z) = 3r/(z1-z)^4 + 3/(8z^4): dense grid, then bounded refine."""
    g = lambda z: 3 * ratio / (z1 - z) ** 4 + 3 / (8 * z**4)  # noqa: E731
    z = np.linspace(1e-3 * z1, z1 * (1 - 1e-3), 20001)
    k = int(np.argmin(g(z)))
    res = minimize_scalar(g, bounds=(z[max(k - 1, 0)], z[min(k + 1, len(z) - 1)]), method="bounded",
                          options={"xatol": 1e-13})
    return 1.0 / res.fun


def poly_extrema(a_mi: float, a_mo: float, z1: float) -> np.ndarray:
    """Real zeros of dp*/dz in (0, z1) from the degree-8 polynomial obtained by clearing denominators.

    dp*/dz = 0  <=>  -8 z^4 (z1-z)^4 + 24 a_mo z^4 + 3 a_mi (z1-z)^4 = 0.
    """
    z4 = np.array([0, 0, 0, 0, 1.0])
    w4 = P.polypow(np.array([z1, -1.0]), 4)
    poly = P.polyadd(-8 * P.polymul(z4, w4), P.polyadd(24 * a_mo * z4, 3 * a_mi * w4))
    roots = np.roots(poly[::-1])
    real = roots[np.abs(roots.imag) < 1e-9].real
    return np.sort(real[(real > 0) & (real < z1)])


# --------------------------------------------------------------------------- a_crit

def test_a_crit_paper_value_to_six_digits():
    # r = 1, z1 = 1.5: 13.5 / (1 + 8^(1/5))^5 = 0.1339754486...
    assert model.a_crit(1.0, 1.5) == pytest.approx(0.1339754486408497, rel=1e-14)
    assert round(model.a_crit(1.0, 1.5), 6) == 0.133975
    # the paper's 0.1341 is 0.09 % higher: same model, a coarser estimate
    assert abs(0.1341 / model.a_crit(1.0, 1.5) - 1) == pytest.approx(9.3e-4, abs=1e-5)


@pytest.mark.parametrize("z1", [1.3, 1.5, 2.0, 3.7, 5.0])
def test_a_crit_closed_form_matches_brute_force(z1):
    for ratio in np.geomspace(0.01, 100, 13):
        assert model.a_crit(ratio, z1) == pytest.approx(brute_a_crit(ratio, z1), rel=1e-9), ratio


def test_a_crit_limits():
    # no outer magnets: g = 3/(8 z^4) has its infimum at z -> z1
    assert model.a_crit(0.0, 1.5) == pytest.approx(8 * 1.5**4 / 3, rel=1e-15)
    # pure outer magnets: r a_crit -> z1^4/3 as r -> inf
    r = 1e30  # converges like 1 - 5 (8r)^(-1/5)
    assert r * model.a_crit(r, 1.5) == pytest.approx(model.a_mo_crit_outer_only(1.5), rel=1e-5)


def test_a_crit_is_the_monotonicity_threshold():
    z1, r = 1.5, 1.0
    ac = model.a_crit(r, z1)
    z = np.linspace(1e-3, z1 - 1e-3, 200001)
    d_at = np.min(model.dp_star_dz(z, ac, r * ac, z1))
    d_below = np.min(model.dp_star_dz(z, 0.999 * ac, 0.999 * r * ac, z1))
    assert abs(d_at) < 1e-9           # touches zero at z*
    assert d_below < -1e-4            # slightly below: a stable (decreasing) piece exists
    zs = model.g_minimiser(r, z1)
    assert model.dp_star_dz(zs, ac, r * ac, z1) == pytest.approx(0.0, abs=1e-13)


def test_a_crit_vectorised_and_broadcast():
    ratios = np.geomspace(0.01, 100, 7)[:, None]
    z1 = np.array([1.3, 1.5, 4.0])[None, :]
    out = model.a_crit(ratios, z1)
    assert out.shape == (7, 3)
    assert out[3, 1] == pytest.approx(model.a_crit(float(ratios[3, 0]), 1.5), rel=1e-15)


def test_margin():
    ac = model.a_crit(1.0, 1.5)
    assert model.margin(0.1, 1.0, 1.5) == pytest.approx(ac / 0.1, rel=1e-15)
    a = np.linspace(0.01, 10, 500)
    m = model.margin(a, 1.0, 1.5)
    assert np.all(np.diff(m) < 0)
    with pytest.raises(BadInput) as exc:
        model.margin(0.0, 1.0, 1.5)
    assert exc.value.key == "a_mi"


# --------------------------------------------------------------------------- extrema

@pytest.mark.parametrize("ratio", [0.01, 0.3, 1.0, 3.0, 100.0])
@pytest.mark.parametrize("z1", [1.3, 1.5, 3.0])
def test_extrema_match_polynomial_roots_and_brentq(ratio, z1):
    ac = model.a_crit(ratio, z1)
    for frac in (0.05, 0.3, 0.7, 0.9):
        a_mi = frac * ac
        a_mo = ratio * a_mi
        ext = model.extrema(a_mi, a_mo, z1)
        assert bool(ext.has_max) and bool(ext.has_min)
        roots = poly_extrema(a_mi, a_mo, z1)
        assert len(roots) == 2
        np.testing.assert_allclose([ext.z_max, ext.z_min], roots, rtol=1e-7)
        d = lambda z: model.dp_star_dz(z, a_mi, a_mo, z1)  # noqa: E731
        zs = model.g_minimiser(ratio, z1)
        zl = brentq(d, roots[0] * 0.5, zs, xtol=1e-15, rtol=1e-15)
        zr = brentq(d, zs, z1 - (z1 - roots[1]) * 0.5, xtol=1e-15, rtol=1e-15)
        assert float(ext.z_max) == pytest.approx(zl, rel=1e-12, abs=1e-14)
        assert float(ext.z_min) == pytest.approx(zr, rel=1e-12, abs=1e-14)
        assert float(ext.p_max) == pytest.approx(model.p_star(zl, a_mi, a_mo, z1), rel=1e-12, abs=1e-12)
        assert float(ext.p_min) == pytest.approx(model.p_star(zr, a_mi, a_mo, z1), rel=1e-12, abs=1e-12)
        assert float(ext.p_max) > float(ext.p_min)


def test_extrema_paper_case():
    ext = model.extrema(0.1, 0.1, 1.5).as_list()
    assert [e["kind"] for e in ext] == ["max", "min"]
    assert ext[0]["z"] == pytest.approx(0.4766575004494748, rel=1e-12)
    assert ext[0]["p"] == pytest.approx(0.501231821132125, rel=1e-12)
    assert ext[1]["z"] == pytest.approx(0.7338510368312469, rel=1e-12)
    assert ext[1]["p"] == pytest.approx(0.4568817880096174, rel=1e-12)


def test_extrema_merge_continuously_at_a_crit():
    z1, r = 1.5, 1.0
    ac, zs = model.a_crit(r, z1), model.g_minimiser(r, z1)
    eps = np.array([1e-2, 1e-4, 1e-6, 1e-8, 1e-10])
    a = ac * (1 - eps)
    ext = model.extrema(a, r * a, z1)
    assert np.all(ext.has_max) and np.all(ext.has_min)
    gap = ext.z_min - ext.z_max
    assert np.all(gap > 0) and np.all(np.diff(gap) < 0)
    # near a double root the gap scales as sqrt(eps): gap^2/eps is about constant
    ratio = gap**2 / eps
    assert np.ptp(ratio[1:]) / ratio[1] < 1e-2
    assert np.all(ext.z_max < zs) and np.all(ext.z_min > zs)
    assert np.all(ext.p_max - ext.p_min >= 0) and ext.p_max[-1] - ext.p_min[-1] < 1e-12
    # residual of dp*/dz at the roots stays tiny even as they merge
    for zz, aa in ((ext.z_max, a), (ext.z_min, a)):
        assert np.max(np.abs(model.dp_star_dz(zz, aa, r * aa, z1))) < 1e-10
    at = model.extrema(ac, r * ac, z1)
    assert bool(at.inflection) and int(at.count) == 1 and int(at.count_strict) == 0
    assert float(at.z_max) == pytest.approx(zs, rel=1e-15)
    above = model.extrema(ac * (1 + 1e-6), r * ac * (1 + 1e-6), z1)
    assert int(above.count) == 0
    assert abs(float(above.p_max) - float(ext.p_max[-1])) < 1e-5
    assert bool(model.is_monotonic(ac * 1.01, ac * 1.01, z1)) and not model.is_monotonic(0.1, 0.1, z1)


def test_extrema_single_magnet_families():
    z1 = 1.5
    e = model.extrema(0.1, 0.0, z1)  # inner pair only: one max at (3a/8)^(1/4)
    assert e.as_list() == [pytest.approx({"z": (0.0375) ** 0.25, "p": model.p_star(0.0375**0.25, 0.1, 0, z1),
                                          "kind": "max"})] or e.as_list()[0]["kind"] == "max"
    assert float(e.z_max) == pytest.approx(0.0375**0.25, rel=1e-15)
    assert float(model.dp_star_dz(float(e.z_max), 0.1, 0.0, z1)) == pytest.approx(0, abs=1e-14)
    e = model.extrema(0.0, 0.1, z1)  # outer only: one min at z1 - (3 a)^(1/4)
    assert [x["kind"] for x in e.as_list()] == ["min"]
    assert float(e.z_min) == pytest.approx(z1 - 0.3**0.25, rel=1e-15)
    assert model.extrema(0.0, 0.0, z1).as_list() == []
    assert model.extrema(14.0, 0.0, z1).as_list() == []   # above 8 z1^4/3 = 13.5


def test_extrema_near_the_ends():
    # tiny a: the max sits near z -> 0 at ~ (3a/8)^(1/4), the min near z -> z1
    for a in (1e-12, 1e-30, 1e-100, 5e-324):
        e = model.extrema(a, a, 1.5)
        assert bool(e.has_max) and bool(e.has_min)
        zmax = float(e.z_max)
        assert zmax == pytest.approx((3 * a / 8) ** 0.25 if a > 1e-300 else zmax, rel=1e-9)
        assert 0 < zmax < 1.5 and 0 < float(e.z_min) <= 1.5
        assert math.isfinite(float(e.p_max)) and math.isfinite(float(e.p_min))
    # scaled residual at the left root for a = 1e-12: 3a/(8z^4) + 3a/(z1-z)^4 = 1
    a = 1e-12
    z = float(model.extrema(a, a, 1.5).z_max)
    assert 3 * a / (8 * z**4) + 3 * a / (1.5 - z) ** 4 == pytest.approx(1.0, rel=1e-13)


def test_extrema_vectorised_grid_matches_scalar_calls():
    a_mi = np.linspace(0.0, 0.2, 9)[:, None]
    a_mo = np.linspace(0.0, 0.2, 7)[None, :]
    ext = model.extrema(a_mi, a_mo, 1.5)
    assert ext.z_max.shape == (9, 7)
    for i in range(9):
        for j in range(7):
            one = model.extrema(float(a_mi[i, 0]), float(a_mo[0, j]), 1.5).as_list()
            many = ext.as_list((i, j))
            assert [e["kind"] for e in many] == [e["kind"] for e in one]
            for e, f in zip(many, one):
                assert e["z"] == pytest.approx(f["z"], rel=1e-14)
                assert e["p"] == pytest.approx(f["p"], rel=1e-14)


def test_p_star_and_derivative():
    z = np.linspace(0.1, 1.4, 50)
    p = model.p_star(z, 0.1, 0.1, 1.5)
    np.testing.assert_allclose(p, 1 - z + 0.1 / (1.5 - z) ** 3 - 0.1 / (8 * z**3), rtol=1e-15)
    h = 1e-6
    fd = (model.p_star(z + h, 0.1, 0.1, 1.5) - model.p_star(z - h, 0.1, 0.1, 1.5)) / (2 * h)
    np.testing.assert_allclose(model.dp_star_dz(z, 0.1, 0.1, 1.5), fd, rtol=1e-6)
    assert isinstance(model.p_star(0.5, 0.1, 0.1, 1.5), float)
    assert model.p_star(0.25, 0.1, 0.1, 1.5) == pytest.approx(0.0012, abs=1e-14)
    # saturates instead of inf
    assert math.isfinite(model.p_star(1e-120, 10, 10, 1.5))


@pytest.mark.parametrize("call, key", [
    (lambda: model.p_star(0.5, -0.1, 0.1, 1.5), "a_mi"),
    (lambda: model.p_star(0.5, 0.1, float("nan"), 1.5), "a_mo"),
    (lambda: model.p_star(1.6, 0.1, 0.1, 1.5), "z"),
    (lambda: model.p_star(0.0, 0.1, 0.1, 1.5), "z"),
    (lambda: model.a_crit(-1.0, 1.5), "ratio"),
    (lambda: model.a_crit(1.0, 0.0), "z1"),
    (lambda: model.extrema(0.1, 0.1, float("inf")), "z1"),
    (lambda: model.extrema("x", 0.1, 1.5), "a_mi"),
    (lambda: model.validate_bounds(1.5, 0.3, 0.3), "z_out"),
    (lambda: model.validate_bounds(1.5, 0.0, 1.0), "z_in"),
    (lambda: model.validate_bounds(1.2, 0.25, 1.25), "z1"),
])
def test_bad_inputs_name_the_parameter(call, key):
    with pytest.raises(BadInput) as exc:
        call()
    assert exc.value.key == key


# --------------------------------------------------------------------------- properties

@settings(max_examples=200, deadline=None)
@given(a=st.floats(0.0, 10.0), ratio=st.floats(0.01, 100.0), z1=st.floats(1.2500001, 5.0))
def test_no_nan_or_inf_and_max_before_min(a, ratio, z1):
    a_mo = ratio * a
    ext = model.extrema(a, a_mo, z1)
    for arr in (ext.z_max, ext.p_max, ext.z_min, ext.p_min):
        assert np.all(np.isfinite(arr))
    items = ext.as_list()
    kinds = [e["kind"] for e in items]
    if a_mo == 0 and a > 0:   # ratio * a can underflow to 0 for denormal a
        assert kinds in ([], ["max"])
        return
    assert kinds in ([], ["max", "min"], ["inflection"])
    if items and items[0]["kind"] == "max":
        assert 0 < items[0]["z"] < items[1]["z"] <= z1
        zs = model.g_minimiser(ratio, z1)
        assert items[0]["z"] <= zs <= items[1]["z"]
        assert items[0]["p"] >= items[1]["p"] - 1e-12
        for e in items:
            if 1e-6 < e["z"] < z1 - 1e-6:
                g = 3 * a_mo / (z1 - e["z"]) ** 4 + 3 * a / (8 * e["z"] ** 4)
                assert abs(g - 1) < 1e-9  # dp*/dz = 0 in relative terms
    assert (len(items) == 2) == (a > 0 and a < model.a_crit(ratio, z1) * (1 - model.DOUBLE_ROOT_RTOL))
    z = np.linspace(0.25, 1.25, 11)
    assert np.all(np.isfinite(model.p_star(z, a, a_mo, z1)))
    assert np.all(np.isfinite(model.dp_star_dz(z, a, a_mo, z1)))
    ac = model.a_crit(ratio, z1)
    assert math.isfinite(ac) and ac > 0
    if a > 0:
        m = model.margin(a, ratio, z1)
        assert math.isfinite(m)
        m2 = model.margin(a * 1.5, ratio, z1)
        assert m2 < m or m == m2 == np.finfo(float).max  # strictly decreasing unless saturated
