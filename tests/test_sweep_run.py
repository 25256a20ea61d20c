"""mehpp sweep end to end: kill -9 and --resume, Dask = local, invalid points, CSV = database."""

from __future__ import annotations

import csv
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from mehpp_cad.cli import main

ROOT = Path(__file__).resolve().parents[1]
BASE = (ROOT / "designs" / "baseline.toml").as_posix()
SPEC = """
name = "t"
base = "{base}"
[vary]
"channel.membrane_thickness_mm" = [0.9, 1.2, 1.5]     # 0.9 leaves too thin a pocket floor
"stiffness.youngs_modulus_mpa" = {{logspace = [0.5, 3.0, 4]}}
"magnets.*.grade" = ["N35", "N42", "N52"]
[sample]
method = "sobol"
n = 4
seed = 2
bounds = {{ "housing.stop_gap_mm" = [0.8, 2.5] }}
[run]
chunk = 8
[report]
top = 3
hifi = 1
"""


@pytest.fixture
def spec_path(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text(SPEC.format(base=BASE))
    return p


def table(out: Path) -> list[tuple]:
    con = sqlite3.connect(out / "results.sqlite")
    try:
        cur = con.execute("SELECT * FROM results ORDER BY idx")
        names = tuple(d[0] for d in cur.description)
        return [names] + [tuple(r) for r in cur]
    finally:
        con.close()


def rows_committed(db: Path) -> int:
    try:
        con = sqlite3.connect(db, timeout=1)
        try:
            return con.execute("SELECT COUNT(*) FROM results").fetchone()[0]
        finally:
            con.close()
    except sqlite3.Error:
        return 0


def test_killed_sweep_resumes_to_the_uninterrupted_table(tmp_path, spec_path):
    ref = tmp_path / "ref"
    assert main(["sweep", str(spec_path), "--out", str(ref), "--workers", "1", "--hifi",
                 "--no-report", "--quiet"]) == 0
    full = table(ref)
    n = len(full) - 1
    assert n == 144

    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "mehpp_cad", "sweep", str(spec_path), "--out",
                             str(out), "--workers", "1", "--hifi", "--no-report", "--quiet"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    db = out / "results.sqlite"
    try:
        deadline = time.monotonic() + 120
        while rows_committed(db) < 16 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    part = rows_committed(db)
    assert 16 <= part < n, "the kill should land mid-way"
    assert part % 8 == 0   # whole chunks only

    # without --resume an existing database is refused and left alone
    assert main(["sweep", str(spec_path), "--out", str(out), "--quiet", "--hifi"]) == 2
    assert rows_committed(db) == part
    assert main(["sweep", str(spec_path), "--out", str(out), "--workers", "2", "--hifi", "--resume",
                 "--no-report", "--quiet"]) == 0
    assert table(out) == full


def test_resume_with_another_spec_is_refused(tmp_path, spec_path, capsys):
    out = tmp_path / "o"
    assert main(["sweep", str(spec_path), "--out", str(out), "--no-report", "--quiet"]) == 0
    before = table(out)
    spec_path.write_text(SPEC.format(base=BASE).replace("seed = 2", "seed = 3"))
    capsys.readouterr()
    assert main(["sweep", str(spec_path), "--out", str(out), "--resume", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--resume" in err and "different spec" in err
    assert table(out) == before
    # resuming a finished sweep with its own spec recomputes nothing
    spec_path.write_text(SPEC.format(base=BASE))
    assert main(["sweep", str(spec_path), "--out", str(out), "--resume", "--no-report", "--quiet"]) == 0
    assert table(out) == before


def test_rows_record_their_code_and_resume_across_code_versions_is_refused(tmp_path, spec_path, capsys):
    import sqlite3

    from mehpp_cad import __version__
    from mehpp_cad.provenance import code_hash

    out = tmp_path / "o"
    assert main(["sweep", str(spec_path), "--out", str(out), "--no-report", "--quiet"]) == 0
    con = sqlite3.connect(out / "results.sqlite")
    assert set(con.execute("SELECT tool_version, code_hash FROM results").fetchall()) == {(__version__, code_hash())}
    meta = dict(con.execute("SELECT key, value FROM meta").fetchall())
    assert meta["code_hash"] == code_hash() and meta["tool_version"] == __version__
    # a database screened by other code (here: its recorded hash changed) is not resumed
    con.execute("UPDATE meta SET value = 'f00' WHERE key = 'code_hash'")
    con.commit()
    con.close()
    before = table(out)
    capsys.readouterr()
    assert main(["sweep", str(spec_path), "--out", str(out), "--resume", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "other code" in err and "f00" in err and code_hash()[:12] in err
    assert table(out) == before


def test_dask_and_local_runs_agree_and_csv_matches(tmp_path, spec_path):
    distributed = pytest.importorskip("distributed")
    local = tmp_path / "local"
    assert main(["sweep", str(spec_path), "--out", str(local), "--workers", "2", "--no-report",
                 "--quiet"]) == 0
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp://", host="127.0.0.1", dashboard_address=None) as cluster:
        dask_out = tmp_path / "dask"
        assert main(["sweep", str(spec_path), "--out", str(dask_out), "--scheduler",
                     cluster.scheduler_address, "--no-report", "--quiet"]) == 0
    assert table(dask_out) == table(local)

    # the CSV holds the database table exactly
    names, *rows = table(local)
    with open(local / "results.csv", newline="") as fh:
        data = list(csv.reader(fh))
    assert tuple(data[0]) == names
    assert len(data) - 1 == len(rows)
    for text_row, row in zip(data[1:], rows):
        for s, v in zip(text_row, row):
            if v is None:
                assert s == ""
            elif isinstance(v, float):
                assert float(s) == v
            else:
                assert s == str(v)


def test_invalid_points_are_recorded_not_fatal(tmp_path, spec_path, capsys):
    out = tmp_path / "o"
    assert main(["sweep", str(spec_path), "--out", str(out), "--workers", "1", "--no-report"]) == 0
    names, *rows = table(out)
    col = {n: i for i, n in enumerate(names)}
    bad = [r for r in rows if r[col["error"]] is not None]
    good = [r for r in rows if r[col["error"]] is None]
    assert len(bad) == 48   # every point with the 0.9 mm membrane
    for r in bad:
        assert r[col["channel.membrane_thickness_mm"]] == 0.9
        assert "channel.membrane_thickness_mm" in r[col["error"]]
        assert r[col["hash"]] is None and r[col["a_mi"]] is None
    assert all(len(r[col["hash"]]) == 64 and r[col["a_mi"]] > 0 for r in good)
    assert [r[col["idx"]] for r in rows] == list(range(144))
    captured = capsys.readouterr()
    assert "144 points, 96 valid designs" in captured.out
    assert "design/s" in captured.err   # the progress bar, on stderr


def test_sweep_does_not_import_cadquery(tmp_path, spec_path):
    code = textwrap.dedent(f"""
        import sys
        from mehpp_cad.cli import main
        rc = main(["sweep", {str(spec_path)!r}, "--out", {str(tmp_path / 'o')!r}, "--workers", "1",
                   "--no-report", "--quiet"])
        assert rc == 0
        assert "cadquery" not in sys.modules and "matplotlib" not in sys.modules, "heavy import"
        assert "distributed" not in sys.modules, "dask without --scheduler"
        from mehpp_cad.report.sweep_report import write_sweep_report
        write_sweep_report({str(tmp_path / 'o')!r})
        assert "cadquery" not in sys.modules and "trimesh" not in sys.modules, "the report needs no CAD"
    """)
    subprocess.run([sys.executable, "-c", code], check=True, env={**os.environ, "PYTHONPATH": str(ROOT)})


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_writes_the_csv_of_the_committed_rows(tmp_path, spec_path, sig):
    out = tmp_path / "o"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "mehpp_cad", "sweep", str(spec_path), "--out",
                             str(out), "--workers", "2", "--hifi", "--no-report", "--quiet"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    db = out / "results.sqlite"
    deadline = time.monotonic() + 120
    while rows_committed(db) < 16 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "--resume" in err
    names, *rows = table(out)
    assert 16 <= len(rows) < 144
    with open(out / "results.csv", newline="") as fh:
        data = list(csv.reader(fh))
    assert len(data) - 1 == len(rows) and tuple(data[0]) == names


def test_best_build_writes_parts_of_the_best_design(tmp_path, spec_path, capsys):
    out = tmp_path / "o"
    assert main(["sweep", str(spec_path), "--out", str(out), "--workers", "1", "--no-report",
                 "--best", "1", "--build", "--quiet"]) == 0
    names, *rows = table(out)
    col = {n: i for i, n in enumerate(names)}
    valid = [r for r in rows if r[col["error"]] is None]
    # working pumps (the section verdict) first, then the widest margin, then the lower controller pressure
    best = max(valid, key=lambda r: (r[col["sequence.peristaltic"]] == 1, r[col["margin"]],
                                     -(r[col["controller.p_high_kpa"]] or 0.0)))
    folder = out / "best" / best[col["hash"]][:12]
    assert (folder / "manifest.json").is_file() and (folder / "membrane.stl").is_file()
    assert f"best 1: point {best[col['idx']]}" in capsys.readouterr().out


def test_failed_best_build_exits_1(tmp_path, spec_path, capsys, monkeypatch):
    from mehpp_cad.cad import build as cad_build
    from mehpp_cad.errors import BadInput

    def refuse(design):
        raise BadInput("magnets.inner.size_mm", "x", "does not fit (a stand-in for a failed check)")

    monkeypatch.setattr(cad_build, "build", refuse)
    out = tmp_path / "o"
    assert main(["sweep", str(spec_path), "--out", str(out), "--workers", "1", "--no-report",
                 "--best", "1", "--build", "--quiet"]) == 1
    captured = capsys.readouterr()
    assert "build of point" in captured.out and "1 of 1 --best builds failed" in captured.err
    assert (out / "results.csv").is_file()   # the sweep itself is kept


def test_build_needs_best(tmp_path, spec_path, capsys):
    assert main(["sweep", str(spec_path), "--out", str(tmp_path / "o"), "--build"]) == 2
    assert "--build" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_failing_design_is_isolated_by_halving_not_one_by_one():
    from mehpp_cad.errors import BadInput
    from mehpp_cad.sweep.runner import _screen_isolating

    calls = []

    def fake_rows(designs, hifi=False):
        calls.append(len(designs))
        if any(d in (13, 40) for d in designs):
            raise BadInput("section.model", "frame", "cannot screen it")
        return [{"d": d} for d in designs]

    out = _screen_isolating(fake_rows, list(range(64)), False)
    assert [o if isinstance(o, str) else o["d"] for o in out] == [
        "section.model = 'frame': cannot screen it" if d in (13, 40) else d for d in range(64)]
    assert len(calls) <= 2 * 2 * 6 + 1          # 2 bad designs, log2(64) = 6 levels
    assert _screen_isolating(fake_rows, [], False) == []


@pytest.mark.parametrize("after", ["BEGIN IMMEDIATE", "COMMIT"])
def test_an_interrupt_at_a_transaction_edge_stays_an_interrupt(tmp_path, after):
    """SIGTERM/Ctrl-C landing just after BEGIN or just after COMMIT: the interrupt, not an SQLite error
    (a ROLLBACK with no transaction active), reaches the CLI (exit 130); met once in CI."""
    from mehpp_cad.sweep.store import Store

    store = Store(tmp_path).open("h", "s", 4, ["x"])
    real = store.con

    class Interrupting:
        in_transaction = property(lambda self: real.in_transaction)

        def execute(self, sql, *args):
            out = real.execute(sql, *args)
            if sql == after:
                raise KeyboardInterrupt
            return out

        def executemany(self, sql, rows):   # the rows of a chunk go in one call
            return real.executemany(sql, rows)

    store.con = Interrupting()
    with pytest.raises(KeyboardInterrupt):
        store.write_chunk([{"idx": 0, "hash": "a", "error": None, "x": 1.0}])
    store.con = real
    assert store.count() == (1 if after == "COMMIT" else 0) and not real.in_transaction
    store.close()


def test_the_csv_streamed_from_the_workers_is_the_tables_export_byte_for_byte(tmp_path, spec_path,
                                                                               monkeypatch):
    """A fresh sweep writes results.csv from the lines its workers format (store.CsvStream); it
    must be exactly what the export from the finished table writes. The spec's chunks mix
    invalid points (shorter rows, padded) with screened ones; 2 workers finish chunks out of order."""
    from mehpp_cad.sweep.store import CsvStream, Store, open_readonly

    # the invalid points (too thin a membrane) last, chunks of 7: a chunk of both kinds and
    # chunks of invalid points only, whose rows lack the screen's columns
    spec_path.write_text(SPEC.format(base=BASE).replace("[0.9, 1.2, 1.5]", "[1.2, 1.5, 0.9]")
                         .replace("chunk = 8", "chunk = 7"))
    kept = []
    real_finish = CsvStream.finish

    def finish(self, columns, n_points):
        kept.append(real_finish(self, columns, n_points))
        return kept[-1]

    monkeypatch.setattr(CsvStream, "finish", finish)
    out = tmp_path / "out"
    assert main(["sweep", str(spec_path), "--out", str(out), "--workers", "2", "--no-report",
                 "--quiet"]) == 0
    assert kept == [out / "results.csv"]             # the streamed file was kept, not re-exported
    store = open_readonly(out)
    assert "error" in store.columns and store.count() == 144
    assert (out / "results.csv").read_text(encoding="utf-8") == store.csv_text()
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == []   # no temporary file

    # a column order the stream did not see (here: the table's columns changed under it) drops
    # the streamed file; the export writes the CSV
    monkeypatch.setattr(CsvStream, "finish", lambda self, columns, n: real_finish(self, columns + ["x"], n))
    out2 = tmp_path / "out2"
    exported = []
    real_export = Store.export_csv
    monkeypatch.setattr(Store, "export_csv", lambda self: exported.append(1) or real_export(self))
    assert main(["sweep", str(spec_path), "--out", str(out2), "--workers", "1", "--no-report",
                 "--quiet"]) == 0
    assert exported == [1]
    assert (out2 / "results.csv").read_text(encoding="utf-8") == (out / "results.csv").read_text(encoding="utf-8")
    assert sorted(p.name for p in out2.iterdir() if p.name.startswith(".")) == []


def test_csv_lines_are_the_csv_modules_for_every_kind_of_cell():
    """The workers' CSV lines (store._csv_lines, texts made once per distinct cell) against the
    csv module's rows on tricky cells: signed zeros, NaN (NULL in the table), inf, repeats, strings
    that need quoting, empty strings, ints, short rows padded with NULLs."""
    import io
    import math

    from mehpp_cad.sweep.store import _csv_lines

    cells = [0.0, -0.0, 0.0, 1.5, 1.5, 1e-300, -2.5e17, math.inf, -math.inf, 0.1 + 0.2, 3, -7, 0,
             "", " lead", 'say "fe"', "a,b", "line\nbreak", "cr\rx", "[]", "plain", "plain", None]
    rows = [tuple(cells), tuple(reversed(cells)), (1, "x"), (2, math.nan, -0.0)]
    width = len(cells)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    for r in rows:
        r = tuple(None if isinstance(v, float) and math.isnan(v) else v for v in r)
        w.writerow(r + (None,) * (width - len(r)))
    assert "".join(_csv_lines(rows, width)) == buf.getvalue()


def test_csv_lines_of_equal_width_rows_column_by_column():
    """Rows of one width (a chunk of screened rows) go column by column: float, int, string, empty and
    mixed columns, NaN, signed zeros and strings that need quoting, against the csv module's rows."""
    import io
    import math

    from mehpp_cad.sweep.store import _csv_lines

    cols = [[0.0, -0.0, math.nan, 1e-300, math.inf, 0.1 + 0.2], [3, -7, 0, 10 ** 20, 1, 2],
            ["", " lead", 'say "fe"', "a,b", "line\nbreak", "cr\rx"], [None] * 6,
            [1.5, None, "x,y", 4, -0.0, math.nan], ["plain", "plain", "[]", '["a \\"b\\", c"]', "nan", "0"],
            [0.0, -0.0, -0.0, 2.5, 2.5, 0.0], [math.nan, 1e-7, math.nan, 1e-7, 1e-7, math.nan]]   # repeats: one repr each
    rows = [tuple(c[i] for c in cols) for i in range(6)]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    for r in rows:
        w.writerow(tuple(None if isinstance(v, float) and math.isnan(v) else v for v in r))
    assert "".join(_csv_lines(rows, len(cols))) == buf.getvalue()
