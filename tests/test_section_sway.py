"""The tube-sway estimate against an independent brute-force beam eigenvalue and hand arithmetic."""

from __future__ import annotations

import numpy as np
import pytest

from mehpp_cad.errors import BadInput
from mehpp_cad.section.sway import CLAMPED_BETA_L, tube_sway_margin


def test_clamped_beam_constant_against_finite_differences():
    """EI w'''' = k w, w = w' = 0 at both ends: the lowest k is EI (beta L)^4 / L^4. Central
    differences on 800 intervals (ghost nodes for w' = 0) give it to O(h^2): measured 1.3e-5 (5.2e-5 at 400)."""
    n, L = 800, 1.0
    h = L / n
    m = n - 1                                    # interior nodes
    a = np.zeros((m, m))
    stencil = np.array([1.0, -4.0, 6.0, -4.0, 1.0])
    for i in range(m):
        for k, c in zip(range(i - 2, i + 3), stencil):
            if 0 <= k < m:
                a[i, k] += c
    a[0, 0] += 1.0                               # clamped: the ghost node mirrors the first interior one
    a[-1, -1] += 1.0
    lowest = np.linalg.eigvalsh(a / h ** 4)[0]
    assert lowest == pytest.approx(CLAMPED_BETA_L ** 4, rel=6e-5)


def test_sway_margin_by_hand():
    """A 16 x 6.1 mm lumen, 1.2 mm wall, E = 1.69 MPa, 30 mm long, 3 stations: the box's
    I = (18.4 * 8.5^3 - 16 * 6.1^3) / 12 mm^4; shear over the two 1.2 x 8.5 mm side walls."""
    E, nu, L = 1.69e6, 0.49, 0.030
    r = tube_sway_margin(0.016, 0.00305, 0.0012, E, nu, L, 3, np.array([0.0, 500.0, 1500.0]))
    inertia = (18.4 * 8.5 ** 3 - 16 * 6.1 ** 3) / 12 * 1e-12
    beta = CLAMPED_BETA_L / L
    k_bend = E * inertia * beta ** 4
    k_shear = E / (2 * (1 + nu)) * 2 * 1.2e-3 * 8.5e-3 * beta ** 2
    assert r.k_bend == pytest.approx(k_bend, rel=1e-12) and r.k_shear == pytest.approx(k_shear, rel=1e-12)
    assert r.k_crit == pytest.approx(k_bend * k_shear / (k_bend + k_shear), rel=1e-12)
    assert np.allclose(r.k_magnets, 2 * 3 * np.array([0.0, 500.0, 1500.0]) / L, rtol=1e-12)
    assert r.margin[0] == 1e12 and r.margin[2] == pytest.approx(r.k_crit / (6 * 1500.0 / L), rel=1e-12)


@pytest.mark.parametrize("args", [(0.0, 0.003, 0.001, 1e6, 0.49, 0.03, 3), (0.016, 0.003, 0.001, 1e6, 0.5, 0.03, 3),
                                  (0.016, 0.003, 0.001, 1e6, 0.49, 0.03, 0)])
def test_sway_margin_refuses_bad_input(args):
    with pytest.raises(BadInput):
        tube_sway_margin(*args, np.ones(2))


def test_sway_margin_of_arrays_is_the_margin_of_each_design():
    """Arrays (D,) of designs give each design's scalar estimate exactly (the verdict's chunk path)."""
    rng = np.random.default_rng(2)
    D = 16
    args = [rng.uniform(0.008, 0.024, D), rng.uniform(0.001, 0.004, D), rng.uniform(0.0008, 0.002, D),
            10 ** rng.uniform(5, 7, D), rng.uniform(0.3, 0.49, D), rng.uniform(0.02, 0.1, D),
            rng.integers(1, 8, D)]
    slope = rng.uniform(-100.0, 3000.0, D)
    r = tube_sway_margin(*args, slope)
    for i in range(D):
        one = tube_sway_margin(*(float(a[i]) if a.dtype.kind == "f" else int(a[i]) for a in args), slope[i:i + 1])
        assert (r.k_crit[i], r.k_magnets[i], r.margin[i]) == (one.k_crit, one.k_magnets[0], one.margin[0])
    with pytest.raises(BadInput):
        tube_sway_margin(*args[:4], np.full(D, 0.5), *args[5:], slope)
