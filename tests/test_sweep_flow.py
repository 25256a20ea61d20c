"""A sweep's [flow] table: validation, flow columns against `simulate()` run directly, resume, Dask,
the CSV, and rank_by's order."""

from __future__ import annotations

import math
import sqlite3
import textwrap
from pathlib import Path

import pytest

from mehpp_cad.cli import main
from mehpp_cad.errors import BadInput
from mehpp_cad.sweep.flow_columns import FLOW_COLUMNS
from mehpp_cad.sweep.spec import load_spec

from test_sweep_spec import assert_spec_refused

ROOT = Path(__file__).resolve().parents[1]
BASE = (ROOT / "designs" / "baseline.toml").as_posix()
# 6 points in chunks of 4: point 2 (0.9 mm) is not a valid design (too thin a pocket floor), so the
# first chunk mixes error rows with flow rows
GRID = """
[vary]
"channel.membrane_thickness_mm" = [1.2, 0.9, 1.5]
"magnets.*.grade" = ["N35", "N52"]
[run]
chunk = 4
[report]
top = 3
hifi = 0
"""


def write_spec(tmp_path: Path, flow: str, name: str = "f", grid: str = GRID) -> Path:
    path = tmp_path / f"{name}.toml"
    top, tables = (flow, "") if not flow.startswith("[") else ("", flow)   # a top-level key goes first
    path.write_text(f'name = "{name}"\nbase = "{BASE}"\n' + top + textwrap.dedent(grid) + textwrap.dedent(tables))
    return path


def table(out: Path) -> list[tuple]:
    con = sqlite3.connect(out / "results.sqlite")
    try:
        cur = con.execute("SELECT * FROM results ORDER BY idx")
        return [tuple(d[0] for d in cur.description)] + [tuple(r) for r in cur]
    finally:
        con.close()


def dict_rows(out: Path) -> list[dict]:
    names, *rows = table(out)
    return [dict(zip(names, r)) for r in rows]


@pytest.mark.parametrize("flow, key, words", [
    ('[flow]\ntier = "cell"\n', "flow.tier", "quasi-static, lumped"),
    ('[flow]\ntier = "lumped"\ncell_length_mm = 1.0\n', "flow.cell_length_mm", 'needs tier = "cells"'),
    ('[flow]\ncell_length_mm = 0.01\n', "flow.cell_length_mm", "at least 0.1 mm"),
    ('[flow]\ncell_length_mm = -1\n', "flow.cell_length_mm", "> 0"),
    ('[flow]\nfrequncy_hz = 2.0\n', "flow.frequncy_hz", "did you mean 'frequency_hz'"),
    ('[flow]\nfrequency_hz = 0\n', "flow.frequency_hz", "> 0"),
    ('[flow]\nfrequency_hz = "fast"\n', "flow.frequency_hz", "finite number"),
    ('[flow]\nfrequency_hz = true\n', "flow.frequency_hz", "finite number"),
    ('[flow]\nfluid = "oil"\n', "flow.fluid", "water, blood, glycerol50"),
    ('[flow]\ntube_id_mm = -4\n', "flow.tube_id_mm", "> 0"),
    ('[flow]\ntube_length_mm = inf\n', "flow.tube_length_mm", "finite number"),
    ('[flow]\ntube_id_mm = 400\n', "flow.tube_id_mm", "must be from 0.5 to 25 mm (micro-bore"),
    ('[flow]\ntube_length_mm = 6000\n', "flow.tube_length_mm", "must be from 10 to 5000 mm"),
    ('[flow]\ntier = "quasi-static"\nback_pressure_kpa = 1.0\n', "flow.back_pressure_kpa",
     'needs tier = "cells" or "lumped"'),
    ('[flow]\ntier = "lumped"\nback_pressure_kpa = nan\n', "flow.back_pressure_kpa", "finite number"),
    ('[flow]\nwall_loss_factor = -0.1\n', "flow.wall_loss_factor", "from 0 to 10"),
    ('[flow]\nwall_loss_factor = nan\n', "flow.wall_loss_factor", "from 0 to 10"),
    ('[flow]\nwall_loss_factor = "high"\n', "flow.wall_loss_factor", "from 0 to 10"),
    ('[flow]\ntier = "quasi-static"\nwall_loss_factor = 0.1\n', "flow.wall_loss_factor",
     'needs tier = "cells" or "lumped"'),
    ('[flow]\nrank_by = "backflow_fraction"\n', "flow.rank_by", "net_volume_ul, mean_flow_ml_min"),
    ('[flow]\nrank_by = "mean_flow"\n', "flow.rank_by", "did you mean 'mean_flow_ml_min'"),
    ('flow = 3\n', "flow", "TOML table"),
])
def test_bad_flow_tables_exit_2_naming_key_value_and_rule(tmp_path, capsys, flow, key, words):
    err = assert_spec_refused(write_spec(tmp_path, flow), tmp_path, capsys, key, words)
    value = flow.split("=", 1)[-1].strip().splitlines()[-1].split("=")[-1].strip().strip('"')
    assert value.lower() in err.lower()   # the value as read


def test_a_spec_without_flow_hashes_as_before_and_a_flow_table_changes_the_hash(tmp_path):
    # regression pins: the example and throughput specs' hashes at the commit before [flow]
    # existed (computed there), so their databases still resume
    assert load_spec(ROOT / "designs/sweeps/example.toml").spec_hash.startswith("cdded23ca417")
    assert load_spec(ROOT / "designs/sweeps/throughput.toml").spec_hash.startswith("f94766623176")
    plain = load_spec(write_spec(tmp_path, "", "a")).spec_hash
    qs = load_spec(write_spec(tmp_path, '[flow]\ntier = "quasi-static"\n', "a")).spec_hash
    ranked = load_spec(write_spec(tmp_path, '[flow]\ntier = "quasi-static"\nrank_by = "net_volume_ul"\n',
                                  "a")).spec_hash
    faster = load_spec(write_spec(tmp_path, '[flow]\ntier = "quasi-static"\nfrequency_hz = 2.0\n', "a")).spec_hash
    assert plain != qs and qs != faster
    assert ranked == qs   # rank_by only orders the rows
    # the default tier is the cells tier, and its cell length is part of what the columns depend on
    cells = load_spec(write_spec(tmp_path, '[flow]\n', "a"))
    finer = load_spec(write_spec(tmp_path, '[flow]\ncell_length_mm = 0.625\n', "a"))
    assert cells.flow.tier == "cells" and cells.flow.cell_length_mm == 1.25
    # the spec module keeps its own copy of the length (it imports no flow code): the same one
    from mehpp_cad.flow.setup import COARSE_CELL_LENGTH
    from mehpp_cad.sweep.flow_columns import SWEEP_CELL_LENGTH_MM

    assert SWEEP_CELL_LENGTH_MM * 1e-3 == COARSE_CELL_LENGTH
    assert len({cells.spec_hash, finer.spec_hash, qs}) == 3
    damped = load_spec(write_spec(tmp_path, '[flow]\nwall_loss_factor = 0.1\n', "a"))
    undamped = load_spec(write_spec(tmp_path, '[flow]\nwall_loss_factor = 0\n', "a"))
    assert damped.flow.settings().wall_loss_factor == 0.1
    # unset: each design's own loss factor (undamped unless it gives one), hashed as before; an
    # explicit 0 overrides a design's, so it is a spec of its own
    assert cells.flow.wall_loss_factor is None and cells.flow.settings().wall_loss_factor is None
    assert "wall_loss_factor" not in cells.flow.hash_body()
    assert len({undamped.spec_hash, cells.spec_hash, damped.spec_hash}) == 3


def _direct(spec, idx: int, tier: str, frequency: float = 1.0) -> dict:
    """`mehpp simulate`'s numbers for one point, by a path that shares nothing with the sweep's
    chunk: the design from the file-shaped dict and the verdict traced anew by `simulate`."""
    from mehpp_cad.design import design_from_dict
    from mehpp_cad.flow.api import Tier, simulate
    from mehpp_cad.flow.setup import FlowSettings

    from mehpp_cad.flow.setup import COARSE_CELL_LENGTH, cells_settings

    d = design_from_dict(spec.point_raw(idx))
    settings = FlowSettings(frequency=frequency, wall_loss_factor=spec.flow.wall_loss_factor)
    if tier == "cells":   # the sweep's default cell length, 1.25 mm
        settings = cells_settings(d, settings, COARSE_CELL_LENGTH)
    return simulate(d, settings, Tier(tier)).to_dict()


def _check_against_direct(spec, rows: list[dict], tier: str, frequency: float) -> int:
    n = 0
    for r in rows:
        if r["error"] is not None or r["controller.p_high_kpa"] is None:
            assert all(r.get(c) is None for c in FLOW_COLUMNS), r["idx"]
            continue
        f = _direct(spec, r["idx"], tier, frequency)
        stroke = max(f["displaced_volume_ul"].values())
        # measured: bit-identical (0 difference on 16 quasi-static and 16 lumped points, the screen's
        # verdict row is the scalar verdict); the tolerance allows rounding only
        tol = 1e-12 * stroke
        assert r["flow.net_volume_ul"] == pytest.approx(f["net_volume_per_cycle_ul"], abs=tol)
        assert r["flow.mean_flow_ml_min"] == pytest.approx(f["mean_flow_ml_min"], abs=tol * 6e-2 * frequency)
        assert r["flow.backflow_fraction"] == pytest.approx(f["backflow_fraction"], abs=1e-12)
        assert r["flow.displaced_left_ul"] == pytest.approx(f["displaced_volume_ul"]["left"], abs=tol)
        assert r["flow.displaced_right_ul"] == pytest.approx(f["displaced_volume_ul"]["right"], abs=tol)
        for side in ("left", "right"):
            assert r[f"flow.valve_ratio_{side}"] == f["valve_ratio"][side]
        assert r["flow.periodicity"] == f["periodicity"] and r["flow.error"] is None
        # mean flow = net volume x frequency (uL/s -> mL/min)
        assert r["flow.mean_flow_ml_min"] == pytest.approx(r["flow.net_volume_ul"] * frequency * 0.06, rel=1e-12)
        n += 1
    return n


def test_flow_columns_equal_simulate_on_each_points_design(tmp_path, capsys, monkeypatch):
    # the report's tables are checked, not its figures (matplotlib is most of a report's time)
    from mehpp_cad import screen_plots
    from mehpp_cad.report import sweep_report

    for name in ("_plot_ami", "_plot_map", "_plot_best", "figure_png"):
        monkeypatch.setattr(sweep_report, name, lambda *a: b"")
    monkeypatch.setattr(screen_plots, "draw_screen", lambda *a: None)
    path = write_spec(tmp_path, '[flow]\ntier = "quasi-static"\nfrequency_hz = 2.0\nrank_by = "mean_flow_ml_min"\n')
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1", "--best", "3", "--quiet"]) == 0
    text = capsys.readouterr().out
    spec = load_spec(path)
    names, *_ = table(out)
    assert names[-len(FLOW_COLUMNS):] == FLOW_COLUMNS   # after the screen's columns
    rows = dict_rows(out)
    assert [r["idx"] for r in rows if r["error"]] == [2, 3]
    assert _check_against_direct(spec, rows, "quasi-static", 2.0) >= 3
    # the CSV is the table's export byte for byte (the stream or the export, whichever wrote it)
    from mehpp_cad.sweep.store import open_readonly

    store = open_readonly(out)
    assert (out / "results.csv").read_text(encoding="utf-8") == store.csv_text()
    store.close()
    # --best and the report rank by the flow column, largest first
    from mehpp_cad.report.sweep_report import rank_best

    best = rank_best(rows, 3, "flow.mean_flow_ml_min")
    assert [f"best {k}: point {r['idx']} " in text for k, r in enumerate(best, 1)] == [True] * len(best)
    flows = [r["flow.mean_flow_ml_min"] for r in best]
    assert flows == sorted(flows, reverse=True) and len(best) >= 2
    report = (out / "report.md").read_text()
    assert "designs by flow.mean_flow_ml_min" in report and "mean flow mL/min" in report


@pytest.mark.parametrize("tier, table", [("lumped", '[flow]\ntier = "lumped"\n'), ("cells", "[flow]\n"),
                                         ("lumped", '[flow]\ntier = "lumped"\nwall_loss_factor = 0.1\n')])
def test_dynamic_tier_columns_equal_simulate(tmp_path, tier, table):
    """Each pumping point's flow is `simulate` on its design; the cells tier (the default, so the
    table names no tier) with the sweep's cells of at most 1.25 mm (16 + 24 on the baseline); a
    damped wall's too."""
    from mehpp_cad.design import design_from_dict
    from mehpp_cad.flow.setup import default_cells

    path = write_spec(tmp_path, table, grid="""
        [vary]
        "stiffness.youngs_modulus_mpa" = [1.0, 1.5]
        [run]
        chunk = 2
    """)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1", "--no-report", "--quiet"]) == 0
    spec = load_spec(path)
    assert default_cells(design_from_dict(spec.point_raw(0)), 1.25e-3) == (16, 24)
    assert _check_against_direct(spec, dict_rows(out), tier, 1.0) == 2


def test_resume_keeps_the_flow_columns_and_refuses_another_flow_table(tmp_path, capsys, monkeypatch):
    # the lumped tier: a tenth of the quasi-static tier's time per design (README)
    path = write_spec(tmp_path, '[flow]\ntier = "lumped"\nrank_by = "net_volume_ul"\n')
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "2", "--no-report", "--quiet"]) == 0
    full = table(out)
    assert sum(r[full[0].index("flow.net_volume_ul")] is not None for r in full[1:]) >= 3
    # the last chunk lost, as a killed sweep loses it; --resume computes it alone, to the same rows
    con = sqlite3.connect(out / "results.sqlite")
    con.execute("DELETE FROM results WHERE idx >= 4")
    con.commit()
    con.close()
    computed = []
    from mehpp_cad.sweep import runner

    real = runner.run_chunk
    monkeypatch.setattr(runner, "run_chunk",
                        lambda spec, idx, *a, **k: computed.append(list(idx)) or real(spec, idx, *a, **k))
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1", "--resume", "--no-report",
                 "--quiet"]) == 0
    monkeypatch.setattr(runner, "run_chunk", real)
    assert computed == [[4, 5]]
    assert table(out) == full
    # another operating point is another spec; rank_by alone is not
    capsys.readouterr()
    other = write_spec(tmp_path, '[flow]\ntier = "lumped"\nfrequency_hz = 3.0\nrank_by = "net_volume_ul"\n')
    assert main(["sweep", str(other), "--out", str(out), "--resume", "--quiet"]) == 2
    assert "different spec" in capsys.readouterr().err
    assert table(out) == full
    reranked = write_spec(tmp_path, '[flow]\ntier = "lumped"\nrank_by = "mean_flow_ml_min"\n')
    assert main(["sweep", str(reranked), "--out", str(out), "--resume", "--no-report", "--quiet"]) == 0
    assert table(out) == full
    # a database made without [flow] is not continued with one
    plain = tmp_path / "plain"
    assert main(["sweep", str(write_spec(tmp_path, "", "p")), "--out", str(plain), "--no-report", "--quiet"]) == 0
    assert main(["sweep", str(write_spec(tmp_path, "[flow]\n", "p")), "--out", str(plain), "--resume",
                 "--quiet"]) == 2


def test_dask_and_local_flow_tables_agree(tmp_path):
    distributed = pytest.importorskip("distributed")
    path = write_spec(tmp_path, '[flow]\ntier = "lumped"\n')
    local = tmp_path / "local"
    assert main(["sweep", str(path), "--out", str(local), "--workers", "2", "--no-report", "--quiet"]) == 0
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp://", host="127.0.0.1", dashboard_address=None) as cluster:
        dask_out = tmp_path / "dask"
        assert main(["sweep", str(path), "--out", str(dask_out), "--scheduler",
                     cluster.scheduler_address, "--no-report", "--quiet"]) == 0
    assert table(dask_out) == table(local)
    assert "flow.net_volume_ul" in table(local)[0]


def _row(idx, flow=None, passes=1, peri=1, margin=1.0, p_high=10.0):
    return {"idx": idx, "hash": f"h{idx}", "error": None, "margin": margin, "passes": passes,
            "sequence.peristaltic": peri, "controller.p_high_kpa": p_high, "flow.mean_flow_ml_min": flow}


def test_rank_by_orders_pumping_designs_by_the_flow_column_descending():
    from mehpp_cad.report.sweep_report import rank_best

    rows = [_row(0, 50.0, margin=3.0), _row(1, 120.0, margin=1.1), _row(2, None, margin=9.0),   # no flow
            _row(3, 200.0, passes=0), _row(4, 120.0, margin=2.0), _row(5, -5.0, peri=0, margin=5.0),
            _row(6, 80.0, peri=0)]
    # whether a design pumps is the section verdict's: point 3 fails the paper's a_mi < a_crit
    # but pumps the most, so it leads
    assert [r["idx"] for r in rank_best(rows, 10, "flow.mean_flow_ml_min")] == [3, 4, 1, 6, 0, 5]
    # without rank_by: working pumps first, then margin
    assert [r["idx"] for r in rank_best(rows, 10)] == [2, 0, 4, 1, 3, 5, 6]
    assert not any(math.isnan(r["margin"]) for r in rows)


def test_a_design_the_flow_model_refuses_keeps_its_screen_row_and_says_why(tmp_path, capsys):
    # a circular lumen: screened (the linear section model), not simulated (rectangular lumens only)
    text = (ROOT / "designs" / "baseline.toml").read_text()
    lines = [ln for ln in text.splitlines() if not ln.startswith("lumen_width_mm")]
    lines = ['cross_section = "circular"' if ln.startswith("cross_section") else
             "z0_mm = 5.0" if ln.startswith("z0_mm") else ln for ln in lines]   # room for the magnets
    (tmp_path / "circ.toml").write_text("\n".join(lines) + "\n")
    path = tmp_path / "c.toml"
    path.write_text('name = "c"\nbase = "circ.toml"\n[vary]\n"stiffness.youngs_modulus_mpa" = [1.0, 2.0]\n'
                    '[flow]\ntier = "lumped"\nrank_by = "net_volume_ul"\n')
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1", "--best", "2", "--no-report",
                 "--quiet"]) == 0
    assert "computed for 0 designs that pump, refused for 2" in capsys.readouterr().out
    for r in dict_rows(out):
        assert r["error"] is None and r["controller.p_high_kpa"] is not None
        assert "channel.cross_section" in r["flow.error"] and "rectangular lumens only" in r["flow.error"]
        assert all(r[c] is None for c in FLOW_COLUMNS[:-1])


def test_a_large_sweeps_estimate_counts_the_flow_tier():
    from mehpp_cad.sweep.spec import FLOW_SECONDS_PER_POINT, SECONDS_PER_POINT_WORKER, sweep_cost

    assert sweep_cost(1000, 2).seconds == pytest.approx(1000 * SECONDS_PER_POINT_WORKER / 2)
    for tier, extra in FLOW_SECONDS_PER_POINT.items():
        assert sweep_cost(1000, 2, "auto", tier).seconds == pytest.approx(
            1000 * (SECONDS_PER_POINT_WORKER + extra) / 2)
