"""Robust design: tolerance model, Monte Carlo yield, controller window, Sobol sensitivities."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from conftest import DESIGNS, dump_toml, load_raw, set_dotted
from mehpp_cad.cli import main
from mehpp_cad.design import design_from_dict, load_design
from mehpp_cad.errors import BadInput
from mehpp_cad.robust.sensitivity import sobol_indices, switching_separation
from mehpp_cad.robust.tolerances import Factor, perturbed_source, tolerance_model
from mehpp_cad.robust.yield_mc import (SampleOutcome, controller_window, evaluate_samples, sobol_points,
                                       tolerance_yield, yield_estimate)
from mehpp_cad.screen import screen

ZERO = {"magnet_polarization_t": 0.0, "magnet_size_mm": 0.0, "membrane_thickness_mm": 0.0,
        "print_position_mm": 0.0, "modulus_fraction": 0.0}


def _with_tolerances(name: str, **tol):
    raw = load_raw(name)
    raw["tolerances"] = tol
    return design_from_dict(raw)


def test_defaults_come_from_the_grade_and_the_material_and_leave_the_content_hash():
    base = load_design(DESIGNS / "baseline.toml")
    model = {t.name: t for t in tolerance_model(base)}
    assert model["inner polarization (T)"].half_width == 0.025          # N52: 1.43-1.48 T
    assert model["membrane thickness (mm)"].half_width == 0.05
    from mehpp_cad.materials import shore_a_to_youngs_modulus as gent

    e = model["membrane modulus (MPa)"]
    assert e.half_width / e.nominal == pytest.approx(0.5 * (gent(43) - gent(37)) / gent(40), rel=1e-12)
    tight = _with_tolerances("baseline", magnet_size_mm=0.01)
    assert tight.content_hash == base.content_hash      # tolerances change no screen
    assert {t.factor for t in model.values()} == set(Factor)


def test_zero_tolerances_reproduce_the_nominal_screen_exactly():
    d = _with_tolerances("baseline", **ZERO)
    model = tolerance_model(d)
    u = sobol_points(len(model), 4, 1, seed=3)[0]
    for x in u:
        assert design_from_dict(perturbed_source(d, model, x)).content_hash == d.content_hash
    o = evaluate_samples(d, model, u)
    nominal = screen(d, safety_factor=1.0).section
    assert o.works.all()
    np.testing.assert_array_equal(o.p_high, np.full(4, nominal.sequence.p_high))
    np.testing.assert_array_equal(o.right_open, np.full(4, 1e3 * nominal.kpa(nominal.right.p_open)))


def test_a_sample_moves_exactly_the_toleranced_inputs_within_their_half_widths():
    d = load_design(DESIGNS / "baseline.toml")
    model = tolerance_model(d)
    lo = perturbed_source(d, model, np.zeros(len(model)))
    hi = perturbed_source(d, model, np.full(len(model), 1 - 1e-12))
    assert lo["channel"]["membrane_thickness_mm"] == pytest.approx(1.15, abs=1e-12)
    assert hi["housing"]["stop_gap_mm"] == pytest.approx(1.55, abs=1e-9)
    assert lo["magnets"]["inner"]["grade"] is None and lo["magnets"]["inner"]["polarization_t"] == \
        pytest.approx(1.43, abs=1e-12)
    assert lo["magnets"]["outer"]["size_mm"] == pytest.approx([5.95, 5.95, 0.45], abs=1e-12)
    assert lo["channel"]["lumen_width_mm"] == d.source["channel"]["lumen_width_mm"]  # not toleranced


def test_far_inside_pumps_always_and_a_design_that_fails_nominally_never():
    good = _with_tolerances("baseline", magnet_polarization_t=0.005, magnet_size_mm=0.01,
                            membrane_thickness_mm=0.01, print_position_mm=0.01, modulus_fraction=0.01)
    r = tolerance_yield(good, samples=16, replicates=4)
    assert r.yield_fraction == 1.0 and r.interval[1] == 1.0 and r.interval[0] > 0.75
    assert r.window is not None and r.window[0] >= r.nominal_window[0] * 0.95
    # magnets 30x weaker than N52: too little hysteresis, the flow reverses on depressurising
    raw = load_raw("baseline")
    for role in ("inner", "outer"):
        raw["magnets"][role].pop("grade", None)
        raw["magnets"][role]["polarization_t"] = 0.05
    raw["tolerances"] = {"magnet_size_mm": 0.01, "membrane_thickness_mm": 0.01, "print_position_mm": 0.01}
    r = tolerance_yield(design_from_dict(raw), samples=16, replicates=4)
    assert r.yield_fraction == 0.0 and r.interval[0] == 0.0 and r.window is None
    assert r.failures == {"does not pump": 16}


def test_yield_interval_covers_the_true_probability_and_qmc_converges():
    # synthetic indicator with a known probability: P(u0 + u1 < 0.7) = 0.7^2 / 2 = 0.245
    p_true = 0.245
    errors = []
    covered = 0
    for seed in range(40):
        u = sobol_points(3, 64, 8, seed)
        est, (lo, hi) = yield_estimate(u[..., 0] + u[..., 1] < 0.7)
        covered += lo <= p_true <= hi
        errors.append(abs(est - p_true))
    # nominal 95 %: 40 intervals, at least 34 cover (binomial 1 % tail)
    assert covered >= 34
    rms = {}
    for n in (64, 1024):
        e = [yield_estimate(sobol_points(3, n, 8, s)[..., :2].sum(axis=-1) < 0.7)[0] - p_true
             for s in range(20)]
        rms[n] = math.sqrt(np.mean(np.square(e)))
    # measured rate on this discontinuous integrand: n^-0.69 (rms 5.3e-3 at 64 x 8, 7.8e-4 at 1024 x 8;
    # plain MC would be n^-0.5, smooth integrands give QMC nearly n^-1); 40 of 40 intervals covered
    rate = math.log(rms[64] / rms[1024]) / math.log(16)
    assert 0.55 < rate < 1.1


def _outcome(works, hi, lo) -> SampleOutcome:
    n = len(works)
    nan = np.full(n, np.nan)
    return SampleOutcome(works=np.asarray(works), p_high=np.asarray(hi, float), p_low=np.asarray(lo, float),
                         right_close=nan, right_open=nan, left_close=nan, left_open=nan)


def test_controller_window_is_the_smallest_swing_that_serves_the_fraction_brute_force():
    rng = np.random.default_rng(5)
    n = 30
    works = rng.random(n) < 0.9
    hi = rng.normal(15e3, 2e3, n)
    lo = rng.normal(-2e3, 1e3, n)
    o = _outcome(works, hi, lo)
    for q in (0.5, 0.8):
        got = controller_window(o, q)
        best = None
        for a, b in itertools.product(hi, lo):
            served = np.sum(works & (hi <= a) & (lo >= b))
            if served >= math.ceil(q * n) and (best is None or a - b < best[0] - best[1]):
                best = (a, b)
        assert got is not None and got[0] - got[1] == pytest.approx(best[0] - best[1], rel=1e-12)
        assert np.sum(works & (hi <= got[0]) & (lo >= got[1])) >= math.ceil(q * n)
    assert controller_window(o, 1.0) is None          # some samples never pump
    with pytest.raises(BadInput):
        controller_window(o, 0.0)


def test_sobol_indices_of_the_ishigami_function():
    # Ishigami a = 7, b = 0.1 on [-pi, pi]^3: S1 = 0.3139, S2 = 0.4424, S3 = 0, ST1 = 0.5576,
    # ST2 = 0.4424, ST3 = 0.2437 (Saltelli et al., Global Sensitivity Analysis, 2008). Measured
    # with n = 1024, seed 1: largest error 0.004; grouped {x1, x2}: S = 0.7563 measured 0.7539
    def ishigami(u):
        x = -np.pi + 2 * np.pi * u
        return np.sin(x[:, 0]) + 7 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])

    r = sobol_indices(ishigami, ["x1", "x2", "x3"], 1024, seed=1)
    np.testing.assert_allclose(r.first, [0.3139, 0.4424, 0.0], atol=0.03)
    np.testing.assert_allclose(r.total, [0.5576, 0.4424, 0.2437], atol=0.03)
    g = sobol_indices(ishigami, ["x12", "x12", "x3"], 1024, seed=1)
    assert g.names == ("x12", "x3") and g.runs == 1024 * 4
    np.testing.assert_allclose(g.first, [0.7563, 0.0], atol=0.03)
    with pytest.raises(BadInput):
        sobol_indices(ishigami, ["a", "b", "c"], 100)


def test_switching_separation_is_the_smaller_margin_signed_by_the_nominal_order():
    nan = np.full(2, np.nan)
    o = SampleOutcome(works=np.ones(2, bool), p_high=nan, p_low=nan,
                      right_close=np.array([15.0, 1.0]), right_open=np.array([-1.0, 3.0]),
                      left_close=np.array([2.0, 2.0]), left_open=np.array([2.0, 2.0]))
    np.testing.assert_array_equal(switching_separation(o, "left_to_right"), [3.0, -1.0])


def test_cli_yield_json_and_bad_input(tmp_path, capsys):
    import json

    path = tmp_path / "tight.toml"
    raw = load_raw("baseline")
    raw["tolerances"] = {"magnet_size_mm": 0.02}
    path.write_text(dump_toml(raw))
    assert main(["yield", str(path), "--samples", "8", "--replicates", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["samples"] == 8 and out["section_model"] == "frame" and 0 <= out["yield"] <= 1
    assert out["tolerances"][2]["half_width"] == 0.02
    assert main(["yield", str(path), "--samples", "3", "--replicates", "2"]) == 2
    assert "--samples" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    raw["tolerances"] = {"magnet_size_mm": -0.1}
    bad.write_text(dump_toml(raw))
    assert main(["yield", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "tolerances.magnet_size_mm" in err and err.count("\n") == 1


def test_the_interval_covers_a_brute_force_estimate_on_a_small_pump_case():
    # the paper's design with a coarse printer (print position +-0.2 mm, not 0.05) sits near the
    # edge (measured: QMC 75 %, interval 63-84 %; plain MC 76.0 %, 46 of 192 samples fail; at the
    # default tolerances every sample pumps since the frame locates folds before a path's second
    # height and no longer takes its ramp step's secant as a predictor: it yielded 92.7 % before):
    # 64 quasi-random samples' interval against 192 independent plain Monte Carlo samples
    d = design_from_dict(set_dotted(load_raw("paper"), "tolerances.print_position_mm", 0.2))
    r = tolerance_yield(d, samples=64, replicates=8, seed=11)
    model = tolerance_model(d)
    u = np.random.default_rng(12).random((192, len(model)))
    brute = evaluate_samples(d, model, u).works.mean()
    assert 0.0 < brute < 1.0                 # an intermediate yield, so the check is not trivial
    assert r.interval[0] <= brute <= r.interval[1]


def test_verdict_separation_is_the_smaller_margin_of_the_screens_own_pressures():
    from mehpp_cad.robust.sensitivity import verdict_separation

    sec = screen(load_design(DESIGNS / "baseline.toml")).section     # pumps left to right
    rc, ro = sec.kpa(sec.right.p_close), sec.kpa(sec.right.p_open)
    lc, lo = sec.kpa(sec.left.p_close), sec.kpa(sec.left.p_open)
    assert verdict_separation(sec) == pytest.approx(1e3 * min(rc - lc, lo - ro), rel=1e-12)


def test_yield_on_two_workers_equals_one():
    """The samples screened in chunks on 2 local processes give the same outcome sample by sample."""
    from mehpp_cad.robust.yield_mc import tolerance_yield

    d = load_design(DESIGNS / "baseline.toml")
    one = tolerance_yield(d, samples=32, replicates=4, seed=11, workers=1)
    two = tolerance_yield(d, samples=32, replicates=4, seed=11, workers=2)
    np.testing.assert_array_equal(two.outcome.works, one.outcome.works)
    np.testing.assert_array_equal(two.outcome.p_high, one.outcome.p_high)
    assert two.yield_fraction == one.yield_fraction and two.failures == one.failures
