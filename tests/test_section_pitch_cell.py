"""The plate cell of one pitch against plate theory, and the magnet-length estimate's algebra."""

from __future__ import annotations

import numpy as np
import pytest

from mehpp_cad.errors import BadInput
from mehpp_cad.section.magnet_length import magnet_length_limits
from mehpp_cad.section.pitch_cell import POISSON, _fractions, coupling, pad_deflections


def test_the_bare_cell_is_the_clamped_strip():
    """No pad: the clamped strip's centre deflection p b^4 / (384 D) (Timoshenko & Woinowsky-
    Krieger). Measured with Morley elements: 2.3 % at 16 elements across the half-width, 0.25 % at 48."""
    b, t = 1.0, 0.075
    d = t ** 3 / (12 * (1 - POISSON ** 2))
    a, _ = pad_deflections(b, t, 0.5, 0.5, 0.375, elements=16, pad_stiffness=0.0)
    assert a == pytest.approx(b ** 4 / (384 * d), rel=0.07)


def test_a_pad_along_the_whole_pitch_is_the_plane_model_and_a_shorter_one_softens_it():
    """The pad over the whole pitch is a plane strip: its deflections do not depend on the pitch
    (to the discretisation: the triangles' diagonals differ, measured 2.1 % at 12 elements);
    a shorter pad makes the cell softer and its force lever larger (fractions in (0, 1)),
    decreasing with refinement (the corner singularity: from above)."""
    a1, b1 = pad_deflections(1.0, 0.075, 0.5, 0.5, 0.375, elements=12)
    a2, b2 = pad_deflections(1.0, 0.075, 0.25, 0.25, 0.375, elements=12)
    assert a1 == pytest.approx(a2, rel=0.06) and b1 * 0.5 == pytest.approx(b2 * 0.25, rel=0.06)  # per length
    coarse = np.array(_fractions(1.0, 0.075, 0.5, 0.375, 0.375, 8))
    fine = np.array(_fractions(1.0, 0.075, 0.5, 0.375, 0.375, 16))
    assert np.all((fine > 0) & (fine < 1)) and np.all(fine < coarse)
    with pytest.raises(BadInput, match="shorter than its pitch"):
        coupling(0.016, 0.0012, 0.008, 0.008, 0.006, elements=4)


def test_the_estimate_is_the_modelled_centre_tied_or_independent_case_at_its_corners():
    z = np.linspace(0.2375, 1.375, 201)
    magnets = 0.013 / (1.625 - z) ** 3 - 0.13 / (8 * z ** 3)
    e_m, e_g = 1.3 * (1 - z), 0.6 * (1 - z)
    p = e_m + magnets
    for c, name in (((0.0, 0.0), "modelled"), ((1.0, 0.0), "centre_tied"), ((0.0, 1.0), "independent")):
        lim = magnet_length_limits(0.75, z, p, z, e_m, z, e_g, 1.0, 1.0, coupling=c)
        assert lim.estimate == getattr(lim, name)
