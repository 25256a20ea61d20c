"""The FE's disk store: a curve is computed once per machine, keyed by every input and the FE's code."""

from __future__ import annotations

import dataclasses
import io
import math
import os

import numpy as np
import pytest

from mehpp_cad.design import load_design
from mehpp_cad.section import fe, fe_store, models
from mehpp_cad.section.geometry import section_geometry

from conftest import DESIGNS


@pytest.fixture
def store(tmp_path, monkeypatch):
    monkeypatch.setenv("MEHPP_CACHE_DIR", str(tmp_path))
    models._FE_CACHE.clear()
    yield tmp_path / "fe"
    models._FE_CACHE.clear()


@pytest.fixture
def geom():
    return section_geometry(load_design(DESIGNS / "baseline.toml"), with_magnet=True)


@pytest.fixture
def fake_fe(monkeypatch):
    """A stand-in for the FE that counts its calls (the store's logic, not physics, is tested)."""
    calls = []

    def run(g, z, f, lumen_pressure=0.0, mesh=fe.DEFAULT_MESH):
        calls.append(mesh)
        ends = (fe.BranchEnd("inward", fe.PathEnd.COMPLETE, float(z.min()), ""),)
        return fe.FETrace(p=1e3 * (g.z0 - z) + f, reached=np.ones(z.shape, bool), notes=("a note",),
                          ends=ends)

    monkeypatch.setattr(fe, "fe_section_trace", run)
    return calls


def test_a_curve_is_computed_once_then_read_from_the_store(store, geom, fake_fe):
    z = np.linspace(geom.z_in, geom.z_out, 7)
    first = models.fe_curve(geom, z, np.full(7, 0.5))
    models._FE_CACHE.clear()                       # a new process: memory empty, store kept
    second = models.fe_curve(geom, z, np.full(7, 0.5))
    assert len(fake_fe) == 1 and len(list(store.glob("*.npz"))) == 1
    np.testing.assert_array_equal(first.p, second.p)
    assert second.notes == ("a note",) and second.seconds == first.seconds >= 0


def test_every_input_changes_the_key(geom):
    z, f = np.linspace(geom.z_in, geom.z_out, 5), np.zeros(5)
    base = fe_store.curve_key(geom, z, f, 0.0, fe.DEFAULT_MESH)
    variants = [
        fe_store.curve_key(dataclasses.replace(geom, thickness=geom.thickness * (1 + 1e-15)), z, f, 0.0,
                           fe.DEFAULT_MESH),
        fe_store.curve_key(dataclasses.replace(geom, youngs_modulus=2 * geom.youngs_modulus), z, f, 0.0,
                           fe.DEFAULT_MESH),
        fe_store.curve_key(geom, z + 1e-12, f, 0.0, fe.DEFAULT_MESH),
        fe_store.curve_key(geom, z, f + 1e-9, 0.0, fe.DEFAULT_MESH),
        fe_store.curve_key(geom, z, f, 10.0, fe.DEFAULT_MESH),
        fe_store.curve_key(geom, z, f, 0.0, fe.FEMesh(8)),
    ]
    assert len({base, *variants}) == len(variants) + 1


def test_last_bit_changes_of_the_forces_keep_the_key(geom):
    # a force computed another way (a compiled kernel, another summation order) differs by ~1e-16
    # relative: the FE sees the same input, so the stored curve is still its answer
    z, f = np.linspace(geom.z_in, geom.z_out, 5), np.array([-1.3, -0.2, 0.05, 0.7, 2.9])
    base = fe_store.curve_key(geom, z, f, 0.0, fe.DEFAULT_MESH)
    assert fe_store.curve_key(geom, z * (1 + 1e-15), f * (1 + 4e-16), 0.0, fe.DEFAULT_MESH) == base
    assert fe_store.curve_key(geom, z, f * (1 + 1e-9), 0.0, fe.DEFAULT_MESH) != base


def test_a_damaged_file_is_recomputed_and_replaced(store, geom, fake_fe):
    z = np.linspace(geom.z_in, geom.z_out, 4)
    models.fe_curve(geom, z)
    (path,) = store.glob("*.npz")
    path.write_bytes(b"not an npz")
    models._FE_CACHE.clear()
    again = models.fe_curve(geom, z)
    assert len(fake_fe) == 2 and np.all(np.isfinite(again.p))
    assert fe_store.load_curve(path.stem) is not None


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_an_unwritable_store_is_skipped_and_the_fe_still_answers(store, geom, fake_fe):
    store.mkdir(parents=True)
    store.chmod(0o500)
    try:
        c = models.fe_curve(geom, np.linspace(geom.z_in, geom.z_out, 3))
    finally:
        store.chmod(0o700)
    assert len(fake_fe) == 1 and np.all(np.isfinite(c.p)) and not list(store.glob("*.npz"))


def test_save_reports_failure_instead_of_raising(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv("MEHPP_CACHE_DIR", str(blocker))     # a file where the folder should be
    curve = fe_store.StoredCurve(p=np.zeros(2), reached=np.ones(2, bool), notes=(), failure="", seconds=1.0)
    assert fe_store.save_curve("k", curve) is False


def test_fe_seconds_count_the_stored_compute_time(store, geom, fake_fe):
    z = np.linspace(geom.z_in, geom.z_out, 3)
    c = models.fe_curve(geom, z)
    before = models.fe_cache_info()["fe_seconds"]
    models._FE_CACHE.clear()
    models.fe_curve(geom, z)
    assert models.fe_cache_info()["fe_seconds"] - before == pytest.approx(c.seconds, abs=0)


def test_fe_cpu_seconds_come_back_from_the_store_and_old_curves_count_as_untimed(store, geom, fake_fe):
    """The CPU time recorded when a curve was computed is served again from the disk; a curve
    stored without it (an earlier version's) is counted as untimed, never as NaN seconds."""
    z = np.linspace(geom.z_in, geom.z_out, 3)
    c = models.fe_curve(geom, z)
    assert math.isfinite(c.cpu_seconds) and c.cpu_seconds >= 0
    models._FE_CACHE.clear()
    before = models.fe_cache_info()
    models.fe_curve(geom, z)
    after = models.fe_cache_info()
    # the totals accumulate over the whole test session: their difference is exact to their rounding
    assert after["fe_cpu_seconds"] - before["fe_cpu_seconds"] == pytest.approx(
        c.cpu_seconds, abs=1e-14 * max(1.0, after["fe_cpu_seconds"]))
    assert after["fe_cpu_untimed"] == before["fe_cpu_untimed"]
    old = fe_store.StoredCurve(p=np.zeros(2), reached=np.ones(2, bool), notes=(), failure="", seconds=1.0)
    buf = io.BytesIO()     # the format before cpu_seconds was stored
    np.savez(buf, p=old.p, reached=old.reached, notes=np.array((), dtype=str), failure=np.array(""),
             seconds=np.float64(1.0), folds=old.folds)
    (store / "old.npz").write_bytes(buf.getvalue())
    back = fe_store.load_curve("old")
    assert back is not None and math.isnan(back.cpu_seconds)
    models._count_seconds(back)
    assert models.fe_cache_info()["fe_cpu_untimed"] == after["fe_cpu_untimed"] + 1
    assert models.fe_cache_info()["fe_cpu_seconds"] == after["fe_cpu_seconds"]


def test_a_newton_failure_is_refused_also_when_read_back_from_the_store(store, geom, monkeypatch):
    from mehpp_cad.errors import BadInput

    def failing(g, z, f, lumen_pressure=0.0, mesh=fe.DEFAULT_MESH):
        ok = z >= g.z0
        ends = (fe.BranchEnd("inward", fe.PathEnd.NEWTON_FAILURE, float(g.z0), "no convergence"),)
        return fe.FETrace(p=np.where(ok, 1.0, 0.0), reached=ok, notes=(), ends=ends)

    monkeypatch.setattr(fe, "fe_section_trace", failing)
    z = np.linspace(geom.z_in, geom.z_out, 5)
    for _ in range(2):                              # computed, then from the store
        with pytest.raises(BadInput, match="Newton failure, not a shown fold"):
            models.section_reach(models.SectionModel.FE, [geom], z[None])
        models._FE_CACHE.clear()
    assert len(list(store.glob("*.npz"))) == 1


def test_fe_mesh_sets_the_mesh_of_every_curve_in_its_block_and_is_undone_after(store, geom, fake_fe):
    z = np.linspace(geom.z_in, geom.z_out, 5)
    fine = fe.FEMesh(6)
    with models.fe_mesh(fine):
        models.fe_curve(geom, z)
        models.fe_curve(geom, z, mesh=fe.FEMesh(2))       # an explicit mesh still wins
    models.fe_curve(geom, z)
    assert fake_fe == [fine, fe.FEMesh(2), fe.DEFAULT_MESH]
    # each mesh its own entry, in memory and on disk
    assert len(list(store.glob("*.npz"))) == 3


def test_the_benchs_relative_switching_error_judges_near_zero_pressures_against_p_l():
    from mehpp_cad.section.fe_check import relative_switch_error

    ref = np.array([[10.0, -0.1, 2.0], [np.nan, 1.0, 2.0]])
    sw = np.array([[11.0, 0.1, 2.0], [np.nan, np.nan, 2.2]])
    rel = relative_switch_error(sw, ref, np.array([2.0, 2.0]))
    # 1/10; 0.2 against P_L = 2 (not against 0.1); 0; neither switches: 0; only one does: inf
    np.testing.assert_allclose(rel[0], [0.1, 0.1, 0.0], rtol=1e-14)
    assert rel[1, 0] == 0.0 and rel[1, 1] == np.inf and rel[1, 2] == pytest.approx(0.1, rel=1e-14)


def test_a_curve_keeps_its_fold_points_through_the_store(store):
    """The located fold points (z, p) of each branch come back from the disk exactly (NaN: none)."""
    folds = np.array([[4.3815e-3, 49740.8], [np.nan, np.nan]])
    curve = fe_store.StoredCurve(p=np.arange(3.0), reached=np.ones(3, bool), notes=("n",), failure="",
                                 seconds=2.0, folds=folds)
    assert fe_store.save_curve("fold", curve)
    back = fe_store.load_curve("fold")
    np.testing.assert_array_equal(back.folds, folds)


def test_reach_with_folds_reads_each_curve_once(store, geom, fake_fe):
    """section_reach_folds gives the pressures and the folds from one lookup per section, so the FE
    seconds a benchmark reads from fe_cache_info count each curve once."""
    z = np.linspace(geom.z_in, geom.z_out, 4)[None, :]
    before = models.fe_cache_info()
    p, ok, folds = models.section_reach_folds(models.SectionModel.FE, [geom], z)
    after = models.fe_cache_info()
    assert len(fake_fe) == 1 and after["hits"] + after["misses"] - before["hits"] - before["misses"] == 1
    assert np.all(ok) and np.all(np.isnan(folds))
