"""The frame model's driver (section/frame.py): the vectorised mesh and the row cache are
exact rewrites, so they are held bit for bit to the design-by-design reference."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mehpp_cad.bench.section import random_designs
from mehpp_cad.section import frame
from mehpp_cad.section.geometry import Support, section_geometry


def _geometries():
    ds = random_designs(24, seed=11)
    out = []
    for with_magnet in (True, False):
        for sup in (Support.FREE_TUBE, Support.CLAMPED):
            out.append([section_geometry(d, with_magnet, support=sup) for d in ds])
    # a magnet without clearance (no pocket contact element)
    out.append([dataclasses.replace(g, magnet=dataclasses.replace(g.magnet, clearance=0.0))
                for g in out[0]])
    return out


@pytest.mark.parametrize("law", list(frame.AxialLaw))
def test_the_vectorised_mesh_equals_the_design_by_design_one(law):
    for gs in _geometries():
        a, b = frame._build_mesh(gs, frame.DEFAULT_ELEMENTS, law), frame._build_mesh_rowwise(gs, frame.DEFAULT_ELEMENTS, law)
        for name, va in a.__dict__.items():
            vb = getattr(b, name)
            if isinstance(va, np.ndarray):
                assert va.shape == vb.shape and np.array_equal(va, vb), name
            else:
                assert va == vb, name


def _heights(g, n=12):
    return np.linspace(g.z_in, g.z_out, n)


def test_cached_rows_equal_a_fresh_trace_and_scale_exactly_with_e():
    gs = _geometries()[1][:6]        # clamped, with magnets
    z = np.stack([_heights(g) for g in gs])
    frame.clear_row_cache()
    args = (gs, z, None, 0.0, frame.DEFAULT_ELEMENTS, frame.AxialLaw.NEO_HOOKEAN)
    fresh = frame._solve(*args, keep_u=True)[0]        # NaN where a branch folded
    cold = frame._solve(*args)[0]
    info = frame._ROWS.info()
    warm = frame._solve(*args)[0]
    assert np.array_equal(fresh, cold, equal_nan=True) and np.array_equal(cold, warm, equal_nan=True)
    assert frame._ROWS.info()["hits"] > info["hits"]
    # p / E of a magnet-free section depends on the dimensionless geometry alone: a design
    # differing only in E is a cache hit, exactly E times the other's p
    soft = [dataclasses.replace(g, youngs_modulus=0.5 * g.youngs_modulus) for g in gs]
    before = frame._ROWS.info()["misses"]
    p_soft = frame._solve(soft, *args[1:])[0]
    assert frame._ROWS.info()["misses"] == before
    np.testing.assert_array_equal(p_soft, 0.5 * cold)  # NaN where not reached, in both


def test_a_row_does_not_depend_on_its_batch_through_the_cache():
    gs = _geometries()[0][:8]
    z = np.stack([_heights(g, 20) for g in gs])
    frame.clear_row_cache()
    batch = frame.frame_section_reach(gs, z)
    frame.clear_row_cache()
    for i in range(len(gs)):
        one = frame.frame_section_reach(gs[i:i + 1], z[i:i + 1])
        assert np.array_equal(one[0][0], batch[0][i]) and np.array_equal(one[1][0], batch[1][i])


def test_a_row_resumed_from_an_end_state_continues_bit_for_bit():
    # what the fold location relies on: continued from the state after a height (slot 0: the
    # last reached, slot 1: the one before), a row gives what the row traced from rest through
    # all its heights gives, bit for bit; the shipped designs' right sections under their own
    # magnet forces (pocket contact, halved steps, and a fold before z_out) in both directions
    from mehpp_cad import screen as sc
    from mehpp_cad.design import load_design
    from mehpp_cad.verdict import net_force_per_length

    from conftest import DESIGNS

    gs, rows_z, rows_f = [], [], []
    for name in ("baseline", "too_strong", "paper"):
        d = load_design(DESIGNS / f"{name}.toml")
        c = sc.magnet_curves_batch([d], "auto", 1e-3)[0]
        f = net_force_per_length(d, c.closing, c.opening)
        g = section_geometry(d, True)
        b, e = g.lumen_width, g.youngs_modulus
        for sel in (c.z >= g.z0, c.z < g.z0):
            order = np.argsort(c.z[sel]) if sel[-1] else np.argsort(c.z[sel])[::-1]
            gs.append(g)
            rows_z.append((c.z[sel][order] - g.z0) / b)
            rows_f.append(f[sel][order] / (e * b))
    k = min(len(r) for r in rows_z)
    path, fpath = np.stack([r[:k] for r in rows_z]), np.stack([r[:k] for r in rows_f])
    mesh = frame._build_mesh(gs, frame.DEFAULT_ELEMENTS, frame.AxialLaw.NEO_HOOKEAN)
    tail = (np.zeros(len(gs)), frame._pressure_scale(gs))
    p_all = frame._trace(mesh, path, fpath, *tail, keep_u=False)[0]
    assert not np.all(np.isfinite(p_all))       # some rows fold: their NaN tails agree too
    for j in (2, k // 2, k - 3):
        p_head, _, _, (last, before_last) = frame._trace(mesh, path[:, :j], fpath[:, :j], *tail,
                                                         keep_u=False)
        assert np.array_equal(p_head, p_all[:, :j], equal_nan=True)
        sel = np.flatnonzero(np.isfinite(p_head[:, -1]))
        assert sel.size
        for state, at in ((last, j), (before_last, j - 1)):
            p_rest = frame._trace(frame._sub_mesh(mesh, sel), path[sel, at:], fpath[sel, at:],
                                  tail[0][sel], tail[1][sel], keep_u=False, start=state.take(sel))[0]
            assert np.array_equal(p_rest, p_all[sel, at:], equal_nan=True)
