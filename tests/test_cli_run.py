"""`mehpp run`: the main job end to end on the baseline, and nothing written on bad input."""

from __future__ import annotations

import json

import pytest

from mehpp_cad.cli import main

from conftest import DESIGNS, load_raw, set_dotted


def test_run_writes_parts_screen_and_report(tmp_path, capsys):
    out = tmp_path / "baseline"
    assert main(["run", str(DESIGNS / "baseline.toml"), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "baseline: PASSES the screen" in text and "pumps left to right" in text
    names = {p.name for p in out.iterdir()}
    for part in ("membrane", "housing_body", "cap_inlet", "cap_outlet"):
        assert {f"{part}.stl", f"{part}.step", f"{part}.svg"} <= names
    assert {"assembly.step", "manifest.json", "screen.json", "report.html", "report.md"} <= names
    screen = json.loads((out / "screen.json").read_text())
    manifest = json.loads((out / "manifest.json").read_text())
    assert screen["content_hash"] == manifest["content_hash"]
    assert screen["passes"] is True and manifest["model"]["passed"] is True
    assert not [n for n in names if n.endswith(".tmp")]
    # the verdict is the FE's, with the fast model's numbers printed beside it
    assert screen["section"]["model"] == "fe" and screen["controller"]["p_high_kpa"] is not None
    assert "the fast frame model (sweeps, screens) gives" in text
    # the magnet-length bracket of the right section (6 mm magnets at an 8 mm pitch)
    assert "3-D magnet length (an estimate): a magnet fills 75% of its pitch" in text
    assert "a linear plate cell of one pitch puts the wall at" in text and "still switch it" in text


def test_run_section_option_and_design_key_choose_the_verdict_model(write_design, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["run", str(DESIGNS / "paper.toml"), "--out", str(out), "--no-build",
                 "--section", "frame"]) == 0
    assert json.loads((out / "screen.json").read_text())["section"]["model"] == "frame"
    assert "the fast frame model" not in capsys.readouterr().out
    linear = write_design(set_dotted(load_raw("paper"), "section.model", "linear"))
    assert main(["run", str(linear), "--out", str(out), "--no-build"]) == 0
    assert json.loads((out / "screen.json").read_text())["section"]["model"] == "linear"
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["run", str(linear), "--out", str(out), "--no-build", "--section", "bogus"])
    assert exc.value.code == 2 and "--section" in capsys.readouterr().err


def test_run_on_an_invalid_design_writes_nothing(write_design, tmp_path, capsys):
    path = write_design(set_dotted(load_raw(), "housing.skin_thickness_mm", 0.1))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    assert "housing.skin_thickness_mm" in capsys.readouterr().err
    assert not out.exists()


def test_run_without_build_is_screen_and_report_only(tmp_path):
    out = tmp_path / "screen_only"
    assert main(["run", str(DESIGNS / "paper.toml"), "--out", str(out), "--no-build"]) == 0
    names = {p.name for p in out.iterdir()}
    assert "screen.json" in names and "report.html" in names
    assert not [n for n in names if n.endswith(".stl")]
