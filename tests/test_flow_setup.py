"""The simulated wall laws are the screen's: the same reached paths, so the same switching pressures.

The baseline's right section folds (frame model) before its outer stop; the
screen's loop ends at the located fold (`SectionVerdict.path`), so its
closing pressure is the fold's. The quasi-static tier on the laws
`flow.setup` builds must switch at the screen's pressures: the fold's for
closing, the inner contact's for opening (a latching section releases
there, `loops`).
"""

from __future__ import annotations

import numpy as np
import pytest

from mehpp_cad.design import load_design
from mehpp_cad.flow.api import design_verdict
from mehpp_cad.flow.quasistatic import follow_branch, quasi_static_cycle
from mehpp_cad.flow.setup import FlowSettings, pump_model

from conftest import DESIGNS


@pytest.fixture(scope="module")
def baseline():
    design = load_design(DESIGNS / "baseline.toml")
    verdict = design_verdict(design)
    return verdict, pump_model(design, verdict, FlowSettings(cells_left=1, cells_right=1))


def _screen(verdict, section: str, event: str) -> float:
    (p,) = [e.pressure for e in verdict.sequence.events if e.section == section and e.event == event]
    return p


def test_the_laws_run_over_the_verdicts_reached_paths(baseline):
    verdict, model = baseline
    assert verdict.right_folds, "the baseline's right section is expected to fold (frame model)"
    for law, side in zip(model.laws, ("left", "right")):
        z, p = verdict.path(side)
        assert (law.z_in, law.z_out) == (z[0], z[-1])
        np.testing.assert_allclose(law.pressure(z), p, rtol=0, atol=1e-9 * np.max(np.abs(p)))
    (zf, pf), = verdict.right_folds
    assert model.laws[1].z_out == zf


def test_right_section_switches_at_the_screens_pressures(baseline):
    verdict, model = baseline
    law = model.laws[1]
    p_close, p_open = _screen(verdict, "right", "close"), _screen(verdict, "right", "open")
    dp = 1e-6 * abs(p_close)
    # held at the outer stop (the fold) just below p_close, through to the inner contact just above
    assert follow_branch(law, law.z_out, p_close - dp) > law.z_out - 0.01 * (law.z_out - law.z_in)
    assert follow_branch(law, law.z_out, p_close + dp) == law.z_in
    assert follow_branch(law, law.z_in, p_open + dp) == law.z_in
    assert follow_branch(law, law.z_in, p_open - dp) > law.z_out - 0.01 * (law.z_out - law.z_in)


def test_quasi_static_tier_snaps_at_the_screens_pressures(baseline):
    verdict, model = baseline
    samples = 401
    qs = quasi_static_cycle(model, samples)
    step = (model.drive.p_high - model.drive.p_low) / (samples - 1)
    z = qs.z[1]
    law = model.laws[1]
    jumps = np.nonzero(np.abs(np.diff(z)) > 0)[0]
    travel = law.z_out - law.z_in
    # the snap's path points sit at one chamber pressure: the first sample past the switch
    closing = [k for k in jumps if z[k] > law.z_out - 0.05 * travel and z[k + 1] < z[k] - 0.5 * travel / 400]
    p_snap_close = qs.p[closing[0] + 1]
    p_close = _screen(verdict, "right", "close")
    assert p_close <= p_snap_close < p_close + step
    falling = np.arange(len(qs.p)) >= np.nonzero(qs.p == qs.p.max())[0][-1]
    opening = [k for k in jumps if falling[k] and z[k] < law.z_in + 0.05 * travel
               and z[k + 1] > z[k] + 0.5 * travel / 400]
    p_snap_open = qs.p[opening[0] + 1]
    p_open = _screen(verdict, "right", "open")
    assert p_open - step < p_snap_open <= p_open
