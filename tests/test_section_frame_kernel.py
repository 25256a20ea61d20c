"""The frame model's compiled kernel (section/frame_kernel.py).

REGRESSION PINS, not physics: the values below were printed by the numpy
implementation of the frame model that the kernel replaced (commit 07dffa5),
so they hold the kernel to that code (measured agreement 2e-13 relative on the
shipped designs and 20 random designs, 1e-9 asserted). The physics is checked
against independent references in test_section_frame.py, unchanged.
"""

from __future__ import annotations

import numpy as np
import pytest

from mehpp_cad import screen as sc
from mehpp_cad.design import load_design
from mehpp_cad.section.frame import frame_section_reach
from mehpp_cad.section.geometry import section_geometry
from mehpp_cad.verdict import net_force_per_length

from conftest import DESIGNS

#: (right section, left section) at every 5th of the screen's 41 heights, Pa, under the
#: design's own magnet forces; 0 where the right section's path folded (not reached)
PINS = {
    "baseline": (
        [-1635.71092101264, 794.898879335462, 1532.45457968464, 1835.31912358715, 2244.0100784896,
         3114.7115495548, 4823.65433107626, 8904.63915691654, 0.0],
        [1939.1369592211, 1551.57302754818, 1197.42687362258, 857.87370483581, 514.347716346227,
         145.371479872936, -278.127152088802, -801.351566327135, -1503.66244907822]),
    "too_strong": (
        [-930.843964865399, 6467.37431090775, 10433.409786877, 13002.4115642866, 15056.4642127176,
         17224.1731333677, 20379.4099017343, 27505.7506295727, 0.0],
        [3921.87323199467, 3317.25672970055, 2748.38166531606, 2199.69587453008, 1656.06553970227,
         1101.56520323706, 518.018987945872, -116.98450779428, -833.059803867121]),
}

#: heights the right section's path reached (of 41) before it folds
REACHED = {"baseline": 39, "too_strong": 40}

#: a synthetic net magnet force (see below), 9 heights over [z_in, z_out]
PINS_SYNTHETIC = {
    "baseline": (
        [2148.53817760751, 1629.82998270924, 1153.4724738728, 686.350626118726, 304.484445631208,
         87.0226441852605, -171.253721777661, -516.782366597636, -1036.13895473128],
        [1939.1369592211, 1551.57302754818, 1197.42687362258, 857.87370483581, 514.347716346227,
         145.371479872936, -278.127152088802, -801.351566327135, -1503.66244907822]),
    "paper": (
        [4629.75036632186, 3803.99771119274, 3018.25112140369, 2232.88592985407, 1395.00773604389,
         428.763767283074, 0.0, -346.19276895477, -873.155383347647],
        [4441.48484275607, 3654.60727026051, 2936.21278558006, 2250.96605362621, 1563.19479536935,
         831.432570312828, 0.0, -1016.08328462532, -2361.16331373738]),
    "too_strong": (
        [14106.2192572009, 12915.2108765056, 11510.5812908922, 9775.72956306981, 7600.8094002023,
         4888.37905379653, 1541.31961498174, -223.928230221942, -1671.42681918766],
        [3921.87323199467, 3317.25672970055, 2748.38166531606, 2199.69587453008, 1656.06553970227,
         1101.56520323706, 518.018987945872, -116.98450779428, -833.059803867121]),
}

REL = 1e-9   # of the curve's largest |p|; measured 2e-13


def _close(p: np.ndarray, pin: list[float]) -> None:
    pin_a = np.array(pin)
    assert np.max(np.abs(p - pin_a)) <= REL * np.max(np.abs(pin_a))


@pytest.mark.parametrize("name", sorted(PINS))
def test_regression_pin_real_magnet_forces_with_halvings_and_a_fold(name):
    # the right sections' paths here halve steps (the pocket contact) and fold before z_out
    d = load_design(DESIGNS / f"{name}.toml")
    c = sc.magnet_curves_batch([d], "auto", 1e-3)[0]
    f = net_force_per_length(d, c.closing, c.opening)
    r, left = section_geometry(d, True), section_geometry(d, False)
    p, ok = frame_section_reach([r, left], np.stack([c.z, c.z]), np.stack([f, 0 * f]))
    assert ok[0].sum() == REACHED[name] and ok[0, :REACHED[name]].all() and ok[1].all()
    _close(p[0, ::5], PINS[name][0])
    _close(p[1, ::5], PINS[name][1])


@pytest.mark.parametrize("name", sorted(PINS_SYNTHETIC))
def test_regression_pin_synthetic_force(name):
    d = load_design(DESIGNS / f"{name}.toml")
    r, left = section_geometry(d, True), section_geometry(d, False)
    z = np.linspace(r.z_in, r.z_out, 9)
    # 0 at z0, outward above: a share of the wall's bending scale E t^3 / b^2 (N/m)
    f = 2.0 * (z - r.z0) / (r.z_out - r.z_in) * r.youngs_modulus * r.thickness**3 / r.lumen_width**2
    p, ok = frame_section_reach([r, left], np.stack([z, z]), np.stack([f, 0 * f]))
    assert ok.all()
    _close(p[0], PINS_SYNTHETIC[name][0])
    _close(p[1], PINS_SYNTHETIC[name][1])


def test_rows_do_not_depend_on_their_batch():
    d = load_design(DESIGNS / "baseline.toml")
    c = sc.magnet_curves_batch([d], "auto", 1e-3)[0]
    f = net_force_per_length(d, c.closing, c.opening)
    r, left = section_geometry(d, True), section_geometry(d, False)
    alone = frame_section_reach([r], c.z[None, :], f[None, :])[0]
    batch = frame_section_reach([left, r, r], np.stack([c.z] * 3), np.stack([0 * f, f, 0.5 * f]))[0]
    assert np.array_equal(alone[0], batch[1])
