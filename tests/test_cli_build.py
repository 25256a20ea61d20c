"""`mehpp build`: files, manifest, reproducibility, refusals that write nothing."""

from __future__ import annotations

import hashlib
import io
import json
import subprocess
import sys

import pytest
import trimesh

from mehpp_cad import __version__
from mehpp_cad.cli import main

from conftest import DESIGNS, SMALL_DESIGN

BASELINE = DESIGNS / "baseline.toml"
PARTS = ("membrane", "housing_body", "cap_inlet", "cap_outlet")


@pytest.fixture(scope="module")
def two_builds(tmp_path_factory):
    """The baseline built twice by the CLI, into two folders."""
    outs = []
    for i in range(2):
        out = tmp_path_factory.mktemp(f"build{i}") / "out"
        assert main(["build", str(BASELINE), "--out", str(out)]) == 0
        outs.append(out)
    return outs


def test_writes_every_file(two_builds):
    names = {p.name for p in two_builds[0].iterdir()}
    want = {f"{p}.{ext}" for p in PARTS for ext in ("stl", "step", "svg")}
    assert names == want | {"assembly.step", "manifest.json"}
    assert not [n for n in names if n.startswith(".")]  # no temporary files left


def test_rebuild_is_byte_identical(two_builds):
    a, b = two_builds
    for p in PARTS:
        assert (a / f"{p}.stl").read_bytes() == (b / f"{p}.stl").read_bytes(), p
        assert (a / f"{p}.step").read_bytes() == (b / f"{p}.step").read_bytes(), p
        assert (a / f"{p}.svg").read_bytes() == (b / f"{p}.svg").read_bytes(), p
    assert (a / "assembly.step").read_bytes() == (b / "assembly.step").read_bytes()


def test_manifest_describes_the_files(two_builds):
    out = two_builds[0]
    m = json.loads((out / "manifest.json").read_text())
    assert m["design"] == "baseline" and len(m["content_hash"]) == 64
    assert m["tool_version"] == __version__
    for name, entry in m["files"].items():
        data = (out / name).read_bytes()
        assert entry["sha256"] == hashlib.sha256(data).hexdigest()
        if name.endswith(".stl"):
            mesh = trimesh.load(io.BytesIO(data), file_type="stl")
            assert entry["triangle_count"] == len(mesh.faces)
            assert entry["volume_mm3"] == pytest.approx(mesh.volume, rel=5e-3)
            assert all(entry["checks"].values())
            assert entry["material"] == ("silicone_40a" if entry["part"] == "membrane" else "clear_v4")
            (lo, hi) = entry["bbox_mm"]
            assert mesh.bounds[0] == pytest.approx(lo, abs=0.01)
            assert mesh.bounds[1] == pytest.approx(hi, abs=0.01)
            assert entry["build_time_s"] >= 0
    assert m["model"]["passed"]
    assert b"2000-01-01T00:00:00" in (out / "membrane.step").read_bytes()


def test_stl_is_binary_in_millimetres(two_builds):
    data = (two_builds[0] / "membrane.stl").read_bytes()
    n = int.from_bytes(data[80:84], "little")
    assert len(data) == 84 + 50 * n
    from mehpp_cad.design import load_design

    d = load_design(BASELINE)
    length = (d.channel.left_length + d.channel.right_length + 2 * d.channel.flange_length) * 1e3
    mesh = trimesh.load(io.BytesIO(data), file_type="stl")
    assert mesh.extents[0] == pytest.approx(length, abs=1e-4)


def test_default_out_and_parts_subset(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    rc = main(["build", str(BASELINE), "--parts", "membrane", "--formats", "stl"])
    assert rc == 0
    out = tmp_path / "exports" / "baseline"
    assert sorted(p.name for p in out.iterdir()) == ["manifest.json", "membrane.stl"]
    assert "membrane" in capsys.readouterr().out


BASE = {**SMALL_DESIGN, "name": "t"}


def test_base_design_file_builds(tmp_path, write_design):
    path = write_design(BASE, "ok")
    out = tmp_path / "out"
    assert main(["build", str(path), "--out", str(out), "--formats", "stl"]) == 0
    assert (out / "manifest.json").exists()


def test_wall_thinner_than_minimum_is_refused_and_nothing_written(tmp_path, capsys, write_design):
    import copy

    d = copy.deepcopy(BASE)
    d["channel"]["membrane_thickness_mm"] = 1.5  # 0.5 mm under the 1 mm pockets < 0.6 mm
    path = write_design(d, "thin")
    out = tmp_path / "out"
    assert main(["build", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "channel.membrane_thickness_mm" in err
    # the message names the other half of the rule: the pocket depth the magnets set
    assert "pocket depth 1 mm leaves 0.5 mm" in err and "thinner inner magnets" in err
    assert not out.exists()


def test_bad_option_values_exit_2_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["build", str(BASELINE), "--out", str(out), "--parts", "membrane,lid"]) == 2
    assert "--parts" in capsys.readouterr().err
    assert main(["build", str(BASELINE), "--out", str(out), "--formats", "obj"]) == 2
    assert "--formats" in capsys.readouterr().err
    assert not out.exists()


def test_part_too_large_for_the_printer_fails_and_writes_nothing(tmp_path, capsys, write_design):
    import copy

    d = copy.deepcopy(BASE)
    d["printer"] = "form3"  # 145 x 145 x 185 mm
    d["channel"]["left_length_mm"] = 170.0
    path = write_design(d, "long")
    out = tmp_path / "out"
    assert main(["build", str(path), "--out", str(out), "--formats", "stl"]) == 2
    err = capsys.readouterr().err
    assert "printer = 'form3'" in err and "build volume" in err
    assert not out.exists()
    # refused before the CAD, and `check` applies the same rule
    assert main(["check", str(path)]) == 2
    assert "printer = 'form3'" in capsys.readouterr().err


def test_the_mesh_check_of_the_printer_volume_still_refuses_with_exit_2(tmp_path, capsys,
                                                                          monkeypatch):
    monkeypatch.setattr("mehpp_cad.cad.check_buildable", lambda design: None)
    import copy

    d = copy.deepcopy(BASE)
    d["printer"] = "form3"
    d["channel"]["left_length_mm"] = 170.0
    out = tmp_path / "out"
    path = tmp_path / "long.toml"
    from conftest import dump_toml

    path.write_text(dump_toml(d))
    assert main(["build", str(path), "--out", str(out), "--formats", "stl",
                 "--parts", "cap_inlet,membrane"]) == 2
    err = capsys.readouterr().err
    assert "fits_build_volume" in err and "nothing written" in err
    assert not out.exists()


def test_failed_mesh_check_exits_1_and_writes_nothing(tmp_path, capsys, monkeypatch):
    from mehpp_cad.cad import checks

    real = checks.run_checks

    def broken(mesh, spec):
        res = real(mesh, spec)
        if spec.part == "housing_body":
            res["min_wall"] = checks.CheckResult("min_wall", False, None, spec.min_wall, "forced")
        return res

    monkeypatch.setattr("mehpp_cad.cad.build.run_checks", broken)
    out = tmp_path / "out"
    assert main(["build", str(BASELINE), "--out", str(out), "--formats", "stl"]) == 1
    err = capsys.readouterr().err
    assert "housing_body" in err and "min_wall" in err
    assert not out.exists()


def test_check_does_not_import_cadquery():
    code = ("import sys; from mehpp_cad.cli import main; "
            f"rc = main(['check', {str(BASELINE)!r}]); "
            "print('RESULT', rc, 'cadquery' in sys.modules, 'OCP' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    last = [line for line in out.stdout.splitlines() if line.startswith("RESULT")][-1]
    assert last.split()[1:] == ["0", "False", "False"]
