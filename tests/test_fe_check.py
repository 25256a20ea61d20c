"""The FE check of a shortlist (section/fe_check.py, `mehpp sweep --best K --check-fe`,
`mehpp optimize --check-fe`): both verdicts side by side, the bench's error measure, nothing
written on bad input.

The FE runs at a coarse mesh here (2 elements through the wall, aspect 2: seconds per design);
what is checked is that each number is the one the two screens give and the bench's measure
of them, not the FE's accuracy (tests/test_section_fe.py holds that)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from conftest import DESIGNS, load_raw, set_dotted

from mehpp_cad.cli import main
from mehpp_cad.design import design_from_dict, load_design
from mehpp_cad.errors import BadInput
from mehpp_cad.section import fe
from mehpp_cad.section.fe import FEMesh
from mehpp_cad.section.fe_check import SWITCH_NAMES, ModelSide, check_design, describe_checks


@pytest.fixture
def coarse_fe(monkeypatch):
    monkeypatch.setattr(fe, "DEFAULT_MESH", FEMesh(2, 2.0))


def _side(pumps: bool, direction: str) -> ModelSide:
    return ModelSide("x", pumps, direction, (1.0, -1.0, 0.5), 2.0, -2.0, 0.4)


def test_check_reports_each_models_own_screen_and_the_benchs_measure_of_their_difference(coarse_fe):
    from mehpp_cad.screen import screen

    d = load_design(DESIGNS / "baseline.toml")
    c = check_design(d, label="best 1")
    fast, ref = screen(d, section_model="frame").to_dict(), screen(d, section_model="fe").to_dict()
    assert c.fast.model == "frame" and c.fe.model == "fe" and c.domain == "beam"
    for side, res in ((c.fast, fast), (c.fe, ref)):
        want = (res["right"]["p_close_kpa"], res["right"]["p_open_kpa"], res["left"]["p_close_kpa"])
        np.testing.assert_allclose(side.switching_kpa, want, rtol=1e-12)
        assert side.p_high_kpa == pytest.approx(res["controller"]["p_high_kpa"], rel=1e-12)
        assert side.pumps == res["sequence"]["peristaltic"] and side.direction == res["sequence"]["direction"]
    # the bench's measure by hand: each pressure against the FE's, or against the FE's left
    # section's closing pressure at z_in (P_L) where that is larger
    p_l = c.verdicts[1].p_left[0] / 1e3
    rel = [abs(a - b) / max(abs(b), p_l) for a, b in zip(c.fast.switching_kpa, c.fe.switching_kpa)]
    assert c.switch_error == pytest.approx(max(rel), rel=1e-12)
    assert c.error_bar == fast["section"]["error_bar"] and c.error_bar["domain"] == "beam"
    body = json.loads(json.dumps(c.to_dict(), allow_nan=False))      # finite, JSON as written
    assert set(body["fe"]["switching_kpa"]) == set(SWITCH_NAMES) and body["label"] == "best 1"
    assert c.line().startswith("best 1: same verdict; frame pumps left to right")


def test_same_verdict_needs_both_pumping_the_same_way_or_neither():
    from mehpp_cad.section.fe_check import FeCheck

    def check(a, b):
        return FeCheck("d", "h" * 64, "beam", a, b, 0.1, None)

    assert check(_side(True, "left_to_right"), _side(True, "left_to_right")).same_verdict
    assert not check(_side(True, "left_to_right"), _side(True, "right_to_left")).same_verdict
    assert not check(_side(True, "left_to_right"), _side(False, "none")).same_verdict
    assert check(_side(False, "none"), _side(False, "none")).same_verdict
    none_switch = FeCheck("d", "h" * 64, "beam", _side(True, "left_to_right"), _side(False, "none"), None, None)
    assert "VERDICTS DIFFER" in none_switch.line() and "one model only" in none_switch.line()
    assert none_switch.within_bar is None
    bar = {"max": 0.05, "median": 0.02, "designs": 21, "this_design": None, "domain": "beam"}
    outside = FeCheck("d", "h" * 64, "beam", _side(True, "left_to_right"), _side(True, "left_to_right"), 0.1, bar)
    assert outside.within_bar is False and outside.line().endswith("max 5 %): OUTSIDE it")
    assert outside.to_dict()["within_bar"] is False
    assert describe_checks([none_switch]).startswith("Checked on the FE: 0/1 same verdict, 0/1 pump")


def test_checking_the_fe_against_itself_is_refused():
    d = design_from_dict(set_dotted(load_raw("baseline"), "section.model", "fe"))
    with pytest.raises(BadInput, match="section.model"):
        check_design(d)


def _spec(tmp_path) -> str:
    spec = tmp_path / "s.toml"
    spec.write_text(f'name = "fc"\nbase = "{(DESIGNS / "baseline.toml").as_posix()}"\n'
                    '[vary]\n"channel.membrane_thickness_mm" = [1.2, 1.3]\n')
    return str(spec)


def test_sweep_check_fe_writes_the_comparison_and_the_report_shows_it(coarse_fe, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", _spec(tmp_path), "--out", str(out), "--best", "1", "--check-fe", "--quiet"]) == 0
    text = capsys.readouterr().out
    body = json.loads((out / "fe_check.json").read_text())
    assert len(body["checks"]) == 1 and body["checks"][0]["label"].startswith("best 1 (point ")
    c = body["checks"][0]
    assert c["fast"]["model"] == "frame" and c["fe"]["model"] == "fe" and math.isfinite(c["switch_rel_error"])
    assert "Checked on the FE: " in text and c["label"] in text
    report = (out / "report.md").read_text()
    assert "checked on the FE (--check-fe)" in report and c["content_hash"][:12] in report


def test_sweep_check_fe_bad_uses_exit_2_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", _spec(tmp_path), "--out", str(out), "--check-fe", "--quiet"]) == 2
    assert "--check-fe = True: needs --best K" in capsys.readouterr().err
    assert main(["sweep", _spec(tmp_path), "--out", str(out), "--best", "0", "--check-fe", "--quiet"]) == 2
    assert "--best = 0: must be at least 1" in capsys.readouterr().err
    base = tmp_path / "fe_base.toml"
    from mehpp_cad.toml_files import dump_toml

    base.write_text(dump_toml(set_dotted(load_raw("baseline"), "section.model", "fe")))
    spec = tmp_path / "fe.toml"
    spec.write_text(f'name = "fcfe"\nbase = "{base.as_posix()}"\n[vary]\n"channel.membrane_thickness_mm" = [1.2]\n')
    assert main(["sweep", str(spec), "--out", str(out), "--best", "1", "--check-fe", "--quiet"]) == 2
    assert "--check-fe = True: the sweep already screens on the FE" in capsys.readouterr().err
    assert not out.exists()


def test_optimize_check_fe_scores_the_best_design_on_the_fe(coarse_fe, tmp_path, capsys):
    from mehpp_cad.robust.sensitivity import verdict_separation
    from mehpp_cad.screen import screen

    spec = tmp_path / "o.toml"
    spec.write_text(f'name = "fco"\nbase = "{(DESIGNS / "baseline.toml").as_posix()}"\n'
                    'objective = "separation"\n[free]\n"channel.membrane_thickness_mm" = [1.15, 1.25]\n'
                    '[run]\npopulation = 2\ngenerations = 1\nseed = 1\n')
    out = tmp_path / "oout"
    assert main(["optimize", str(spec), "--out", str(out), "--top", "1", "--check-fe", "--no-progress"]) == 0
    assert "on the FE: " in capsys.readouterr().out
    best = json.loads((out / "report.json").read_text())["best"][0]
    chk = best["fe_check"]
    assert chk["feasible_on_fe"] and chk["reason_on_fe"] == ""
    # the FE's objective is the separation of the best design's own FE screen
    d = load_design(out / "best1.toml")
    want = verdict_separation(screen(d, section_model="fe").section) / 1e3
    assert chk["objectives_on_fe"]["separation"] == pytest.approx(want, rel=1e-9)
    assert chk["fast"]["separation_kpa"] == pytest.approx(best["objective"], rel=1e-9)


def test_sweep_best_flags_narrow_walls_and_points_to_check_fe(tmp_path, capsys):
    """too_strong's wall beside the magnet is under frame.SHORT_WALL thicknesses: its best line says
    so and the summary points to --check-fe (without running the FE)."""
    spec = tmp_path / "n.toml"
    spec.write_text(f'name = "fcn"\nbase = "{(DESIGNS / "too_strong.toml").as_posix()}"\n'
                    '[vary]\n"channel.membrane_thickness_mm" = [1.6]\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--best", "1", "--quiet",
                 "--no-report"]) == 0
    out = capsys.readouterr().out
    assert "(a narrow wall: the frame's bar there is wide)" in out
    assert "1 of the 1 best have a wall beside the magnet under the frame's beam width" in out
    assert "add --check-fe" in out and not (tmp_path / "out" / "fe_check.json").exists()
