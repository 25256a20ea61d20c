"""The quasi-static limit of the flow model against a closed form, and the pump's symmetry.

Ideal sections: P(z) rises linearly from p_open at z_in to p_close at z_out, so
every interior point is unstable and each section only moves by snapping
(closing at p_close, opening at p_open) while the other one rests at a stop.
In the slow-drive limit a snap of section k is a volume source at its node
that the resistive network splits between the reservoirs; with the upwind
face rule the share reaching the outlet is written out below by hand for the
four snaps of a peristaltic cycle (left closes, right closes, left opens,
right opens) and integrated over the snapping section's height by quad.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from mehpp_cad.flow.drive import Drive
from mehpp_cad.flow.duct import duct_shape_factor, line_inertance, rect_duct_conductance
from mehpp_cad.flow.fluids import fluid
from mehpp_cad.flow.integrate import integrate_cycles
from mehpp_cad.flow.network import Line, PumpModel
from mehpp_cad.flow.quasistatic import quasi_static_cycle
from mehpp_cad.flow.wall import SectionLaw

Z0, Z_IN, Z_OUT, B, H = 4e-3, 1e-3, 5e-3, 16e-3, 3e-3
WATER = fluid("water")


def ideal_law(p_open: float, p_close: float) -> SectionLaw:
    z = np.linspace(Z_IN, Z_OUT, 21)
    return SectionLaw(z, p_open + (p_close - p_open) * (z - Z_IN) / (Z_OUT - Z_IN), Z0, Z_IN, Z_OUT, B, H)


def ideal_model(frequency: float = 0.05, r_line: float = 4e6, inertance: float = 1e2,
                leak: float = 1e-16) -> PumpModel:
    # left closes first (3 kPa) and opens first (2.5 kPa); right closes at 4, opens at 1 kPa
    laws = (ideal_law(2.5e3, 3e3), ideal_law(1e3, 4e3))
    return PumpModel(laws=laws, cell_law=np.array([0, 1]), dx=np.array([0.02, 0.03]), fluid=WATER,
                     inlet=Line(r_line, inertance), outlet=Line(1.5 * r_line, inertance),
                     drive=Drive(5e3, 0.0, frequency, 0.4 / frequency), leak=leak, section_names=("left", "right"))


def closed_form(model: PumpModel) -> float:
    """Net outlet volume per cycle (m^3) of the ideal pump in the quasi-static limit."""
    mu = model.fluid.viscosity
    dx1, dx2 = model.dx
    mid = 0.5 * (dx1 + dx2)
    r_in, r_out = model.inlet.resistance, model.outlet.resistance
    law = model.laws[0]

    def g(z):
        return rect_duct_conductance(B, 2 * 8 / 15 * (z - Z_IN), mu) + model.leak

    g_open, g_closed = g(Z_OUT), g(Z_IN)
    dvdz = [law.area_rate * dx1, law.area_rate * dx2]

    def left_out(z):    # left pushes out, right open at its stop
        a, m, c = r_in + 0.5 * dx1 / g(z), mid / g(z), r_out + 0.5 * dx2 / g_open
        return a / (a + m + c)

    def right_out(z):   # right pushes out, left closed
        a, m, c = r_in + 0.5 * dx1 / g_closed, mid / g(z), r_out + 0.5 * dx2 / g(z)
        return (a + m) / (a + m + c)

    def left_in(z):     # left draws in, right closed
        a, m, c = r_in, mid / g_closed, r_out
        return a / (a + m + c)

    def right_in(z):    # right draws in, left open
        a, m, c = r_in, mid / g_open, r_out
        return (a + m) / (a + m + c)

    kw = dict(limit=200, epsabs=0, epsrel=1e-12)
    v = quad(left_out, Z_IN, Z_OUT, **kw)[0] * dvdz[0]
    v += quad(right_out, Z_IN, Z_OUT, **kw)[0] * dvdz[1]
    v -= quad(left_in, Z_IN, Z_OUT, **kw)[0] * dvdz[0]
    v -= quad(right_in, Z_IN, Z_OUT, **kw)[0] * dvdz[1]
    return v


def test_duct_shape_factor_against_the_classical_values():
    # square duct: f Re = 56.91 (Shah & London 1978), i.e. G = 0.42173 b^4 / (12 mu)
    assert duct_shape_factor(1.0) == pytest.approx(0.421731, abs=2e-6)
    # the slit limit and the first correction 1 - 0.630 a (White 2006)
    assert duct_shape_factor(1e-6) == pytest.approx(1.0, abs=1e-6)
    assert duct_shape_factor(0.05) == pytest.approx(1 - 192 / np.pi**5 * 0.05 * 1.0045237627, rel=1e-9)


def test_quasi_static_cycle_matches_the_closed_form():
    m = ideal_model()
    ref = closed_form(m)
    qs = quasi_static_cycle(m)
    # measured relative error 2e-4 (the midpoint rule along the snaps)
    assert qs.net_out == pytest.approx(ref, rel=1e-3)
    assert ref > 0.1 * qs.strokes.max()


def test_no_magnets_pumps_nothing_by_symmetry():
    """Both sections magnet-free (the same stable law), mirror-symmetric chain: zero net volume."""
    z = np.linspace(Z_IN, Z_OUT, 21)
    law = SectionLaw(z, 2e6 * (Z0 - z), Z0, Z_IN, Z_OUT, B, H)
    m = PumpModel(laws=(law, law), cell_law=np.array([0, 1]), dx=np.array([0.025, 0.025]), fluid=WATER,
                  inlet=Line(3e7, line_inertance(4e-3, 0.2, WATER.density)),
                  outlet=Line(3e7, line_inertance(4e-3, 0.2, WATER.density)),
                  drive=Drive(6e3, 1e3, 1.0, 0.02), leak=1e-14, section_names=("left", "right"))
    qs = quasi_static_cycle(m)
    assert abs(qs.net_out) <= 1e-9 * qs.strokes.max()
    # the dynamic lumped tier, from rest: the mirror makes q_out(t) = -q_in(t) at every instant,
    # so the outlet's net is minus the inlet's in every cycle (measured: exactly, 0.0, at rtol
    # 1e-4 and 1e-5: the stepper's arithmetic is mirror-symmetric; the bound is rounding's)
    run = integrate_cycles(m, max_cycles=1, rtol=1e-5, fixed=True)
    stroke = qs.strokes.max()
    for c in run.cycles:
        assert c.net_out == pytest.approx(-c.net_in, abs=1e-6 * stroke)
    assert run.cycles[-1].fwd_out > 0.1 * stroke
