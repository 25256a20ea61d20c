"""The flow in the design report (`report.flow_section`) and the curves' figure of `mehpp simulate`."""

from __future__ import annotations

from mehpp_cad.cli import main
from mehpp_cad.design import load_design
from mehpp_cad.flow.api import design_verdict
from mehpp_cad.report.flow_section import FlowReport, add_flow_section, flow_report
from mehpp_cad.report.html import Report

from conftest import DESIGNS

PNG = b"\x89PNG\r\n\x1a\n"


def test_run_report_has_the_flow_section(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["run", str(DESIGNS / "baseline.toml"), "--out", str(out), "--no-build",
                 "--section", "frame"]) == 0
    text = capsys.readouterr().out
    assert "flow (cells tier, 32 + 48 cells, 1 Hz, water, wall loss factor 0 (undamped" in text
    for name in ("flow_cycle.png", "flow_curves.png"):
        assert (out / name).read_bytes()[:8] == PNG
    md = (out / "report.md").read_text()
    assert "## Flow (mehpp simulate)" in md and "| net volume per cycle |" in md
    assert "wall loss factor 0 (undamped" in md
    assert "the curves' chain pumps" in md and "stall back-pressure (curves' chain)" in md
    assert main(["run", str(DESIGNS / "baseline.toml"), "--out", str(out), "--no-build",
                 "--section", "frame", "--no-flow"]) == 0
    assert not (out / "flow_cycle.png").exists() and "## Flow" not in (out / "report.md").read_text()


def test_flow_report_point_obeys_continuity_and_the_strokes():
    design = load_design(DESIGNS / "baseline.toml")
    fr = flow_report(design, design_verdict(design, "frame"))
    d = fr.point.to_dict()
    assert fr.cells == (32, 48)
    stroke = sum(d["displaced_volume_ul"].values())
    # the baseline's leaky valves (default deformed lumen) do not settle: the point is the mean of the
    # last cycles, whose lumen returns on average: inlet and outlet nets within the cycles' own spread
    # (measured: -0.1 and -0.6 uL, the cycles' nets spanning -26 to 11 uL, of a 4420 uL stroke)
    assert d["periodicity"] in ("periodic", "period_2", "not_reached")
    spread = 0.0 if d["net_volume_range_ul"] is None else d["net_volume_range_ul"][1] - d["net_volume_range_ul"][0]
    assert abs(d["inlet"]["net_ul"] - d["outlet"]["net_ul"]) <= max(spread, 1e-3 * stroke)
    # a pump cannot move more per cycle than its two sections displace
    assert abs(d["net_volume_per_cycle_ul"]) < stroke
    assert len(fr.sweep.points) == 8 and len(fr.curve.points) == 6 and fr.curve_cells == (16, 24)


def test_a_design_that_does_not_pump_says_so():
    rep = Report("x")
    add_flow_section(rep, FlowReport(point=None, cells=(4, 6), sweep=None, curve=None), "x")
    add_flow_section(rep, FlowReport(point=None, cells=(4, 6), sweep=None, curve=None,
                                     failure="InternalError: boom"), "x")
    text = " ".join(str(b) for b in rep.blocks)
    assert "it does not pump in the screen" in text and "the flow model failed (InternalError: boom)" in text


def test_simulate_plots_the_curves(tmp_path, capsys):
    png = tmp_path / "curves.png"
    assert main(["simulate", str(DESIGNS / "baseline.toml"), "--tier", "lumped", "--pump-curve", "0,0.5,1",
                 "--frequency-sweep", "0.5,1", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "stall pressure" in out and out.splitlines()[-1] == f"wrote {png}"
    assert png.read_bytes()[:8] == PNG


def test_the_reports_optimum_is_over_the_periodic_points_and_none_says_why():
    """The report's row uses flow.curves' optimum (periodic points only) and says why there is none."""
    from dataclasses import replace

    from mehpp_cad.flow.curves import SweepSummary, optimum
    from mehpp_cad.flow.setup import FlowSettings
    from mehpp_cad.report.flow_section import CURVE_FREQUENCIES, _rows

    from test_flow_cli import _fake_point

    base = FlowSettings()
    pts = [_fake_point(base, frequency=f, periodicity="periodic" if f < 3 else "not_reached",
                       net=f * 1e-7 if f < 3 else 1e-5) for f in CURVE_FREQUENCIES]
    curve = SweepSummary(points=pts[:2], stall_pressure=None)

    def row(sweep):
        fr = FlowReport(point=pts[0], cells=(32, 48), sweep=sweep, curve=curve, curve_cells=(16, 24))
        return dict(_rows(fr))["optimum frequency (curves' chain)"]

    best = optimum(CURVE_FREQUENCIES, [p.mean_flow for p in pts], [p.periodicity == "periodic" for p in pts])
    assert best == 2.0   # the largest flow, 5 Hz, did not settle
    assert row(SweepSummary(points=pts, optimum_frequency=best)) == "2 Hz (over the periodic points)"
    unsettled = [replace(p, periodicity="not_reached") for p in pts]
    assert row(SweepSummary(points=unsettled)) == "none: no point in 0.25-5 Hz settled to a periodic cycle"
    assert row(SweepSummary(points=pts)) == "none: no periodic point in 0.25-5 Hz pumps forward"
