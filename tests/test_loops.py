"""The vectorised loops against the tracer (the oracle), row by row."""

from __future__ import annotations

import numpy as np
import pytest

from mehpp_cad import model
from mehpp_cad.errors import BadInput
from mehpp_cad.hysteresis import Classification, PowerLawCurve, SampledCurve, hysteresis_loop
from mehpp_cad.loops import power_law_loops, sampled_loops


def assert_matches_tracer(got, i, loop, rel_p, rel_area):
    r = got.row(i)
    assert r.classification == loop.classification, i
    assert r.zero_pressure_state == loop.zero_pressure_state, i
    assert r.n_jumps == loop.n_jumps, i
    assert r.p_close == pytest.approx(loop.p_close, rel=rel_p, abs=rel_p), i
    assert r.p_open == pytest.approx(loop.p_open, rel=rel_p, abs=rel_p), i
    assert r.loop_area == pytest.approx(loop.loop_area, rel=rel_area, abs=rel_area), i


def test_power_law_loops_match_the_tracer_on_random_parameters():
    rng = np.random.default_rng(7)
    n = 600
    z1 = rng.uniform(1.2, 2.5, n)
    z_in = rng.uniform(0.05, 0.9, n)
    z_out = np.maximum(np.minimum(rng.uniform(1.05, 2.4, n), z1 - rng.uniform(0.02, 0.3, n)), 1.01)
    z1 = np.maximum(z1, z_out + 0.01)
    a_mi = 10 ** rng.uniform(-4, 0.5, n)
    a_mo = np.where(rng.random(n) < 0.1, 0.0, a_mi * 10 ** rng.uniform(-2, 1, n))
    a_mi[:20] = 0.0   # outer magnets only, and none at all
    a_mo[:5] = 0.0
    got = power_law_loops(a_mi, a_mo, z1, z_in, z_out)
    seen = set()
    for i in range(n):
        loop = hysteresis_loop(PowerLawCurve(a_mi[i], a_mo[i], z1[i]), float(z_in[i]), float(z_out[i]))
        seen.add(loop.classification)
        # measured: p 3e-16, area 3e-13 relative (the tracer integrates branches by Gauss-Legendre)
        assert_matches_tracer(got, i, loop, 1e-12, 3e-12)
    assert seen == {"latching", "hysteresis_interior_branch", "no_hysteresis"}


def test_power_law_loops_at_a_crit():
    """An inflection in range (a = a_crit, a double root of dp*/dz) and just below it."""
    ac = float(model.a_crit(1.0, 1.5))
    cases = [(ac, ac, 1.5, 0.25, 1.25), (ac * (1 - 1e-13), ac * (1 - 1e-13), 1.5, 0.25, 1.25),
             (ac, ac, 1.5, 0.25, 0.7)]
    for a_mi, a_mo, z1, zi, zo in cases:
        got = power_law_loops(a_mi, a_mo, z1, zi, zo)
        loop = hysteresis_loop(PowerLawCurve(a_mi, a_mo, z1), zi, zo)
        assert_matches_tracer(got, 0, loop, 1e-12, 1e-12)


def _curves(rng, D, P, n_extrema):
    """Random sampled curves on random linspace grids with a chosen number of wiggles."""
    z = np.linspace(0.0, 1.0, P)[None, :] * rng.uniform(0.5, 3.0, (D, 1)) + rng.uniform(0.1, 2.0, (D, 1))
    x = (z - z[:, :1]) / (z[:, -1:] - z[:, :1])
    slope = rng.uniform(-3, 0.5, (D, 1))
    if n_extrema == 0:
        return z, slope * x
    if n_extrema == 1:
        return z, -(x - rng.uniform(0.2, 0.8, (D, 1))) ** 2 * rng.choice([-1, 1], (D, 1)) + 0.1 * x
    if n_extrema == 2:
        c = rng.uniform(0.2, 0.8, (D, 1))
        return z, (x - c) ** 3 - rng.uniform(0.01, 0.1, (D, 1)) * (x - c) + slope * 0.01
    k = rng.uniform(2, 6, (D, 1))
    return z, np.sin(k * np.pi * x + rng.uniform(0, 6, (D, 1))) * rng.uniform(0.2, 2, (D, 1)) + slope * x


@pytest.mark.parametrize("n_extrema", [0, 1, 2, "many"])
def test_sampled_loops_match_the_tracer_on_random_curves(n_extrema):
    rng = np.random.default_rng({0: 1, 1: 2, 2: 3, "many": 4}[n_extrema])
    D = 60
    z, p = _curves(rng, D, 41, n_extrema)
    got = sampled_loops(z, p)
    counts = []
    for i in range(D):
        loop = hysteresis_loop(SampledCurve(z[i], p[i]), float(z[i, 0]), float(z[i, -1]))
        counts.append(len(loop.extrema))
        # measured: p 1e-14; area 3.4e-7 relative, the tracer's Gauss-Legendre rule across
        # spline knots (the vectorised area integrates the cubic pieces exactly)
        assert_matches_tracer(got, i, loop, 1e-11, 3e-6)
    if n_extrema == "many":
        assert max(counts) >= 4
    else:
        assert set(counts) == {n_extrema}


def test_sampled_loops_on_irregular_grids_and_the_exact_area():
    """Rows that are not affine images of one grid take the per-row spline; area vs scipy."""
    from scipy.interpolate import CubicSpline

    rng = np.random.default_rng(5)
    z = np.sort(rng.uniform(0.2, 1.5, (8, 30)), axis=1)
    z[:, 0], z[:, -1] = 0.2, 1.5
    p = np.sin(5 * z) - 0.5 * z
    got = sampled_loops(z, p)
    for i in range(len(z)):
        loop = hysteresis_loop(SampledCurve(z[i], p[i]), 0.2, 1.5)
        assert_matches_tracer(got, i, loop, 1e-11, 3e-6)
    # a latching loop of a straight increasing line is the rectangle, exact
    line = np.linspace(0.2, 1.5, 10)
    one = sampled_loops(line[None, :], (2 * line - 1)[None, :])
    assert one.row(0).classification == Classification.LATCHING
    assert one.loop_area[0] == pytest.approx(1.3 * 2.6, rel=1e-14)
    # no hysteresis: the decreasing spline p = 1 - z^3; loop area 0, p_close = p(z_in)
    dec = sampled_loops(line[None, :], (1 - line**3)[None, :])
    assert dec.loop_area[0] == pytest.approx(0.0, abs=1e-15)
    assert dec.p_close[0] == pytest.approx(CubicSpline(line, 1 - line**3)(0.2), rel=1e-15)


def test_loops_bad_inputs():
    with pytest.raises(BadInput):
        sampled_loops(np.array([[0.0, 1.0, 1.0, 2.0]]), np.zeros((1, 4)))
    with pytest.raises(BadInput):
        sampled_loops(np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(BadInput):
        power_law_loops(0.1, 0.1, 1.5, 0.5, 0.4)
    with pytest.raises(BadInput):
        power_law_loops(-0.1, 0.1, 1.5, 0.25, 1.25)
