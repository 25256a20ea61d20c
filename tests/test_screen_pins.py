"""The default (frame) screen against its REGRESSION PINS (tests/data/screen_pins.json:
the code's own output at d90d630, re-written when the frame began to locate its folds (see
scripts/pin_screen_pressures.py, which writes them), on 120
seeded random designs: speed work (batching, vectorised loops, the frame's driver) must
not move the switching pressures beyond the stated tolerance, nor which designs screen.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mehpp_cad.bench.section import random_designs
from mehpp_cad.screen import screen_batch_or_errors

PINS = json.loads((Path(__file__).parent / "data" / "screen_pins.json").read_text())
KEYS = ("right.p_close_kpa", "right.p_open_kpa", "left.p_close_kpa", "left.p_open_kpa")
#: relative to the design's left closing pressure (a near-zero opening pressure has no
#: relative scale of its own); see the measured change in the test
TOL = 1e-6


def _value(r, key):
    s = r.section
    side, what = key.split(".")
    loop = s.right if side == "right" else s.left
    return s.kpa(loop.p_close if what == "p_close_kpa" else loop.p_open)


@pytest.fixture(scope="module")
def screened():
    designs = random_designs(PINS["n"], seed=PINS["seed"])
    # batched as a sweep chunk would be (the pins were screened one by one)
    return designs, screen_batch_or_errors(designs)


def test_the_pins_are_of_these_designs(screened):
    designs, _ = screened
    assert [d.content_hash for d in designs] == [p["hash"] for p in PINS["designs"]]


def test_switching_pressures_hold_their_pins(screened):
    _, results = screened
    worst = 0.0
    for pin, r in zip(PINS["designs"], results):
        assert (pin["error"] is None) == (not isinstance(r, Exception)), pin["name"]
        if pin["error"] is not None:
            continue
        scale = abs(pin["left.p_close_kpa"])
        for key in KEYS:
            if pin[key] is None:
                assert _value(r, key) is None, (pin["name"], key)
                continue
            worst = max(worst, abs(_value(r, key) - pin[key]) / scale)
        assert str(r.section.right.classification) == pin["right.classification"], pin["name"]
        assert r.section.sequence.peristaltic == pin["peristaltic"], pin["name"]
        assert r.section.k_secant == pytest.approx(pin["k_secant"], rel=TOL)
    # measured: 1e-14 after the batched loops (own not-a-knot solve, rounding only); TOL
    # leaves room for the frame driver's changes (error-controlled, stated in frame.py)
    assert worst <= TOL, worst
