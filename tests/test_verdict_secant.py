"""The pressure scale's secant k_s: to the lumen closure, or to a located fold of the bare wall."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DESIGNS

from mehpp_cad import verdict
from mehpp_cad.design import load_design
from mehpp_cad.errors import BadInput
from mehpp_cad.section.models import SectionModel


def _secant_with(monkeypatch, p: float, reached: bool, fold: tuple[float, float]):
    """k_s, errors and notes of the baseline's secant when the model's magnet-free path gives
    (p at z_in, reached, inward fold (z, p)); the model itself is stood in for."""
    design = load_design(DESIGNS / "baseline.toml")
    right, _ = verdict._geometries(design, SectionModel.FRAME)

    def stand_in(model, geoms, z, f=None, lumen_pressure=0.0, k_e=None):
        assert f is None and np.allclose(z, [[g.z_in] for g in geoms])
        folds = np.full((len(geoms), 2, 2), np.nan)
        folds[:, 1] = fold
        return np.full(z.shape, p if reached else 0.0), np.full(z.shape, reached), folds

    monkeypatch.setattr(verdict, "section_reach_folds", stand_in)
    errors, notes = {}, {}
    k_s = verdict._secants([SectionModel.FRAME], [right], [None], [design], errors, notes)
    return right, k_s[0], errors, notes


def test_secant_to_the_lumen_closure(monkeypatch):
    g, k_s, errors, notes = _secant_with(monkeypatch, 3.0e3, True, (np.nan, np.nan))
    assert k_s == pytest.approx(3.0e3 / (g.z0 - g.z_in), rel=1e-15) and not errors and not notes


def test_secant_to_a_located_fold_of_the_bare_wall(monkeypatch):
    """A magnet-free path that buckles before the lumen closes (too_strong at 6 elements through
    t, random15 at 4) gives the secant to its turning point, said in a note, not a refusal."""
    design = load_design(DESIGNS / "baseline.toml")
    g0, _ = verdict._geometries(design, SectionModel.FRAME)
    z_fold = 0.5 * (g0.z_in + g0.z0)
    g, k_s, errors, notes = _secant_with(monkeypatch, 0.0, False, (z_fold, 2.5e3))
    assert not errors
    assert k_s == pytest.approx(2.5e3 / (g.z0 - z_fold), rel=1e-15)
    assert len(notes[0]) == 1 and "folds at z = " in notes[0][0] and "taken to the fold" in notes[0][0]


@pytest.mark.parametrize("fold", [(np.nan, np.nan), (1.0, 2.5e3), (-1.0, 2.5e3)])
def test_a_bare_wall_path_that_stops_elsewhere_refuses_the_design(monkeypatch, fold):
    """No located fold, or one outside (z_in, z0): the model cannot give the secant."""
    _, k_s, errors, notes = _secant_with(monkeypatch, 0.0, False, fold)
    assert np.isnan(k_s) and isinstance(errors[0], BadInput) and not notes
    assert "folds before the lumen closes even without magnet forces" in errors[0].rule


@pytest.mark.parametrize("reached, fold", [(True, (np.nan, np.nan)), (False, None)])
def test_a_bare_wall_that_moves_in_only_under_suction_refuses_the_design(monkeypatch, reached, fold):
    """A negative secant (the lumen closure, or a located fold, at p < 0: a tube whose side walls
    go in first) is the design's, not a bug: BadInput that says so, no stiffness."""
    design = load_design(DESIGNS / "baseline.toml")
    g0, _ = verdict._geometries(design, SectionModel.FRAME)
    if fold is None:
        fold = (0.5 * (g0.z_in + g0.z0), -2.3e3)
    _, k_s, errors, notes = _secant_with(monkeypatch, -2.3e3, reached, fold)
    assert np.isnan(k_s) and isinstance(errors[0], BadInput)
    assert "moves inward only under suction" in errors[0].rule and "-2.3 kPa" in errors[0].rule


def test_a_tall_narrow_lumen_is_refused_with_exit_2(tmp_path, capsys):
    """Hypothesis found it (tests/test_fuzz_designs.py): a 6 mm wide lumen 11 mm tall behind 2 mm
    walls; under chamber pressure the frame's side walls go in and lift the magnet's wall (the
    bare wall's first reached height, 9 um in, needs -2.3 kPa). It was an internal error."""
    from mehpp_cad.cli import main
    from mehpp_cad.toml_files import dump_toml, read_toml

    raw = read_toml(DESIGNS / "baseline.toml", "design")
    raw["channel"].update(lumen_width_mm=6.0, z0_mm=7.0, membrane_thickness_mm=2.0, right_length_mm=20.0)
    raw["magnets"]["inner"].update(size_mm=[1.0, 1.0, 1.0], grade="N35", count=1)
    raw["magnets"]["inner"].pop("pitch_mm", None)
    raw["magnets"]["outer"].update(size_mm=[1.0, 1.0, 1.0], grade="N35")
    raw["housing"].update(stop_gap_mm=1.0, skin_thickness_mm=1.0)
    path = tmp_path / "tall.toml"
    path.write_text(dump_toml(raw), encoding="utf-8")
    assert main(["screen", str(path), "--section", "frame"]) == 2
    err = capsys.readouterr().err
    assert "section.model" in err and "moves inward only under suction" in err and "11 mm tall" in err
