"""The magnet-length cases against independent results: the paper's p*(z) with exact extrema
(`PowerLawCurve`, the general tracer; with linear elastic parts each case is again a p*(z)),
and a direct solve of two slices joined by a spring between their heights (nonlinear walls),
whose weak- and strong-spring ends are the independent and the centre-tied cases."""

from __future__ import annotations

import numpy as np
import pytest

from mehpp_cad.errors import BadInput
from mehpp_cad.hysteresis import PowerLawCurve, hysteresis_loop
from mehpp_cad.section.magnet_length import _loop, magnet_length_limits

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
    np.testing.assert_allclose(lim.centre_tied, _exact(fill * S_M + (1 - fill) * S_G, 1.0), atol=1e-9)
    np.testing.assert_allclose(lim.independent, _exact(S_M, 1.0 / fill), atol=1e-9)


def test_a_magnet_filling_its_pitch_changes_nothing():
    z, p, e_m, e_g = _curves(41)
    lim = magnet_length_limits(1.0, z, p, z, e_m, z, e_g, 1.0, 1.0)
    assert lim.centre_tied == lim.modelled == lim.independent


def test_curves_that_do_not_cover_the_path_or_a_bad_fill_are_refused():
    z, p, e_m, e_g = _curves(41)
    with pytest.raises(BadInput, match="must cover"):
        magnet_length_limits(0.75, z, p, z[5:], e_m[5:], z, e_g, 1.0, 1.0)
    with pytest.raises(BadInput, match=r"\(0, 1\]"):
        magnet_length_limits(0.0, z, p, z, e_m, z, e_g, 1.0, 1.0)


def _two_slices(z, e_m, e_g, magnets, fill: float, spring: float) -> np.ndarray:
    """Chamber pressure at each magnet height z of a pitch of two slices solved directly: the
    magnet's (length fill, wall e_m, the whole force) and the gap's (1 - fill, wall e_g, at its
    own height), joined by a spring (per pitch) between their heights; Newton from rest outward
    and inward."""
    from scipy.optimize import newton

    def p_magnet(zm, zg):
        return e_m(zm) - magnets(zm) / fill - spring / fill * (zm - zg)

    def gap_balance(zg, zm):
        return (1 - fill) * (e_g(zg) - p_magnet(zm, zg)) - spring * (zg - zm)

    p = np.empty_like(z)
    start = int(np.searchsorted(z, 1.0))
    for heights in (range(start, len(z)), range(start - 1, -1, -1)):
        zg = 1.0
        for i in heights:
            zg = newton(gap_balance, zg, args=(z[i],), tol=1e-14, maxiter=200)
            p[i] = p_magnet(z[i], zg)
    return p


def test_the_independent_and_centre_tied_cases_are_the_ends_of_a_direct_two_slice_solve():
    """Stiffening walls (cubic terms), the magnet forces as in the paper: the spring -> 0 gives the
    independent case, the spring -> infinity the centre-tied one (measured: 0 and 6.5e-8 of the
    scale at a spring of 1e6), and a spring between gives pressures between them."""
    def e_m(z):
        return 1.3 * (1 - z) + 0.8 * (1 - z) ** 3

    def e_g(z):
        return 0.6 * (1 - z) + 0.5 * (1 - z) ** 3

    def magnets(z):
        return A_MI / (8 * z ** 3) - A_MO / (Z1 - z) ** 3

    fill = 0.75
    z = np.linspace(Z_IN, Z_OUT, 401)
    lim = magnet_length_limits(fill, z, e_m(z) - magnets(z), z, e_m(z), z, e_g(z), 1.0, 1.0)
    loose = _loop(z, _two_slices(z, e_m, e_g, magnets, fill, 0.0), 1.0, 1.0)
    tight = _loop(z, _two_slices(z, e_m, e_g, magnets, fill, 1e6), 1.0, 1.0)
    np.testing.assert_allclose(loose, lim.independent, atol=1e-9)
    np.testing.assert_allclose(tight, lim.centre_tied, atol=4e-7)
    mid = _loop(z, _two_slices(z, e_m, e_g, magnets, fill, 0.3), 1.0, 1.0)
    for k in (0, 1):
        lo, hi = sorted((lim.independent[k], lim.centre_tied[k]))
        assert lo < mid[k] < hi


def test_a_designs_cases_start_from_its_own_verdict_and_refuse_a_gappy_curve(monkeypatch):
    """Wiring, by the frame on the baseline: the modelled case is the verdict's own right loop (the
    same path, the same loop routine); a section without magnet forces whose path misses a height
    inside the right section's is refused, not bridged."""
    from conftest import DESIGNS

    from mehpp_cad.design import load_design
    from mehpp_cad.screen import magnet_curves
    from mehpp_cad.section import magnet_length, models
    from mehpp_cad.verdict import section_verdict

    d = load_design(DESIGNS / "baseline.toml")
    c = magnet_curves(d)
    v = section_verdict(d, c.z, c.closing, c.opening, model="frame")
    lim = magnet_length.design_magnet_length_limits(d, v)
    scale = v.pressure_scale
    np.testing.assert_allclose(lim.modelled, (v.right.p_close * scale, v.right.p_open * scale), rtol=1e-12)
    assert lim.fill == pytest.approx(0.75, rel=1e-12)
    assert all(np.isfinite(lim.centre_tied)) and all(np.isfinite(lim.independent))
    real = models.section_reach_folds

    def gappy(*args, **kw):
        p, ok, folds = real(*args, **kw)
        ok = ok.copy()
        ok[0, len(v.z) // 2] = False
        return p, ok, folds

    monkeypatch.setattr(models, "section_reach_folds", gappy)
    with pytest.raises(BadInput, match="misses 1 heights"):
        magnet_length.design_magnet_length_limits(d, v)
