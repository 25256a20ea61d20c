"""The periodic state of the dynamic tiers: the test on the last cycle, the warm-up's start.

The reference for a warm-started run is the plain cycle-by-cycle run of the
same chain from rest, every cycle at the run's tolerance: the warm-up (a first
cycle at a looser tolerance, never compared) may only change how many cycles
it takes to get there, not where it gets.
"""

from __future__ import annotations

import numpy as np
import pytest

from mehpp_cad.design import load_design
from mehpp_cad.flow.api import design_verdict
from mehpp_cad.flow.integrate import Periodicity, _section_scale, integrate_cycles
from mehpp_cad.flow.setup import FlowSettings, LumenLaw, pump_model

from conftest import DESIGNS

RTOL, PERIODIC_TOL = 1e-3, 1e-2


@pytest.fixture(scope="module")
def chain16():
    """The baseline's chain at 16 + 24 cells on the sealed lumen (it settles in a few cycles; on the
    default deformed lumen, whose valves leak, the baseline does not settle: test_flow_unsettled)."""
    design = load_design(DESIGNS / "baseline.toml")
    return pump_model(design, design_verdict(design), FlowSettings(cells_left=16, cells_right=24,
                                                                   lumen=LumenLaw.SEALED))


@pytest.fixture(scope="module")
def runs(chain16):
    plain = integrate_cycles(chain16, max_cycles=20, rtol=RTOL, periodic_tol=PERIODIC_TOL)
    warm = integrate_cycles(chain16, max_cycles=20, rtol=RTOL, periodic_tol=PERIODIC_TOL, warmup_cycles=1,
                            warmup_rtol=10 * RTOL)
    return plain, warm


def test_the_reported_cycle_ends_where_it_started(chain16, runs):
    """Periodic means the last cycle, the one reported, closes (its recorded start against its end)
    and pumps what the one before did."""
    n = chain16.n_cells
    scale = _section_scale(chain16)
    for run in runs:
        assert run.periodicity is Periodicity.PERIODIC
        assert np.max(np.abs(run.y_end[:n] - run.y[:n, 0])) <= PERIODIC_TOL * scale
        assert abs(run.cycles[-1].net_out - run.cycles[-2].net_out) <= PERIODIC_TOL * scale


def test_warm_up_reaches_the_plain_runs_periodic_state(chain16, runs):
    plain, warm = runs
    n = chain16.n_cells
    scale = _section_scale(chain16)
    # the warm-up cycle is never one of the two compared
    assert warm.warmup_cycles == 1 and len(warm.cycles) >= 3
    # measured: the last cycles' nets 1.6e-4 of the section's stroke apart (0.35 uL of 1609; the
    # warm run's own last two cycles differ by 1.4e-4: the cycle-to-cycle wander at rtol 1e-3),
    # the end volumes 1.9e-6-4.5e-6; the periodicity test's own tolerance is 1e-2
    assert abs(warm.cycles[-1].net_out - plain.cycles[-1].net_out) <= 1e-3 * scale
    assert np.max(np.abs(warm.y_end[:n] - plain.y_end[:n])) <= 3e-5 * scale


def test_a_step_size_underflow_is_retried_at_a_tighter_tolerance(monkeypatch):
    """Wiring: simulate_model redoes a run whose step underflows at rtol / RETRY_RTOL_FACTOR (at most
    RETRY_ATTEMPTS times), says the tolerance it ran at, and raises the underflow after the last."""
    from mehpp_cad.flow import api
    from mehpp_cad.flow.integrate import StepSizeUnderflow

    design = load_design(DESIGNS / "baseline.toml")
    model = pump_model(design, design_verdict(design), FlowSettings(cells_left=1, cells_right=1,
                                                                    lumen=LumenLaw.SEALED))
    real, tried = api.integrate_cycles, []

    def flaky(m, **kw):
        tried.append(kw["rtol"])
        if kw["rtol"] > limit:
            raise StepSizeUnderflow("step size underflow (test)")
        return real(m, **kw)

    monkeypatch.setattr(api, "integrate_cycles", flaky)
    limit = 1e-4 / api.RETRY_RTOL_FACTOR ** 1.5       # passes on the second retry
    r = api.simulate_model(model, api.Tier.LUMPED, rtol=1e-4)
    assert tried == pytest.approx([1e-4, 1e-4 / 3, 1e-4 / 9]) and r.solver_rtol == pytest.approx(1e-4 / 9)
    assert r.to_dict()["solver_rtol"] == r.solver_rtol and r.periodicity == "periodic"
    tried.clear()
    limit = 0.0                                       # never passes
    with pytest.raises(StepSizeUnderflow):
        api.simulate_model(model, api.Tier.LUMPED, rtol=1e-4)
    assert len(tried) == api.RETRY_ATTEMPTS + 1
