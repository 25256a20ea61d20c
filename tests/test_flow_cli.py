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
        "section_model", "tier_error", "section_law_error", "solver_rtol", "lumen", "valve_ratio",
        "averaged_cycles", "net_volume_range_ul", "wall_loss_factor", "wall_loss_factor_source"}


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
    # and the frame's laws' effect on the flow against the FE's laws, as that bench stored it
    from mehpp_cad.flow.tier_errors import section_law_error

    laws = section_law_error("frame", "beam")   # the baseline's wall beside its magnets is 4.1 t wide
    assert laws is not None and data["section_law_error"] == asdict(laws)
    out, inlet = data["outlet"], data["inlet"]
    # continuity over a closed cycle: the same net volume through both lines
    assert out["net_ul"] == pytest.approx(inlet["net_ul"], rel=1e-9)
    assert out["net_ul"] == pytest.approx(out["forward_ul"] - out["backward_ul"], rel=1e-9)
    # left to right, a little (the leaky valves of the default deformed lumen leave 1 % of the
    # two strokes; sealed 47 %: test_flow_unsettled), below the two strokes
    assert 0 < out["net_ul"] < sum(data["displaced_volume_ul"].values())
    assert data["lumen"] == "deformed" and set(data["valve_ratio"]) == {"left", "right"}
    assert data["mean_flow_ml_min"] == pytest.approx(out["net_ul"] * 1e-3 * 2 * 60, rel=1e-9)


@pytest.mark.parametrize("argv", [["--back-pressure-kpa", "1"], ["--plot", "x.svg"], ["--plot", "x.png"], ["--cycles", "1"], ["--pump-curve", "0,1"], ["--frequency-sweep", "1"]])
def test_simulate_bad_input_exits_2(argv, capsys):
    assert main(["simulate", str(DESIGNS / "baseline.toml"), "--tier", "quasi-static"] + argv) == 2
    assert "error" in capsys.readouterr().err


def test_simulate_lumped_with_a_plot(tmp_path, capsys):
    png = tmp_path / "flow.png"
    assert main(["simulate", str(DESIGNS / "baseline.toml"), "--tier", "lumped", "--lumen", "sealed", "--json",
                 "--plot", str(png)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["periodicity"] == "periodic" and data["lumen"] == "sealed"
    assert data["averaged_cycles"] == 0 and data["net_volume_range_ul"] is None
    # the volume budget over the periodic cycle: inlet and outlet nets agree (the lumen returns)
    assert data["inlet"]["net_ul"] == pytest.approx(data["outlet"]["net_ul"], rel=1e-3)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("lumen", ["deformed", "sealed"])
def test_simulate_states_the_valves_it_assumes(capsys, lumen):
    """Every printed flow names its lumen law's valves (which bound of the leak it is) and the valve
    ratios."""
    from mehpp_cad.flow.tier_errors import SEAL_ASSUMPTIONS

    assert main(["simulate", str(DESIGNS / "baseline.toml"), "--tier", "quasi-static", "--lumen", lumen]) == 0
    out = capsys.readouterr().out
    assert SEAL_ASSUMPTIONS[lumen] in out and "valve ratio" in out
    # the deformed lumen's ratios are 0.039 and 0.088 (no valves: said in words), the sealed one's 7e3, 1e4
    assert ("the left and right sections are no valve" in out) == (lumen == "deformed")


def test_valve_advice_names_the_sections_below_one():
    from mehpp_cad.flow.metrics import valve_advice

    assert valve_advice(None) is None and valve_advice({"left": None, "right": 5.0}) is None
    assert "the right section is no valve" in valve_advice({"left": 3.0, "right": 0.5})
    assert "diameter^4 / length" in valve_advice({"left": 0.1, "right": 0.2})


def test_curve_summaries():
    from mehpp_cad.flow.curves import optimum, stall_pressure

    assert stall_pressure([0.0, 1e3, 2e3, 3e3], [4.0, 2.0, -1.0, -3.0]) == pytest.approx(1e3 + 2 / 3 * 1e3)
    assert stall_pressure([0.0, 1e3], [1.0, 0.5]) is None
    assert optimum([0.5, 1.0, 2.0], [1.0, 3.0, 2.0]) == 1.0
    assert optimum([0.5, 1.0], [-1.0, -2.0]) is None


def test_quasi_static_frequency_sweep_is_refused(capsys):
    """The quasi-static tier has no frequency dependence (its flow is the stroke's times the
    frequency): a sweep there would name the top of the list the optimum. Refused, as
    --pump-curve is, before any flow runs."""
    from mehpp_cad.design import load_design
    from mehpp_cad.errors import BadInput
    from mehpp_cad.flow.api import Tier
    from mehpp_cad.flow.curves import frequency_sweep
    from mehpp_cad.flow.setup import FlowSettings

    assert main(["simulate", str(DESIGNS / "baseline.toml"), "--tier", "quasi-static",
                 "--frequency-sweep", "0.5,1,2"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert "--frequency-sweep = [0.5, 1.0, 2.0]: needs a dynamic tier" in err and "no frequency dependence" in err
    with pytest.raises(BadInput, match="needs a dynamic tier"):
        frequency_sweep(load_design(DESIGNS / "baseline.toml"), FlowSettings(), [0.5, 1.0], Tier.QUASI_STATIC)


def test_the_optimum_is_over_the_periodic_points_only():
    """Regression pin: the baseline's lumped sweep at 3.75, 4, 4.5, 5 Hz gave these mean flows
    (mL/min, measured) with 4.5 and 5 Hz not_reached after 60 cycles; 4.5 Hz was named the optimum."""
    from mehpp_cad.flow.curves import optimum

    freqs, flows = [3.75, 4.0, 4.5, 5.0], [397.0, 365.1, 536.6, 359.2]
    assert optimum(freqs, flows) == 4.5                                  # every point counted
    assert optimum(freqs, flows, [True, True, False, False]) == 3.75
    assert optimum(freqs, flows, [False] * 4) is None                    # nothing settled
    assert optimum(freqs, [-1.0, 2.0, 3.0, 4.0], [True, False, False, False]) is None


def _fake_point(settings, frequency=None, periodicity="periodic", cycles=6, net=1e-6, reopens=True):
    from mehpp_cad.flow.metrics import FlowResult

    return FlowResult(design="baseline", tier="lumped", frequency=frequency or settings.frequency,
                      fluid="water", back_pressure=settings.back_pressure, p_high=2e3, p_low=-2e3,
                      displaced={"left": 2e-6, "right": 2e-6}, net_out=net, net_in=net, fwd_out=net,
                      bwd_out=0.0, fwd_in=net, bwd_in=0.0, peak_pressure=1e3, pneumatic_work=1e-3,
                      hydraulic_work=0.0, closing_time={"left": 0.01, "right": 0.02},
                      reopening_time={"left": 0.05, "right": 0.06 if reopens else None},
                      periodicity=periodicity, cycles=cycles, steps=100, run_time=0.01)


def test_the_sweep_text_says_each_points_periodicity_and_the_periodic_optimum(monkeypatch, capsys):
    """With the flow runs replaced by points shaped as the baseline's lumped sweep measured."""
    import mehpp_cad.flow.curves as curves

    shape = {3.75: ("periodic", 6, 1.764e-6, True), 4.0: ("periodic", 5, 1.521e-6, False),
             4.5: ("not_reached", 60, 1.988e-6, False), 5.0: ("not_reached", 60, 1.197e-6, False)}

    def fake(design, settings, tier, verdict=None, **kw):
        per, cycles, net, reopens = shape[settings.frequency]
        return _fake_point(settings, periodicity=per, cycles=cycles, net=net, reopens=reopens)

    monkeypatch.setattr(curves, "simulate", fake)
    assert main(["simulate", str(DESIGNS / "baseline.toml"), "--tier", "lumped", "--section", "linear",
                 "--frequency-sweep", "3.75,4,4.5,5"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].strip().startswith("3.75 Hz") and lines[1].endswith("periodic after 6 cycles")
    assert lines[3].strip().startswith("4.5 Hz") and lines[3].endswith("not_reached after 60 cycles")
    assert "optimum 3.75 Hz (over the periodic points); magnet section no longer reopens from 4 Hz" in lines[5]

    shape = {f: ("not_reached", 60, 1e-6, True) for f in shape}
    assert main(["simulate", str(DESIGNS / "baseline.toml"), "--tier", "lumped", "--section", "linear",
                 "--frequency-sweep", "3.75,4,4.5,5", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["frequency_sweep"]["optimum_frequency_hz"] is None
    assert main(["simulate", str(DESIGNS / "baseline.toml"), "--tier", "lumped", "--section", "linear",
                 "--frequency-sweep", "3.75,4,4.5,5"]) == 0
    out = capsys.readouterr().out
    assert "optimum none (no periodic point pumps forward); magnet section reopens at every sampled " \
           "frequency" in out and "None" not in out


def test_the_pump_curve_text_says_each_points_periodicity_and_a_rounded_stall(monkeypatch, capsys):
    """The stall pressure to 3 significant digits in the text (was 0.5907600691540239 kPa), in
    full in the JSON; the flow runs replaced by a line whose stall is 1 / 1.6927 kPa."""
    import mehpp_cad.flow.curves as curves

    def fake(design, settings, tier, verdict=None, **kw):
        settled = settings.back_pressure < 500
        return _fake_point(settings, periodicity="periodic" if settled else "period_2",
                           cycles=7 if settled else 60, net=1e-6 - 1.6927e-9 * settings.back_pressure)

    monkeypatch.setattr(curves, "simulate", fake)
    argv = ["simulate", str(DESIGNS / "baseline.toml"), "--tier", "lumped", "--section", "linear",
            "--pump-curve", "0,1"]
    assert main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].endswith("periodic after 7 cycles") and lines[2].endswith("period_2 after 60 cycles")
    assert lines[3] == "  stall pressure 0.591 kPa"
    assert main([*argv, "--json"]) == 0
    stall = json.loads(capsys.readouterr().out)["pump_curve"]["stall_pressure_kpa"]
    assert stall == pytest.approx(1 / 1.6927, rel=1e-12)
    monkeypatch.setattr(curves, "simulate", lambda design, settings, tier, **kw: _fake_point(settings))
    assert main(argv) == 0
    assert "  stall pressure none: the net flow does not change sign over the curve" in capsys.readouterr().out


def test_the_default_tier_is_the_cells_tier():
    """The one-state tiers are far from the cells tier (bench flow_tiers), so a plain
    `mehpp simulate` answers on the cells tier."""
    import argparse

    from mehpp_cad.cli import simulate as cmd

    sub = argparse.ArgumentParser().add_subparsers()
    args = cmd.add_parser(sub).parse_args([str(DESIGNS / "baseline.toml")])
    assert args.tier == "cells" and args.cells_left is None and args.cells_right is None


@pytest.mark.parametrize("option, value, rule", [
    ("--tube-id-mm", "400", "must be from 0.5 to 25 mm (micro-bore tubing to 1-inch hose)"),
    ("--tube-id-mm", "0.1", "must be from 0.5 to 25 mm (micro-bore tubing to 1-inch hose)"),
    ("--tube-length-mm", "2", "must be from 10 to 5000 mm (a stub over the hose barb to a 5 m line)"),
    ("--tube-length-mm", "1e5", "must be from 10 to 5000 mm (a stub over the hose barb to a 5 m line)"),
    ("--cells-left", "-3", "must be an integer from 1 to 400"),
                                                 ("--cells-right", "401", "must be an integer from 1 to 400"),
                                                 ("--wall-loss-factor", "-1", "must be a number from 0 to 10")])
def test_a_bad_flow_setting_names_the_option_not_the_field(option, value, rule, monkeypatch, capsys):
    """Was: `cells_left = -3: ...` (FlowSettings' field), and `--tube-id-mm 400` accepted;
    refused before the section verdict."""
    import mehpp_cad.flow.api as api

    monkeypatch.setattr(api, "design_verdict", lambda *a, **k: pytest.fail("the work started"))
    assert main(["simulate", str(DESIGNS / "baseline.toml"), option, value]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith(f"mehpp simulate: error: {option} = ") and err.rstrip().endswith(rule)
