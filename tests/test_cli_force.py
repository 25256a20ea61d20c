"""`mehpp force`: JSON keys, table, bad inputs (exit 2 naming the option)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mehpp_cad.cli import main
from mehpp_cad.magnets.analytic_cuboid import cuboid_force
from mehpp_cad.magnets.analytic_cylinder import cylinder_axial_force
from mehpp_cad.materials import GRADE_REMANENCE_T

CUBOID = ["--shape", "cuboid", "--size-mm", "5", "5", "2"]
CYLINDER = ["--shape", "cylinder", "--size-mm", "5", "2"]


def _json(capsys, argv):
    assert main(["force", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_json_keys_and_values_cuboid(capsys):
    out = _json(capsys, [*CUBOID, "--grade", "N52", "--distance-mm", "2.5", "3", "4", "6", "10"])
    assert {"distance_mm", "force_n", "method", "rel_error_estimate"} <= set(out)
    assert out["distance_mm"] == pytest.approx([2.5, 3, 4, 6, 10])
    assert out["method"] == "analytic"
    assert 0 < out["rel_error_estimate"] < 1e-3
    j = GRADE_REMANENCE_T["N52"]
    d = np.array([2.5, 3, 4, 6, 10]) * 1e-3
    exact = -cuboid_force((5e-3, 5e-3, 2e-3), (5e-3, 5e-3, 2e-3), j, j, np.c_[0 * d, 0 * d, d])[:, 2]
    np.testing.assert_allclose(out["force_n"], exact, rtol=1e-12)
    assert all(f > 0 for f in out["force_n"])  # attraction magnitude
    assert out["force_n"] == sorted(out["force_n"], reverse=True)


def test_json_cylinder_polarization_and_methods(capsys):
    d = np.array([2.0, 3.0])
    exact = -cylinder_axial_force(5e-3, 2e-3, 5e-3, 2e-3, 1.44, 1.44, d * 1e-3)
    for method, rtol in (("auto", 1e-12), ("surface:16", 1e-4), ("mesh:512", 0.05)):
        out = _json(capsys, [*CYLINDER, "--polarization-t", "1.44", "--distance-mm", "2", "3",
                             "--method", method])
        assert out["method"] == ("analytic" if method == "auto" else method)
        np.testing.assert_allclose(out["force_n"], exact, rtol=rtol)


def test_contact_allowed_and_table_output(capsys):
    assert main(["force", *CUBOID, "--grade", "n42", "--distance-mm", "2", "3"]) == 0
    text = capsys.readouterr().out
    assert "method analytic" in text and "force N" in text
    assert len([ln for ln in text.splitlines() if ln.strip().startswith(("2 ", "3 "))]) == 2


@pytest.mark.parametrize("argv,names", [
    ([*CUBOID, "--grade", "N52", "--distance-mm", "1.5", "3"], "--distance-mm"),
    ([*CYLINDER, "--grade", "N52", "--distance-mm", "1.99"], "--distance-mm"),
    (["--shape", "cuboid", "--size-mm", "5", "2", "--grade", "N52", "--distance-mm", "3"], "--size-mm"),
    (["--shape", "cylinder", "--size-mm", "5", "5", "2", "--grade", "N52", "--distance-mm", "3"],
     "--size-mm"),
    ([*CUBOID, "--grade", "N52", "--polarization-t", "1.4", "--distance-mm", "3"], "--grade"),
    ([*CUBOID, "--distance-mm", "3"], "--grade"),
    ([*CUBOID, "--grade", "N99", "--distance-mm", "3"], "--grade"),
    ([*CUBOID, "--grade", "N52", "--distance-mm", "3", "--method", "fem:3"], "--method"),
])
def test_bad_input_exit_2_names_the_option(capsys, argv, names):
    assert main(["force", *argv]) == 2
    captured = capsys.readouterr()
    assert names in captured.err
    assert captured.out == ""


def test_overlap_message_states_the_rule(capsys):
    assert main(["force", *CUBOID, "--grade", "N52", "--distance-mm", "1.5"]) == 2
    err = capsys.readouterr().err
    assert "at least the magnet thickness 2 mm" in err


def test_argparse_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["force", "--shape", "cuboid", "--size-mm", "5", "-5", "2", "--grade", "N52",
              "--distance-mm", "3"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["force", "--shape", "sphere", "--size-mm", "5", "--grade", "N52", "--distance-mm", "3"])
    assert exc.value.code == 2


def test_help_explains(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["force", "--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    for phrase in ("centre-to-centre", "LENGTH WIDTH THICKNESS", "DIAMETER HEIGHT", "surface:N",
                   "mesh:N", "attract", "examples:"):
        assert phrase in text


def test_force_does_not_import_cad_libraries():
    import subprocess
    import sys

    code = ("import sys, io, contextlib\n"
            "from mehpp_cad.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    rc = main(['force', '--shape', 'cuboid', '--size-mm', '5', '5', '2', '--grade', 'N52',\n"
            "               '--distance-mm', '3', '--json'])\n"
            "print(rc, [m for m in ('cadquery', 'OCP', 'trimesh') if m in sys.modules])\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert res.stdout.strip() == "0 []"
