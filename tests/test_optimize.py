"""mehpp optimize: finds a known optimum, never reports a design that breaks a constraint, resumes."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import DESIGNS, ROOT, dump_toml
from mehpp_cad.cli import main
from mehpp_cad.errors import BadInput
from mehpp_cad.robust.optimize import _evaluate, optimize, optimize_spec_from_dict, write_results

# free keys that leave the magnet geometry alone (its forces are computed once), so a
# generation is one fast batch of frame screens
FREE = {"stiffness.youngs_modulus_mpa": [0.8, 3.0], "channel.lumen_width_mm": [12.0, 20.0]}


def _spec(tmp_path, **over):
    raw = {"name": "t", "base": str(DESIGNS / "baseline.toml"), "objective": "separation",
           "free": dict(FREE), "run": {"population": 8, "generations": 8, "seed": 3, "tol": 0.0}}
    raw.update(over)
    path = tmp_path / "spec.toml"
    path.write_text(dump_toml(raw))
    return path, optimize_spec_from_dict(raw, path)


def test_finds_the_optimum_a_brute_force_sweep_of_the_same_space_finds(tmp_path):
    _, spec = _spec(tmp_path)
    e = np.linspace(0.8, 3.0, 9)
    w = np.linspace(12.0, 20.0, 9)
    grid = np.array([[a, b] for a in e for b in w])
    evals = _evaluate(spec, grid, "left_to_right")
    best_grid = max(v.value for v in evals if v.feasible)
    res = optimize(spec, tmp_path / "out")
    # DE searches the continuum: at least the grid's best less 1 % (measured: above it)
    assert res.best[0].value >= best_grid * 0.99
    assert res.best[0].value > res.base.value          # better than the hand-chosen baseline
    assert all(b.feasible for b in res.best)
    files = write_results(res, tmp_path / "out")
    from mehpp_cad.design import load_design

    best = load_design(tmp_path / "out" / "best1.toml")
    assert best.source["stiffness"]["youngs_modulus_mpa"] == pytest.approx(res.best[0].x[0], rel=1e-12)
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["best"][0]["objective"] == res.best[0].value and len(report["history"]) >= 1
    assert all(os.path.exists(f) for f in files)


def test_no_reported_design_breaks_a_constraint(tmp_path):
    # the unconstrained optimum needs a controller of 13.35 kPa, the grid least 12.24 kPa (measured,
    # with the frame's located folds; 11.3 and 9.8 kPa when its folds were the last heights
    # reached): 13.2 kPa binds (the low controllers lie along E = 0.8 MPa; the seeded run finds
    # 3 candidates within it, 13.06 kPa the best)
    _, spec = _spec(tmp_path, constraints={"max_chamber_kpa": 13.2})
    res = optimize(spec, tmp_path / "out", top=5)
    assert res.best, "some candidates meet 13.2 kPa"
    for e in res.best:
        assert e.feasible and max(abs(e.p_high), abs(e.p_low)) <= 13.2e3
    assert any(not e.feasible and e.reason == "exceeds max_chamber_kpa"
               for e in _stored(tmp_path / "out", spec))
    free_dir = tmp_path / "free"
    free_dir.mkdir()
    _, free = _spec(free_dir)
    top = optimize(free, free_dir / "out").best[0]
    assert max(abs(top.p_high), abs(top.p_low)) > 13.2e3 and top.value >= res.best[0].value


def _count(db) -> int:
    """Rows stored so far, read without holding a lock the writer would wait on."""
    try:
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1)
        try:
            return con.execute("SELECT COUNT(*) FROM evaluations").fetchall()[0][0]
        finally:
            con.close()
    except sqlite3.Error:
        return 0


def _stored(out, spec):
    from mehpp_cad.robust.optimize import _Store

    store = _Store(out / "evaluations.sqlite", spec.spec_hash)
    try:
        return store.all()
    finally:
        store.close()


def test_a_killed_run_resumes_without_redoing_finished_evaluations(tmp_path):
    path, spec = _spec(tmp_path, run={"population": 6, "generations": 5, "seed": 5, "tol": 0.0})
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "mehpp_cad", "optimize", str(path), "--out", str(out), "--no-progress",
           "--json"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    db = out / "evaluations.sqlite"
    done = 0
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and proc.poll() is None:   # a guard against a hang, not a timing test
        if db.exists():
            done = _count(db)
            if done >= 24:
                break
        time.sleep(0.05)
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGKILL)
    _, err = proc.communicate()
    assert done >= 24, f"the run should have stored some evaluations before the kill: {err.decode()[-500:]}"
    kept = _count(db)
    again = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    resumed = json.loads(again.stdout)
    assert resumed["evaluations_read_back"] >= kept - 1       # all stored ones read back (base incl.)
    fresh = optimize(spec, tmp_path / "fresh")
    assert resumed["evaluations_computed"] + resumed["evaluations_read_back"] == fresh.computed + fresh.cached
    assert resumed["best"][0]["objective"] == fresh.best[0].value     # the same seeded search


@pytest.mark.parametrize("over, key", [
    ({"objective": "speed"}, "objective"),
    ({"free": {"channel.lumen_width_mm": [20.0, 12.0]}}, "free.channel.lumen_width_mm"),
    ({"free": {"magnets.inner.grade": ["N42", "N52"]}}, "free.magnets.inner.grade"),
    ({"free": {"channel.lumen_wdth_mm": [12.0, 20.0]}}, "free.channel.lumen_wdth_mm"),
    ({"constraints": {"max_chamber": 3}}, "constraints.max_chamber"),
    ({"run": {"population": 0}}, "run.population"),
])
def test_bad_specs_are_refused_naming_the_key(tmp_path, capsys, over, key):
    path = tmp_path / "spec.toml"
    raw = {"name": "t", "base": str(DESIGNS / "baseline.toml"), "free": dict(FREE), **over}
    path.write_text(dump_toml(raw))
    with pytest.raises(BadInput):
        optimize_spec_from_dict(raw, path)
    assert main(["optimize", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert key in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_cli_writes_the_best_designs_their_flow_and_with_build_their_parts(tmp_path, capsys):
    path, _ = _spec(tmp_path, run={"population": 3, "generations": 1, "seed": 1})
    out = tmp_path / "out"
    assert main(["optimize", str(path), "--out", str(out), "--top", "2", "--build", "--no-progress",
                 "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert [f.split("/")[-1] for f in rep["files"][:2]] == ["best1.toml", "best2.toml"]
    assert rep["best"][0]["flow"]["tier"] == "cells" and rep["best"][0]["flow"]["net_volume_ul"] > 0
    assert (out / "best1" / "manifest.json").exists() and (out / "best1" / "membrane.stl").exists()
    assert all(os.path.exists(f) for f in rep["files"])


def _pareto_spec(tmp_path, generations):
    return _spec(tmp_path, objective=["separation", "swing"],
                 run={"population": 8, "generations": generations, "seed": 3})[1]


def test_nondominated_is_the_definition_of_the_front():
    """pareto.nondominated against the definition, brute force, on points with ties and duplicates."""
    from mehpp_cad.robust.pareto import nondominated

    rng = np.random.default_rng(4)
    v = rng.integers(0, 6, size=(300, 3)).astype(float)
    brute = [i for i in range(len(v))
             if not any(np.all(v[j] >= v[i]) and np.any(v[j] > v[i]) for j in range(len(v)))]
    assert list(nondominated(v)) == brute


def test_pareto_front_covers_the_front_of_a_brute_force_sweep_and_resumes(tmp_path):
    """Two objectives (separation up, controller swing down) over two free keys: the NSGA-II front
    covers the front of a 13 x 13 grid of the same space to within 5 % of its span in each
    objective (additive epsilon indicator; measured 0.85 % at 25 generations of 16, 6.8 % at 10);
    every front point is feasible; a second run of the same spec re-proposes the same candidates
    and computes none."""
    from mehpp_cad.robust.pareto import nondominated

    spec = _pareto_spec(tmp_path, 25)
    grid = np.array([[a, b] for a in np.linspace(0.8, 3.0, 13) for b in np.linspace(12.0, 20.0, 13)])
    gv = np.array([e.values for e in _evaluate(spec, grid, "left_to_right") if e.feasible])
    grid_front = gv[nondominated(gv)]
    res = optimize(spec, tmp_path / "out")
    front = np.array([e.values for e in res.pareto])
    assert all(e.feasible for e in res.pareto) and len(res.best) == 3
    span = grid_front.max(axis=0) - grid_front.min(axis=0)
    eps = max(min(np.max((b - f) / span) for f in front) for b in grid_front)
    assert eps < 0.05
    # the best designs written are spread along the front: its two ends are among them
    assert res.best[0].values[0] == front[:, 0].max() and res.best[-1].values[1] == front[:, 1].max()
    again = optimize(spec, tmp_path / "out")
    assert again.computed == 0 and again.cached == res.computed + res.cached
    assert [e.x for e in again.pareto] == [e.x for e in res.pareto]
    files = write_results(res, tmp_path / "out")
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert len(report["pareto_front"]) == len(res.pareto)
    assert report["objective"] == ["separation", "swing"]
    assert set(report["best"][0]["objectives"]) == {"separation", "swing"}
    assert (tmp_path / "out" / "pareto.png").stat().st_size > 0 and all(os.path.exists(f) for f in files)


@pytest.mark.parametrize("objective", [["separation", "separation"], ["separation"] * 4, [], ["speed", "swing"]])
def test_a_bad_objective_list_is_refused(tmp_path, objective):
    with pytest.raises(BadInput, match="objective"):
        _spec(tmp_path, objective=objective)


def test_the_shipped_specs_are_valid():
    from mehpp_cad.robust.optimize import load_optimize_spec

    specs = {p.stem: load_optimize_spec(p) for p in (DESIGNS / "optimize").glob("*.toml")}
    assert {"separation", "five_keys", "pareto"} <= set(specs)
    assert specs["pareto"].pareto and not specs["separation"].pareto


def test_workers_do_not_change_the_search(tmp_path):
    """A generation split over 2 local processes (the sweeps' pool) gives the same evaluations,
    in the same order, as one process: each candidate's screen does not depend on its chunk."""
    _, spec = _spec(tmp_path, run={"population": 4, "generations": 3, "seed": 3, "tol": 0.0})
    one = optimize(spec, tmp_path / "one", workers=1)
    two = optimize(spec, tmp_path / "two", workers=2)
    assert two.computed == one.computed
    assert [(e.x, e.score, e.values) for e in two.feasible] == [(e.x, e.score, e.values) for e in one.feasible]
    assert two.history == one.history


def test_beam_walls_keeps_candidates_where_the_frame_is_a_beam(tmp_path):
    """constraints.beam_walls: a candidate whose wall beside the magnets is under frame.SHORT_WALL
    thicknesses is infeasible (the baseline's 6 mm magnets and 1.2 mm wall in a 12 mm lumen leave
    (6 - 3 - 0.1) / 1.2 = 2.42 t; in 16 mm, 4.08 t), scored by its shortfall; off by default."""
    _, plain = _spec(tmp_path)
    _, beams = _spec(tmp_path, constraints={"beam_walls": True})
    _, off = _spec(tmp_path, constraints={"beam_walls": False})
    assert off.spec_hash == plain.spec_hash != beams.spec_hash   # unset and false: the same runs
    x = np.array([[1.69, 12.0], [1.69, 16.0]])
    narrow, wide = _evaluate(beams, x, "left_to_right")
    assert not narrow.feasible and "beam_walls" in narrow.reason
    from mehpp_cad.robust.optimize import PENALTY

    assert narrow.score == pytest.approx(PENALTY * 1.5 + (2.5 - 2.9 / 1.2) / 2.5, rel=1e-12)
    assert wide.feasible
    free_narrow, free_wide = _evaluate(plain, x, "left_to_right")
    assert "beam_walls" not in free_narrow.reason and free_wide.value == wide.value


def test_beam_walls_must_be_a_boolean(tmp_path):
    raw = {"name": "t", "base": str(DESIGNS / "baseline.toml"), "free": dict(FREE),
           "constraints": {"beam_walls": "yes"}}
    with pytest.raises(BadInput) as err:
        optimize_spec_from_dict(raw, tmp_path / "spec.toml")
    assert err.value.key == "constraints.beam_walls"
