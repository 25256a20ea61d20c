"""`mehpp simulate`: the quasi-static tier on the baseline, its JSON keys and its bad inputs."""

from __future__ import annotations

import json

import pytest

from mehpp_cad.cli import main

from conftest import DESIGNS

KEYS = {"design", "tier", "frequency_hz", "fluid", "back_pressure_kpa", "p_high_kpa", "p_low_kpa",
        "displaced_volume_ul", "outlet", "inlet", "net_volume_per_cycle_ul", "mean_flow_ml_min",
        "backflow_fraction", "peak_fluid_pressure_kpa", "pneumatic_work_mj", "hydraulic_efficiency",
        "closing_time_s", "reopening_time_s", "periodicity", "cycles", "solver_steps", "run_time_s",
        "section_model"}


def test_simulate_json_on_the_baseline(capsys):
    assert main(["simulate", str(DESIGNS / "baseline.toml"), "--json", "--frequency-hz", "2"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == KEYS
    assert data["tier"] == "quasi-static" and data["section_model"] == "linear"
    out, inlet = data["outlet"], data["inlet"]
    # continuity over a closed cycle: the same net volume through both lines
    assert out["net_ul"] == pytest.approx(inlet["net_ul"], rel=1e-9)
    assert out["net_ul"] == pytest.approx(out["forward_ul"] - out["backward_ul"], rel=1e-9)
    # the shipped pump pumps left to right: a positive net volume, below the two strokes
    assert 0 < out["net_ul"] < sum(data["displaced_volume_ul"].values())
    assert data["mean_flow_ml_min"] == pytest.approx(out["net_ul"] * 1e-3 * 2 * 60, rel=1e-9)


@pytest.mark.parametrize("argv", [["--back-pressure-kpa", "1"], ["--plot", "x.svg"], ["--cycles", "1"]])
def test_simulate_bad_input_exits_2(argv, capsys):
    assert main(["simulate", str(DESIGNS / "baseline.toml")] + argv) == 2
    assert "error" in capsys.readouterr().err
