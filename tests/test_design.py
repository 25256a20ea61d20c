"""Design files: derived geometry and every validation rule (exit 2, key named)."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from mehpp_cad.cli import main
from mehpp_cad.design import design_from_dict, load_design
from mehpp_cad.design_schema import all_keys
from mehpp_cad.errors import BadInput
from mehpp_cad.materials import MATERIALS, shore_a_to_youngs_modulus

from conftest import circular_raw, DESIGNS, ROOT, load_raw, set_dotted


def test_paper_design_has_the_papers_ratios():
    g = load_design(DESIGNS / "paper.toml").geometry
    nd = g.nondimensional
    assert nd["z_in"] == pytest.approx(0.25, abs=1e-12)
    assert nd["z_out"] == pytest.approx(1.25, abs=1e-12)
    assert nd["z1"] == pytest.approx(1.5, abs=1e-12)


def test_baseline_geometry_follows_from_thicknesses():
    d = load_design(DESIGNS / "baseline.toml")
    g = d.geometry
    t, h, depth = 1.2e-3, 0.5e-3, 0.5e-3  # membrane, magnet, pocket (flush)
    assert g.z_in == pytest.approx(t - (depth - h / 2), abs=1e-15)
    assert g.z_out == pytest.approx(4e-3 + 1.5e-3, abs=1e-15)
    # stop surface = z0 + (depth - h/2) + stop_gap; z1 = stop + skin + h_o/2
    assert g.z1 == pytest.approx(4e-3 + 0.25e-3 + 1.5e-3 + 0.5e-3 + 0.25e-3, abs=1e-15)
    assert g.z_in < g.z0 < g.z_out < g.z1
    assert d.inner.polarization == pytest.approx(1.455)


def test_content_hash_ignores_name_but_not_geometry():
    raw = load_raw()
    a = design_from_dict(raw)
    b = design_from_dict(set_dotted(raw, "name", "renamed"))
    c = design_from_dict(set_dotted(raw, "channel.z0_mm", 4.1))
    assert a.content_hash == b.content_hash != c.content_hash


def test_gent_conversion_reference_value():
    # Gent (1958) at Shore 40A: 0.0981*(56+7.62336*40)/(0.137505*(254-101.6)) MPa
    assert shore_a_to_youngs_modulus(40) == pytest.approx(1.6898e6, rel=1e-4)
    assert MATERIALS["silicone_40a"].youngs_modulus == pytest.approx(1.6898e6, rel=1e-4)


BAD = [
    # (dotted key to change, new value, key expected in the message, words of the rule)
    ("chanel.z0_mm", 4.0, "chanel", "did you mean 'channel'"),
    ("channel.z0mm", 4.0, "channel.z0mm", "did you mean 'channel.z0_mm'"),
    ("channel.z0_mm", "four", "channel.z0_mm", "must be a number"),
    ("channel.z0_mm", -1.0, "channel.z0_mm", "must be positive"),
    ("channel.z0_mm", 0.0, "channel.z0_mm", "must be positive"),
    ("channel.z0_mm", None, "channel.z0_mm", "is required"),
    ("channel.z0_mm", 0.9, "channel.z0_mm", "lumen is open"),
    ("channel.cross_section", "square", "channel.cross_section", "must be one of"),
    ("channel.cross_section", "circular", "channel.lumen_width_mm", "must be omitted"),
    ("channel.lumen_width_mm", None, "channel.lumen_width_mm", "required for a rectangular"),
    ("channel.lumen_width_mm", 3.0, "magnets.inner.size_mm", "wider than the lumen"),
    ("channel.membrane_thickness_mm", 1.0, "channel.membrane_thickness_mm", "needs at least"),
    ("channel.material", "silicone40a", "channel.material", "did you mean 'silicone_40a'"),
    ("channel.right_length_mm", 20.0, "magnets.inner.count", "longer than channel.right_length_mm"),
    ("printer", "form5", "printer", "must be one of"),
    ("magnets.inner.size_mm", [3.0, 3.0], "magnets.inner.size_mm", "needs 3 entries"),
    ("magnets.inner.size_mm", [3.0, 3.0, 1.0, 1.0], "magnets.inner.size_mm", "must have 2 or 3"),
    ("magnets.inner.size_mm", [3.0, -3.0, 1.0], "magnets.inner.size_mm", "must be positive"),
    ("magnets.inner.size_mm", 3.0, "magnets.inner.size_mm", "must be a list"),
    ("magnets.inner.shape", "sphere", "magnets.inner.shape", "must be one of"),
    ("magnets.inner.grade", "N60", "magnets.inner.grade", "must be one of"),
    ("magnets.inner.polarization_t", 1.2, "magnets.inner.grade", "exactly one of"),
    ("magnets.inner.count", 2.5, "magnets.inner.count", "must be an integer"),
    ("magnets.inner.count", 0, "magnets.inner.count", "at least 1"),
    ("magnets.inner.pitch_mm", 3.0, "magnets.inner.pitch_mm", "pockets must not merge"),
    ("magnets.inner.pocket_depth_mm", 0.4, "magnets.inner.pocket_depth_mm", "fully in its pocket"),
    ("magnets.inner.pocket_clearance_mm", -0.1, "magnets.inner.pocket_clearance_mm", "must not be negative"),
    ("magnets.outer.count", 2, "magnets.outer.count", "must equal magnets.inner.count"),
    ("magnets.outer.pitch_mm", 9.0, "magnets.outer.pitch_mm", "must equal magnets.inner.pitch_mm"),
    ("housing.skin_thickness_mm", 0.2, "housing.skin_thickness_mm", "minimum wall"),
    ("housing.wall_thickness_mm", 0.3, "housing.wall_thickness_mm", "minimum wall"),
    ("housing.port_barb_od_mm", 2.4, "housing.port_barb_od_mm", "barb wall"),
    ("housing.fluid_bore_mm", 6.5, "housing.fluid_bore_mm", "lumen opening"),
    ("housing.stop_gap_mm", True, "housing.stop_gap_mm", "must be a number"),
    ("housing.colour", "red", "housing.colour", "unknown key"),
    ("stiffness.calibration_pressure_kpa", 1.0, "stiffness.calibration_deflection_mm", "needs both"),
    ("stiffness.k_e_kpa_per_mm", float("nan"), "stiffness.k_e_kpa_per_mm", "must be finite"),
]


@pytest.mark.parametrize("dotted,value,key,rule", BAD, ids=[b[0] + "=" + repr(b[1]) for b in BAD])
def test_bad_design_exits_2_naming_the_key(dotted, value, key, rule, write_design, capsys):
    raw = set_dotted(load_raw(), dotted, value)
    if dotted == "magnets.inner.polarization_t":
        pass  # grade stays set: both given
    path = write_design(raw)
    before = sorted(p.name for p in path.parent.iterdir())
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, "one line only"
    assert key in err and rule in err, err
    assert "Traceback" not in err
    assert sorted(p.name for p in path.parent.iterdir()) == before  # nothing written


def test_neither_grade_nor_polarization(write_design, capsys):
    raw = set_dotted(load_raw(), "magnets.inner.grade", None)
    assert main(["check", str(write_design(raw))]) == 2
    assert "magnets.inner.grade" in capsys.readouterr().err


def test_k_e_and_calibration_are_exclusive():
    raw = set_dotted(load_raw(), "stiffness.k_e_kpa_per_mm", 1.0)
    raw = set_dotted(raw, "stiffness.calibration_pressure_kpa", 1.0)
    raw = set_dotted(raw, "stiffness.calibration_deflection_mm", 0.1)
    with pytest.raises(BadInput, match="stiffness.k_e_kpa_per_mm"):
        design_from_dict(raw)


def test_invalid_toml_and_missing_file(tmp_path, capsys):
    bad = tmp_path / "broken.toml"
    bad.write_text("[channel\nz0_mm = 4")
    assert main(["check", str(bad)]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    assert main(["check", str(tmp_path / "absent.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_circular_lumen_width_is_derived():
    raw = circular_raw()
    g = design_from_dict(raw).geometry
    assert g.lumen_width == pytest.approx(2 * g.lumen_half_opening)


def test_every_shipped_design_is_valid():
    for path in sorted(DESIGNS.glob("*.toml")):
        load_design(path)


def test_designs_readme_documents_every_key_with_its_default():
    text = (DESIGNS / "README.md").read_text()
    text = text.split("<!-- keys:start -->")[1].split("<!-- keys:end -->")[0]
    documented = set(re.findall(r"^\| `([a-z0-9_.]+)` \|", text, flags=re.M))
    assert documented == set(all_keys())


def test_designs_readme_states_each_shipped_designs_grade_and_sizes_as_its_file_does():
    """The shipped-designs table's magnet grade, magnet size, membrane thickness and lumen width
    are the files' (was: 'small N42 cuboids' for the baseline's N52)."""
    text = (DESIGNS / "README.md").read_text()
    rows = dict(re.findall(r"^\| `([a-z_]+\.toml)` \| (.*) \|$", text, flags=re.M))
    assert set(rows) == {p.name for p in DESIGNS.glob("*.toml")}
    for name, what in rows.items():
        raw = load_raw(name.removesuffix(".toml"))
        mags = raw["magnets"]
        grades = {m["grade"] for m in mags.values()}
        assert set(re.findall(r"\bN\d\d\b", what)) == grades, name
        sizes = {" x ".join(f"{v:g}" for v in m["size_mm"]) + " mm" for m in mags.values()}
        assert set(re.findall(r"\d+(?:\.\d+)?(?: x \d+(?:\.\d+)?)+ mm", what)) == sizes, name
        ch = raw["channel"]
        for value, label in re.findall(r"(\d+(?:\.\d+)?) mm (Silicone|rectangular)", what):
            key = "membrane_thickness_mm" if label == "Silicone" else "lumen_width_mm"
            assert float(value) == ch[key], (name, key)


def test_check_json_and_no_heavy_imports():
    code = (
        "import sys, json, io, contextlib\n"
        "from mehpp_cad.cli import main\n"
        "buf = io.StringIO()\n"
        "with contextlib.redirect_stdout(buf):\n"
        f"    rc = main(['check', r'{DESIGNS / 'paper.toml'}', '--json'])\n"
        "out = json.loads(buf.getvalue())\n"
        "heavy = [m for m in ('cadquery', 'OCP', 'magpylib', 'trimesh', 'matplotlib') if m in sys.modules]\n"
        "print(rc, round(out['z0_units']['z1'], 12), heavy)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert res.stdout.strip() == "0 1.5 []"


def test_parts_are_shared_only_between_tables_of_equal_content():
    """design._built: equal tables give the same (frozen) part; a table with a zero is built each
    time (0.0 and -0.0 are equal keys but two parts), so is one holding a list (a calibration)."""
    from mehpp_cad import design as dm

    h = {"stop_gap_mm": 1.5, "skin_thickness_mm": 0.5, "wall_thickness_mm": 2.0, "side_clearance_mm": 1.0,
         "port_bore_mm": 2.0, "port_barb_od_mm": 4.4, "fluid_bore_mm": 3.0, "fluid_barb_od_mm": 5.0,
         "barb_length_mm": 8.0, "bond_gap_mm": 0.1, "material": "clear_v4"}
    a, b = dm._built("housing", dict(h), dm._build_housing), dm._built("housing", dict(h), dm._build_housing)
    assert a is b and a == dm._build_housing(h)
    assert dm._built("housing", {**h, "stop_gap_mm": 2.0}, dm._build_housing).stop_gap == 2.0e-3
    plus, minus = ({**h, "side_clearance_mm": v} for v in (0.0, -0.0))
    p, m = dm._built("housing", plus, dm._build_housing), dm._built("housing", minus, dm._build_housing)
    assert str(p.side_clearance) == "0.0" and str(m.side_clearance) == "-0.0"
    cal = {"youngs_modulus_mpa": None, "k_e_kpa_per_mm": None, "calibration_pressure_kpa": [1.0, 2.0],
           "calibration_deflection_mm": [0.1, 0.2], "wall_loss_factor": None, "decay_peaks_mm": None}
    assert dm._built("stiffness", cal, dm._build_stiffness) is not dm._built("stiffness", cal, dm._build_stiffness)
