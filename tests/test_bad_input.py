"""Issue 13, part 2: a user's mistake is exit 2 (one line, nothing written), never exit 1.

Physical bounds on every length, `check` applying every rule `build` does,
the command-line numbers, file-system situations detected before the work,
large sweeps refused without --yes and streamed, conflicting keys, and no
library warning on stderr.
"""

from __future__ import annotations

import errno
import json
import os
import tracemalloc
from pathlib import Path

import pytest

from mehpp_cad.cli import main
from mehpp_cad.design import design_from_dict
from mehpp_cad.design_schema import MAX_LENGTH_MM, SCHEMA
from mehpp_cad.errors import BadInput

from conftest import DESIGNS, SMALL_DESIGN, dump_toml, load_raw, set_dotted


def test_every_length_has_a_physical_upper_bound():
    for table, specs in SCHEMA.items():
        for s in specs:
            if s.kind in ("float", "floats"):
                assert s.maximum is not None, f"{table}.{s.name} has no maximum"
                if s.name.endswith("_mm") and not s.name.endswith("_per_mm"):
                    assert s.maximum <= MAX_LENGTH_MM
    assert MAX_LENGTH_MM == 353.0  # the Form 4L's longest side


@pytest.mark.parametrize("key, value", [("channel.lumen_width_mm", 1e308),
                                        ("channel.lumen_width_mm", 1e6),
                                        ("channel.right_length_mm", 1e308),
                                        ("magnets.inner.size_mm", [6.0, 6.0, 1e308]),
                                        ("stiffness.youngs_modulus_mpa", 1e308)])
def test_huge_values_are_refused_by_check_naming_the_key(key, value, write_design, capsys):
    path = write_design(set_dotted(load_raw(), key, value))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mehpp check: error: {key} = ") and "at most" in err


def test_check_applies_the_layout_rules_that_build_applies(write_design, capsys):
    # accepted by the loader, refused by the part layout: check must refuse it too
    raw = set_dotted(load_raw(), "housing.side_clearance_mm", 0.5)
    path = write_design(set_dotted(raw, "housing.bond_gap_mm", 0.6))
    assert main(["check", str(path)]) == 2
    assert "housing.bond_gap_mm" in capsys.readouterr().err


def test_conflicting_stiffness_keys_are_refused():
    raw = set_dotted(load_raw(), "stiffness.youngs_modulus_mpa", 2.0)
    with pytest.raises(BadInput, match="stiffness.youngs_modulus_mpa .*conflicts with k_e_kpa_per_mm"):
        design_from_dict(set_dotted(raw, "stiffness.k_e_kpa_per_mm", 3.0))
    raw = set_dotted(raw, "stiffness.calibration_pressure_kpa", 5.0)
    with pytest.raises(BadInput, match="conflicts with the calibration pair"):
        design_from_dict(set_dotted(raw, "stiffness.calibration_deflection_mm", 1.0))


def test_a_rigid_membrane_or_a_soft_housing_is_refused():
    with pytest.raises(BadInput, match="channel.material = 'clear_v4': .* is rigid"):
        design_from_dict(set_dotted(load_raw(), "channel.material", "clear_v4"))
    with pytest.raises(BadInput, match="housing.material = 'silicone_40a': .* elastomer"):
        design_from_dict(set_dotted(load_raw(), "housing.material", "silicone_40a"))


@pytest.mark.parametrize("argv, option", [
    (["force", "--shape", "cuboid", "--size-mm", "5", "5", "2", "--grade", "N52",
      "--distance-mm", "1e308"], "--distance-mm"),
    (["force", "--shape", "cuboid", "--size-mm", "5", "5", "1e308", "--grade", "N52",
      "--distance-mm", "3"], "--size-mm"),
    (["hysteresis", "--a", "1e308"], "--a"),
    (["hysteresis", "--a-mo", "1e300"], "--a-mo"),
    (["hysteresis", "--z-in", "1e-300", "--a", "1e4"], "--z-in"),
    (["hysteresis", "--z1", "1e308"], "--z1"),
    (["check", "."], "design"),
])
def test_command_line_numbers_out_of_range_name_the_option(argv, option, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f": error: {option} = " in err and "nan" not in err and "Traceback" not in err


def test_check_of_a_folder_says_it_is_a_folder(tmp_path, capsys):
    assert main(["check", str(tmp_path)]) == 2
    assert "is a folder, not a .toml file" in capsys.readouterr().err


def test_force_at_a_metre_is_finite(capsys):
    assert main(["force", "--shape", "cuboid", "--size-mm", "5", "5", "2", "--grade", "N52",
                 "--distance-mm", "1000", "--json"]) == 0
    f = json.loads(capsys.readouterr().out)["force_n"][0]
    # dipole limit 3 mu0 m^2 / (2 pi d^4), m = J V / mu0 (an independent closed form)
    import math

    mu0 = 4e-7 * math.pi
    m = 1.455 * 5e-3 * 5e-3 * 2e-3 / mu0
    assert f == pytest.approx(3 * mu0 * m * m / (2 * math.pi * 1.0 ** 4), rel=1e-4)


# ------------------------------------------------------------------ the file system

def _no_work(monkeypatch):
    def fail(*a, **k):
        raise AssertionError("the work started before the output was checked")

    monkeypatch.setattr("mehpp_cad.screen.screen", fail)


def test_out_naming_a_file_is_exit_2_before_the_work(tmp_path, monkeypatch, capsys):
    _no_work(monkeypatch)
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["run", str(DESIGNS / "baseline.toml"), "--out", str(f), "--no-build"]) == 2
    assert f"--out = '{f}': exists and is not a folder" in capsys.readouterr().err
    assert main(["run", str(DESIGNS / "baseline.toml"), "--out", str(f / "sub"), "--no-build"]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err
    assert f.read_text() == "x"


def _without_root_rights() -> list[str]:
    """A command prefix that runs a process without root's right to write anywhere.

    The suite runs as root in CI; util-linux's setpriv drops the capabilities
    that override file permissions (CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH), so
    the process is held to the folder's mode bits like any user.
    """
    if os.geteuid() != 0:
        return []
    import shutil

    setpriv = shutil.which("setpriv")
    if setpriv is None:
        pytest.fail("running as root needs util-linux's setpriv to test a non-writable folder")
    return [setpriv, "--bounding-set=-dac_override,-dac_read_search"]


@pytest.mark.parametrize("existing", [False, True])
def test_a_folder_that_is_not_writable_is_exit_2_before_the_work(existing, tmp_path):
    """The real thing, in a process without root's rights: the mode bits say no."""
    import subprocess
    import sys

    from conftest import ROOT

    ro = tmp_path / "ro"
    ro.mkdir()
    if existing:   # an earlier export is there, but its folder is swapped in ro/
        (ro / "x").mkdir()
    ro.chmod(0o500)
    try:
        res = subprocess.run([*_without_root_rights(), sys.executable, "-m", "mehpp_cad", "run",
                              str(DESIGNS / "paper.toml"), "--out", str(ro / "x"), "--no-build"],
                             capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
        assert res.returncode == 2, res
        assert res.stderr == (f"mehpp run: error: --out = '{ro / 'x'}': {ro} is not writable "
                              "(Permission denied)\n")
        assert res.stdout == ""   # refused before "screening ..."
        assert [p.name for p in ro.iterdir()] == (["x"] if existing else [])
    finally:
        ro.chmod(0o700)


def test_a_folder_the_user_may_not_write_is_exit_2_before_the_work(tmp_path, monkeypatch, capsys):
    """The same rule as above, where the suite runs as root (root may write anywhere)."""
    import mehpp_cad.paths as paths

    _no_work(monkeypatch)
    monkeypatch.setattr(paths.os, "access", lambda p, mode: False)
    out = tmp_path / "x"
    assert main(["run", str(DESIGNS / "baseline.toml"), "--out", str(out), "--no-build"]) == 2
    err = capsys.readouterr().err
    assert f"{tmp_path} is not writable (Permission denied)" in err
    assert not out.exists()


def test_a_full_disk_is_exit_2_before_the_work(tmp_path, monkeypatch, capsys):
    import shutil
    from collections import namedtuple

    _no_work(monkeypatch)
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**9, 10**9 - 1000, 1000))
    out = tmp_path / "o"
    assert main(["run", str(DESIGNS / "baseline.toml"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(out) in err and "MB free" in err
    assert not out.exists()


def test_a_write_failing_midway_is_exit_2_with_path_and_reason(tmp_path, monkeypatch, capsys):
    import mehpp_cad.report.html as html

    def full(path, text):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(html, "atomic_write_text", full)
    out = tmp_path / "o"
    assert main(["run", str(DESIGNS / "paper.toml"), "--out", str(out), "--no-build"]) == 2
    err = capsys.readouterr().err
    assert "report.md: No space left on device" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []   # no export, no staging debris


def test_a_permission_error_on_a_system_folder_is_exit_2(capsys):
    assert main(["run", str(DESIGNS / "paper.toml"), "--out", "/proc/mehpp-out", "--no-build"]) == 2
    assert "/proc" in capsys.readouterr().err


# ------------------------------------------------------------------ sweeps

def _big_spec(tmp_path: Path, extra: str = "") -> Path:
    base = tmp_path / "base.toml"
    base.write_text(dump_toml(SMALL_DESIGN))
    spec = tmp_path / "big.toml"
    spec.write_text('base = "base.toml"\n' + extra + "[vary]\n"
                    '"channel.z0_mm" = {linspace = [3.5, 4.5, 1000]}\n'
                    '"housing.stop_gap_mm" = {linspace = [0.5, 2.0, 1000]}\n'
                    '"stiffness.youngs_modulus_mpa" = {linspace = [1.0, 2.0, 10]}\n')
    return spec


def test_a_large_sweep_refuses_without_yes_and_prints_its_cost(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(_big_spec(tmp_path)), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--yes" in err and "10,000,000 points" in err and " h on " in err and "GB of disk" in err
    assert not out.exists()


def test_a_large_sweep_with_yes_still_checks_the_disk(tmp_path, monkeypatch, capsys):
    import shutil
    from collections import namedtuple

    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**12, 10**12 - 10**9, 10**9))
    out = tmp_path / "out"
    spec = _big_spec(tmp_path, "[run]\nyes = true\n")
    assert main(["sweep", str(spec), "--out", str(out), "--quiet"]) == 2
    assert "MB free" in capsys.readouterr().err
    assert not out.exists()


def test_the_points_of_a_ten_million_point_sweep_are_streamed(tmp_path):
    from mehpp_cad.sweep.runner import iter_chunks
    from mehpp_cad.sweep.spec import load_spec

    tracemalloc.start()
    spec = load_spec(_big_spec(tmp_path))
    chunks = iter_chunks(spec)
    first = [next(chunks) for _ in range(3)]
    spec.spec_hash
    spec.point_raw(spec.n_points - 1)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert spec.n_points == 10_000_000 and first[2][0] == 2 * spec.chunk
    assert peak < 20e6, peak  # materialising the indices alone would take ~400 MB


# ------------------------------------------------------------------ stderr stays clean

def test_a_cjk_design_name_leaks_no_warning(tmp_path, capsys):
    path = tmp_path / "d.toml"
    path.write_text(dump_toml({**load_raw("paper"), "name": "泵设计"}))
    out = tmp_path / "o"
    # pytest turns any warning into an error here (filterwarnings = error)
    assert main(["run", str(path), "--out", str(out), "--no-build"]) == 0
    assert main(["screen", str(path), "--plot", str(tmp_path / "p.png")]) == 0
    assert capsys.readouterr().err == ""
    assert (out / "report.html").read_text(encoding="utf-8").count("泵设计") >= 1
