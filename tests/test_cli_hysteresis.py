"""`mehpp hysteresis`: JSON keys and values, bad arguments, the PNG, no heavy imports."""

from __future__ import annotations

import json
import struct
import subprocess
import sys

import pytest

from mehpp_cad.cli import main

KEYS = {"a_mi", "a_mo", "z1", "z_in", "z_out", "a_crit", "margin", "passes", "classification",
        "extrema", "p_close", "p_open", "loop_area", "path", "sequence"}


def run_json(capsys, *args):
    rc = main(["hysteresis", *args, "--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    return json.loads(out)


def test_json_paper_case(capsys):
    res = run_json(capsys, "--a", "0.1")
    assert KEYS <= set(res)
    assert res["a_mi"] == res["a_mo"] == 0.1
    assert res["a_crit"] == pytest.approx(0.1339754486408497, rel=1e-12)
    assert res["margin"] == pytest.approx(1.339754486408497, rel=1e-12)
    assert res["passes"] is True
    assert res["classification"] == "latching"
    assert res["p_close"] == pytest.approx(6.1436, abs=1e-10)
    assert res["p_open"] == pytest.approx(0.0012, abs=1e-10)
    assert res["loop_area"] == pytest.approx(6.1424, abs=1e-10)
    assert [e["kind"] for e in res["extrema"]] == ["max", "min"]
    assert all(set(e) >= {"z", "p", "kind"} for e in res["extrema"])
    assert [p["point"] for p in res["path"] if p["point"]] == ["1", "2", "3", "4", "5"]
    assert all(set(p) >= {"point", "z", "p"} for p in res["path"])
    seq = res["sequence"]
    assert seq["peristaltic"] is True and seq["direction"] == "left_to_right"
    assert seq["p_high"] == pytest.approx(6.75784, abs=1e-9)
    assert seq["p_low"] == pytest.approx(-0.61304, abs=1e-9)


def test_json_separate_coefficients_and_zero(capsys):
    res = run_json(capsys, "--a", "0.3", "--a-mi", "0.05", "--a-mo", "0.1", "--z1", "1.6")
    assert res["a_mi"] == 0.05 and res["a_mo"] == 0.1 and res["z1"] == 1.6
    assert res["passes"] is (0.05 < res["a_crit"])
    res = run_json(capsys, "--a", "0")
    assert res["classification"] == "no_hysteresis"
    assert res["margin"] is None and res["a_crit"] is None and res["passes"] is False
    assert res["p_close"] == pytest.approx(0.75, abs=1e-12) == res["p_open"]
    res = run_json(capsys, "--a", "0.1", "--p-max", "1", "--p-min", "-1")
    assert res["p_close"] is None and res["classification"] == "does_not_close"


def test_table_output(capsys):
    assert main(["hysteresis", "--a", "0.1"]) == 0
    out = capsys.readouterr().out
    assert "a_crit = 0.133975" in out and "latching" in out and "p_close = 6.1436" in out
    assert "left_to_right" in out


@pytest.mark.parametrize("args, option", [
    (["--z-in", "1.3"], "--z-in"),
    (["--z-in", "0"], "--z-in"),
    (["--z-out", "1.6"], "--z-out"),
    (["--p-max", "-1"], "--p-max"),
    (["--p-min", "2"], "--p-min"),
    (["--plot", "out.jpg"], "--plot"),
])
def test_bad_values_exit_2_naming_the_option(capsys, tmp_path, args, option):
    png = tmp_path / "never.png"
    extra = [] if "--plot" in args else ["--plot", str(png)]
    rc = main(["hysteresis", *args, *extra])
    out, err = capsys.readouterr()
    assert rc == 2
    assert out == ""
    assert err.count("\n") == 1 and option in err
    assert not png.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args, option", [(["--a", "-0.1"], "--a"), (["--a-mi", "x"], "--a-mi"),
                                          (["--z1", "nan"], "--z1")])
def test_bad_types_exit_2_naming_the_option(capsys, args, option):
    with pytest.raises(SystemExit) as exc:
        main(["hysteresis", *args])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and option in err


def test_help_explains(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["hysteresis", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for word in ("p*(z) = 1 - z", "z_in", "a_crit", "p_close", "peristaltic", "--plot"):
        assert word in out


def test_plot_writes_a_valid_png(capsys, tmp_path):
    png = tmp_path / "sub" / "loop.png"
    assert main(["hysteresis", "--a", "0.1", "--plot", str(png), "--json"]) == 0
    capsys.readouterr()
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert data[12:16] == b"IHDR"
    width, height = struct.unpack(">II", data[16:24])
    assert width > 600 and height > 300
    assert data[-8:-4] == b"IEND"
    assert [p.name for p in png.parent.iterdir()] == ["loop.png"]   # no temporary left behind


def test_no_cad_imports_in_process():
    code = (
        "import sys, io, contextlib\n"
        "import mehpp_cad.cli.hysteresis\n"
        "from mehpp_cad.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    rc = main(['hysteresis', '--a', '0.1', '--json'])\n"
        "heavy = [m for m in ('cadquery', 'magpylib', 'trimesh', 'matplotlib') if m in sys.modules]\n"
        "print(rc, ','.join(heavy) or '-')\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.split() == ["0", "-"], res.stdout + res.stderr
