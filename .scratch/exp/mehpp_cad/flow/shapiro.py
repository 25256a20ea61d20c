"""The fluid scheme alone against Shapiro, Jaffrin & Weinberg (J. Fluid Mech. 37:799, 1969).

A planar channel (gap H, width b >> H, so the duct bracket is 1) whose walls
carry a prescribed sinusoidal wave H(x, t) = 2 a (1 + phi sin(2 pi (x - c t) /
lambda)), with both ends at the same reservoir pressure (zero pressure rise).
Lubrication theory in the wave frame gives the time-mean flow per unit width

    Q / b = 2 a c * 3 phi^2 / (2 + phi^2)

(SJW's Theta = 3 phi^2 / (2 + phi^2) at Delta p = 0). Here the same network
and upwind face rule as the pump's (`quasistatic.outlet_volumes`, which
solves the resistive network for given cell sources) get the wall's exact
cell-averaged gaps and volume rates at M instants over a period, and the
outlet flow is averaged (the midpoint rule, spectrally accurate for a
periodic integrand), so the only error is the scheme's in x.
"""

from __future__ import annotations

import numpy as np

from .drive import Drive
from .fluids import fluid
from .network import Line, PumpModel
from .quasistatic import outlet_volumes
from .wall import SHAPE_MEAN, SectionLaw

__all__ = ["sjw_mean_flow", "scheme_mean_flow"]


def sjw_mean_flow(a: float, phi: float, c: float) -> float:
    """SJW's time-mean flow per unit width (m^2/s) at zero pressure rise."""
    return 2.0 * a * c * 3.0 * phi**2 / (2.0 + phi**2)


def scheme_mean_flow(cells_per_wave: int, waves: int = 2, phi: float = 0.5, a: float = 1e-4,
                     wavelength: float = 0.02, c: float = 0.02, instants: int = 64) -> float:
    """The network's time-mean outlet flow per unit width (m^2/s) for the prescribed wave."""
    b = 1e5 * a                           # slit: the duct bracket 1 - 0.63 H / b is 1 - 1e-5
    z_in, z0 = 0.0, 1.0                   # any heights: only the gap H enters the fluid scheme
    law = SectionLaw(np.array([z_in, 2.0]), np.array([0.0, 0.0]), z0, z_in, 2.0, b, 1.0)
    n = cells_per_wave * waves
    dx = wavelength / cells_per_wave
    water = fluid("water")
    g_cell = b * (2 * a) ** 3 / (12 * water.viscosity) / dx
    tiny = Line(1e-9 / g_cell, 1.0)       # reservoirs at the ends, no line in between
    model = PumpModel(laws=(law,), cell_law=np.zeros(n, int), dx=np.full(n, dx), fluid=water,
                      inlet=tiny, outlet=tiny, drive=Drive(1.0, 0.0, 1.0, 0.1), leak=0.0)
    k = 2 * np.pi / wavelength
    x_lo = np.arange(n) * dx
    period = wavelength / c
    t = (np.arange(instants) + 0.5) / instants * period
    ph_lo = k * (x_lo[None, :] - c * t[:, None])
    ph_hi = ph_lo + k * dx
    # exact cell averages of H and of dH/dt
    h_mean = 2 * a * (1 + phi * (np.cos(ph_lo) - np.cos(ph_hi)) / (k * dx))
    dh_dt = 2 * a * phi * c * (np.sin(ph_lo) - np.sin(ph_hi)) / dx   # d/dt of the cell mean
    z = z_in + h_mean / (2 * SHAPE_MEAN)
    dv = b * dx * dh_dt                   # volume rates (m^3/s) as the network's sources
    q_out = outlet_volumes(model, z, dv)
    return float(q_out.mean() / b)
