"""Leaky valves (the default deformed lumen): the valve ratios, what a run that does not settle
reports, and what the leak does to the quasi-static net against the sealed lumen's."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from mehpp_cad.design import load_design
from mehpp_cad.flow.api import Tier, design_verdict, simulate, simulate_model
from mehpp_cad.flow.duct import corner_leak_conductance
from mehpp_cad.flow.setup import FlowSettings, LumenLaw, pump_model
from mehpp_cad.section.geometry import section_geometry
from mehpp_cad.section.models import lumen_conductances

from conftest import DESIGNS


@pytest.fixture(scope="module")
def baseline():
    d = load_design(DESIGNS / "baseline.toml")
    return d, design_verdict(d, "frame")


def test_valve_ratios_from_the_lumen_at_touchdown_and_hagen_poiseuille(baseline):
    d, v = baseline
    m = pump_model(d, v, FlowSettings())
    mu, tube = m.fluid.viscosity, FlowSettings().tubing
    r_line = 128 * mu * tube.inlet_length / (math.pi * tube.inner_diameter**4)
    for side, length in (("left", d.channel.left_length), ("right", d.channel.right_length)):
        g = section_geometry(d, with_magnet=side == "right")
        z_in = float(v.path(side)[0][0])
        f = None
        if side == "right":
            from mehpp_cad.flow.setup import _magnet_force
            f = _magnet_force(d, np.array([z_in]))
        g_mu = lumen_conductances(g, np.array([z_in]), f)[0][0]
        assert m.valve_ratios()[side] == pytest.approx(length * mu / g_mu / r_line, rel=1e-9)
    # the free tube's corner lobes: far from a valve (measured 0.039 and 0.088)
    assert max(m.valve_ratios().values()) < 0.5
    # the sealed lumen's corner-channel floor is a valve by orders of magnitude
    sealed = pump_model(d, v, FlowSettings(lumen=LumenLaw.SEALED))
    floor = corner_leak_conductance(0.25 * d.channel.membrane_thickness, mu)
    assert sealed.valve_ratios()["left"] == pytest.approx(d.channel.left_length / floor / r_line, rel=1e-9)
    assert min(sealed.valve_ratios().values()) > 1e3


def test_an_unsettled_run_reports_the_mean_of_its_last_cycles(baseline):
    d, v = baseline
    m = pump_model(d, v, FlowSettings(cells_left=1, cells_right=1))
    r = simulate_model(m, Tier.LUMPED, d.name)
    if r.periodicity != "not_reached":
        pytest.skip("the lumped baseline settled")     # measured: it does not in 60 cycles
    tail = r.run.cycles[-r.averaged_cycles:]
    assert r.averaged_cycles == len(r.run.cycles) // 2
    assert r.net_out == pytest.approx(np.mean([c.net_out for c in tail]), rel=1e-12)
    assert r.fwd_in == pytest.approx(np.mean([c.fwd_in for c in tail]), rel=1e-12)
    assert r.net_range == (min(c.net_out for c in tail), max(c.net_out for c in tail))
    assert r.net_range[0] <= r.net_out <= r.net_range[1]
    assert r.to_dict()["net_volume_range_ul"] == pytest.approx([x * 1e9 for x in r.net_range])


def test_the_leak_takes_the_quasi_static_net_to_near_zero(baseline):
    """The same sections and strokes; only the closed sections' conductance differs: sealed, the
    stroke splits by the lines (net 47 % of the stroke), leaking at 4-9 % of a line's resistance
    back through the closed section instead (measured 1.0 %)."""
    d, v = baseline
    leak = simulate(d, FlowSettings(), Tier.QUASI_STATIC, v)
    sealed = simulate(d, FlowSettings(lumen=LumenLaw.SEALED), Tier.QUASI_STATIC, v)
    stroke = sum(sealed.displaced.values())
    assert sum(leak.displaced.values()) == pytest.approx(stroke, rel=1e-12)
    assert sealed.net_out > 0.3 * stroke
    assert abs(leak.net_out) < 0.05 * stroke


def test_a_section_without_a_leak_is_a_perfect_valve_not_inf():
    import json

    from test_flow_volume import chain

    m = replace(chain(1, 1, False), leak=0.0, _cache={})
    ratios = m.valve_ratios()
    assert ratios == {"left": None, "right": None}
    json.dumps(ratios, allow_nan=False)


def test_a_period_2_run_reports_the_mean_of_its_two_cycles():
    """random22 of the flow_tiers bench alternated -384 and +383 uL between tiers: each reported one
    cycle of a period-2 state. The pair's mean is what the pump moves per cycle."""
    from mehpp_cad.flow import api
    from mehpp_cad.flow.integrate import CycleRecord, Periodicity

    class Run:
        periodicity = Periodicity.PERIOD_2
        cycles = [CycleRecord(index=k, net_in=v, net_out=v, fwd_in=abs(v), fwd_out=abs(v), pneumatic_work=1.0,
                              hydraulic_work=0.0) for k, v in enumerate([9.0, 5.0, -3.0, 5.0, -3.0])]

    rec, n, span = api._reported_cycle(Run())
    assert n == 2 and rec.net_out == pytest.approx(1.0) and span == (-3.0, 5.0)


def test_a_damped_wall_settles_and_valves_from_wider_tubing_pump(baseline):
    """The baseline's cycles wander only on an undamped wall: at a loss factor of 0.1 its cells tier
    reaches a periodic state (in 5-6 cycles), pumping a trace with the default 4 mm tubing (valve
    ratios 0.039 / 0.088) and a seventh of its stroke with 12 mm tubing, whose ratios (x 81, as d^4)
    make the closed sections valves (README: The lumen's conductance). Measured on these coarse
    4 + 6 cells: 6.4 uL of a 4488 uL stroke (0.14 %) and 622 of 4529 uL (14 %); on the default
    cells 4.3 and 527 uL. The claim is the settling and the valves' effect, not the volume."""
    from mehpp_cad.flow.setup import Tubing

    d, v = baseline
    nets = {}
    for mm in (4.0, 12.0):
        s = FlowSettings(wall_loss_factor=0.1, tubing=Tubing(inner_diameter=mm * 1e-3), cells_left=4, cells_right=6)
        m = pump_model(d, v, s)
        r = simulate_model(m, Tier.CELLS, "baseline", max_cycles=40)
        stroke = sum(r.displaced.values())
        assert r.periodicity == "periodic", (mm, r.periodicity)
        nets[mm] = r.net_out / stroke
        if mm == 12.0:
            assert min(m.valve_ratios().values()) > 1.0
    assert abs(nets[4.0]) < 0.01 and nets[12.0] > 0.05
