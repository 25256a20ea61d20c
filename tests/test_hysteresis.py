"""The quasi-static loop over a pneumatic cycle and the two-section sequence.

Closed-form switching pressures for the paper's Fig. 3 case
a_mi = a_mo = 0.1, z1 = 1.5, z_in = 0.25, z_out = 1.25:

* dp*/dz(z_out) = -1 + 3(0.1)/0.25^4 + 3(0.1)/(8 * 1.25^4) = 75.815 > 0: the
  outer stop sits on an unstable (increasing) part of p*. Outer contact holds
  while p <= p*(z_out); at p = p*(z_out) the contact force vanishes and the
  membrane must jump inward. p*(z_out) = -0.25 + 0.1/0.25^3 - 0.1/(8 * 1.25^3)
  = -0.25 + 6.4 - 0.0064 = 6.1436. The only stable branch lies between the
  extrema z = 0.47666 (max, p* = 0.50123) and z = 0.73385 (min, p* = 0.45688);
  its largest pressure 0.50123 < 6.1436, so nothing catches the jump: it goes
  straight to the inner contact. p_close = p*(z_out) = 6.1436.
* dp*/dz(z_in) = -1 + 3(0.1)/1.25^4 + 3(0.1)/(8 * 0.25^4) = 8.72 > 0: the inner
  contact is also on an unstable part. It holds while p >= p*(z_in); then the
  membrane jumps outward. p*(z_in) = 0.75 + 0.1/1.25^3 - 0.1/(8 * 0.25^3)
  = 0.75 + 0.0512 - 0.8 = 0.0012. The branch's smallest pressure 0.45688 >
  0.0012, so the jump goes straight to the outer stop. p_open = p*(z_in) = 0.0012.
* Both jumps go contact to contact: 'latching'. The loop is the rectangle
  [z_in, z_out] x [p_open, p_close]: area = 1.0 * (6.1436 - 0.0012) = 6.1424.
  p_open > 0, so at p = 0 the only state is open (it reopens by itself).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from mehpp_cad import model
from mehpp_cad.errors import BadInput
from mehpp_cad.hysteresis import (
    PowerLawCurve,
    PressureCurve,
    SampledCurve,
    hysteresis_loop,
    two_section_sequence,
)

Z1, ZIN, ZOUT = 1.5, 0.25, 1.25


def pstar(z, a, z1=Z1):
    return 1 - z + a / (z1 - z) ** 3 - a / (8 * z**3)


def coords(loop, label):
    pt = loop.point(label)
    assert pt is not None, label
    return pt.z, pt.p


def test_paper_fig3_switching_pressures_closed_form():
    loop = hysteresis_loop(PowerLawCurve(0.1, 0.1, Z1), ZIN, ZOUT)
    p_close, p_open = pstar(ZOUT, 0.1), pstar(ZIN, 0.1)
    assert p_close == pytest.approx(6.1436, abs=1e-12)
    assert p_open == pytest.approx(0.0012, abs=1e-12)
    assert loop.p_close == pytest.approx(p_close, abs=1e-10)
    assert loop.p_open == pytest.approx(p_open, abs=1e-10)
    assert loop.loop_area == pytest.approx((ZOUT - ZIN) * (p_close - p_open), abs=1e-10)
    assert loop.loop_area == pytest.approx(6.1424, abs=1e-10)
    assert loop.classification == "latching"
    assert loop.zero_pressure_state == "open" and not loop.latches_closed
    assert loop.n_jumps == 2
    # the paper's points 1-5
    assert coords(loop, "1") == (ZOUT, 0.0)
    assert coords(loop, "2") == pytest.approx((ZOUT, p_close), abs=1e-10)
    assert coords(loop, "3") == pytest.approx((ZIN, p_close), abs=1e-10)
    assert coords(loop, "4") == pytest.approx((ZIN, p_open), abs=1e-10)
    assert coords(loop, "5") == pytest.approx((ZOUT, p_open), abs=1e-10)
    assert [pt.point for pt in loop.path if pt.point] == ["1", "2", "3", "4", "5"]
    assert np.all(np.isfinite(loop.dense_z)) and np.all(np.isfinite(loop.dense_p))
    assert loop.dense_z[-1] == ZOUT and loop.dense_p[-1] == 0.0   # closed cycle


def test_linear_spring_has_no_hysteresis():
    loop = hysteresis_loop(PowerLawCurve(0.0, 0.0, Z1), ZIN, ZOUT)
    assert loop.p_close == pytest.approx(1 - ZIN, abs=1e-12)
    assert loop.p_open == pytest.approx(1 - ZIN, abs=1e-12)
    assert loop.p_outer_reached == pytest.approx(1 - ZOUT, abs=1e-12)
    assert loop.classification == "no_hysteresis" and loop.n_jumps == 0
    assert loop.loop_area < 1e-12
    assert coords(loop, "1") == (1.0, 0.0)         # the natural height, free
    # z = 1 - p clipped to the contacts, all along the dense path
    np.testing.assert_allclose(loop.dense_z, np.clip(1 - loop.dense_p, ZIN, ZOUT), atol=1e-12)


def test_start_state_on_the_stop_when_natural_height_is_beyond_it():
    loop = hysteresis_loop(PowerLawCurve(0.0, 0.0, Z1), ZIN, 0.9)
    assert coords(loop, "1") == (0.9, 0.0)
    assert loop.p_outer_release == pytest.approx(0.1, abs=1e-12)
    # a curve in other units: the rest height is a parameter (a = 0 spring is p = 1 - z)
    z = np.linspace(2.0, 8.0, 40)
    loop = hysteresis_loop(SampledCurve(z, 5.0 - z), 2.5, 7.5, z_rest=5.0)
    assert coords(loop, "1") == pytest.approx((5.0, 0.0), abs=1e-12)
    assert loop.p_close == pytest.approx(2.5, abs=1e-12) and loop.classification == "no_hysteresis"


def test_interior_branch_catches_the_outer_release():
    # z_out = 0.8 lies right of the min (0.7339): p*(0.8) = 0.46713 lies between the
    # branch's min 0.45688 and max 0.50123, so the release jump lands on the branch;
    # the lumen closes at the branch's end (the max), opens at p*(z_in) (straight to z_out).
    a, zo = 0.1, 0.8
    loop = hysteresis_loop(PowerLawCurve(a, a, Z1), ZIN, zo)
    ext = model.extrema(a, a, Z1)
    p_rel = pstar(zo, a)
    assert float(ext.p_min) < p_rel < float(ext.p_max)
    assert loop.classification == "hysteresis_interior_branch"
    assert loop.p_outer_release == pytest.approx(p_rel, abs=1e-12)
    assert loop.p_close == pytest.approx(float(ext.p_max), abs=1e-10)
    assert loop.p_open == pytest.approx(pstar(ZIN, a), abs=1e-10)
    land = next(pt for pt in loop.path if pt.event.startswith("land_on_branch"))
    assert float(ext.z_max) < land.z < float(ext.z_min)
    assert pstar(land.z, a) == pytest.approx(p_rel, abs=1e-12)
    assert coords(loop, "2") == pytest.approx((float(ext.z_max), float(ext.p_max)), abs=1e-10)
    # area from the pieces: jump in, branch up to the max, jump to z_in, jump back out
    integral = (p_rel * (land.z - zo) + quad(lambda z: pstar(z, a), land.z, float(ext.z_max),
                                             epsabs=1e-14, epsrel=1e-14)[0]
                + float(ext.p_max) * (ZIN - float(ext.z_max)) + pstar(ZIN, a) * (zo - ZIN))
    assert loop.loop_area == pytest.approx(abs(integral), abs=1e-10)
    assert loop.loop_area == pytest.approx(0.2674549136, abs=1e-9)


def test_stable_outer_stop_releases_smoothly():
    # z_out = 0.7 is inside the stable branch: leaving the stop is not a jump
    loop = hysteresis_loop(PowerLawCurve(0.1, 0.1, Z1), ZIN, 0.7)
    assert not any(pt.event.startswith("land_on_branch") for pt in loop.path)
    assert loop.p_close == pytest.approx(0.501231821132125, abs=1e-10)
    assert loop.n_jumps == 2 and loop.classification == "hysteresis_interior_branch"


@pytest.mark.parametrize("a, zo", [(0.1, 1.25), (0.1, 0.8), (0.05, 1.25), (0.05, 0.9), (0.0, 1.25),
                                   (0.2, 1.25)])
def test_sampled_curve_reproduces_the_exact_loop(a, zo):
    exact = hysteresis_loop(PowerLawCurve(a, a, Z1), ZIN, zo)
    # samples that do not contain the contacts, so values there are interpolated
    z = np.linspace(ZIN - 0.0123, zo + 0.0117, 1500)
    sampled = hysteresis_loop(SampledCurve(z, pstar(z, a)), ZIN, zo, exact.p_max, exact.p_min)
    assert sampled.classification == exact.classification
    # measured: at most 1.3e-10 (p_close and area of a = 0.2, the spline's interpolation error
    # at the interpolated contact), 3e-12 on p_open
    assert sampled.p_close == pytest.approx(exact.p_close, abs=5e-10)
    assert sampled.p_open == pytest.approx(exact.p_open, abs=2e-11)
    assert sampled.loop_area == pytest.approx(exact.loop_area, abs=5e-10)
    assert [pt.point for pt in sampled.path] == [pt.point for pt in exact.path]


def test_switching_pressures_continuous_across_a_crit():
    ac = float(model.a_crit(1.0, Z1))
    for zo in (ZOUT, 0.8, 0.62):
        a = ac * np.linspace(0.97, 1.03, 61)
        pc = np.array([hysteresis_loop(PowerLawCurve(x, x, Z1), ZIN, zo).p_close for x in a])
        po = np.array([hysteresis_loop(PowerLawCurve(x, x, Z1), ZIN, zo).p_open for x in a])
        # Lipschitz in a: steps no larger than a few times |dp*/da| ~ 1/(z1-z)^3 + 1/(8z^3) at the contacts
        bound = 3 * (1 / (Z1 - zo) ** 3 + 1 / (8 * ZIN**3)) * (a[1] - a[0])
        assert np.max(np.abs(np.diff(pc))) < bound, zo
        assert np.max(np.abs(np.diff(po))) < bound, zo
        left = hysteresis_loop(PowerLawCurve(ac * (1 - 1e-9), ac * (1 - 1e-9), Z1), ZIN, zo)
        right = hysteresis_loop(PowerLawCurve(ac * (1 + 1e-9), ac * (1 + 1e-9), Z1), ZIN, zo)
        assert abs(left.p_close - right.p_close) < 1e-6 and abs(left.p_open - right.p_open) < 1e-6


def test_above_a_crit_the_contacts_latch():
    # p* increasing everywhere: every free state is unstable, the membrane sits on one
    # contact or the other; bistable at p = 0 when p*(z_in) < 0 < p*(z_out)
    loop = hysteresis_loop(PowerLawCurve(0.2, 0.2, Z1), ZIN, ZOUT)
    assert loop.classification == "latching"
    assert loop.p_close == pytest.approx(pstar(ZOUT, 0.2), abs=1e-10)
    assert loop.p_open == pytest.approx(pstar(ZIN, 0.2), abs=1e-10)
    assert loop.p_open < 0 and loop.latches_closed and loop.zero_pressure_state == "bistable"


def test_bistable_rest_state_reports_the_periodic_cycle():
    # a_mi = 4, a_mo = 12, z1 = 4: from z = 1 at p = 0 the net force is inward
    # (p*(1) = 12/27 - 4/8 < 0), the membrane relaxes onto the inner contact; but
    # p*(z_out) = 0.0712 > 0 keeps it open once opened. The periodic cycle starts open.
    a_mi, a_mo, z1 = 4.0, 12.0, 4.0
    assert model.p_star(1.0, a_mi, a_mo, z1) < 0 < model.p_star(ZOUT, a_mi, a_mo, z1)
    loop = hysteresis_loop(PowerLawCurve(a_mi, a_mo, z1), ZIN, ZOUT)
    assert not loop.from_rest
    assert coords(loop, "1") == (ZOUT, 0.0)
    assert loop.p_close == pytest.approx(float(model.p_star(ZOUT, a_mi, a_mo, z1)), abs=1e-10)
    assert loop.p_open == pytest.approx(float(model.p_star(ZIN, a_mi, a_mo, z1)), abs=1e-10)
    assert loop.classification == "latching" and loop.zero_pressure_state == "bistable"
    assert hysteresis_loop(PowerLawCurve(0.1, 0.1, Z1), ZIN, ZOUT).from_rest


def test_cycle_that_does_not_reach_closing():
    loop = hysteresis_loop(PowerLawCurve(0.1, 0.1, Z1), ZIN, ZOUT, p_max=1.0, p_min=-1.0)
    assert loop.p_close is None and loop.classification == "does_not_close"
    assert loop.loop_area == 0.0


@pytest.mark.parametrize("kwargs, key", [
    ({"z_in": 0.5, "z_out": 0.5}, "z_out"),
    ({"z_in": -0.1}, "z_in"),
    ({"z_out": 1.6}, "z1"),
    ({"p_max": -1.0}, "p_max"),
    ({"p_min": 0.5}, "p_min"),
    ({"p_max": float("nan")}, "p_max"),
])
def test_loop_bad_inputs(kwargs, key):
    with pytest.raises(BadInput) as exc:
        hysteresis_loop(PowerLawCurve(0.1, 0.1, Z1), **kwargs)
    assert exc.value.key == key


def test_power_law_curve_validates():
    with pytest.raises(BadInput) as exc:
        PowerLawCurve(-0.1, 0.1, Z1)
    assert exc.value.key == "a_mi"
    with pytest.raises(BadInput):
        SampledCurve([0, 1, 1, 2], [0, 1, 2, 3])
    curve = SampledCurve(np.linspace(0.2, 1.3, 50), np.linspace(0.2, 1.3, 50))
    with pytest.raises(BadInput):
        curve.p(1.5)  # no extrapolation


@settings(max_examples=150, deadline=None)
@given(a=st.floats(0.0, 10.0), ratio=st.floats(0.01, 100.0), z1=st.floats(1.26, 5.0))
def test_loop_properties(a, ratio, z1):
    loop = hysteresis_loop(PowerLawCurve(a, ratio * a, z1), ZIN, ZOUT)
    assert np.all(np.isfinite(loop.dense_z)) and np.all(np.isfinite(loop.dense_p))
    assert np.all((loop.dense_z >= ZIN) & (loop.dense_z <= ZOUT))
    assert loop.p_close is not None and loop.p_open is not None   # default range reaches both
    for v in (loop.p_close, loop.p_open, loop.loop_area, loop.p_max, loop.p_min):
        assert math.isfinite(v)
    assert loop.p_close >= loop.p_open - 1e-12                  # a loop never runs backwards
    assert loop.p_max > loop.p_close and loop.p_min < loop.p_open
    # the loop lies between the extreme switching pressures (not the cycle's p_max/p_min)
    switching = [pt.p for pt in loop.path if pt.event not in ("start", "p_max", "p_min", "p_end")]
    assert loop.loop_area <= (ZOUT - ZIN) * (max(switching) - min(switching)) + 1e-9
    if loop.classification == "latching":
        assert loop.loop_area == pytest.approx((ZOUT - ZIN) * (loop.p_close - loop.p_open),
                                               rel=1e-9, abs=1e-12)
    labels = [pt.point for pt in loop.path if pt.point]
    if loop.zero_pressure_state == "closed":   # closed at rest: opens first, recloses on the way back
        assert labels == ["1", "4", "5", "2", "3"] and loop.p_close <= 0
    else:
        assert labels == ["1", "2", "3", "4", "5"]
    # every interior resting point is an equilibrium: p = p*(z) there
    for pt in loop.path:
        if ZIN < pt.z < ZOUT and pt.event not in ("start",):
            assert float(loop.curve.p(pt.z)) == pytest.approx(pt.p, rel=1e-8, abs=1e-9)


# --------------------------------------------------------------------------- two sections

def paper_pair(right_zout=ZOUT):
    right = hysteresis_loop(PowerLawCurve(0.1, 0.1, Z1), ZIN, right_zout)
    left = hysteresis_loop(PowerLawCurve(0.0, 0.0, Z1), ZIN, right_zout)
    return right, left


def test_two_section_paper_sequence_is_peristaltic_left_to_right():
    right, left = paper_pair()
    v = two_section_sequence(right, left)
    assert v.closing_order == ["left", "right"] and v.opening_order == ["left", "right"]
    assert v.peristaltic and v.direction == "left_to_right"
    assert [(e.section, e.event) for e in v.events] == [
        ("left", "close"), ("right", "close"), ("left", "open"), ("right", "open")]
    p_c, p_o = 6.1436, 0.0012          # last to close: right at p*(z_out); last to open: right
    c, h = (p_c + p_o) / 2, (p_c - p_o) / 2
    assert v.p_high == pytest.approx(c + 1.2 * h, abs=1e-10)   # 6.75784
    assert v.p_low == pytest.approx(c - 1.2 * h, abs=1e-10)    # -0.61304
    assert v.p_high == pytest.approx(6.75784, abs=1e-10) and v.p_low == pytest.approx(-0.61304, abs=1e-10)


def test_two_section_mirror_and_scales():
    right, left = paper_pair()
    v = two_section_sequence(left, right)  # design on the left
    assert v.peristaltic and v.direction == "right_to_left"
    v = two_section_sequence(right, left, right_scale=1000.0, left_scale=2000.0, safety_factor=1.0)
    assert [e.pressure for e in v.events] == pytest.approx([1500.0, 6143.6, 1500.0, 1.2], abs=1e-7)
    assert v.p_high == pytest.approx(6143.6, abs=1e-7) and v.p_low == pytest.approx(1.2, abs=1e-7)


def test_two_section_not_peristaltic_cases():
    right, left = paper_pair(0.7)   # right closes at 0.501 < 0.75: right first, but left opens first
    v = two_section_sequence(right, left)
    assert v.closing_order == ["right", "left"] and v.opening_order == ["left", "right"]
    assert not v.peristaltic and v.direction == "none"
    same = two_section_sequence(left, left)
    assert not same.peristaltic and "same pressure" in same.reason
    assert same.p_high > 0.75 > same.p_low
    with pytest.raises(BadInput) as exc:
        two_section_sequence(right, left, safety_factor=0.5)
    assert exc.value.key == "safety_factor"
