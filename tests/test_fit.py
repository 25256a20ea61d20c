"""Power-law fits of magnetic pressure curves (synthetic data with known answers)."""

from __future__ import annotations

import numpy as np
import pytest

from mehpp_cad.errors import BadInput
from mehpp_cad.fit import fit_free_exponent, fit_power_law


def test_recovers_k_exactly_on_inverse_cube_data():
    d = np.linspace(2e-3, 1e-2, 40)
    k = 3.7e-5
    fit = fit_power_law(d, k / d**3)
    assert fit.k == pytest.approx(k, rel=1e-12)
    assert fit.max_rel_error < 1e-12
    assert fit.r_squared == pytest.approx(1.0, abs=1e-12)


def test_within_noise_on_noisy_data():
    rng = np.random.default_rng(7)
    d = np.linspace(2e-3, 1e-2, 400)
    k, sigma = 3.7e-5, 0.02
    p = k / d**3 * (1 + sigma * rng.standard_normal(d.size))
    fit = fit_power_law(d, p)
    # standard error of the mean relative residual: sigma / sqrt(N) = 1e-3; allow 4 of them
    assert fit.k == pytest.approx(k, rel=4 * sigma / np.sqrt(d.size))
    assert 2 * sigma < fit.max_rel_error < 6 * sigma


def test_relative_fit_weights_the_far_end():
    # an absolute fit would follow the near end; the relative one balances both ends
    d = np.linspace(2e-3, 1e-2, 50)
    p = 1e-8 / d**4  # dipole-like
    fit = fit_power_law(d, p)
    rel = fit.pressure(d) / p - 1
    assert rel[0] < 0 < rel[-1]  # under at short range, over at long range
    assert abs(abs(rel[0]) - abs(rel[-1])) < 0.5 * abs(rel).max()


def test_free_exponent_finds_the_dipole_law():
    d = np.geomspace(2e-3, 2e-2, 30)
    fit = fit_free_exponent(d, 2.5e-9 / d**4)
    assert fit.n == pytest.approx(4.0, abs=1e-10)
    assert fit.k == pytest.approx(2.5e-9, rel=1e-9)


def test_fit_scales_with_polarization_squared():
    d = np.linspace(2e-3, 1e-2, 20)
    base = 1e-8 / d**4 + 3e-6 / d**3
    assert fit_power_law(d, 4 * base).k == pytest.approx(4 * fit_power_law(d, base).k, rel=1e-12)


@pytest.mark.parametrize("d,p", [([1e-3], [1.0]), ([1e-3, 2e-3], [1.0, -1.0]),
                                 ([1e-3, np.nan], [1.0, 1.0]), ([0.0, 1e-3], [1.0, 1.0])])
def test_bad_samples_raise(d, p):
    with pytest.raises(BadInput):
        fit_power_law(d, p)


def test_r_squared_of_a_hand_computed_fit():
    """Three points whose R^2 is worked by hand: d = 1, 2, 4 and p = 8, 2, 1/4 against p = k/d^3.

    u = 1/(d^3 p) = 1/8, 1/16, 1/16; k = sum u / sum u^2 = (1/4)/(6/256) = 32/3, so the fit is
    32/3, 4/3, 1/6; residuals 8 - 32/3 = -8/3, 2 - 4/3 = 2/3, 1/4 - 1/6 = 1/12; SS_res = 64/9 +
    4/9 + 1/144 = 1089/144; mean p = 41/12, SS_tot = (55/12)^2 + (17/12)^2 + (38/12)^2 =
    4758/144; R^2 = 1 - 1089/4758 = 3669/4758. Max relative error: |32/3/8 - 1| = 1/3.
    """
    fit = fit_power_law(np.array([1.0, 2.0, 4.0]), np.array([8.0, 2.0, 0.25]))
    assert fit.k == pytest.approx(32 / 3, rel=1e-14)
    assert fit.r_squared == pytest.approx(3669 / 4758, rel=1e-13)
    assert fit.max_rel_error == pytest.approx(1 / 3, rel=1e-13)
