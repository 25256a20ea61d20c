"""Sweep specs: syntax, expansion order, and validation errors (exit 2 naming the key, nothing written)."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from mehpp_cad.cli import main
from mehpp_cad.errors import BadInput
from mehpp_cad.sweep.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
BASE = (ROOT / "designs" / "baseline.toml").as_posix()


def write_spec(tmp_path: Path, body: str, name: str = "s") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(f'base = "{BASE}"\n' + textwrap.dedent(body))
    return path


def test_grid_order_ranges_wildcard_and_index(tmp_path):
    spec = load_spec(write_spec(tmp_path, """
        [vary]
        "channel.membrane_thickness_mm" = [1.2, 1.5]
        "stiffness.youngs_modulus_mpa" = {linspace = [1.0, 2.0, 3]}
        "magnets.*.grade" = ["N42", "N52"]
        "magnets.inner.size_mm[2]" = {logspace = [0.4, 0.8, 2]}
    """))
    assert spec.n_points == 2 * 3 * 2 * 2
    assert spec.keys[0] == "channel.membrane_thickness_mm"
    # the last key varies fastest
    assert spec.values(0)["magnets.inner.size_mm[2]"] == pytest.approx(0.4)
    assert spec.values(1)["magnets.inner.size_mm[2]"] == pytest.approx(0.8)
    assert spec.values(2)["magnets.*.grade"] == "N52"
    assert [spec.values(i)["stiffness.youngs_modulus_mpa"] for i in (0, 4, 8)] == [1.0, 1.5, 2.0]
    raw = spec.point_raw(3)
    assert raw["magnets"]["inner"]["grade"] == raw["magnets"]["outer"]["grade"] == "N52"
    assert raw["magnets"]["inner"]["size_mm"] == [6.0, 6.0, 0.8]
    assert raw["magnets"]["outer"]["size_mm"] == [6.0, 6.0, 0.5]   # untouched
    assert raw["name"] == "s-3"


def test_samples_times_grid_and_dotted_toml_keys(tmp_path):
    spec = load_spec(write_spec(tmp_path, """
        [vary]
        channel.membrane_thickness_mm = [1.2, 1.5]
        [sample]
        method = "lhs"
        n = 5
        seed = 3
        log = ["housing.stop_gap_mm"]
        bounds = { "housing.stop_gap_mm" = [0.5, 3.0], "channel.z0_mm" = [3.0, 5.0] }
    """))
    assert spec.n_points == 10
    gaps = [spec.values(i)["housing.stop_gap_mm"] for i in range(5)]
    assert gaps == [spec.values(5 + i)["housing.stop_gap_mm"] for i in range(5)]
    assert all(0.5 <= g <= 3.0 for g in gaps)
    # lhs: one sample per stratum of each axis
    z0 = np.array([spec.values(i)["channel.z0_mm"] for i in range(5)])
    assert sorted(np.floor((z0 - 3.0) / 0.4).astype(int).tolist()) == [0, 1, 2, 3, 4]
    assert spec.spec_hash == load_spec(tmp_path / "s.toml").spec_hash


@pytest.mark.parametrize("body, key, words", [
    ('[vary]\n"channel.z0_mm" = [3.0]\n[repot]\ntop = 2\n', "repot", "did you mean 'report'"),
    ('[vary]\n"channel.z0_mmm" = [3.0]\n', "vary.channel.z0_mmm", "did you mean 'channel.z0_mm'"),
    ('[vary]\n"magnets.*.colour" = ["red"]\n', "vary.magnets.*.colour", "unknown design key"),
    ('[vary]\n"channel.z0_mm" = {linspace = [3.0, 4.0]}\n', "vary.channel.z0_mm.linspace", "[a, b, n]"),
    ('[vary]\n"channel.z0_mm" = {logspace = [0.0, 4.0, 3]}\n', "vary.channel.z0_mm.logspace", "positive"),
    ('[vary]\n"channel.z0_mm" = {linspase = [1, 2, 3]}\n', "vary.channel.z0_mm.linspase", "did you mean"),
    ('[vary]\n"channel.z0_mm" = ["thick"]\n', "vary.channel.z0_mm", "must be a number"),
    ('[vary]\n"channel.z0_mm" = [-1.0]\n', "vary.channel.z0_mm", "positive"),
    ('[vary]\n"magnets.inner.grade" = ["N99"]\n', "vary.magnets.inner.grade", "must be one of"),
    ('[vary]\n"channel.z0_mm[1]" = [3.0]\n', "vary.channel.z0_mm[1]", "not a list"),
    ('[vary]\n"magnets.inner.size_mm[5]" = [3.0]\n', "vary.magnets.inner.size_mm[5]", "index"),
    ('[vary]\n"magnets.*.grade" = ["N42"]\n"magnets.inner.grade" = ["N52"]\n',
     "vary.magnets.inner.grade", "same design key"),
    ('[vary]\n"channel.z0_mm" = []\n', "vary.channel.z0_mm", "at least one"),
    ('[sample]\nn = 4\nbounds = { "channel.z0_mm" = [5.0, 3.0] }\n', "sample.bounds.channel.z0_mm",
     "low < high"),
    ('[sample]\nmethod = "sobl"\nn = 4\nbounds = { "channel.z0_mm" = [3.0, 5.0] }\n', "sample.method",
     "did you mean 'sobol'"),
    ('[sample]\nn = 4\nbounds = { "magnets.*.grade" = [1, 2] }\n', "sample.bounds.magnets.*.grade",
     "number key"),
    ('[vary]\n"channel.z0_mm" = [3.0]\n[report]\nmap = ["channel.z0_mm", "housing.stop_gap_mm"]\n',
     "report.map", "not a varied key"),
    ('[run]\nchunk = 0\n[vary]\n"channel.z0_mm" = [3.0]\n', "run.chunk", "at least 1"),
    ("", "vary", "nothing to sweep"),
])
def test_bad_specs_exit_2_naming_the_key(tmp_path, capsys, body, key, words):
    assert_spec_refused(write_spec(tmp_path, body), tmp_path, capsys, key, words)


@pytest.mark.parametrize("body, line", [
    ('[vary]\n"channel.membrane_thicknes_mm" = [1.2, 1.6]\n',
     "vary.channel.membrane_thicknes_mm = [1.2, 1.6]: unknown design key; did you mean "
     "'channel.membrane_thickness_mm'?"),
    ('[vary]\n"channel.z0_mm[1]" = [3.0]\n', "vary.channel.z0_mm[1] = [3.0]: [1] indexes a list"),
    ('[sample]\nn = 4\nbounds = { "channel.z0_mmm" = [3.0, 5.0] }\n',
     "sample.bounds.channel.z0_mmm = [3.0, 5.0]: unknown design key"),
])
def test_a_bad_key_shows_the_value_given(tmp_path, capsys, body, line):
    """Was: `vary.channel.membrane_thicknes_mm = None: unknown design key; ...`."""
    err = assert_spec_refused(write_spec(tmp_path, body), tmp_path, capsys, line.split(" = ")[0], line)
    assert "= None" not in err


def assert_spec_refused(path: Path, tmp_path: Path, capsys, key: str, words: str) -> str:
    """load_spec refuses the spec naming key, and `mehpp sweep` exits 2 with one stderr line
    holding key and words, writing nothing; returns that line."""
    with pytest.raises(BadInput) as exc:
        load_spec(path)
    assert exc.value.key == key
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and key in err and words in err
    assert not out.exists()
    return err


def test_missing_base_and_bad_toml(tmp_path, capsys):
    p = tmp_path / "nobase.toml"
    p.write_text('base = "nope.toml"\n[vary]\n"channel.z0_mm" = [3.0]\n')
    assert main(["sweep", str(p), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "base" in capsys.readouterr().err
    p.write_text("[vary\n")
    assert main(["sweep", str(p), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "not valid TOML" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_example_specs_load():
    for path in sorted((ROOT / "designs" / "sweeps").glob("*.toml")):
        spec = load_spec(path)
        assert spec.n_points >= 1
    assert load_spec(ROOT / "designs" / "sweeps" / "example.toml").n_points <= 500


def test_the_cost_estimate_follows_the_section_model():
    """The frame's measured ~0.06 s per point and worker, the linear model's 1/600 s
    (README, Sweeps): 1,000,000 points on 2 workers are hours with the default, minutes linear."""
    from mehpp_cad.sweep.spec import sweep_cost

    frame, linear = sweep_cost(1_000_000, 2), sweep_cost(1_000_000, 2, "linear")
    assert 3 * 3600 < frame.seconds < 24 * 3600
    assert 10 * 60 < linear.seconds < 60 * 60
    assert frame.bytes == linear.bytes


def _design_or_error(build):
    try:
        return build(), None
    except BadInput as exc:
        return None, str(exc)


@pytest.mark.parametrize("body", [
    # grid: a wildcard, an indexed element, a full list, a string choice, a number range
    """
    [vary]
    "channel.membrane_thickness_mm" = [0.6, 1.2, 1.5]
    "magnets.*.grade" = ["N42", "N52"]
    "magnets.inner.size_mm[2]" = {logspace = [0.4, 0.8, 2]}
    "magnets.outer.size_mm" = [[6.0, 6.0, 0.5], [5.0, 5.0, 1.0]]
    "channel.z0_mm" = [0.9, 3.0, 4.5]
    """,
    # samples times a grid (log-uniform, values between the checked bounds)
    """
    [vary]
    "section.model" = ["linear", "frame"]
    [sample]
    n = 40
    seed = 2
    log = ["housing.stop_gap_mm"]
    bounds = { "housing.stop_gap_mm" = [0.3, 3.0], "channel.z0_mm" = [0.5, 6.0] }
    """,
])
def test_point_design_is_the_design_of_point_raw(tmp_path, body):
    """The sweep's cheap derivation (the base's normalized dict with the point's values put in
    place, the hash from a template) against the full path (the point's file-shaped dict through
    design_from_dict): equal designs, equal content hashes, the same BadInput where a point breaks
    a rule between keys (here z0 below z_in, a membrane too thin for its pockets)."""
    from mehpp_cad.design import design_from_dict

    spec = load_spec(write_spec(tmp_path, body))
    errors = 0
    for i in range(spec.n_points):
        want, want_err = _design_or_error(lambda: design_from_dict(spec.point_raw(i)))
        got, got_err = _design_or_error(lambda: spec.point_design(i))
        assert got_err == want_err
        if want is None:
            errors += 1
            continue
        assert got == want and got.source == want.source and got.name == f"s-{i}"
        assert got.content_hash == want.content_hash
        got.__dict__.pop("content_hash")            # the template's hash against the full text's
        assert got.content_hash == want.content_hash
    assert 0 < errors < spec.n_points               # both paths met


def test_point_design_takes_the_base_parts_only_where_their_tables_are_unchanged(tmp_path):
    """A base without the inner pitch (its default: right length / count): varying the right length
    changes the magnets' pitch, so they are rebuilt; the tables no key touches (housing aside from its
    stop gap, stiffness, section) are the base's objects. Equal to the full path in every point."""
    from mehpp_cad.design import design_from_dict

    text = Path(BASE).read_text().replace("pitch_mm = 8.0\n", "")
    assert "pitch_mm" not in text
    (tmp_path / "base.toml").write_text(text)
    path = tmp_path / "s.toml"
    path.write_text('base = "base.toml"\n' + textwrap.dedent("""
        [vary]
        "channel.right_length_mm" = [24.0, 30.0, 45.0]
        "housing.stop_gap_mm" = [1.0, 1.5]
        """))
    spec = load_spec(path)
    like = spec._derivation[-1]
    for i in range(spec.n_points):
        got, want = spec.point_design(i), design_from_dict(spec.point_raw(i))
        assert got == want and got.content_hash == want.content_hash
        assert got.inner.pitch == got.channel.right_length / 3
        assert (got.inner is like.inner) == (got.channel.right_length == like.channel.right_length)
        assert got.stiffness is like.stiffness and got.section is like.section
        assert (got.housing is like.housing) == (got.housing.stop_gap == like.housing.stop_gap)
