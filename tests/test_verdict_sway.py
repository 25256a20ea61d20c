"""The verdict's 3-D sway warning: said exactly where `tube_sway_margin` (tested against a beam
eigenvalue in test_section_sway.py) falls below 1 at the right section's path end."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DESIGNS

from mehpp_cad import verdict
from mehpp_cad.design import load_design
from mehpp_cad.section.geometry import section_geometry
from mehpp_cad.section.sway import tube_sway_margin


def _critical_slope(design, geom) -> float:
    """dF_open/dz (N/m per magnet) at which the margin is exactly 1."""
    r = tube_sway_margin(geom.lumen_width, geom.half_opening, geom.thickness, geom.youngs_modulus,
                         geom.poisson_ratio, design.channel.right_length, design.inner.count,
                         np.array([1.0]))
    return float(r.margin[0])


@pytest.mark.parametrize("factor, warned", [(0.5, False), (2.0, True)])
def test_sway_note_where_the_margin_falls_below_one(factor, warned):
    design = load_design(DESIGNS / "baseline.toml")
    geom = section_geometry(design, with_magnet=True)
    slope = factor * _critical_slope(design, geom)     # a linear opening force: dF/dz = slope
    z = np.linspace(0.5e-3, 5e-3, 10)
    notes = verdict._sway_note(design, geom, z, slope * z, z_end=4e-3)
    assert bool(notes) is warned
    if warned:
        assert "3-D sway estimate" in notes[0] and f"{factor:.2g}x" in notes[0] and "z = 4 mm" in notes[0]


def test_no_sway_note_without_a_wall_magnet_or_on_a_non_increasing_grid():
    design = load_design(DESIGNS / "baseline.toml")
    bare = section_geometry(design, with_magnet=False)
    z = np.linspace(0.5e-3, 5e-3, 10)
    assert verdict._sway_note(design, bare, z, 1e9 * z, 4e-3) == []
    geom = section_geometry(design, with_magnet=True)
    assert verdict._sway_note(design, geom, z[::-1], 1e9 * z, 4e-3) == []


@pytest.mark.parametrize("P", [2, 3, 5, 41])
def test_row_gradient_and_interp_are_numpys_bit_for_bit(P):
    """The sway note's slope over a chunk (`_row_gradient`, `_row_interp`) is np.interp of np.gradient
    row by row, to the last bit: random, equal-step and linspace rows; queries outside, at and between
    the samples."""
    rng = np.random.default_rng(P)
    for trial in range(60):
        n = 20
        x = np.sort(rng.uniform(0, 5e-3, (n, P)), axis=1)
        if trial % 3 == 0:
            x = np.tile(np.linspace(1e-3, 4e-3, P), (n, 1))
        elif trial % 3 == 1:
            x = np.tile(np.arange(P) * 0.25, (n, 1))
        f = rng.normal(size=(n, P)) * 10 ** rng.uniform(-3, 3, (n, 1))
        g = verdict._row_gradient(f, x)
        ref = np.stack([np.gradient(f[i], x[i]) for i in range(n)])
        assert np.array_equal(g.view(np.int64), ref.view(np.int64))
        at = x[np.arange(n), rng.integers(0, P, n)]
        xq = np.where(rng.random(n) < 0.3, at, rng.uniform(-1e-3, 6e-3, n))
        v = verdict._row_interp(xq, x, ref)
        assert np.array_equal(v.view(np.int64), np.array([np.interp(xq[i], x[i], ref[i]) for i in range(n)]).view(np.int64))


def test_sway_notes_of_a_batch_equal_the_scalar_estimate():
    """A batch of designs with different lumens, moduli and counts: each row's note is the one the
    scalar estimate (np.gradient, np.interp, tube_sway_margin of one design) gives, word for word."""
    from dataclasses import replace

    base = load_design(DESIGNS / "baseline.toml")
    rng = np.random.default_rng(5)
    designs, geoms, zs, ops, ends = [], [], [], [], []
    for k in range(24):
        d = replace(base, inner=replace(base.inner, count=int(rng.integers(1, 5))))
        g = section_geometry(d, with_magnet=True)
        g = replace(g, lumen_width=g.lumen_width * rng.uniform(0.6, 1.5),
                    youngs_modulus=g.youngs_modulus * 10 ** rng.uniform(-1.5, 1.0))
        z = np.linspace(0.5e-3, 5e-3, 41)
        crit = _critical_slope(d, g)
        designs.append(d), geoms.append(g), zs.append(z)
        ops.append(crit * rng.uniform(0.2, 3.0) * z + 1e3 * rng.normal() * z ** 2)
        ends.append(float(rng.uniform(1e-3, 5e-3)))
    z, op = np.stack(zs), np.stack(ops)
    notes = verdict._sway_notes(designs, geoms, z, op, ends, np.ones(len(designs), bool))
    warned = 0
    for d, g, zi, oi, e, got in zip(designs, geoms, z, op, ends, notes):
        slope = float(np.interp(e, zi, np.gradient(oi, zi)))
        r = tube_sway_margin(g.lumen_width, g.half_opening, g.thickness, g.youngs_modulus, g.poisson_ratio,
                             d.channel.right_length, d.inner.count, np.array([slope]))
        assert bool(got) is bool(r.margin[0] < 1.0)
        if got:
            warned += 1
            assert f"(z = {e * 1e3:.3g} mm)" in got[0] and f"grows {1 / r.margin[0]:.2g}x faster" in got[0]
    assert 0 < warned < len(designs)
