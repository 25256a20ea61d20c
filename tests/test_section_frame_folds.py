"""The frame model's located folds (section/frame.py: frame_section_folds, _locate_ends).

References: a brute-force dense trace of the same frame (heights 1e-5 t apart, the magnet force
linear between the screen's heights as the kernel ramps it) with the square-root law of a limit
point, z_fold - z = a (p - p_fold)^2, fitted by least squares to its last 30 points; the same
fold located with deeper bisection; and the screen's verdict on thinner height grids.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from mehpp_cad import screen as sc
from mehpp_cad.design import load_design
from mehpp_cad.section import frame
from mehpp_cad.section.fe import PathEnd
from mehpp_cad.section.geometry import section_geometry
from mehpp_cad.verdict import net_force_per_length, section_verdict

from conftest import DESIGNS


@pytest.fixture(scope="module")
def baseline():
    d = load_design(DESIGNS / "baseline.toml")
    c = sc.magnet_curves_batch([d], "auto", 1e-3)[0]
    f = net_force_per_length(d, c.closing, c.opening)
    return d, c, f, section_geometry(d, True), section_geometry(d, False)


def test_baseline_right_section_fold_against_a_dense_trace(baseline):
    _, c, f, r, _ = baseline
    t = r.thickness
    res = frame.frame_section_folds([r], c.z[None], f[None])
    assert res.ends[0] == (PathEnd.FOLD, PathEnd.COMPLETE)
    z_fold, p_fold = res.folds[0, 0]
    assert np.all(np.isnan(res.folds[0, 1]))
    k = int(res.reached[0].sum())                       # the last reached grid height is k - 1
    assert c.z[k - 1] < z_fold < c.z[k]
    # the dense trace from the grid height before the last one, 1e-5 t apart
    zz = np.r_[c.z[:k - 1], np.arange(c.z[k - 2] + 1e-5 * t, c.z[k], 1e-5 * t)]
    p, ok = frame.frame_section_reach([r], zz[None], np.interp(zz, c.z, f)[None])
    j = int(ok[0].sum())
    z_d, p_d = zz[:j], p[0, :j]
    # its last point lies before the fold, within 2.1e-6 t and 0.12 % of p (measured)
    assert 0 <= z_fold - z_d[-1] < 1e-5 * t
    assert 0 < p_fold - p_d[-1] < 5e-3 * p_fold
    # the square-root law through its last 30 points: vertex within 9.2e-7 t and 1.7e-4 of p (measured)
    cc = np.polyfit(p_d[-30:] - p_d[-1], z_d[-30:], 2)
    p_v = -cc[1] / (2 * cc[0])
    z_v = np.polyval(cc, p_v)
    assert z_fold == pytest.approx(z_v, abs=5e-6 * t)
    assert p_fold == pytest.approx(p_v + p_d[-1], rel=1e-3)


def test_deeper_bisection_moves_the_fold_by_little(baseline, monkeypatch):
    """At the default bracket 1e-5 t the fold's p is within 1.9e-5 (relative) and z within 4e-8 t of
    the one located to 1e-7 t (measured); to 1e-2 t it is 1.7 % high (z 1e-3 t): near a fold
    p - p_fold ~ (z_fold - z)^(1/2), and the vertex of z(p) extrapolates the last three points."""
    _, c, f, r, _ = baseline
    got = {}
    for tol in (1e-2, frame.FOLD_Z_TOL, 1e-7):
        monkeypatch.setattr(frame, "FOLD_Z_TOL", tol)
        frame.clear_row_cache()
        got[tol] = frame.frame_section_folds([r], c.z[None], f[None]).folds[0, 0]
    frame.clear_row_cache()
    (z_def, p_def), (z_deep, p_deep), (z_coarse, p_coarse) = got[frame.FOLD_Z_TOL], got[1e-7], got[1e-2]
    assert abs(p_def - p_deep) < 2e-4 * p_deep and abs(z_def - z_deep) < 1e-6 * r.thickness
    assert abs(p_coarse - p_deep) > 10 * abs(p_def - p_deep)


def test_the_closing_pressure_does_not_depend_on_the_height_grid(baseline):
    """The frame's right closing pressure on the screen's 41 heights and on 22 of them (every other
    one): 20.686 vs 20.707 kPa, 0.10 % (measured; the fold moves by 2 um with the magnet force's
    linear interpolation between heights, which the FE shares). Ending at the last height reached,
    as before, gave 15.41 kPa, a lower bound, and moved with the grid. Removing the two heights
    around the fold interpolates the force over 0.34 mm near the stop: 20.858 kPa (0.83 %)."""
    d, c, f, r, _ = baseline
    closes = []
    for sel in (slice(None), np.r_[0, 1:40:2, 40]):
        v = section_verdict(d, c.z[sel], c.closing[sel], c.opening[sel], "frame")
        (z_fold, p_fold), = v.right_folds
        assert v.right_range[1] == z_fold and v.path("right")[1][-1] == p_fold
        assert any("turning point" in n for n in v.notes) and not any("at least" in n for n in v.notes)
        closes.append(v.kpa(v.right.p_close))
    assert closes[0] == pytest.approx(closes[1], rel=5e-3)
    # the old lower bound: the last grid height reached
    p, ok = frame.frame_section_reach([r], c.z[None], f[None])
    assert p[0, ok[0]][-1] < 0.8 * 1e3 * closes[0]


def test_a_section_without_a_fold_gets_nan(baseline):
    d, c, f, r, left = baseline
    res = frame.frame_section_folds([left, r], np.stack([c.z, c.z]), np.stack([0 * f, 0 * f]))
    assert res.reached.all() and np.all(np.isnan(res.folds))
    assert res.ends == ((PathEnd.COMPLETE, PathEnd.COMPLETE),) * 2
    v = section_verdict(d, c.z, c.closing, c.opening, "frame")
    assert v.left_folds == ()


def test_end_classifier_on_a_square_root_law_and_on_a_smooth_path():
    """_classify_end on synthetic ends: points on z = z_f - a (q - q_f)^2 approaching the vertex
    (the parabola is exact there, so the vertex is recovered to round-off), and points on a smooth
    line (a Newton failure at a regular point: no vertex ahead, no steepening)."""
    z_f, q_f, a = 0.3, 1.7, 0.05
    dz = 1e-6 * 0.5 ** np.arange(6)[::-1]          # gaps to the fold, shrinking
    q = q_f - np.sqrt(dz / a)                      # the approach side q < q_f
    z = z_f - dz
    order = np.argsort(z)
    zs, qs = np.r_[0.2, 0.25, z[order]], np.r_[0.5, 0.9, q[order]]
    grid_slope = abs((qs[1] - qs[0]) / (zs[1] - zs[0]))
    zv, qv, kind = frame._classify_end(zs, qs, grid_slope, bracket=dz[0])
    assert kind is PathEnd.FOLD and zv == pytest.approx(z_f, abs=1e-12) and qv == pytest.approx(q_f, abs=1e-9)
    line = np.linspace(0.2, 0.25, 8)
    zv, qv, kind = frame._classify_end(line, 1.0 + 2.0 * line + 0.1 * line**2, 2.0, bracket=1e-7)
    assert kind is PathEnd.NEWTON_FAILURE and math.isnan(zv) and math.isnan(qv)
    # inward (offsets < 0, moving down): the mirror image is a fold too
    zv, qv, kind = frame._classify_end(-zs, qs, grid_slope, bracket=dz[0])
    assert kind is PathEnd.FOLD and zv == pytest.approx(-z_f, abs=1e-12)


def test_a_row_that_reaches_no_height_is_a_newton_failure():
    from mehpp_cad.bench.section import random_designs
    from mehpp_cad.screen import magnet_curves

    d = {x.name: x for x in random_designs(15)}["random14"]   # its magnet is not held near rest
    c = magnet_curves(d)
    f = net_force_per_length(d, c.closing, c.opening)
    res = frame.frame_section_folds([section_geometry(d, True)], c.z[None], f[None])
    assert res.ends[0] == (PathEnd.NEWTON_FAILURE, PathEnd.NEWTON_FAILURE)
    assert np.all(np.isnan(res.folds))


def test_repeated_heights_at_the_end_still_locate_the_fold(baseline):
    """A height grid with the last reached height and the first missed one repeated: the same fold
    (measured: 1.3e-5 of p, 4e-8 t: the re-trace's targets differ), and no warning (pytest turns one
    into an error)."""
    _, c, f, r, _ = baseline
    ref = frame.frame_section_folds([r], c.z[None], f[None]).folds[0, 0]
    k = int(frame.frame_section_reach([r], c.z[None], f[None])[1][0].sum())
    zz = np.sort(np.r_[c.z, c.z[k - 1], c.z[k]])
    got = frame.frame_section_folds([r], zz[None], np.interp(zz, c.z, f)[None])
    assert got.ends[0][0] is PathEnd.FOLD
    assert got.folds[0, 0, 1] == pytest.approx(ref[1], rel=1e-4)
    assert got.folds[0, 0, 0] == pytest.approx(ref[0], abs=1e-6 * r.thickness)


def test_locate_chooses_designs_and_a_located_end_does_not_depend_on_the_others(baseline):
    # frame_section_folds(locate=...): the verdict asks only for the designs it does not refuse;
    # the others get NaN folds and ends None, and the ones located are those of locating them all
    # (bit for bit: each row is re-traced on its own)
    _, c, f, r, left = baseline
    geoms, z, ff = [r, left, r], np.stack([c.z] * 3), np.stack([f, 0 * f, 0.5 * f])
    every = frame.frame_section_folds(geoms, z, ff)
    seen = []

    def only_first(reached):
        seen.append(reached.copy())
        return np.array([True, False, False])

    some = frame.frame_section_folds(geoms, z, ff, locate=only_first)
    assert len(seen) == 1 and np.array_equal(seen[0], every.reached)
    assert np.isfinite(every.folds[0, 0]).all()
    assert some.folds[0].tobytes() == every.folds[0].tobytes() and some.ends[0] == every.ends[0]
    assert np.isnan(some.folds[1:]).all() and some.ends[1:] == (None, None)
    assert some.p.tobytes() == every.p.tobytes() and np.array_equal(some.reached, every.reached)


@pytest.fixture(scope="module")
def bench_random():
    """Two random designs of bench section (seed 2026) whose frame paths start next to a fold or
    a ramp: random34 (outward fold 0.06 mm past z0, before the first outward height) and
    random46 (first inward height 0.15 um inside z0)."""
    from mehpp_cad.bench.section import random_designs

    out = {}
    for d in random_designs(47):
        if d.name in ("random34", "random46"):
            c = sc.magnet_curves_batch([d], "auto", 1e-3)[0]
            out[d.name] = (d, c, net_force_per_length(d, c.closing, c.opening), section_geometry(d, True))
    return out


def test_a_first_height_next_to_z0_does_not_spoil_the_next_step(bench_random):
    """From rest the first height's force is ramped in along the first step; its secant is no
    predictor of the path. random46's first inward height lies 0.15 um inside z0: the same heights
    without it must give the same equilibria (before the predictor was reset after that step, no
    step past it converged and the frame refused the design)."""
    _, c, f, r = bench_random["random46"]
    inward = c.z < r.z0
    z_all, f_all = c.z[inward][::-1], f[inward][::-1]
    assert 0 < r.z0 - z_all[0] < 1e-6                         # 0.15 um: the case
    full = frame.frame_section_folds([r], z_all[None], f_all[None])
    assert full.ends[0][1] is PathEnd.COMPLETE and full.reached.all()
    rest = frame.frame_section_folds([r], z_all[None, 1:], f_all[None, 1:])
    np.testing.assert_allclose(full.p[0, 1:], rest.p[0], rtol=1e-8)


def test_a_fold_before_a_paths_first_height_is_located(bench_random):
    """random34's outward path folds between z0 and its first outward height: it is located from
    the rest state, the force linear from its value at z0. Reference: the same fold located by
    the ordinary refinement on a grid with heights inserted between z0 and that first height
    (which then reaches two before the fold), the force interpolated the same way."""
    _, c, f, r = bench_random["random34"]
    res = frame.frame_section_folds([r], c.z[None], f[None])
    assert res.ends[0][0] is PathEnd.FOLD
    k = int(np.searchsorted(c.z, r.z0))
    z_fold, p_fold = res.folds[0, 0]
    assert r.z0 < z_fold < c.z[k]                              # before the first outward height
    zz = np.sort(np.r_[c.z, r.z0 + (c.z[k] - r.z0) * np.arange(1, 8) / 8])
    ref = frame.frame_section_folds([r], zz[None], np.interp(zz, c.z, f)[None])
    assert ref.ends[0][0] is PathEnd.FOLD and ref.reached[0, :np.searchsorted(zz, z_fold)].all()
    # measured: the same fold to 7e-10 t in z and 6e-7 of p
    assert z_fold == pytest.approx(ref.folds[0, 0, 0], abs=1e-5 * r.thickness)
    assert p_fold == pytest.approx(ref.folds[0, 0, 1], rel=1e-5)
