"""Volume conservation of the dynamic tiers: inlet minus outlet volume equals the lumen's change."""

from __future__ import annotations

import numpy as np
import pytest

from mehpp_cad.flow.drive import Drive
from mehpp_cad.flow.duct import corner_leak_conductance, line_inertance, line_resistance
from mehpp_cad.flow.fluids import fluid
from mehpp_cad.flow.integrate import integrate_cycles
from mehpp_cad.flow.network import Line, PumpModel, coupling_coefficients
from mehpp_cad.flow.wall import SectionLaw

Z0, Z_IN, Z_OUT, B, H = 4e-3, 1e-3, 5e-3, 16e-3, 3e-3
WATER = fluid("water")


def chain(cells_left: int, cells_right: int, coupled: bool) -> PumpModel:
    z = np.linspace(Z_IN, Z_OUT, 41)
    # a magnet-free wall and a bistable one (an unstable middle branch, like the magnet section)
    left = SectionLaw(z, 1.9e6 * (Z0 - z), Z0, Z_IN, Z_OUT, B, H)
    right = SectionLaw(z, 1.9e6 * (Z0 - z) + 2.5e3 * np.exp((z - Z_OUT) / 4e-4), Z0, Z_IN, Z_OUT, B, H)
    d_x, t_x = coupling_coefficients(1.69e6, 1.2e-3, 0.49, B) if coupled else (0.0, 0.0)
    line = Line(line_resistance(4e-3, 0.2, WATER.viscosity), line_inertance(4e-3, 0.2, WATER.density))
    return PumpModel(laws=(left, right), cell_law=np.array([0] * cells_left + [1] * cells_right),
                     dx=np.concatenate([np.full(cells_left, 0.02 / cells_left),
                                        np.full(cells_right, 0.03 / cells_right)]),
                     fluid=WATER, inlet=line, outlet=line, drive=Drive(8e3, 1e3, 1.0, 0.02),
                     leak=corner_leak_conductance(3e-4, WATER.viscosity), d_x=d_x, t_x=t_x,
                     section_names=("left", "right"))


@pytest.mark.parametrize("cells, coupled", [((1, 1), False), ((3, 4), True)])
def test_inlet_minus_outlet_is_the_lumen_change(cells, coupled):
    m = chain(*cells, coupled)
    run = integrate_cycles(m, max_cycles=1, rtol=1e-3, fixed=True)
    n = m.n_cells
    dv = run.y_end[:n].sum() - run.y0[:n].sum()
    q_in, q_out = run.y_end[n + 2] - run.y0[n + 2], run.y_end[n + 3] - run.y0[n + 3]
    stroke = float(np.max(m.area_rate() * (Z_OUT - Z_IN) * m.dx))
    # the stepper keeps the linear invariant sum V - Q_in + Q_out to rounding (measured ~1e-16 of the stroke)
    assert q_in - q_out - dv == pytest.approx(0.0, abs=1e-10 * stroke)
    assert run.cycles[-1].fwd_out > 1e-3 * stroke
    # the cycle records add up to the run's totals
    assert sum(c.net_in for c in run.cycles) == pytest.approx(q_in, abs=1e-12 * stroke)


def test_coupling_coefficients_from_the_galerkin_integrals():
    """D_x = D int s^2 / int s and T_x = 2 D int s'^2 / int s for s = (1 - (2y/b)^2)^2, by quadrature."""
    from scipy.integrate import quad

    b, e, t, nu = 0.016, 1.69e6, 1.2e-3, 0.49
    d = e * t**3 / (12 * (1 - nu**2))
    s = lambda y: (1 - (2 * y / b) ** 2) ** 2
    ds = lambda y: 2 * (1 - (2 * y / b) ** 2) * (-8 * y / b**2)
    i_s = quad(s, -b / 2, b / 2)[0]
    d_x, t_x = coupling_coefficients(e, t, nu, b)
    assert d_x == pytest.approx(d * quad(lambda y: s(y) ** 2, -b / 2, b / 2)[0] / i_s, rel=1e-10)
    assert t_x == pytest.approx(2 * d * quad(lambda y: ds(y) ** 2, -b / 2, b / 2)[0] / i_s, rel=1e-10)
