"""The magnet-length limits against the paper's p*(z) with exact extrema (`PowerLawCurve`, the
general tracer): on curves whose elastic parts are linear, each limit is again a p*(z), with
k and the magnet coefficients rescaled by hand."""

from __future__ import annotations

import numpy as np
import pytest

from mehpp_cad.errors import BadInput
from mehpp_cad.hysteresis import PowerLawCurve, hysteresis_loop
from mehpp_cad.section.magnet_length import magnet_length_limits

A_MI, A_MO, Z1, Z_IN, Z_OUT = 0.13, 0.013, 1.625, 0.2375, 1.375
S_M, S_G = 1.3, 0.6            # the inclusion's and the bare wall's stiffness (units of the scale)


def _curves(n: int = 401):
    z = np.linspace(Z_IN, Z_OUT, n)
    magnets = A_MO / (Z1 - z) ** 3 - A_MI / (8 * z ** 3)        # the forces' share, -M(z)
    return z, S_M * (1 - z) + magnets, S_M * (1 - z), S_G * (1 - z)


def _exact(stiffness: float, force_scale: float) -> tuple[float, float]:
    """Switching pressures of stiffness (1 - z) + force_scale (a_mo/(z1-z)^3 - a_mi/(8 z^3))."""
    loop = hysteresis_loop(PowerLawCurve(force_scale * A_MI / stiffness, force_scale * A_MO / stiffness, Z1),
                           Z_IN, Z_OUT)
    assert loop.p_close is not None and loop.p_open is not None
    return stiffness * loop.p_close, stiffness * loop.p_open


@pytest.mark.parametrize("fill", [0.75, 0.5])
def test_each_limit_is_the_paper_curve_with_rescaled_coefficients(fill):
    z, p, e_m, e_g = _curves()
    lim = magnet_length_limits(fill, z, p, z, e_m, z, e_g, 1.0, 1.0)
    # the spline through 401 samples against exact extrema (the modelled and coupled curves close
    # at an interior maximum, the independent ones at the outer contact): measured <= 1.8e-10
    np.testing.assert_allclose(lim.modelled, _exact(S_M, 1.0), atol=1e-9)
    np.testing.assert_allclose(lim.coupled, _exact(fill * S_M + (1 - fill) * S_G, 1.0), atol=1e-9)
    np.testing.assert_allclose(lim.independent, _exact(S_M, 1.0 / fill), atol=1e-9)
    shifts = lim.shifts()
    assert shifts["coupled"][0] == lim.coupled[0] - lim.modelled[0]


def test_a_magnet_filling_its_pitch_changes_nothing():
    z, p, e_m, e_g = _curves(41)
    lim = magnet_length_limits(1.0, z, p, z, e_m, z, e_g, 1.0, 1.0)
    assert lim.coupled == lim.modelled == lim.independent


def test_curves_that_do_not_cover_the_path_or_a_bad_fill_are_refused():
    z, p, e_m, e_g = _curves(41)
    with pytest.raises(BadInput, match="must cover"):
        magnet_length_limits(0.75, z, p, z[5:], e_m[5:], z, e_g, 1.0, 1.0)
    with pytest.raises(BadInput, match=r"\(0, 1\]"):
        magnet_length_limits(0.0, z, p, z, e_m, z, e_g, 1.0, 1.0)
