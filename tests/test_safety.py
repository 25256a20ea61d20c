"""Issue 13, part 1: the tool cannot be tricked into writing the wrong place.

Safe names, output folders proven under their root, an export written as one
unit (staging folder swapped in), a build folder holding exactly what its
manifest lists, and every interrupt exiting 130 with 'interrupted'.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from mehpp_cad.cli import main
from mehpp_cad.design import design_from_dict
from mehpp_cad.errors import BadInput
from mehpp_cad.paths import check_name, folder_under

from conftest import DESIGNS, ROOT, SMALL_DESIGN, dump_toml, load_raw, set_dotted

BAD_NAMES = ["../../evil", "/tmp/absolute", "", " ", ".", "..", "a/b", "a\\b", "a:b", "a*b", "a?b",
             "a|b", 'a"b', "a<b", "tab\there", "nl\nx", "nul\x00x", "trailing.", "trailing ",
             " leading", "CON", "nul.txt", "x" * 81, "bidi\u202eevil"]


@pytest.mark.parametrize("name", BAD_NAMES)
def test_unsafe_design_names_are_refused(name):
    with pytest.raises(BadInput, match="^name = "):
        design_from_dict({**SMALL_DESIGN, "name": name})


@pytest.mark.parametrize("name", ["泵设计", "Pumpe-Größe 2", "s 设计", "baseline.v2", "a_b-c"])
def test_unicode_names_are_fine(name):
    assert design_from_dict({**SMALL_DESIGN, "name": name}).name == name


@pytest.mark.parametrize("name", ["../../evil", "/tmp/absolute-evil", "", "a:b", "tab\there"])
def test_run_with_an_unsafe_name_writes_nothing_anywhere(name, tmp_path, monkeypatch, capsys):
    work = tmp_path / "work" / "deep"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    design = work / "d.toml"
    design.write_text(dump_toml({**load_raw(), "name": name}))
    before = sorted(p for p in tmp_path.rglob("*"))
    assert main(["run", str(design), "--no-build"]) == 2
    assert capsys.readouterr().err.startswith("mehpp run: error: name = ")
    assert sorted(p for p in tmp_path.rglob("*")) == before
    assert not Path("/tmp/absolute-evil").exists()


def test_sweep_names_accept_unicode(tmp_path):
    from mehpp_cad.sweep.spec import load_spec

    base = tmp_path / "base.toml"
    base.write_text(dump_toml(SMALL_DESIGN))
    spec = tmp_path / "s 设计.toml"
    spec.write_text('base = "base.toml"\n[vary]\n"channel.z0_mm" = [4.0, 4.2]\n')
    assert load_spec(spec).name == "s 设计"
    spec.write_text('name = "../x"\nbase = "base.toml"\n[vary]\n"channel.z0_mm" = [4.0]\n')
    with pytest.raises(BadInput, match="^name = '../x'"):
        load_spec(spec)


def test_folder_under_refuses_a_symlink_out_of_the_root(tmp_path):
    root = tmp_path / "exports"
    root.mkdir()
    (root / "evil").symlink_to(tmp_path)
    with pytest.raises(BadInput, match="symbolic link"):
        folder_under(root, "evil")
    assert folder_under(root, "good") == root.resolve() / "good"
    with pytest.raises(BadInput):
        check_name("name", 3)


# ------------------------------------------------------------------ one unit

def _digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def test_an_interrupted_run_leaves_the_old_export_intact_and_no_debris(tmp_path, monkeypatch,
                                                                        capsys):
    out = tmp_path / "exports" / "baseline"
    assert main(["run", str(DESIGNS / "paper.toml"), "--out", str(out), "--no-build"]) == 0
    old = _digest(out)
    capsys.readouterr()

    import mehpp_cad.report.design_report as dr

    real = dr.write_design_report

    def interrupted(out_dir, *a, **k):
        paths = real(out_dir, *a, **k)     # every file written into the staging folder ...
        signal.raise_signal(signal.SIGINT)  # ... then Ctrl-C before the swap
        return paths

    monkeypatch.setattr(dr, "write_design_report", interrupted)
    assert main(["run", str(DESIGNS / "baseline.toml"), "--out", str(out), "--no-build"]) == 130
    assert capsys.readouterr().err.strip().endswith("interrupted")
    assert _digest(out) == old
    assert sorted(p.name for p in out.parent.iterdir()) == ["baseline"]


def test_a_rerun_replaces_the_export_whole(tmp_path, capsys):
    out = tmp_path / "x"
    assert main(["run", str(DESIGNS / "paper.toml"), "--out", str(out), "--no-build"]) == 0
    (out / "stale.md").write_text("from an older version")
    assert main(["run", str(DESIGNS / "baseline.toml"), "--out", str(out), "--no-build"]) == 0
    assert not (out / "stale.md").exists()
    assert json.loads((out / "screen.json").read_text())["design"] == "baseline"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x"]
    text = capsys.readouterr().out
    assert "screening baseline" in text and "wrote 7 files" in text and "report.html" in text   # with the flow PNGs


def test_after_any_build_the_folder_holds_exactly_what_its_manifest_lists(tmp_path, capsys):
    from mehpp_cad.cad.build import listed_files

    out = tmp_path / "b"
    assert main(["run", str(DESIGNS / "baseline.toml"), "--out", str(out)]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert {p.name for p in out.iterdir()} == listed_files(manifest)
    assert {"report.html", "screen.json"} <= set(manifest["extra_files"])
    for name, entry in manifest["extra_files"].items():
        assert hashlib.sha256((out / name).read_bytes()).hexdigest() == entry["sha256"]
    # a partial rebuild replaces the folder: nothing of the earlier build is left unlisted
    assert main(["build", str(DESIGNS / "baseline.toml"), "--out", str(out), "--parts", "membrane",
                 "--formats", "stl"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert {p.name for p in out.iterdir()} == listed_files(manifest) == {"membrane.stl",
                                                                          "manifest.json"}
    # a design report into a build folder keeps the build and lists itself
    assert main(["report", str(out), "--design", str(DESIGNS / "baseline.toml")]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert {p.name for p in out.iterdir()} == listed_files(manifest)
    assert "membrane.stl" in manifest["files"] and "report.html" in manifest["extra_files"]


def test_out_that_is_not_an_export_is_refused_not_deleted(tmp_path, capsys):
    mine = tmp_path / "documents"
    mine.mkdir()
    (mine / "thesis.tex").write_text("precious")
    assert main(["run", str(DESIGNS / "paper.toml"), "--out", str(mine), "--no-build"]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "does not hold an mehpp export" in err
    assert [p.name for p in mine.iterdir()] == ["thesis.tex"]


def test_out_that_is_the_current_folder_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for out in (".", str(tmp_path.parent)):
        assert main(["run", str(DESIGNS / "paper.toml"), "--out", out, "--no-build"]) == 2
        assert "is the current folder or contains it" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ interrupts

def test_ctrl_c_turned_into_an_import_error_is_still_an_interrupt(tmp_path, monkeypatch, capsys):
    """OCP reports 'ImportError: initialization failed' when Ctrl-C lands in its import."""
    import mehpp_cad.cli.build as cli_build

    def import_interrupted(*a, **k):
        try:
            signal.raise_signal(signal.SIGINT)
        except KeyboardInterrupt:
            raise ImportError("initialization failed") from None

    monkeypatch.setattr(cli_build, "checked_build", import_interrupted)
    out = tmp_path / "o"
    assert main(["run", str(DESIGNS / "paper.toml"), "--out", str(out)]) == 130
    err = capsys.readouterr().err
    assert err.strip() == "mehpp run: interrupted"
    assert not out.exists()


def _python(code: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          cwd=ROOT)


def test_ctrl_c_after_the_command_finished_exits_130_with_a_word():
    code = ("import atexit, os, signal, sys, time\n"
            "atexit.register(lambda: (os.kill(os.getpid(), signal.SIGINT), time.sleep(5)))\n"
            f"sys.argv = ['mehpp', 'check', {str(DESIGNS / 'baseline.toml')!r}]\n"
            "from mehpp_cad.cli import entry\nentry()\n")
    res = _python(code)
    assert res.returncode == 130, res
    assert "design baseline: valid" in res.stdout
    assert res.stderr.strip().endswith("interrupted")
    assert "Traceback" not in res.stderr


def test_sigterm_during_the_work_is_an_interrupt():
    code = ("import os, signal, sys\n"
            "import mehpp_cad.screen as s\n"
            "def slow(*a, **k):\n    os.kill(os.getpid(), signal.SIGTERM)\n"
            "s.screen = slow\n"
            f"sys.argv = ['mehpp', 'screen', {str(DESIGNS / 'paper.toml')!r}]\n"
            "from mehpp_cad.cli import entry\nentry()\n")
    res = _python(code)
    assert res.returncode == 130 and res.stderr.strip() == "mehpp screen: interrupted", res


def test_ctrl_c_in_a_finaliser_is_an_interrupt_without_a_traceback(monkeypatch, capsys):
    """Seen by hand: Ctrl-C just after 'wrote 19 files' landed in WeakValueDictionary's
    remove callback; Python printed 'Exception ignored in ... Traceback ... KeyboardInterrupt'
    above 'mehpp run: interrupted'."""
    import mehpp_cad.design as design_mod

    class Finalised:
        def __del__(self):
            signal.raise_signal(signal.SIGINT)   # the handler raises inside __del__

    real = design_mod.load_design

    def load(path):
        Finalised()   # collected at once: its __del__ runs, the interrupt is "ignored"
        return real(path)

    monkeypatch.setattr(design_mod, "load_design", load)
    assert main(["check", str(DESIGNS / "baseline.toml")]) == 130
    captured = capsys.readouterr()
    assert captured.err == "mehpp check: interrupted\n"


def test_ctrl_c_inside_a_held_block_is_raised_at_its_end(monkeypatch, capsys):
    import mehpp_cad.cli.check as check_cmd
    from mehpp_cad.cli import interrupts_held

    reached = []

    def run(args):
        with interrupts_held():
            signal.raise_signal(signal.SIGINT)
            reached.append("after the signal")   # the block is not cut short
        reached.append("after the block")        # pragma: no cover - not reached
        return 0

    monkeypatch.setattr(check_cmd, "run", run)
    assert main(["check", str(DESIGNS / "baseline.toml")]) == 130
    assert reached == ["after the signal"]
    assert capsys.readouterr().err == "mehpp check: interrupted\n"
    with interrupts_held():   # outside a command it holds nothing back
        pass


def test_ctrl_c_during_the_cad_import_waits_for_it_and_exits_130(tmp_path):
    """Found by hand: Ctrl-C at 8 s into `mehpp run`, inside VTK's import (cadquery imports
    it), was a segfault (exit 139, no message). An import hook sends the SIGINT as the import
    of vtkmodules begins; the import must complete, then the command exits 130."""
    code = ("import os, signal, sys\n"
            "class Hook:\n"
            "    def find_spec(self, name, path=None, target=None):\n"
            "        if name == 'vtkmodules':\n"
            "            sys.meta_path.remove(self)\n"
            "            os.kill(os.getpid(), signal.SIGINT)\n"
            "        return None\n"
            "sys.meta_path.insert(0, Hook())\n"
            "from mehpp_cad.cli import main\n"
            f"rc = main(['build', {str(DESIGNS / 'paper.toml')!r}, '--out', {str(tmp_path / 'o')!r},"
            " '--parts', 'membrane', '--formats', 'stl'])\n"
            "print('RESULT', rc, 'cadquery' in sys.modules, 'vtkmodules.vtkCommonCore' in sys.modules)\n")
    res = _python(code)
    assert res.stdout.splitlines()[-1] == "RESULT 130 True True", res
    assert res.stderr == "mehpp build: interrupted\n", res
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_during_python_s_teardown_does_not_kill_the_process_by_the_signal():
    """Issue 13: 'a Ctrl-C just after "wrote 18 files" exits -2 with no message'. Python resets
    the handlers to the default before tearing the modules down; an object whose finaliser
    runs in that teardown sends the SIGINT. At HEAD the process died by the signal
    (returncode -2); the command's work is done and its exit code stands."""
    code = ("import os, signal, sys, time\n"
            "class LastToGo:\n"
            "    def __del__(self):\n"
            "        os.kill(os.getpid(), signal.SIGINT)\n"
            "        time.sleep(2)\n"
            "import mehpp_cad\n"
            "mehpp_cad._last_to_go = LastToGo()   # collected in the modules' teardown\n"
            f"sys.argv = ['mehpp', 'check', {str(DESIGNS / 'baseline.toml')!r}]\n"
            "from mehpp_cad.cli import entry\nentry()\n")
    res = _python(code)
    assert res.returncode == 0, res
    assert "design baseline: valid" in res.stdout and res.stderr == "", res


def test_an_interrupted_sweep_says_where_its_points_are_and_interrupted_once(tmp_path,
                                                                             monkeypatch, capsys):
    """Seen by hand on a 1e7-point sweep with --yes: stderr said 'interrupted' twice."""
    import mehpp_cad.sweep.runner as runner

    base = tmp_path / "base.toml"
    base.write_text(dump_toml(SMALL_DESIGN))
    spec = tmp_path / "s.toml"
    spec.write_text('base = "base.toml"\n[vary]\n"channel.z0_mm" = [4.0, 4.2]\n')

    def interrupted(*a, **k):
        signal.raise_signal(signal.SIGINT)

    monkeypatch.setattr(runner, "run_chunk", interrupted)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]) == 130
    err = capsys.readouterr().err
    assert err == (f"mehpp sweep: 0 of 2 points are in {out / 'results.sqlite'}; continue with "
                   "--resume\nmehpp sweep: interrupted\n"), err
