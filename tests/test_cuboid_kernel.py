"""The compiled Akoun-Yonnet kernel (magnets/cuboid_kernel.py): its symmetry shortcuts
against the plain 64-term sum in 80-bit arithmetic, rows against single calls, and the
numpy sum it replaced (REGRESSION PINS, tests/data/force_pins.json, written at f72b460 by
scripts/pin_forces.py).

Why the pins are held to the old sum's rounding and not to 1e-12: the old numpy sum
itself differs from the 80-bit value by up to 1.3e-8 relative (a 0.1 mm cube beside a
50 mm one) and by 7e-11 on the baseline's far array terms (measured here and printed), so
any other float64 evaluation of the formula -- including this kernel, whose own error is
of the same size -- differs from it by that much. The array curves the screen uses differ
by at most 3.3e-12 of their largest value (measured).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mehpp_cad.magnets import analytic_cuboid, cuboid_force_with_error
from mehpp_cad.magnets.analytic_cuboid import cuboid_force_rows

from akoun_reference import akoun_sum_80, exact_longdouble

PINS = json.loads((Path(__file__).parent / "data" / "force_pins.json").read_text())
EPS = np.finfo(float).eps


def _kernel(hs, ht, off):
    return analytic_cuboid._closed_form(np.asarray(hs, float)[None], np.asarray(ht, float)[None],
                                        np.asarray(off, float)[None])[0]


def _cases(kind: str, seed: int, n: int = 40):
    """(hs, ht, offsets (n, 3)) in scaled units (largest side 1) for one branch of the kernel."""
    rng = np.random.default_rng(seed)
    hs, ht = rng.uniform(0.05, 0.5, 3), rng.uniform(0.05, 0.5, 3)
    if kind.endswith("equal"):
        ht = hs.copy()                  # coincident corner coordinates are merged
    hs[np.argmax(hs)] = 0.5
    off = rng.normal(size=(n, 3)) * rng.choice([0.7, 2.0, 6.0], size=(n, 1))
    off[:, 2] = np.where(off[:, 2] < 0, -1, 1) * (np.abs(off[:, 2]) + hs[2] + ht[2])
    off[:4, 2] = np.array([1, -1, 1, -1]) * (hs[2] + ht[2])           # touching faces
    if kind.startswith("coaxial"):
        off[:, :2] = 0.0
    elif kind.startswith("lateral"):
        off[:, 1] = 0.0
    return hs, ht, off


@pytest.mark.parametrize("kind", ["coaxial", "coaxial_equal", "lateral", "lateral_equal", "general",
                                  "general_equal"])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_each_branch_matches_the_plain_sum_in_80_bits(kind, seed):
    hs, ht, off = _cases(kind, seed)
    f = _kernel(hs, ht, off)
    ref = akoun_sum_80(hs, ht, off)
    norm = np.linalg.norm(ref, axis=1)
    actual = np.linalg.norm(f - ref, axis=1) / norm
    _, est = cuboid_force_with_error(2 * hs, 2 * ht, 1.0, 1.0, off, method="exact")
    # the documented rounding model: estimate >= 5 x actual (as for the plain sum)
    assert np.all(est >= 5 * actual), (actual / est).max()
    if kind.startswith("coaxial"):
        assert np.all(f[:, :2] == 0.0)        # F_x, F_y cancel exactly on the axis
    elif kind.startswith("lateral"):
        assert np.all(f[:, 1] == 0.0)         # F_y cancels exactly for beta = 0


def test_rows_equal_single_calls_bit_for_bit():
    rng = np.random.default_rng(4)
    ds, dt = rng.uniform(1, 8, (5, 3)) * 1e-3, rng.uniform(1, 8, (5, 3)) * 1e-3
    off = rng.normal(size=(5, 7, 3)) * 10e-3
    off[..., 2] = np.abs(off[..., 2]) + 8e-3
    off[:, 0, :2] = 0.0
    off[:, 1, 1] = 0.0
    off[0, 2] = [0, 0, 300e-3]              # far: the far-field branch
    js, jt = rng.uniform(0.5, 1.5, 5), rng.uniform(-1.5, 1.5, 5)
    f, e = cuboid_force_rows(ds, dt, js, jt, off)
    for d in range(5):
        fd, ed = cuboid_force_with_error(ds[d], dt[d], js[d], jt[d], off[d])
        np.testing.assert_array_equal(f[d], fd)
        np.testing.assert_array_equal(e[d], ed)


def test_pair_forces_hold_the_numpy_sums_pins_within_its_rounding():
    worst = 0.0
    for c in PINS["pairs"]:
        off = np.array(c["offsets"])
        f, err = cuboid_force_with_error(c["dim_source"], c["dim_target"], c["j_source"], c["j_target"], off)
        old = np.array(c["force"])
        ref = exact_longdouble(np.array(c["dim_source"]), np.array(c["dim_target"]), c["j_source"],
                               c["j_target"], off)
        norm = np.linalg.norm(ref, axis=1)
        old_error = np.linalg.norm(old - ref, axis=1) / norm
        new_error = np.linalg.norm(f - ref, axis=1) / norm
        # the kernel moves a force by no more than its stated error, and its own error is of
        # the old sum's size: over a case at most 5 x the old's largest (measured 3.0 x)
        assert np.all(np.linalg.norm(f - old, axis=1) / norm <= err)
        assert new_error.max() <= 5 * old_error.max() + 1e-15
        np.testing.assert_allclose(err, c["rel_error"], rtol=1e-7)
        worst = max(worst, float(new_error.max() / old_error.max()))
    print(f"\nworst kernel error / old sum's error (80-bit reference, per case): {worst:.2f}")


def test_screen_curves_hold_the_numpy_sums_pins():
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    from pin_forces import curve_designs

    from mehpp_cad.screen import _unit, magnet_curves_batch

    designs = curve_designs()
    assert [d.content_hash for d in designs] == [p["hash"] for p in PINS["curves"]]
    worst = 0.0
    for pin, c in zip(PINS["curves"], magnet_curves_batch([_unit(d) for d in designs])):
        np.testing.assert_array_equal(c.z, pin["z"])
        assert c.method == pin["method"]
        assert c.rel_error_estimate == pytest.approx(pin["rel_error_estimate"], rel=1e-6)
        for key in ("closing", "opening"):
            old = np.array(pin[key])
            worst = max(worst, float(np.max(np.abs(getattr(c, key) - old)) / np.max(np.abs(old))))
    print(f"\nworst change of a curve, relative to its largest value: {worst:.1e}")
    # measured 3.3e-12 (the old sum's own rounding, see the module docstring)
    assert worst <= 1e-11
