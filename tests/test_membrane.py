"""Membrane stiffness against independent references and the calibration round trip."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate

from mehpp_cad.design import design_from_dict
from mehpp_cad.membrane import (RING_FLATTENING, bending_stiffness, membrane_stiffness,
                                strip_stiffness)

from conftest import circular_raw, load_raw, set_dotted


def clamped_strip_midspan_fd(p: float, d: float, b: float, n: int = 400) -> float:
    """Mid-span deflection of a clamped strip, D w'''' = p, by finite differences."""
    h = b / n
    m = n - 1  # interior nodes; w = 0 at both ends, w' = 0 by ghost nodes w_-1 = w_1
    a = np.zeros((m, m))
    stencil = [1, -4, 6, -4, 1]
    for i in range(m):
        for k, c in enumerate(stencil):
            j = i + k - 2
            if 0 <= j < m:
                a[i, j] += c
            elif j == -2 or j == m + 1:  # ghost beyond a clamped end mirrors node 0/m-1
                a[i, 0 if j == -2 else m - 1] += c
    w = np.linalg.solve(a, np.full(m, p * h**4 / d))
    return float(w[m // 2])


def test_strip_stiffness_matches_beam_equation():
    e, t, nu, b = 1.69e6, 1.6e-3, 0.49, 10e-3
    d = bending_stiffness(e, t, nu)
    assert d == pytest.approx(e * t**3 / (12 * (1 - nu**2)), rel=1e-15)
    p = 1000.0
    w = clamped_strip_midspan_fd(p, d, b)
    assert strip_stiffness(d, b) == pytest.approx(p / w, rel=2e-4)


def test_ring_coefficient_by_castigliano():
    # Ring under two opposite loads P: M(phi) = P R / 2 (cos phi - 2/pi) over each
    # quarter; the load-line deflection is 4 int M dM/dP R dphi / EI.
    val, _ = integrate.quad(lambda f: (np.cos(f) - 2 / np.pi) ** 2, 0, np.pi / 2)
    assert RING_FLATTENING == pytest.approx(val, rel=1e-12)


def test_baseline_stiffness_value():
    ms = membrane_stiffness(design_from_dict(load_raw()))
    d = bending_stiffness(1.6898e6, 1.2e-3, 0.49)
    assert ms.source == "plate_strip"
    assert ms.k_e == pytest.approx(384 * d / 16e-3**4, rel=1e-4)
    assert ms.deflection_ratio == pytest.approx((4.0 - 0.95) / 1.2)
    assert "beyond the small-deflection range" in ms.note


def test_calibration_round_trips():
    raw = load_raw()
    k_model = membrane_stiffness(design_from_dict(raw)).k_e
    w_mm = 0.5
    p_kpa = k_model * w_mm * 1e-3 / 1e3
    raw = set_dotted(raw, "stiffness.calibration_pressure_kpa", p_kpa)
    raw = set_dotted(raw, "stiffness.calibration_deflection_mm", w_mm)
    ms = membrane_stiffness(design_from_dict(raw))
    assert ms.source == "calibration"
    assert ms.k_e == pytest.approx(k_model, rel=1e-12)


def test_override_and_modulus_override():
    raw = load_raw()
    ms = membrane_stiffness(design_from_dict(set_dotted(raw, "stiffness.k_e_kpa_per_mm", 12.5)))
    assert (ms.source, ms.k_e) == ("override", pytest.approx(12.5e6))
    base = membrane_stiffness(design_from_dict(raw)).k_e
    doubled = membrane_stiffness(design_from_dict(
        set_dotted(raw, "stiffness.youngs_modulus_mpa", 2 * 1.6898))).k_e
    assert doubled == pytest.approx(2 * base, rel=1e-4)


def test_circular_lumen_uses_the_ring_model():
    raw = circular_raw()
    design = design_from_dict(raw)
    ms = membrane_stiffness(design)
    r = design.geometry.lumen_half_opening + 0.6e-3
    d = bending_stiffness(1.6898e6, 1.2e-3, 0.49)
    assert ms.source == "ring"
    assert ms.k_e == pytest.approx(d / (RING_FLATTENING * r**4), rel=1e-4)
