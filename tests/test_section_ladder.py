"""The section-model ladder's plumbing: linear law, calibration, verdict, `mehpp section`."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import DESIGNS, load_raw, set_dotted
from mehpp_cad.cli import main
from mehpp_cad.design import design_from_dict, load_design
from mehpp_cad.errors import BadInput
from mehpp_cad.section import Support, section_geometry
from mehpp_cad.section.calibration import fit_modulus
from mehpp_cad.section.linear import linear_section_curves, linear_stiffness
from mehpp_cad.section.models import SectionModel, resolve_model, section_pressures
from mehpp_cad.screen import magnet_curves, screen
from mehpp_cad.verdict import section_verdict


@pytest.fixture(scope="module")
def baseline():
    return load_design(DESIGNS / "baseline.toml")


def test_linear_law_is_the_plate_spring_plus_smeared_magnet_force(baseline):
    g = section_geometry(baseline, with_magnet=True)
    d = g.youngs_modulus * g.thickness**3 / (12 * (1 - g.poisson_ratio**2))
    assert linear_stiffness(g) == pytest.approx(384 * d / g.lumen_width**4, rel=1e-14)
    z = np.array([[g.z_in, g.z0, g.z_out]])
    f = np.array([[-3.0, 0.5, 2.0]])  # N/m
    p = linear_section_curves([g], z, f)
    assert p == pytest.approx(linear_stiffness(g) * (g.z0 - z) + f / g.lumen_width, rel=1e-14)


def test_linear_verdict_reproduces_the_hifi_loop(baseline):
    # the same physics by two routes: screen's hi-fi spline of p* and the section verdict
    r = screen(baseline, hifi=True, section_model="linear")   # the hi-fi spring is then the plate
    c = magnet_curves(baseline)
    v = section_verdict(baseline, c.z, c.closing, c.opening, model="linear")
    assert v.kpa(v.right.p_close) == pytest.approx(r.hifi.p_close_kpa, rel=1e-9)
    assert v.kpa(v.right.p_open) == pytest.approx(r.hifi.p_open_kpa, rel=1e-9)
    assert v.kpa(v.left.p_close) == pytest.approx(r.kpa(r.left.p_close), rel=1e-9)
    assert v.sequence.peristaltic == r.hifi.left_sequence.peristaltic


def test_modulus_fit_recovers_the_modulus_from_synthetic_points(baseline):
    left = section_geometry(baseline, with_magnet=False, youngs_modulus=2.3e6)
    w = np.array([0.3e-3, 1.0e-3, 2.0e-3])
    p = section_pressures(SectionModel.LINEAR, [left], (left.z0 - w)[None, :])[0]
    ref = section_geometry(baseline, with_magnet=False)     # starts from the Shore estimate
    fit = fit_modulus(SectionModel.LINEAR, ref, p, w)
    assert fit.youngs_modulus == pytest.approx(2.3e6, rel=1e-12)
    assert fit.max_rel_residual < 1e-12


def test_one_calibration_point_gives_the_measured_spring_in_the_linear_model():
    raw = set_dotted(load_raw(), "stiffness.calibration_pressure_kpa", 3.0)
    raw = set_dotted(raw, "stiffness.calibration_deflection_mm", 0.75)
    d = design_from_dict(raw)
    c = magnet_curves(d)
    v = section_verdict(d, c.z, c.closing, c.opening, model="linear")
    assert v.k_secant == pytest.approx(3e3 / 0.75e-3, rel=1e-12)


@pytest.mark.parametrize("model, w_mm, rule", [(SectionModel.FRAME, 10.0, "closing travel"),
                                               (SectionModel.LINEAR, -1.0, "between 0")])
def test_calibration_deflection_beyond_the_travel_is_refused(baseline, model, w_mm, rule):
    left = section_geometry(baseline, with_magnet=False)
    with pytest.raises(BadInput, match=rule):
        fit_modulus(model, left, [3e3], [w_mm * 1e-3])


def test_calibration_lists_must_pair_up():
    raw = set_dotted(load_raw(), "stiffness.calibration_pressure_kpa", [1.0, 2.0])
    raw = set_dotted(raw, "stiffness.calibration_deflection_mm", [0.5])
    with pytest.raises(BadInput, match="calibration_deflection_mm"):
        design_from_dict(raw)


def test_model_names_resolve():
    assert resolve_model("linear") is SectionModel.LINEAR
    with pytest.raises(BadInput, match="section.model"):
        resolve_model("spline")


def test_k_e_override_is_linear_only(baseline):
    g = section_geometry(baseline, with_magnet=True)
    with pytest.raises(BadInput, match="linear section model only"):
        section_pressures(SectionModel.FRAME, [g], np.array([[g.z0]]), k_e=np.array([1e6]))


def test_support_comes_from_the_design():
    raw = set_dotted(load_raw(), "section.support", "clamped")
    assert section_geometry(design_from_dict(raw), True).support is Support.CLAMPED
    with pytest.raises(BadInput, match="section.support"):
        design_from_dict(set_dotted(load_raw(), "section.support", "glued"))


def test_cli_section_json_and_plot(tmp_path, capsys):
    png = tmp_path / "s.png"
    assert main(["section", str(DESIGNS / "baseline.toml"), "--section", "linear", "--json",
                 "--plot", str(png)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["model"] == "linear"
    for side in ("left", "right"):
        assert len(data[side]["z_mm"]) == len(data[side]["p_kpa"]) > 10
        assert all(np.isfinite(data[side]["p_kpa"]))
    assert png.stat().st_size > 10_000
    assert main(["section", str(DESIGNS / "baseline.toml"), "--plot", str(tmp_path / "x.svg")]) == 2
    assert not (tmp_path / "x.svg").exists()


def test_cli_section_plot_of_a_path_that_ends_at_a_fold(tmp_path):
    """The frame's right section of the baseline ends at a located fold, which a trace from rest
    does not land on: the deformed outline is drawn at the last reached grid height."""
    png = tmp_path / "frame.png"
    assert main(["section", str(DESIGNS / "baseline.toml"), "--section", "frame", "--plot", str(png)]) == 0
    assert png.stat().st_size > 10_000


def test_a_design_the_model_cannot_screen_is_its_rows_error_and_the_others_are_unchanged(baseline):
    from mehpp_cad.bench.section import random_designs
    from mehpp_cad.screen import screen_batch_or_errors
    from mehpp_cad.verdict import section_verdicts_or_errors

    stuck = random_designs(4)[3]     # its path folds within a few samples of z0 (frame and FE)
    ds = [baseline, stuck]
    cs = [magnet_curves(d) for d in ds]
    z, cl, op = (np.stack([getattr(c, k) for c in cs]) for k in ("z", "closing", "opening"))
    out = section_verdicts_or_errors(ds, z, cl, op, model="frame")
    assert isinstance(out[1], BadInput) and "rest height" in str(out[1]) and "frame" in str(out[1])
    alone = section_verdict(baseline, cs[0].z, cs[0].closing, cs[0].opening, model="frame")
    assert np.array_equal(out[0].p_right, alone.p_right) and out[0].right == alone.right
    rows = screen_batch_or_errors(ds)
    assert isinstance(rows[1], BadInput) and rows[0].section.right == alone.right
    with pytest.raises(BadInput, match="rest height"):
        screen(stuck)


def test_error_bar_is_the_designs_own_only_for_the_exact_design_the_bench_measured(baseline):
    from mehpp_cad.section.models import _error_table, describe_error_bar, model_error

    table = _error_table()
    assert table is not None, "section/bench_errors.json is missing: run mehpp bench --suite section"
    own = model_error(SectionModel.FRAME, baseline.content_hash)
    assert own is not None and own.this_design is not None
    # the bench's own record for this hash (a lookup check, not physics)
    assert own.this_design == table["errors"]["frame"]["by_design"][baseline.content_hash]["switch_rel_error"]
    assert own.median <= own.max and own.estimate == own.this_design
    edited = design_from_dict(set_dotted(load_raw("baseline"), "channel.membrane_thickness_mm", 1.3))
    # an unmeasured design gets the spread over the bench's designs of its own domain (a beam here)
    other = model_error(SectionModel.FRAME, edited.content_hash, "beam")
    assert other is not None and other.this_design is None and other.estimate == other.max
    assert other.domain == "beam" and other.max == table["errors"]["frame"]["domains"]["beam"]["max"]
    assert "not measured for this design" in describe_error_bar(other.to_dict(), "frame")
    assert "this design" in describe_error_bar(own.to_dict(), "frame")
    assert "not measured" in describe_error_bar(None, "frame")
    x = screen(edited).to_dict()["section"]
    assert x["error_bar"] == other.to_dict() and x["rel_error_estimate"] == other.max


def test_frame_domain_is_the_free_wall_beside_the_magnet_in_thicknesses(baseline):
    from mehpp_cad.section.frame import SHORT_WALL, FrameDomain, frame_domain, free_wall_thicknesses

    # baseline: 16 mm lumen, 6 mm magnet, 0.1 mm clearance, 1.2 mm wall: (8 - 3 - 0.1) / 1.2
    right = section_geometry(baseline, with_magnet=True)
    assert free_wall_thicknesses(right) == pytest.approx(4.9 / 1.2, rel=1e-12)
    assert frame_domain(right) is FrameDomain.BEAM
    assert free_wall_thicknesses(section_geometry(baseline, with_magnet=False)) is None
    # too_strong: a 12 mm magnet in the 16 mm lumen, 1.6 mm wall: (8 - 6 - 0.1) / 1.6 = 1.19 < 2.5
    strong = section_geometry(load_design(DESIGNS / "too_strong.toml"), with_magnet=True)
    assert free_wall_thicknesses(strong) == pytest.approx(1.9 / 1.6, rel=1e-12)
    assert 1.9 / 1.6 < SHORT_WALL
    assert frame_domain(strong) is FrameDomain.SHORT_WALL


def test_a_frame_verdict_outside_the_beam_domain_says_so(baseline):
    strong = load_design(DESIGNS / "too_strong.toml")
    notes = [n for n in screen(strong, section_model="frame").to_dict()["section"]["notes"] if "squat block" in n]
    assert len(notes) == 1 and "1.2 wall thicknesses wide (under 2.5)" in notes[0]
    assert not any("squat block" in n for n in screen(baseline, section_model="frame").to_dict()["section"]["notes"])


def test_the_bench_error_bars_by_domain_hold_their_designs():
    """bench_errors.json's consistency (a lookup check, not physics): each domain's spread covers
    the designs filed under it, and the domains' counts add up to the set."""
    from mehpp_cad.section.models import _error_table, describe_error_bar, model_error

    table = _error_table()
    # the shipped bars are a full run's (a --quick run's 4 designs were shipped from 60c59d7 to
    # stop 27, so every screen quoted 4 designs' spread)
    assert table["written_by"] == "mehpp bench --suite section" and table["designs"] >= 40
    frame = table["errors"]["frame"]
    doms = frame["domains"]
    assert set(doms) <= {"beam", "short_wall"}
    assert sum(d["designs"] for d in doms.values()) == frame["designs"]
    assert max(d["max"] for d in doms.values()) == frame["max"]
    for dom, spread in doms.items():
        bar = model_error(SectionModel.FRAME, None, dom)
        assert (bar.max, bar.median, bar.designs, bar.domain) == (spread["max"], spread["median"],
                                                                   spread["designs"], dom)
        assert "thicknesses wide" in describe_error_bar(bar.to_dict(), "frame")
    # a domain the bench did not measure falls back to the whole set
    assert model_error(SectionModel.FRAME, None, "nowhere").max == frame["max"]


def test_the_cli_section_choices_are_the_models():
    from mehpp_cad.cli._common import SECTION_CHOICES

    assert SECTION_CHOICES == ("auto", *(m.value for m in SectionModel))
