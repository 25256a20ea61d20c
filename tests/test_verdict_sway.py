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
