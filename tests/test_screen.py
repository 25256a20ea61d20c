"""The design screen: fitted coefficients, scaling laws, hi-fi agreement, verdicts, CLI."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from mehpp_cad import model
from mehpp_cad.cli import main
from mehpp_cad.design import design_from_dict, load_design
from mehpp_cad.membrane import membrane_stiffness
from mehpp_cad.screen import MagnetCurves, Z_SAMPLES, screen, screen_from_curves

from conftest import DESIGNS, ROOT, load_raw, set_dotted


def _synthetic(design, k_mi: float, k_mo: float) -> MagnetCurves:
    """Force curves that follow the paper's law exactly: F = area k / d^3."""
    g = design.geometry
    z = np.linspace(g.z_in, g.z_out, Z_SAMPLES)
    area = design.inner.pitch * g.lumen_width
    return MagnetCurves(z=z, closing=area * k_mi / (2 * z) ** 3, opening=area * k_mo / (g.z1 - z) ** 3,
                        method="synthetic", rel_error_estimate=0.0)


def _with(raw, **keys):
    for k, v in keys.items():
        raw = set_dotted(raw, k.replace("__", "."), v)
    return raw


@pytest.fixture(scope="module")
def baseline():
    return screen(load_design(DESIGNS / "baseline.toml"), hifi=True)


def test_fit_recovers_k_and_a_exactly_on_the_papers_law():
    design = load_design(DESIGNS / "paper.toml")
    k_e = membrane_stiffness(design).k_e
    z0 = design.geometry.z0
    k = 0.1 * k_e * z0**4  # a = 0.1, as in the paper's Fig. 3
    # the paper's a uses the plate k_e when the section model is the linear one
    r = screen_from_curves(design, _synthetic(design, k, k), hifi=True, section_model="linear")
    assert r.k_mi == pytest.approx(k, rel=1e-12) and r.k_mo == pytest.approx(k, rel=1e-12)
    assert r.a_mi == pytest.approx(0.1, rel=1e-12) and r.a_mo == pytest.approx(r.a_mi, rel=1e-12)
    assert r.mi.cube.max_rel_error < 1e-12 and r.mi.free.n == pytest.approx(3.0, abs=1e-9)
    # the paper's numbers: a_crit(1, 1.5) and its Fig. 3 switching pressures
    assert r.a_crit == pytest.approx(0.1339754486, rel=1e-9)
    assert r.right.p_close == pytest.approx(6.1436, abs=1e-9)
    assert r.right.p_open == pytest.approx(0.0012, abs=1e-9)
    assert r.sequence.peristaltic and r.sequence.direction == "left_to_right"


def test_hifi_agrees_with_fit_when_the_curve_is_inverse_cube():
    design = load_design(DESIGNS / "paper.toml")
    k = 0.1 * membrane_stiffness(design).k_e * design.geometry.z0**4
    r = screen_from_curves(design, _synthetic(design, k, k), hifi=True)
    h = r.hifi
    # the spline interpolates the samples, and both switching pressures are sample values
    # (p at the contacts): measured 4e-16 relative on p_close, 1e-16 absolute on p_open
    # (0.0012, the paper's); the traced hi-fi loop agrees with its vectorised numbers
    for got in (h.summary, h.loop):
        assert got.p_close == pytest.approx(r.right.p_close, rel=1e-14)
        assert got.p_open == pytest.approx(r.right.p_open, abs=1e-15)
    assert h.summary.loop_area == pytest.approx(r.right.loop_area, rel=1e-14)
    assert h.classification == r.right.classification
    assert h.differences == []


def test_hifi_reports_where_the_inverse_cube_law_misleads(baseline):
    # real magnets of the baseline: the short-range force flattens, so the fitted
    # law over-predicts the latching at the outer stop by far
    h = baseline.hifi
    assert h.p_close_kpa < 0.5 * baseline.kpa(baseline.right.p_close)
    assert any("closing pressure" in d for d in h.differences)
    assert any("not 1/d^3" in w for w in baseline.warnings)


def test_k_scales_with_polarization_squared():
    raw = load_raw()
    base = screen(design_from_dict(raw))
    j = 0.7
    doubled = screen(design_from_dict(_with(
        raw, magnets__inner__grade=None, magnets__outer__grade=None,
        magnets__inner__polarization_t=2 * j, magnets__outer__polarization_t=2 * j)))
    single = screen(design_from_dict(_with(
        raw, magnets__inner__grade=None, magnets__outer__grade=None,
        magnets__inner__polarization_t=j, magnets__outer__polarization_t=j)))
    assert doubled.k_mi == pytest.approx(4 * single.k_mi, rel=1e-9)
    assert doubled.k_mo == pytest.approx(4 * single.k_mo, rel=1e-9)
    ratio = (1.455 / j) ** 2  # baseline is N52
    assert base.k_mi == pytest.approx(ratio * single.k_mi, rel=1e-9)
    # outer magnets alone: k_mo ~ J_i J_o, k_mi untouched
    outer = screen(design_from_dict(_with(raw, magnets__outer__grade=None,
                                          magnets__outer__polarization_t=1.455 / 2)))
    assert outer.k_mo == pytest.approx(base.k_mo / 2, rel=1e-9)
    assert outer.k_mi == pytest.approx(base.k_mi, rel=1e-12)


def test_scaling_every_length_keeps_a_and_the_pressures():
    """Lengths x s at fixed J and E: F ~ s^2, area ~ s^2, k ~ s^3, k_e ~ 1/s, so a is invariant."""
    raw = load_raw()
    s = 2.0
    scaled = raw
    for key, value in (
        ("channel.lumen_width_mm", raw["channel"]["lumen_width_mm"]),
        ("channel.z0_mm", raw["channel"]["z0_mm"]),
        ("channel.membrane_thickness_mm", raw["channel"]["membrane_thickness_mm"]),
        ("channel.left_length_mm", raw["channel"]["left_length_mm"]),
        ("channel.right_length_mm", raw["channel"]["right_length_mm"]),
        ("channel.flange_length_mm", raw["channel"]["flange_length_mm"]),
        ("magnets.inner.pitch_mm", raw["magnets"]["inner"]["pitch_mm"]),
        ("housing.stop_gap_mm", raw["housing"]["stop_gap_mm"]),
        ("housing.skin_thickness_mm", raw["housing"]["skin_thickness_mm"]),
    ):
        scaled = set_dotted(scaled, key, s * value)
    for role in ("inner", "outer"):
        scaled = set_dotted(scaled, f"magnets.{role}.size_mm",
                            [s * v for v in raw["magnets"][role]["size_mm"]])
        scaled = set_dotted(scaled, f"magnets.{role}.pocket_clearance_mm", 0.2)
    a, b = screen(design_from_dict(raw)), screen(design_from_dict(scaled))
    assert b.k_mi == pytest.approx(s**3 * a.k_mi, rel=1e-9)
    assert b.stiffness.k_e == pytest.approx(a.stiffness.k_e / s, rel=1e-12)
    assert b.a_mi == pytest.approx(a.a_mi, rel=1e-9) and b.a_mo == pytest.approx(a.a_mo, rel=1e-9)
    assert b.kpa(b.right.p_close) == pytest.approx(a.kpa(a.right.p_close), rel=1e-9)


def test_real_identical_magnets_give_different_a_mi_and_a_mo(baseline):
    # identical inner and outer magnets, but the pairs work over different ranges
    # (inner 2z = 1.9..11 mm, inner-outer z1 - z = 1.0..5.55 mm): the ratio is far from 1
    assert baseline.design.inner.dimensions == baseline.design.outer.dimensions
    assert baseline.a_mo / baseline.a_mi == pytest.approx(0.384, abs=0.01)


def test_a_follows_from_k_and_the_membrane():
    x = screen(load_design(DESIGNS / "baseline.toml"), section_model="linear").to_dict()
    z0 = x["z0_mm"] * 1e-3
    k_e = x["k_e_kpa_per_mm"] * 1e6
    assert x["a_mi"] == pytest.approx(x["k_mi_pa_m3"] / (k_e * z0**4), rel=1e-12)
    assert x["a_mo"] == pytest.approx(x["k_mo_pa_m3"] / (k_e * z0**4), rel=1e-12)
    assert x["a_crit"] == pytest.approx(model.a_crit(x["a_mo"] / x["a_mi"], x["z1"]), rel=1e-12)
    assert x["margin"] == pytest.approx(x["a_crit"] / x["a_mi"], rel=1e-12)
    # the magnet-free left section is a linear spring: it closes and opens at k_e z0 (1 - z_in)
    p_left = k_e * z0 * (1 - x["z_in"]) / 1e3
    assert x["left"]["p_close_kpa"] == pytest.approx(p_left, rel=1e-9)
    assert x["left"]["p_open_kpa"] == pytest.approx(p_left, rel=1e-9)


def test_shipped_designs_verdicts(baseline):
    # regression pins of the default (frame) section model's verdicts (README's shipped table)
    assert baseline.passes and baseline.margin == pytest.approx(1.41, abs=0.02)
    assert baseline.section.sequence.peristaltic and baseline.section.sequence.direction == "left_to_right"
    assert baseline.sequence.peristaltic and baseline.hifi.left_sequence.peristaltic
    strong = screen(load_design(DESIGNS / "too_strong.toml"))
    assert not strong.passes and strong.margin < 0.75  # a_mi above a_crit
    assert strong.right.classification == "latching" and strong.section.right.classification == "latching"
    assert bool(model.is_monotonic(strong.a_mi, strong.a_mo, strong.design.geometry.nondimensional["z1"]))
    # with the plate k_e (the linear section model) the paper design sits at the paper's a = 0.1
    paper = screen(load_design(DESIGNS / "paper.toml"), section_model="linear")
    assert paper.a_mi == pytest.approx(0.1, abs=0.005)
    assert paper.design.geometry.nondimensional == pytest.approx({"z_in": 0.25, "z_out": 1.25, "z1": 1.5})


def test_screen_is_finite_for_circular_and_single_magnet():
    raw = set_dotted(load_raw(), "magnets.inner.count", 1)
    circ = set_dotted(set_dotted(raw, "channel.cross_section", "circular"), "channel.lumen_width_mm", None)
    for role in ("inner", "outer"):
        circ = set_dotted(circ, f"magnets.{role}.size_mm", [4.0, 4.0, 0.5])
    for r in (screen(design_from_dict(raw), hifi=True), screen(design_from_dict(circ), hifi=True)):
        x = r.to_dict()
        json.dumps(x, allow_nan=False)  # raises on NaN or inf
        for key in ("k_e_kpa_per_mm", "k_mi_pa_m3", "k_mo_pa_m3", "a_mi", "a_mo", "a_crit", "margin"):
            assert np.isfinite(x[key]) and x[key] > 0, key
    assert r.stiffness.source == "ring"


JSON_KEYS = {"design", "content_hash", "z0_mm", "z_in", "z_out", "z1", "k_e_kpa_per_mm", "k_e_source",
             "k_e_note", "area_mm2", "k_mi_pa_m3", "k_mo_pa_m3", "a_mi", "a_mo", "ratio", "a_crit",
             "margin", "passes", "classification", "zero_pressure_state", "pressure_scale_kpa", "right",
             "left", "sequence", "controller", "fit", "force_method", "force_rel_error_estimate",
             "warnings", "section", "paper"}


def test_cli_json_keys_and_no_cadquery(tmp_path):
    plot = tmp_path / "screen.png"
    code = ("import sys, io, contextlib, json\n"
            "from mehpp_cad.cli import main\n"
            "buf = io.StringIO()\n"
            "with contextlib.redirect_stdout(buf):\n"
            f"    rc = main(['screen', r'{DESIGNS / 'baseline.toml'}', '--json', '--hifi', '--plot', r'{plot}'])\n"
            "print(json.dumps({'rc': rc, 'out': json.loads(buf.getvalue()),\n"
            "                  'cq': 'cadquery' in sys.modules or 'OCP' in sys.modules}))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    got = json.loads(res.stdout.strip().splitlines()[-1])
    assert got["rc"] == 0 and not got["cq"]
    assert set(got["out"]) == JSON_KEYS | {"hifi"}
    assert got["out"]["passes"] is True
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("key,value,named", [
    ("channel.lumen_width_mm", 5.0, "magnets.inner.size_mm"),   # magnets wider than the lumen
    ("magnets.inner.pitch_mm", 5.0, "magnets.inner.pitch_mm"),  # pitch smaller than the magnet
])
def test_bad_designs_exit_2_from_screen(key, value, named, write_design, capsys):
    path = write_design(set_dotted(load_raw(), key, value))
    assert main(["screen", str(path), "--plot", str(path.parent / "p.png")]) == 2
    err = capsys.readouterr().err
    assert named in err and err.count("\n") == 1
    assert not (path.parent / "p.png").exists()


def test_bad_cli_arguments(capsys):
    assert main(["screen", str(DESIGNS / "baseline.toml"), "--method", "fast"]) == 2
    assert "method" in capsys.readouterr().err
    assert main(["screen", str(DESIGNS / "baseline.toml"), "--plot", "x.jpg"]) == 2
    assert "--plot" in capsys.readouterr().err


@pytest.mark.parametrize("free_n,cube_error,warns", [
    (3.30, 0.05, True),    # exponent 0.30 off 3 (the rule: more than 0.25)
    (2.70, 0.05, True),
    (3.20, 0.05, False),
    (3.10, 0.12, True),    # the 1/d^3 fit misses by 12 % (the rule: more than 10 %)
    (3.10, 0.08, False),
])
def test_the_fit_warning_fires_where_the_law_is_not_inverse_cube(free_n, cube_error, warns):
    """`screen_warnings`' documented rule on fits built by hand: |n - 3| > 0.25 or a 1/d^3 fit
    error above 10 % says the paper's law misleads."""
    from mehpp_cad.fit import PowerLawFit
    from mehpp_cad.membrane import MembraneStiffness
    from mehpp_cad.screen import ForceFit, screen_warnings

    z = np.linspace(1e-3, 3e-3, 4)

    def force_fit(n, err):
        law = PowerLawFit(k=1e-6, n=3.0, max_rel_error=err, r_squared=0.99, d_min=2e-3, d_max=6e-3)
        free = PowerLawFit(k=1e-6, n=n, max_rel_error=0.01, r_squared=0.999, d_min=2e-3, d_max=6e-3)
        return ForceFit(z=z, distance=2 * z, force=np.ones(4), pressure=np.ones(4), cube=law, free=free,
                        method="analytic", rel_error_estimate=1e-12)

    stiff = MembraneStiffness(k_e=1e6, source="plate_strip", youngs_modulus=1e6, span=1e-2,
                              deflection_ratio=0.1, note="")
    good = force_fit(3.0, 0.01)
    got = screen_warnings(force_fit(free_n, cube_error), good, stiff)
    assert bool(got) == warns and (not got or "inner pair (k_mi)" in got[0])
    assert bool(screen_warnings(good, force_fit(free_n, cube_error), stiff)) == warns
