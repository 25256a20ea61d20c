"""One screen pipeline: the batch against independent references and the tracer (the oracle).

`screen(design)` is `screen_batch([design])[0]` and the sweep's `screen_rows` is
`screen_batch` on a chunk, so there is no second implementation to compare
with. What is checked instead: the vectorised loops, sequence and a_crit of
every design against the general tracer, `two_section_sequence` and the closed
form, on random designs that exercise what the old batch-vs-scalar test never
met: sparse arrays whose far terms are dropped (counts 4-8, pitches up to
40 mm), cylinders and mixed shapes (surface quadrature), non-default rtol
and safety factor, the hi-fi loop; and that a design's row does not depend
on the chunk it is screened in.
"""

from __future__ import annotations

import copy
import random

import numpy as np
import pytest

from conftest import load_raw
from mehpp_cad.design import design_from_dict
from mehpp_cad.errors import BadInput
from mehpp_cad.hysteresis import two_section_sequence
from mehpp_cad.magnets.scenes import array_forces
from mehpp_cad.screen import magnet_curves_batch, screen, screen_batch
from mehpp_cad.sweep.batch import curve_cache_info, clear_curve_cache, flatten, screen_rows


def random_designs(n: int, seed: int, sparse: bool = False, mixed: bool = False) -> list:
    """Random valid designs around the baseline; sparse: 4-8 magnets at pitches up to 40 mm."""
    base = load_raw("baseline")
    rng = random.Random(seed)
    out = []
    while len(out) < n:
        r = copy.deepcopy(base)
        # the paper's pipeline (forces, fits, loops, sequence) against its oracles: the linear wall
        # keeps these hundreds of designs fast; the section models have their own tests
        r["section"] = {"model": "linear"}
        ch, hs, mi, mo = r["channel"], r["housing"], r["magnets"]["inner"], r["magnets"]["outer"]
        ch["z0_mm"] = rng.uniform(1.5, 6.0)
        ch["membrane_thickness_mm"] = rng.uniform(0.6, 2.0)
        ch["lumen_width_mm"] = rng.uniform(8.0, 20.0)
        hs["stop_gap_mm"] = rng.uniform(0.3, 4.0)
        hs["skin_thickness_mm"] = rng.uniform(0.4, 3.0)
        mi["count"] = rng.randint(4, 8) if sparse else rng.choice([1, 2, 3])
        mi["size_mm"] = [rng.uniform(2, 7), rng.uniform(2, 7), rng.uniform(0.3, 1.5)]
        mo["size_mm"] = [rng.uniform(2, 7), rng.uniform(2, 7), rng.uniform(0.3, 3.0)]
        mi["pitch_mm"] = rng.uniform(max(mi["size_mm"][0], mo["size_mm"][0]) + 0.5, 40.0 if sparse else 12.0)
        ch["right_length_mm"] = mi["count"] * mi["pitch_mm"]
        mi["grade"] = rng.choice(["N35", "N42", "N52"])
        if not sparse and rng.random() < 0.25:
            mi["shape"] = mo["shape"] = "cylinder"
            mi["count"] = 1
            ch["right_length_mm"] = mi["pitch_mm"]
            mi["size_mm"], mo["size_mm"] = mi["size_mm"][1:], mo["size_mm"][1:]
        if mixed:
            mo["shape"] = "cylinder"
            mo["size_mm"] = mo["size_mm"][1:]
            mi["count"] = rng.choice([1, 2])
            ch["right_length_mm"] = mi["count"] * mi["pitch_mm"]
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


def a_crit_closed_form(ratio: float, z1: float) -> float:
    """8 z1^4 / (3 (1 + (8 r)^(1/5))^5), written out here independently of model.a_crit."""
    return 8.0 * z1**4 / (3.0 * (1.0 + (8.0 * ratio) ** 0.2) ** 5)


def assert_result_matches_the_oracle(r, safety_factor: float) -> None:
    """The vectorised numbers of one ScreenResult against the tracer and two_section_sequence."""
    nd = r.design.geometry.nondimensional
    assert r.a_crit == pytest.approx(a_crit_closed_form(r.a_mo / r.a_mi, nd["z1"]), rel=1e-13)
    assert r.passes == (r.a_mi < r.a_crit)
    for summary, loop in ((r.right, r.right_loop), (r.left, r.left_loop)):
        assert summary.classification == loop.classification
        assert summary.zero_pressure_state == loop.zero_pressure_state
        # measured: 3e-16 relative on p, 3e-13 on the area (the tracer's Gauss-Legendre rule)
        assert summary.p_close == pytest.approx(loop.p_close, rel=1e-12, abs=1e-13)
        assert summary.p_open == pytest.approx(loop.p_open, rel=1e-12, abs=1e-13)
        assert summary.loop_area == pytest.approx(loop.loop_area, rel=1e-11, abs=1e-12)
    ref = two_section_sequence(r.right_loop, r.left_loop, r.pressure_scale, r.pressure_scale, safety_factor)
    seq = r.sequence
    assert (seq.peristaltic, seq.direction, seq.closing_order, seq.opening_order) == \
           (ref.peristaltic, ref.direction, ref.closing_order, ref.opening_order)
    assert seq.reason == ref.reason and seq.safety_factor == safety_factor
    assert seq.p_high == pytest.approx(ref.p_high, rel=1e-12) and seq.p_low == pytest.approx(ref.p_low, rel=1e-12)
    if r.hifi is not None:
        h, loop = r.hifi, r.hifi.loop
        assert h.classification == loop.classification
        assert h.summary.p_close == pytest.approx(loop.p_close, rel=1e-11, abs=1e-12)
        assert h.summary.p_open == pytest.approx(loop.p_open, rel=1e-11, abs=1e-12)
        # the tracer integrates branches across spline knots by a 64-point Gauss-Legendre rule:
        # measured up to 5e-9 absolute (loops without hysteresis, whose exact area is 0, as
        # the vectorised antiderivative gives) and 4e-3 relative on a 6e-8 area
        assert h.summary.loop_area == pytest.approx(loop.loop_area, rel=1e-2, abs=2e-8)


def test_screen_matches_the_oracle_on_random_designs():
    designs = random_designs(120, seed=11)
    assert {d.channel.cross_section for d in designs} == {"rectangular", "circular"}
    assert {d.inner.shape for d in designs} == {"cuboid", "cylinder"}
    results = screen_batch(designs, hifi=True)
    classes = {str(r.classification) for r in results}
    for r in results:
        assert_result_matches_the_oracle(r, 1.2)
    assert {"latching", "hysteresis_interior_branch", "no_hysteresis"} <= classes


@pytest.mark.parametrize("rtol, safety_factor, min_dropping", [(1e-2, 1.7, 15), (1e-3, 1.0, 12), (1e-4, 1.2, 6)])
def test_sparse_arrays_that_drop_far_terms(rtol, safety_factor, min_dropping):
    designs = random_designs(24, seed=int(1 / rtol) + 3, sparse=True)
    drops = [array_forces(d, rtol=rtol).dropped for d in designs]
    assert sum(1 for x in drops if x) >= min_dropping     # the far-term branches are met
    results = screen_batch(designs, rtol=rtol, safety_factor=safety_factor)
    for r in results:
        assert_result_matches_the_oracle(r, safety_factor)
        assert r.to_dict()["controller"]["safety_factor"] == safety_factor
        assert r.mi.rel_error_estimate < rtol and r.mo.rel_error_estimate < rtol
    # the dropped terms change the curves by less than the reported estimate
    for d, r in zip(designs[:6], results[:6]):
        full = array_forces(d, rtol=rtol, drop_tol=0.0)
        for got, ref in ((r.mi.force, full.mean_membrane.force), (r.mo.force, full.mean_wall.force)):
            assert np.max(np.abs(got / ref - 1)) <= max(r.mi.rel_error_estimate, r.mo.rel_error_estimate)


def test_mixed_shapes_and_cylinder_arrays_take_the_quadrature():
    designs = random_designs(2, seed=5, mixed=True)
    raw = load_raw("baseline")
    raw["magnets"]["inner"]["shape"] = raw["magnets"]["outer"]["shape"] = "cylinder"
    raw["magnets"]["inner"]["size_mm"] = raw["magnets"]["outer"]["size_mm"] = [5.0, 0.5]
    designs.append(design_from_dict(raw))   # 3 cylinders: lateral offsets, no closed form
    results = screen_batch(designs, safety_factor=1.4, hifi=True)
    for r in results:
        assert "surface" in r.to_dict()["force_method"]
        assert_result_matches_the_oracle(r, 1.4)


def test_rows_do_not_depend_on_the_chunk():
    """Bit for bit: what makes local, Dask and resumed tables identical."""
    designs = random_designs(40, seed=2) + random_designs(6, seed=9, sparse=True)
    clear_curve_cache()
    together = screen_rows(designs, safety_factor=1.3)
    for i in (0, 17, 39, 44):
        clear_curve_cache()
        assert screen_rows([designs[i]], safety_factor=1.3)[0] == together[i]
    assert together[3] == flatten(screen(designs[3], safety_factor=1.3).to_dict())


def test_grades_share_force_curves():
    clear_curve_cache()
    designs = []
    for grade in ("N35", "N42", "N52"):
        raw = load_raw("baseline")
        raw["magnets"]["inner"]["grade"] = raw["magnets"]["outer"]["grade"] = grade
        designs.append(design_from_dict(raw))
    curves = magnet_curves_batch(designs)
    assert curve_cache_info()["misses"] == 1
    j = [d.inner.polarization for d in designs]
    # closing ~ J_in^2, opening ~ J_in J_out (equal grades here)
    assert curves[0].closing / j[0] ** 2 == pytest.approx(curves[2].closing / j[2] ** 2, rel=1e-15)
    assert curves[1].opening / j[1] ** 2 == pytest.approx(curves[2].opening / j[2] ** 2, rel=1e-15)
