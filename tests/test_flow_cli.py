"""`mehpp simulate`: the quasi-static tier on the baseline, its JSON keys and its bad inputs; the default tier."""

from __future__ import annotations

import json

import pytest

from mehpp_cad.cli import main

from conftest import DESIGNS

KEYS = {"design", "tier", "frequency_hz", "fluid", "back_pressure_kpa", "p_high_kpa", "p_low_kpa",
        "displaced_volume_ul", "outlet", "inlet", "net_volume_per_cycle_ul", "mean_flow_ml_min",
        "backflow_fraction", "peak_fluid_pressure_kpa", "pneumatic_work_mj", "hydraulic_efficiency",
        "closing_time_s", "reopening_time_s", "periodicity", "cycles", "solver_steps", "run_time_s",
        "section_model", "tier_error"}


def test_simulate_json_on_the_baseline(capsys):
    from dataclasses import asdict

    from mehpp_cad.flow.tier_errors import tier_error

    assert main(["simulate", str(DESIGNS / "baseline.toml"), "--tier", "quasi-static", "--json",
                 "--frequency-hz", "2"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == KEYS
    assert data["tier"] == "quasi-static" and data["section_model"] == "frame"   # the design's default (auto)
    # the tier's error bar against the cells tier, as bench flow_tiers stored it
    bar = tier_error("quasi-static")
    assert bar is not None and data["tier_error"] == asdict(bar)
    out, inlet = data["outlet"], data["inlet"]
    # continuity over a closed cycle: the same net volume through both lines
    assert out["net_ul"] == pytest.approx(inlet["net_ul"], rel=1e-9)
    assert out["net_ul"] == pytest.approx(out["forward_ul"] - out["backward_ul"], rel=1e-9)
    # the shipped pump pumps left to right: a positive net volume, below the two strokes
    assert 0 < out["net_ul"] < sum(data["displaced_volume_ul"].values())
    assert data["mean_flow_ml_min"] == pytest.approx(out["net_ul"] * 1e-3 * 2 * 60, rel=1e-9)


@pytest.mark.parametrize("argv", [["--back-pressure-kpa", "1"], ["--plot", "x.svg"], ["--plot", "x.png"], ["--cycles", "1"], ["--pump-curve", "0,1"], ["--frequency-sweep", "1"]])
def test_simulate_bad_input_exits_2(argv, capsys):
    assert main(["simulate", str(DESIGNS / "baseline.toml"), "--tier", "quasi-static"] + argv) == 2
    assert "error" in capsys.readouterr().err


def test_simulate_lumped_with_a_plot(tmp_path, capsys):
    png = tmp_path / "flow.png"
    assert main(["simulate", str(DESIGNS / "baseline.toml"), "--tier", "lumped", "--json", "--plot", str(png)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["periodicity"] == "periodic"
    # the volume budget over the periodic cycle: inlet and outlet nets agree (the lumen returns)
    assert data["inlet"]["net_ul"] == pytest.approx(data["outlet"]["net_ul"], rel=1e-3)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_curve_summaries():
    from mehpp_cad.flow.curves import optimum, stall_pressure

    assert stall_pressure([0.0, 1e3, 2e3, 3e3], [4.0, 2.0, -1.0, -3.0]) == pytest.approx(1e3 + 2 / 3 * 1e3)
    assert stall_pressure([0.0, 1e3], [1.0, 0.5]) is None
    assert optimum([0.5, 1.0, 2.0], [1.0, 3.0, 2.0]) == 1.0
    assert optimum([0.5, 1.0], [-1.0, -2.0]) is None


def test_quasi_static_frequency_sweep_scales_with_frequency(capsys):
    assert main(["simulate", str(DESIGNS / "baseline.toml"), "--tier", "quasi-static", "--json",
                 "--frequency-sweep", "0.5,1,2"]) == 0
    pts = json.loads(capsys.readouterr().out)["frequency_sweep"]["points"]
    flows = [p["mean_flow_ml_min"] for p in pts]
    assert flows[1] == pytest.approx(2 * flows[0], rel=1e-9) and flows[2] == pytest.approx(4 * flows[0], rel=1e-9)


def test_the_default_tier_is_the_cells_tier():
    """The one-state tiers are far from the cells tier (bench flow_tiers), so a plain
    `mehpp simulate` answers on the cells tier."""
    import argparse

    from mehpp_cad.cli import simulate as cmd

    sub = argparse.ArgumentParser().add_subparsers()
    args = cmd.add_parser(sub).parse_args([str(DESIGNS / "baseline.toml")])
    assert args.tier == "cells" and args.cells_left is None and args.cells_right is None
