"""The vectorised batch screen reproduces screen() design by design."""

from __future__ import annotations

import copy
import random

import pytest

from conftest import load_raw
from mehpp_cad.design import design_from_dict
from mehpp_cad.errors import BadInput
from mehpp_cad.screen import screen
from mehpp_cad.sweep.batch import _batch, batch_applies, flatten, screen_rows

#: the scalars the issue asks to agree; every other to_dict scalar is checked too
KEY_SCALARS = ("a_mi", "a_mo", "a_crit", "margin", "passes", "classification", "right.p_close_kpa",
               "right.p_open_kpa", "left.p_close_kpa", "left.p_open_kpa", "sequence.peristaltic",
               "controller.p_high_kpa", "controller.p_low_kpa")


def random_designs(n: int, seed: int) -> list:
    base = load_raw("baseline")
    rng = random.Random(seed)
    out = []
    while len(out) < n:
        r = copy.deepcopy(base)
        ch, hs, mi, mo = r["channel"], r["housing"], r["magnets"]["inner"], r["magnets"]["outer"]
        ch["z0_mm"] = rng.uniform(1.5, 6.0)
        ch["membrane_thickness_mm"] = rng.uniform(0.6, 2.0)
        ch["lumen_width_mm"] = rng.uniform(8.0, 20.0)
        hs["stop_gap_mm"] = rng.uniform(0.3, 4.0)
        hs["skin_thickness_mm"] = rng.uniform(0.4, 3.0)
        mi["count"] = rng.choice([1, 2, 3])
        mi["size_mm"] = [rng.uniform(2, 7), rng.uniform(2, 7), rng.uniform(0.3, 1.5)]
        mo["size_mm"] = [rng.uniform(2, 7), rng.uniform(2, 7), rng.uniform(0.3, 3.0)]
        mi["grade"] = rng.choice(["N35", "N42", "N52"])
        if rng.random() < 0.25:
            mi["shape"] = mo["shape"] = "cylinder"
            mi["count"] = 1
            mi["size_mm"], mo["size_mm"] = mi["size_mm"][1:], mo["size_mm"][1:]
        if rng.random() < 0.2:
            ch["cross_section"] = "circular"
            del ch["lumen_width_mm"]
        if rng.random() < 0.2:
            mi.pop("grade")
            mi["polarization_t"] = rng.uniform(0.8, 1.45)
        kind = rng.random()
        if kind < 0.6:
            r["stiffness"] = {"youngs_modulus_mpa": rng.uniform(0.3, 5.0)}
        elif kind < 0.8:
            r["stiffness"] = {"k_e_kpa_per_mm": rng.uniform(0.5, 20.0)}
        else:
            r["stiffness"] = {"calibration_pressure_kpa": rng.uniform(1, 20),
                              "calibration_deflection_mm": rng.uniform(0.2, 2.0)}
        try:
            out.append(design_from_dict(r))
        except BadInput:
            pass
    return out


def assert_rows_agree(ref: dict, row: dict) -> None:
    assert set(ref) == set(row)
    for k, v in ref.items():
        w = row[k]
        if isinstance(v, float) and isinstance(w, float):
            # loop_area of a loop without hysteresis is 0 up to the quadrature's rounding
            atol = 1e-12 if k == "right.loop_area" else 0.0
            assert w == pytest.approx(v, rel=1e-9, abs=atol), k
        else:
            assert w == v, k


def test_batch_matches_screen_on_random_designs():
    designs = random_designs(240, seed=11)
    rows = _batch(designs, 1e-3, 1.2)
    covered = [(d, r) for d, r in zip(designs, rows) if r is not None]
    assert len(covered) == len(designs)   # no fallback needed for these
    classes = set()
    assert {d.channel.cross_section for d in designs} == {"rectangular", "circular"}
    assert {d.inner.shape for d in designs} == {"cuboid", "cylinder"}
    for d, row in covered:
        ref = flatten(screen(d).to_dict())
        classes.add(ref["classification"])
        for k in KEY_SCALARS:
            assert k in row
        assert_rows_agree(ref, row)
    assert {"latching", "hysteresis_interior_branch", "no_hysteresis"} <= classes


def test_fallback_for_mixed_shapes_and_hifi():
    raw = load_raw("baseline")
    raw["magnets"]["outer"]["shape"] = "cylinder"
    raw["magnets"]["outer"]["size_mm"] = [6.0, 0.5]
    mixed = design_from_dict(raw)
    assert not batch_applies(mixed)
    plain = design_from_dict(load_raw("baseline"))
    rows = screen_rows([mixed, plain])
    assert rows[0] == flatten(screen(mixed).to_dict())
    assert_rows_agree(flatten(screen(plain).to_dict()), rows[1])
    hifi = screen_rows([plain], hifi=True)[0]
    assert "hifi.classification" in hifi


def test_grades_share_force_curves():
    from mehpp_cad.sweep import batch

    batch.clear_curve_cache()
    designs = []
    for grade in ("N35", "N42", "N52"):
        raw = load_raw("baseline")
        raw["magnets"]["inner"]["grade"] = raw["magnets"]["outer"]["grade"] = grade
        designs.append(design_from_dict(raw))
    rows = screen_rows(designs)
    assert batch.curve_cache_info()["misses"] == 1
    for d, row in zip(designs, rows):
        assert_rows_agree(flatten(screen(d).to_dict()), row)


def test_vectorised_loop_matches_the_tracer_on_random_parameters():
    import numpy as np

    from mehpp_cad.hysteresis import PowerLawCurve, hysteresis_loop
    from mehpp_cad.sweep.batch import _loops

    rng = np.random.default_rng(7)
    n = 600
    z1 = rng.uniform(1.2, 2.5, n)
    z_in = rng.uniform(0.05, 0.9, n)
    z_out = np.minimum(rng.uniform(1.05, 2.4, n), z1 - rng.uniform(0.02, 0.3, n))
    z_out = np.maximum(z_out, 1.01)
    z1 = np.maximum(z1, z_out + 0.01)
    a_mi = 10 ** rng.uniform(-4, 0.5, n)
    a_mo = np.where(rng.random(n) < 0.1, 0.0, a_mi * 10 ** rng.uniform(-2, 1, n))
    got = _loops(a_mi, a_mo, z1, z_in, z_out)
    seen = set()
    for i in range(n):
        if not got["ok"][i]:
            continue
        loop = hysteresis_loop(PowerLawCurve(a_mi[i], a_mo[i], z1[i]), float(z_in[i]), float(z_out[i]))
        seen.add(loop.classification)
        assert got["classification"][i] == loop.classification
        assert got["zero_state"][i] == loop.zero_pressure_state
        assert got["p_close"][i] == pytest.approx(loop.p_close, rel=1e-12, abs=1e-14)
        assert got["p_open"][i] == pytest.approx(loop.p_open, rel=1e-12, abs=1e-14)
        assert got["area"][i] == pytest.approx(loop.loop_area, rel=1e-8, abs=1e-12)
    assert got["ok"].mean() > 0.99
    assert seen == {"latching", "hysteresis_interior_branch", "no_hysteresis"}


def test_curves_do_not_depend_on_the_chunk_they_are_computed_in():
    """Bit for bit: what makes local, Dask and resumed tables identical."""
    import numpy as np

    from mehpp_cad.sweep.batch import _group_curves

    rng = random.Random(1)
    designs = []
    for _ in range(60):
        r = copy.deepcopy(load_raw("baseline"))
        r["channel"]["z0_mm"] = rng.uniform(2.5, 6.0)
        r["housing"]["stop_gap_mm"] = rng.uniform(0.6, 3.0)
        designs.append(design_from_dict(r))
    together = _group_curves(designs, 1e-3)
    for i in (0, 17, 59):
        alone = _group_curves([designs[i]], 1e-3)[0]
        assert np.array_equal(alone[0], together[i][0]) and np.array_equal(alone[1], together[i][1])
        assert alone[3] == together[i][3]
