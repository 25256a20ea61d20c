"""The yield's response surface: its fit and leave-one-out error, the derived sample designs,
and the surrogate yield against every sample screened exactly."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import DESIGNS, dump_toml, load_raw
from mehpp_cad.cli import main
from mehpp_cad.design import design_from_dict, load_design
from mehpp_cad.errors import BadInput
from mehpp_cad.robust.surrogate import feature_count, fit_quadratic, quadratic_features
from mehpp_cad.robust.tolerances import SampleDesigns, perturbed_source, tolerance_model
from mehpp_cad.robust.yield_mc import screen_rows, sobol_points, tolerance_yield
from mehpp_cad.robust.yield_surrogate import (build_designs, face_points, interleaved, margin_weights,
                                              rest_offsets, training_rows)
from mehpp_cad.screen import Z_SAMPLES, magnet_curves_batch, rest_departures_batch, screen


def test_quadratic_fit_is_exact_on_a_quadratic_and_its_leave_one_out_matches_refitting():
    rng = np.random.default_rng(3)
    d, n = 4, 60
    u = rng.random((n, d))
    x = 2 * u - 1
    exact = 1.5 + x[:, 0] - 2 * x[:, 1] * x[:, 2] + 0.5 * x[:, 3] ** 2
    s = fit_quadratic(u, exact[:, None], np.arange(d))
    np.testing.assert_allclose(s.predict(u)[:, 0], exact, atol=1e-12)
    assert s.loo_max() < 1e-11          # a quadratic is represented: no leave-one-out error
    # noisy output: the PRESS residuals equal refitting without each point (brute force)
    y = np.stack([exact + 0.1 * rng.standard_normal(n), np.sin(3 * x[:, 0])], axis=1)
    s = fit_quadratic(u, y, np.arange(d))
    a = quadratic_features(u, np.arange(d))
    assert a.shape[1] == feature_count(d) == 15
    for i in range(n):
        keep = np.arange(n) != i
        coef = np.linalg.lstsq(a[keep], y[keep], rcond=None)[0]
        np.testing.assert_allclose(s.loo[i], y[i] - a[i] @ coef, rtol=1e-9, atol=1e-12)
    # a combination's residuals are the combination's (a margin between two outputs)
    w = np.array([1.0, -1.0])
    assert s.loo_rms(w) == pytest.approx(np.sqrt(np.mean((s.loo @ w) ** 2)), rel=1e-12)
    with pytest.raises(BadInput):
        fit_quadratic(u[:20], y[:20], np.arange(d))       # 20 points for 15 features: too few


def test_the_training_box_and_the_face_points():
    f = face_points(3)
    assert f.shape == (7, 3) and np.all(f[0] == 0.5)
    assert set(f[1:, 0]) == {0.0, 0.5, 1.0}
    s = fit_quadratic(np.r_[np.random.default_rng(1).random((30, 3)) * 0.5 + 0.25, f],
                      np.zeros((37, 1)), np.arange(3))
    assert s.inside(np.array([[0.0, 1.0, 0.5]]))[0] and not s.inside(np.array([[-0.01, 0.5, 0.5]]))[0]
    rows = training_rows(8, 100, 64)
    assert len(rows) == 64 and rows[8] == 100 and rows[-1] == 707   # 8 from each replicate's start


def test_sample_designs_equal_the_full_path_and_refuse_alike():
    d = load_design(DESIGNS / "baseline.toml")
    model = tolerance_model(d)
    sd = SampleDesigns(d, model)
    for x in sobol_points(len(model), 16, 2, seed=5).reshape(-1, len(model)):
        full = design_from_dict(perturbed_source(d, model, x))
        fast = sd.design(x)
        assert fast.source == full.source and fast.content_hash == full.content_hash
    # a membrane thinner than the pockets allow: both paths refuse it naming the same key
    raw = load_raw("baseline")
    raw["tolerances"] = {"membrane_thickness_mm": 0.9}
    wide = design_from_dict(raw)
    m = tolerance_model(wide)
    x = np.full(len(m), 0.5)
    x[[t.name for t in m].index("membrane thickness (mm)")] = 0.0
    with pytest.raises(BadInput) as a:
        design_from_dict(perturbed_source(wide, m, x))
    with pytest.raises(BadInput) as b:
        SampleDesigns(wide, m).design(x)
    assert a.value.key == b.value.key


def _baseline_band(n: int = 1024, width: float = 0.03):
    """The baseline's first n samples (the bench's first replicate) within `width` grid steps of
    rest: (designs, offsets)."""
    d = load_design(DESIGNS / "baseline.toml")
    model = tolerance_model(d)
    designs, refused = build_designs(SampleDesigns(d, model), sobol_points(len(model), n, 1, seed=2026)[0])
    assert not refused
    off = rest_offsets(designs)
    band = np.flatnonzero(off < width)
    return [designs[i] for i in band], off[band]


def test_rest_offsets_are_those_of_the_screens_grid():
    from mehpp_cad.magnets.scenes import z_grid

    designs, _ = _baseline_band(64, 0.5)
    ref = []
    for x in designs:
        z = z_grid(x, Z_SAMPLES)
        ref.append(np.min(np.abs(z - x.geometry.z0)) / (z[1] - z[0]))
    np.testing.assert_array_equal(rest_offsets(designs), ref)


def _stuck_designs():
    """Random designs of bench section (seed 2026) whose wall cannot hold its magnet near rest, by
    the frame and by the FE alike (bench section lists them as left out)."""
    from mehpp_cad.bench.section import random_designs

    return [d for d in random_designs(43) if d.name in ("random3", "random14", "random18", "random28",
                                                        "random42")]


def test_the_rest_test_flags_exactly_the_paths_that_stop_at_rest():
    """Baseline samples within 0.03 grid steps of rest (77 of the first 1024): the two-step rest
    test says True exactly where the exact screen's path leaves rest both ways; and 5 random designs
    whose path ends within two steps of rest (the FE's too): it says False, and the exact screen
    refuses them. Measured: every band sample's path leaves rest since the frame stopped taking its
    ramp step's secant as the next step's predictor; 22 of the 77 stopped at their first step
    before, each an artefact of that predictor (their first height a few hundredths of a step from
    z0). The rest test stays as the guard for such a stop."""
    from mehpp_cad.screen import screen_batch_or_errors

    designs, off = _baseline_band()
    arrays, _ = screen_rows(designs, None, "left_to_right")
    stuck = arrays["stuck"]
    assert not stuck.any()                # no path stops at its first step (the artefact is gone)
    np.testing.assert_array_equal(rest_departures_batch(designs), ~stuck)
    near = _stuck_designs()
    assert not rest_departures_batch(near).any()
    for r in screen_batch_or_errors(near):
        assert isinstance(r, BadInput) and "within a few samples of the rest height" in str(r)
    # the FE traces only whole paths: the test cannot tell, so it says False (screen exactly)
    assert not rest_departures_batch(designs[:2], section_model="fe").any()


def test_a_frame_paths_first_steps_are_its_whole_paths_first_steps():
    from mehpp_cad.section.frame import _solve, AxialLaw, DEFAULT_ELEMENTS, frame_section_prefix
    from mehpp_cad.verdict import _section_inputs

    designs, _ = _baseline_band()
    designs = designs + _stuck_designs()
    curves = magnet_curves_batch(designs)
    z = np.stack([c.z for c in curves])
    _, _, right, left, f = _section_inputs(designs, np.stack([c.closing for c in curves]),
                                           np.stack([c.opening for c in curves]), None)
    geoms, zz, ff = right + left, np.concatenate([z, z]), np.concatenate([f, np.zeros_like(f)])
    whole = _solve(geoms, zz, ff, 0.0, DEFAULT_ELEMENTS, AxialLaw.NEO_HOOKEAN)[0]
    first = _solve(geoms, zz, ff, 0.0, DEFAULT_ELEMENTS, AxialLaw.NEO_HOOKEAN, steps=2)[0]
    traced = _first_two(zz, geoms)
    # the traced heights: two each way from rest, the same numbers bit for bit (NaN where not reached)
    assert np.all(traced.sum(axis=1) == 4)
    np.testing.assert_array_equal(first[traced], whole[traced])
    assert np.isnan(first[~traced]).all()
    np.testing.assert_array_equal(frame_section_prefix(geoms, zz, ff), np.isfinite(first))
    # some paths do stop within two steps (the 5 random designs'; 22 of the band's stopped there
    # too before the predictor fix)
    assert not np.isfinite(whole[traced]).all()


def _first_two(z: np.ndarray, geoms) -> np.ndarray:
    """(D, P) the two heights of each path nearest rest, outward (z >= z0) and inward."""
    z0 = np.array([g.z0 for g in geoms])[:, None]
    above, below = np.where(z >= z0, z, np.inf), np.where(z < z0, z, -np.inf)
    out = np.zeros(z.shape, bool)
    rows = np.arange(len(z))[:, None]
    out[rows, np.argsort(above, axis=1)[:, :2]] = True
    out[rows, np.argsort(-below, axis=1)[:, :2]] = True
    return out


def test_sample_designs_leave_the_nominal_and_each_other_alone():
    d = load_design(DESIGNS / "baseline.toml")
    model = tolerance_model(d)
    sd = SampleDesigns(d, model)
    before = json.dumps(sd._base, sort_keys=True)
    u = sobol_points(len(model), 4, 1, seed=9)[0]
    a, b = sd.design(u[0]), sd.design(u[1])
    assert json.dumps(sd._base, sort_keys=True) == before
    assert a.source["magnets"]["inner"]["size_mm"] is not b.source["magnets"]["inner"]["size_mm"]
    assert a.source["channel"] is not b.source["channel"]
    assert a.source["channel"]["z0_mm"] != b.source["channel"]["z0_mm"]
    chunks = interleaved(3, 10)
    assert [c.tolist() for c in chunks] == [[0, 3, 6, 9], [1, 4, 7], [2, 5, 8]]
    assert [c.tolist() for c in interleaved(4, 2)] == [[0], [1]]


def _paper_at_its_edge():
    """The paper's design with a 4.0 MPa membrane (its switching separation 1.1 kPa, against 5.3
    at the shipped 1.69 MPa) and no magnet size spread (7 toleranced inputs: 36 quadratic
    features): samples on both sides of the edge where the sections' order breaks."""
    raw = load_raw("paper")
    raw["stiffness"] = {"youngs_modulus_mpa": 4.0}
    raw["tolerances"] = {"magnet_size_mm": 0.0}
    return design_from_dict(raw)


def test_surrogate_yield_equals_the_exact_yield_sample_by_sample():
    """512 samples of the paper's design at its edge (`_paper_at_its_edge`) with 64 training screens.

    Measured: 90.4 % pump, 49 samples do not (the sections' order breaks: a physical edge; since
    the frame's continuation stopped taking its ramp step's secant as a predictor no sample's path
    stops at rest, where 28 did on the shipped paper design before, each an artefact of that
    predictor); identical verdicts for all 512, 225 screened exactly (64 training, 15 extra, 46 in
    the rest band). The quantiles within 2.5 of the surrogate's leave-one-out RMS of the exact ones
    (the right opening's q95), the controller window's levels within 0.54 of the larger level RMS.
    On two workers every number is the same.
    """
    d = _paper_at_its_edge()
    sur = tolerance_yield(d, samples=512, replicates=8, seed=2026, method="surrogate", training=64,
                          fraction=0.9)
    two = tolerance_yield(d, samples=512, replicates=8, seed=2026, method="surrogate", training=64,
                          fraction=0.9, workers=2)
    for key in ("works", "p_high", "p_low", "right_close", "right_open", "left_close", "left_open", "stuck"):
        np.testing.assert_array_equal(getattr(two.outcome, key), getattr(sur.outcome, key))
    assert two.screening.to_dict() == sur.screening.to_dict()
    ex = tolerance_yield(d, samples=512, replicates=8, seed=2026, method="exact", fraction=0.9)
    sc = sur.screening
    assert sc.method == "surrogate" and ex.screening.method == "exact"
    assert sc.exact_screens < 300 and sc.training == 64 and sc.extra == 15
    np.testing.assert_array_equal(sur.outcome.works, ex.outcome.works)
    assert sur.yield_fraction == ex.yield_fraction and sur.failures == ex.failures
    assert 0.8 < ex.yield_fraction < 1.0 and set(ex.failures) == {"does not pump"}   # not a trivial case
    # every exactly screened sample carries its exact numbers
    e = sc.exact
    np.testing.assert_array_equal(sur.outcome.right_close[e], ex.outcome.right_close[e])
    for key in ("right_close", "right_open", "p_high", "p_low", "left_close"):
        tol = 5 * sc.errors[key]["rms"] / 1e3
        for q in ("q05", "q50", "q95"):
            assert abs(sur.quantiles[key][q] - ex.quantiles[key][q]) <= tol, (key, q)
    # the controller window's two levels are chosen together (the smallest swing serving 90 %),
    # so either moves with the larger level error
    level = max(sc.errors["p_high"]["rms"], sc.errors["p_low"]["rms"])
    assert sur.window is not None and ex.window is not None
    for k in (0, 1):
        assert abs(sur.window[k] - ex.window[k]) <= 3 * level
    # the rest test sends every path that stops at rest to an exact screen (none here)
    assert np.all(e[ex.outcome.stuck])
    np.testing.assert_array_equal(sur.outcome.stuck, ex.outcome.stuck)
    assert sc.rest_exact == int((ex.outcome.stuck & ~np.isin(np.arange(512), training_rows(8, 64, 64))).sum())


def test_zero_tolerances_give_the_nominal_screen_exactly_by_either_method():
    raw = load_raw("baseline")
    raw["tolerances"] = {"magnet_polarization_t": 0.0, "magnet_size_mm": 0.0, "membrane_thickness_mm": 0.0,
                         "print_position_mm": 0.0, "modulus_fraction": 0.0}
    d = design_from_dict(raw)
    r = tolerance_yield(d, samples=16, replicates=2, method="surrogate", training=8)
    nominal = screen(d, safety_factor=1.0).section
    assert r.screening.method == "exact" and "no toleranced input" in r.screening.reason
    assert r.outcome.works.all()
    np.testing.assert_array_equal(r.outcome.p_high, np.full(16, nominal.sequence.p_high))
    np.testing.assert_array_equal(r.outcome.right_open, np.full(16, 1e3 * nominal.kpa(nominal.right.p_open)))


def test_far_inside_and_far_outside_by_the_surrogate():
    raw = load_raw("baseline")
    raw["tolerances"] = {"magnet_polarization_t": 0.005, "magnet_size_mm": 0.0, "membrane_thickness_mm": 0.01,
                         "print_position_mm": 0.01, "modulus_fraction": 0.01}
    good = tolerance_yield(design_from_dict(raw), samples=256, replicates=8, method="surrogate", training=64)
    assert good.screening.method == "surrogate" and good.yield_fraction == 1.0
    # magnets 30x weaker than N52: the flow reverses on depressurising
    for role in ("inner", "outer"):
        raw["magnets"][role].pop("grade", None)
        raw["magnets"][role]["polarization_t"] = 0.05
    bad = tolerance_yield(design_from_dict(raw), samples=256, replicates=8, method="surrogate", training=64)
    assert bad.yield_fraction == 0.0 and bad.window is None
    assert bad.failures == {"does not pump": 256}
    wc, wo = margin_weights("left_to_right")
    assert wc @ np.array([2.0, 0.0, 1.0, 0.0]) == 1.0 and wo @ np.array([0.0, -1.0, 0.0, 1.0]) == 2.0


def test_cli_method_exact_and_json(tmp_path, capsys):
    raw = load_raw("baseline")
    raw["tolerances"] = {"magnet_size_mm": 0.02}
    path = tmp_path / "d.toml"
    path.write_text(dump_toml(raw))
    assert main(["yield", str(path), "--samples", "16", "--replicates", "2", "--exact", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["method"] == "exact" and out["screening"]["exact_screens"] == 16
    with pytest.raises(SystemExit) as exc:            # argparse refuses an unknown choice
        main(["yield", str(path), "--samples", "8", "--replicates", "2", "--method", "nope"])
    assert exc.value.code == 2


def test_the_validation_error_is_the_worst_margin_error_and_distrusts_a_non_switching_sample():
    """_validation_error against hand arithmetic on a surface that predicts zeros: the margins'
    errors are the exact margins themselves; a sample without all four pressures gives inf."""
    from mehpp_cad.robust import yield_surrogate as ys

    class Zero:
        def predict(self, u):
            return np.zeros((len(u), 4))

    y = np.array([[10.0, -1.0, 4.0, 2.0], [8.0, -2.0, 5.0, 1.0]])   # right close/open, left close/open
    err = ys._validation_error(Zero(), np.zeros((2, 3)), y, "left_to_right")
    # closing margin right_close - left_close: 6, 3; opening margin left_open - right_open: 3, 3
    assert err == {"closing_margin": 6.0, "opening_margin": 3.0}
    y[1, 2] = np.nan
    assert ys._validation_error(Zero(), np.zeros((2, 3)), y, "left_to_right") == {
        "closing_margin": np.inf, "opening_margin": np.inf}
    assert ys._validation_rows(np.ones(10, bool)).tolist() == list(range(10))
    rows = ys._validation_rows(np.ones(1000, bool))
    assert len(rows) == ys.VALIDATION and rows[0] == 0 and rows[-1] == 999
