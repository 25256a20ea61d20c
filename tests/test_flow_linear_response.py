"""The dynamic tier's small-amplitude response against the analytic lumped R-C-I circuit.

One cell with a linear wall P = k (z0 - z) (compliance C = dV/dp = A' dx / k)
between two equal lines (R, I) and reservoirs at 0: by the mirror q_out = -q_in
= -Q, and

    I dQ/dt + R Q + (V - V0) / C = -p_c(t),   dV/dt = 2 Q,

so each harmonic of the drive gives Q_n = -U_n / (i w I + R + 2 / (i w C)). A
damped wall (p_c - p = P(z) - c_w dz/dt) adds the series resistance 2 R_w,
R_w = c_w / (A' dx), to the compliance branch. The
lumen is wide and open (its half-cell resistance is 8e-5 of R), so the cell's
own resistance, the only nonlinearity left, is negligible. The run starts on
the analytic periodic state and must stay on it for a cycle.
"""

from __future__ import annotations

import numpy as np
import pytest

from mehpp_cad.flow.drive import Drive
from mehpp_cad.flow.fluids import fluid
from mehpp_cad.flow.integrate import integrate_cycles
from mehpp_cad.flow.network import N_EXTRA, Line, PumpModel
from mehpp_cad.flow.wall import SectionLaw


@pytest.mark.parametrize("damping", [0.0, 2.0e4])
def test_one_cell_follows_the_rci_circuit(damping):
    z0, h, b, dx, k = 0.01, 0.01, 0.05, 0.02, 1.35e6
    z = np.linspace(z0 - h, z0 + 0.005, 11)
    law = SectionLaw(z, k * (z0 - z), z0, z0 - h, z0 + 0.005, b, h)
    r, inert = 3e7, 1.6e7
    drive = Drive(1000.0, 0.0, 1.0, 0.05)
    m = PumpModel(laws=(law,), cell_law=np.array([0]), dx=np.array([dx]), fluid=fluid("water"),
                  inlet=Line(r, inert), outlet=Line(r, inert), drive=drive, leak=0.0, wall_damping=damping)
    c = law.area_rate * dx / k
    r_w = damping / (law.area_rate * dx)
    # drive harmonics by FFT of the sampled trapezoid wave
    n = 2**14
    ts = np.arange(n) / n * drive.period
    u = np.fft.rfft(drive.pressure(ts)) / n
    w = 2 * np.pi * np.arange(u.size) / drive.period
    hq = np.zeros(u.size, complex)
    hq[1:] = -1.0 / (1j * w[1:] * inert + r + 2.0 * r_w + 2.0 / (1j * w[1:] * c))
    qn = hq * u
    vn = np.zeros(u.size, complex)
    vn[1:] = 2 * qn[1:] / (1j * w[1:])
    v0 = float(m.volumes(np.array([z0]))[0]) - c * u[0].real

    def analytic(t):
        e = np.exp(1j * np.outer(t, w))
        # rfft halves: real signal = c0 + 2 Re sum_{n>=1} c_n e^{i w t}
        return (2 * (e[:, 1:] @ qn[1:]).real, v0 + 2 * (e[:, 1:] @ vn[1:]).real)

    q_a, v_a = analytic(np.array([0.0]))
    y0 = np.zeros(1 + N_EXTRA)
    y0[0], y0[1], y0[2] = v_a[0], q_a[0], -q_a[0]
    run = integrate_cycles(m, max_cycles=1, rtol=1e-7, fixed=True, y0=y0)
    q_a, v_a = analytic(run.t)
    q_amp = np.max(np.abs(q_a))
    v_amp = np.max(v_a) - np.min(v_a)
    # measured at rtol 1e-7: flow 1.8e-5 (damped 1.3e-5) of its amplitude, volume 5.4e-6 of its swing
    assert np.max(np.abs(run.y[1] - q_a)) < 2e-4 * q_amp
    assert np.max(np.abs(run.y[0] - v_a)) < 6e-5 * v_amp
    assert np.max(np.abs(run.y[2] + q_a)) < 2e-4 * q_amp
