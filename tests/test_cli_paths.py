"""CLI paths no other test file covers: `bench --quick` and `--readme`, `--tolerance-mm`,
`screen --method surface:8`, `report --design --hifi`, the sweep's file-system refusals
and exit code 1 for an internal error."""

from __future__ import annotations

import errno
import json
import os

import pytest

from mehpp_cad.cli import main

from conftest import DESIGNS, ROOT, SMALL_DESIGN, dump_toml, load_raw, set_dotted

BASELINE = DESIGNS / "baseline.toml"


# ------------------------------------------------------------------ mehpp bench

def test_bench_quick_writes_its_tables_and_rewrites_only_its_readme_block(tmp_path, capsys):
    """The forces suite (the cheapest one that measures anything: ~20 s quick) into --out, and
    into a copy of README.md between its markers only."""
    readme = tmp_path / "README.md"
    original = (ROOT / "README.md").read_text()
    readme.write_text(original)
    out = tmp_path / "bench"
    assert main(["bench", "--quick", "--suite", "forces", "--out", str(out), "--readme", str(readme)]) == 0
    assert f"wrote {out / 'bench.md'}" in capsys.readouterr().out
    md = (out / "bench.md").read_text()
    assert md.startswith("### forces") and "| cuboid | analytic |" in md
    data = json.loads((out / "bench.json").read_text())
    assert set(data) == {"forces"}
    rows = data["forces"]["rows"]
    # the closed form agrees with the independent converged quadrature (measured 1.7e-11)
    closed = [r for r in rows if r["method"] == "analytic" and r["setting"] == "closed form"]
    assert len(closed) == 2 and all(r["max_rel_error"] < 1e-9 for r in closed)
    assert (out / "forces.png").read_bytes()[:4] == b"\x89PNG"
    text = readme.read_text()
    start, end = "<!-- bench:forces:start -->", "<!-- bench:forces:end -->"
    i, j = text.index(start), text.index(end)
    oi, oj = original.index(start), original.index(end)
    assert text[:i] == original[:oi] and text[j:] == original[oj:]   # nothing outside the block
    block = text[i + len(start):j]
    assert "`mehpp bench --suite forces --quick`" in block and "| cuboid | surface | N = 2 / 4" in block


def test_bench_readme_without_the_markers_is_exit_2_before_measuring(tmp_path, monkeypatch, capsys):
    import mehpp_cad.bench.forces as forces

    monkeypatch.setattr(forces, "run", lambda quick: pytest.fail("measured before checking --readme"))
    readme = tmp_path / "README.md"
    readme.write_text("# no markers\n")
    out = tmp_path / "bench"
    assert main(["bench", "--quick", "--suite", "forces", "--out", str(out), "--readme", str(readme)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--readme" in err and "bench:forces:start" in err
    assert readme.read_text() == "# no markers\n" and not out.exists()
    assert main(["bench", "--suite", "forces", "--readme", str(tmp_path / "none.md")]) == 2
    assert "cannot be read" in capsys.readouterr().err


# ------------------------------------------------------------------ --tolerance-mm

def _triangles(out) -> int:
    return json.loads((out / "manifest.json").read_text())["files"]["cap_inlet.stl"]["triangle_count"]


def test_a_coarser_tolerance_gives_fewer_triangles(tmp_path):
    """The chord tolerance binds only where it is tighter than the angular one (0.1 rad): on
    the cap's ~2 mm barb radii that is below r (1 - cos 0.05) = 2.5 um, so 0.001 mm against
    the default 0.01 mm (at 0.01 and 0.2 mm the counts are equal: the angle governs)."""
    fine, coarse = tmp_path / "fine", tmp_path / "coarse"
    for out, tol in ((fine, "0.001"), (coarse, "0.2")):
        assert main(["build", str(BASELINE), "--out", str(out), "--parts", "cap_inlet", "--formats", "stl",
                     "--tolerance-mm", tol]) == 0
    assert json.loads((coarse / "manifest.json").read_text())["tolerance_mm"] == 0.2
    assert _triangles(coarse) < _triangles(fine)


@pytest.mark.parametrize("command", ["build", "run"])
@pytest.mark.parametrize("value", ["0", "-0.1", "nan", "inf", "x"])
def test_a_bad_tolerance_is_exit_2_and_writes_nothing(command, value, tmp_path, capsys):
    out = tmp_path / "o"
    with pytest.raises(SystemExit) as exc:
        main([command, str(BASELINE), "--out", str(out), "--tolerance-mm", value])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.count("\n") == 1 and "--tolerance-mm" in err
    assert not out.exists()


# ------------------------------------------------------------------ screen --method surface:8

def _screen_json(capsys, *extra) -> dict:
    capsys.readouterr()
    assert main(["screen", str(BASELINE), "--json", "--section", "linear", *extra]) == 0
    return json.loads(capsys.readouterr().out)


def test_screen_surface_8_matches_the_closed_form_within_its_stated_error(capsys):
    exact = _screen_json(capsys, "--method", "analytic")
    quad = _screen_json(capsys, "--method", "surface:8")
    assert exact["force_method"] == "analytic" and quad["force_method"].startswith("surface:8")
    est = quad["force_rel_error_estimate"]
    # the stated error is the worst point's N-vs-N/2 estimate (0.23, near contact): a loose
    # bound; measured on the baseline: k_mi/a_mi 1.7e-5, k_mo/a_mo 6.1e-5, a_crit 4.3e-5,
    # right p_close 1.3e-3 relative, so the test holds 8x those as well as the stated bound
    assert 0 < est < 1
    for key, measured in (("k_mi_pa_m3", 1.7e-5), ("k_mo_pa_m3", 6.1e-5), ("a_mi", 1.7e-5),
                          ("a_mo", 6.1e-5), ("a_crit", 4.3e-5)):
        assert quad[key] == pytest.approx(exact[key], rel=min(est, 8 * measured)), key
        assert quad[key] != exact[key], key            # it really ran the quadrature
    for side in ("p_close_kpa", "p_open_kpa"):
        assert quad["right"][side] == pytest.approx(exact["right"][side], rel=1e-2), side
    assert quad["passes"] == exact["passes"]


# ------------------------------------------------------------------ report --design --hifi

def test_report_design_hifi_writes_the_report_with_the_hifi_loop(tmp_path, capsys):
    out = tmp_path / "rep"
    base = tmp_path / "b.toml"
    base.write_text(dump_toml(set_dotted(load_raw(), "section.model", "linear")))
    assert main(["report", str(out), "--design", str(base), "--hifi"]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"report.html", "report.md", "screen.json"} <= names
    screen = json.loads((out / "screen.json").read_text())
    assert "hifi" in screen and screen["hifi"]["p_close_kpa"] is not None
    assert "hi-fi" in (out / "report.md").read_text().lower()
    # without --hifi the report has no hi-fi loop
    assert main(["report", str(out), "--design", str(base)]) == 0
    assert "hifi" not in json.loads((out / "screen.json").read_text())
    # a bad design writes nothing and says so in one line
    capsys.readouterr()
    assert main(["report", str(tmp_path / "r2"), "--design", str(tmp_path / "missing.toml")]) == 2
    assert capsys.readouterr().err.count("\n") == 1 and not (tmp_path / "r2").exists()


# ------------------------------------------------------------------ the sweep's file-system refusals

@pytest.fixture
def small_spec(tmp_path):
    raw = dict(SMALL_DESIGN, section={"model": "linear"})
    (tmp_path / "base.toml").write_text(dump_toml(raw))
    spec = tmp_path / "s.toml"
    spec.write_text('base = "base.toml"\n[vary]\n"channel.z0_mm" = [3.8, 4.0]\n')
    return spec


def _no_screening(monkeypatch):
    import mehpp_cad.screen as screen

    monkeypatch.setattr(screen, "screen_batch", lambda *a, **k: pytest.fail("screened before the checks"))


def test_sweep_into_an_unwritable_folder_is_exit_2_one_line_nothing_written(small_spec, tmp_path,
                                                                            monkeypatch, capsys):
    import mehpp_cad.paths as paths

    _no_screening(monkeypatch)
    monkeypatch.setattr(paths.os, "access", lambda p, mode: False)
    out = tmp_path / "out"
    assert main(["sweep", str(small_spec), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out" in err and "is not writable" in err
    assert not out.exists()


def test_sweep_onto_a_full_disk_is_exit_2_one_line_nothing_written(small_spec, tmp_path, monkeypatch, capsys):
    import shutil
    from collections import namedtuple

    _no_screening(monkeypatch)
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**9, 10**9 - 10, 10))
    out = tmp_path / "out"
    assert main(["sweep", str(small_spec), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "MB free" in err and str(out) in err
    assert not out.exists()


def test_sweep_whose_disk_fills_midway_is_exit_2_with_path_and_reason(small_spec, tmp_path, monkeypatch,
                                                                      capsys):
    from mehpp_cad.sweep.store import Store

    def full(self, rows):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(tmp_path / "out" / "results.sqlite"))

    monkeypatch.setattr(Store, "write_chunk", full)
    out = tmp_path / "out"
    assert main(["sweep", str(small_spec), "--out", str(out), "--quiet", "--workers", "1", "--no-report"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "results.sqlite: No space left on device" in err
    assert "Traceback" not in err
    assert not (out / "results.csv").exists()


# ------------------------------------------------------------------ exit 1: a genuine bug

def test_a_bug_is_exit_1_with_one_internal_error_line(monkeypatch, capsys):
    import mehpp_cad.screen as screen

    def bug(*a, **k):
        return 1 / 0

    monkeypatch.setattr(screen, "screen_batch", bug)
    assert main(["screen", str(BASELINE), "--section", "linear"]) == 1
    err = capsys.readouterr().err
    assert err == "mehpp screen: internal error: ZeroDivisionError: division by zero\n"


def test_an_os_error_that_is_not_the_users_is_exit_1_not_2(monkeypatch, capsys):
    """EIO (a failing device) is not a user's file-system situation: it must not read as bad input."""
    import mehpp_cad.screen as screen

    def eio(*a, **k):
        raise OSError(errno.EIO, os.strerror(errno.EIO))

    monkeypatch.setattr(screen, "screen_batch", eio)
    assert main(["screen", str(BASELINE), "--section", "linear"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error: OSError" in err


# ------------------------------------------------------------------ output files checked before the work

#: every command with --plot, with the arguments it needs
PLOT_COMMANDS = {"screen": [str(BASELINE)], "section": [str(BASELINE)], "simulate": [str(BASELINE)],
                 "yield": [str(BASELINE)], "hysteresis": []}


def _no_work(monkeypatch):
    """Any design load (every command but hysteresis) or the hysteresis model fails the test."""
    import mehpp_cad.cli.hysteresis as hysteresis
    import mehpp_cad.design as design

    def fail(*a, **k):
        pytest.fail("the work started before --plot was checked")

    monkeypatch.setattr(design, "load_design", fail)
    monkeypatch.setattr(hysteresis, "compute", fail)


def _bad_plots(tmp_path):
    afile = tmp_path / "afile"
    afile.write_text("mine\n")
    (tmp_path / "adir.png").mkdir()
    bad = [(str(afile / "x.png"), f"{afile} is a file, not a folder"),
           (str(afile / "sub" / "x.png"), f"{afile} is a file, not a folder"),
           (str(tmp_path / "adir.png"), "is a folder")]
    if os.path.isdir("/proc/self"):   # Linux: root passes os.access there, the write itself fails
        bad.append(("/proc/x.png", "/proc does not take new files"))
    return bad


@pytest.mark.parametrize("command", sorted(PLOT_COMMANDS))
def test_a_plot_path_that_cannot_be_written_is_exit_2_before_the_work(command, tmp_path, monkeypatch,
                                                                      capsys):
    """The option, the path and the reason, in one line, before any work; nothing written
    (was: the work, then `afile: File exists` or a hidden temporary file's name)."""
    _no_work(monkeypatch)
    for plot, reason in _bad_plots(tmp_path):
        before = sorted(p.name for p in tmp_path.iterdir())
        assert main([command, *PLOT_COMMANDS[command], "--plot", plot]) == 2, plot
        out, err = capsys.readouterr()
        assert out == "" and err.count("\n") == 1, err
        assert err.startswith(f"mehpp {command}: error: --plot = {plot!r}: ") and reason in err, err
        assert ".tmp" not in err and "probe" not in err
        assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_the_commands_with_plot_are_all_checked():
    """Every sub-command with a --plot option is in PLOT_COMMANDS (a new one must be checked too)."""
    from mehpp_cad.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    with_plot = {name for name, p in sub.choices.items()
                 if any("--plot" in a.option_strings for a in p._actions)}
    assert with_plot == set(PLOT_COMMANDS)


def test_preflight_file_leaves_nothing_and_accepts_a_new_folder(tmp_path):
    from mehpp_cad.paths import preflight_file

    assert preflight_file(tmp_path / "new" / "deeper" / "x.png", "--plot") == tmp_path / "new" / "deeper" / "x.png"
    assert list(tmp_path.iterdir()) == []   # neither the folders nor the probe file


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux /proc")
def test_a_failed_atomic_write_names_the_file_not_its_hidden_temporary():
    from mehpp_cad.atomic import atomic_write_bytes

    with pytest.raises(OSError) as exc:
        atomic_write_bytes("/proc/x.png", b"png")
    assert exc.value.filename == "/proc/x.png"


def test_bench_out_and_readme_are_checked_before_measuring(tmp_path, monkeypatch, capsys):
    import mehpp_cad.bench.forces as forces

    monkeypatch.setattr(forces, "run", lambda quick: pytest.fail("measured before checking --out"))
    afile = tmp_path / "afile"
    afile.write_text("mine\n")
    assert main(["bench", "--quick", "--suite", "forces", "--out", str(afile / "bench")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--out = '{afile / 'bench'}'" in err and "is a file, not a folder" in err
    if os.path.isdir("/proc/self"):
        readme = "/proc/self/status"   # readable, but no new file can be made beside it
        assert main(["bench", "--quick", "--suite", "forces", "--out", str(tmp_path / "b"),
                     "--readme", readme]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"--readme = '{readme}': /proc/self " in err
    assert not (tmp_path / "b").exists()


def test_optimize_out_is_checked_before_the_search(tmp_path, monkeypatch, capsys):
    import mehpp_cad.robust.optimize as opt

    monkeypatch.setattr(opt, "optimize", lambda *a, **k: pytest.fail("searched before checking --out"))
    afile = tmp_path / "afile"
    afile.write_text("mine\n")
    spec = DESIGNS / "optimize" / "separation.toml"
    assert main(["optimize", str(spec), "--out", str(afile / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--out" in err and "is a file, not a folder" in err


# ------------------------------------------------------------------ sweep --out: the user's folder

def test_sweep_into_a_folder_of_the_users_files_is_exit_2_and_writes_nothing(small_spec, tmp_path,
                                                                             monkeypatch, capsys):
    """As run/build --out refuse a folder that holds no mehpp export (was: accepted, and the
    database, CSV and report written beside the user's files)."""
    _no_screening(monkeypatch)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("mine\n")
    for extra in ([], ["--resume"]):
        assert main(["sweep", str(small_spec), "--out", str(mine), "--quiet", *extra]) == 2
        out, err = capsys.readouterr()
        assert out == "" and err.count("\n") == 1
        assert f"--out = '{mine}': is a folder that does not hold an mehpp sweep output (results.sqlite)" in err
        assert sorted(p.name for p in mine.iterdir()) == ["thesis.tex"]


def test_sweep_into_an_empty_folder_and_resume_into_its_own_output_still_work(small_spec, tmp_path, capsys):
    out = tmp_path / "empty"
    out.mkdir()
    assert main(["sweep", str(small_spec), "--out", str(out), "--quiet", "--workers", "1", "--no-report"]) == 0
    assert (out / "results.sqlite").is_file() and (out / "results.csv").is_file()
    assert main(["sweep", str(small_spec), "--out", str(out), "--quiet", "--workers", "1", "--no-report",
                 "--resume"]) == 0
    capsys.readouterr()



#: quick settings of each --plot command for a real run
_QUICK = {"screen": ["--section", "linear"], "section": ["--section", "linear"],
          "simulate": ["--tier", "lumped", "--section", "linear"],
          "yield": ["--samples", "8", "--replicates", "2", "--section", "linear", "--workers", "1"],
          "hysteresis": []}


@pytest.mark.parametrize("command", sorted(PLOT_COMMANDS))
def test_every_plot_command_says_wrote_path_last(command, tmp_path, capsys):
    """As `mehpp section` does (was: simulate and yield said nothing, hysteresis 'figure written to')."""
    png = tmp_path / "p.png"
    assert main([command, *PLOT_COMMANDS[command], *_QUICK[command], "--plot", str(png)]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == f"wrote {png}"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
