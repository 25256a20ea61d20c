"""The pump as a chain of cells between two lines: the state equations (SI).

The tube along x is cut into cells, each of one section (its `SectionLaw`),
with length dx_i; the state is each cell's lumen volume V_i = A(z_i) dx_i, the
inlet and outlet line flows q_in, q_out (m^3/s, positive left to right), and
accumulated quantities that feed nothing back (the volumes through each line,
their forward parts, the pneumatic and hydraulic work).

Wall. Each cell's fluid pressure follows from its height (the wall is in
equilibrium; its inertia is negligible at these frequencies):

    p_i = p_c(t) - P_k(z_i) - C_i,    C = (T_x D2 - D_x D4) w,  w = z - z0.

Axial coupling, derived: the wall is a plate of bending stiffness
D = E t^3 / (12 (1 - nu^2)) with deflection w(x, y) = w_c(x) s(y) in the
section's shape s = (1 - (2y/b)^2)^2. Galerkin-projecting D grad^4 w = q on s
(weight s, over y) gives D [w_c'''' int s^2 + 2 w_c'' int s s'' + w_c int s s''''] =
(load) int s. The last term is the section's own stiffness (384 D / b^4, in
the section law already); the first two are the coupling along x, with
int s s'' = -int s'^2:

    D_x = D int s^2 / int s = (16/21) D,    T_x = 2 D int s'^2 / int s = (128/7) D / b^2,

so a short-wavelength ripple costs (D_x k^4 + T_x k^2) w: it is what makes the
chain well posed where dP/dz > 0 (there the section alone is unstable and,
without it, neighbouring cells would snap independently at any scale). No
membrane prestress is assumed; the magnet inclusion's extra stiffness along
x is neglected. D2 is the 3-point second difference on the (possibly
non-uniform) cell centres and D4 = D2 D2, with zero deflection in one ghost
cell beyond each end (the flanges: w = w'' = 0 there). The lumped tier
(one cell per section) has no coupling.

Fluid. Lubrication flow between cell centres, q_{i+1/2} = G_up (p_i - p_{i+1}) /
((dx_i + dx_{i+1}) / 2), G a cell's lumen conductance (`SectionLaw.conductance`: the
deformed lumen's table, or the duct conductance of its gap plus the leak floor, `duct`),
taken from the upstream cell (the one the flow leaves). Why
upwind: the lubrication equation degenerates (G ~ H^3) where the lumen is
closed, and a closed cell must be able to refill from an open neighbour
(an opening front moves into it, as in the porous-medium equation) while a
closed cell still seals against flow *through* it; with the harmonic mean of
the two cells a closed cell could never reopen. A sealed cell is pushed open
when the fluid pressure upstream exceeds p_c - P(z_in), the seal pressure.
Against Shapiro, Jaffrin & Weinberg's mean flow of a prescribed wave the
scheme converges at second order in dx (`shapiro`, tests).
Exact continuity dV_i/dt = q_{i-1/2} -
q_{i+1/2}. The lines: I dq/dt = (pressure drop) - (R + half-cell) q between the
reservoirs (p_in at the inlet, p_out = back-pressure at the outlet) and the end
cells. Since V_i are states and every flow leaves one volume and enters
another, sum V_i - Q_in + Q_out is a linear invariant, which BDF conserves to
rounding.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import sparse

from ..membrane import bending_stiffness
from .drive import Drive
from .fluids import Fluid
from .wall import SectionLaw

__all__ = ["Line", "PumpModel", "coupling_coefficients", "N_EXTRA"]

#: q_in, q_out, Q_in, Q_out, Q_in forward, Q_out forward, pneumatic work, hydraulic work
N_EXTRA = 8


def coupling_coefficients(youngs_modulus: float, thickness: float, poisson_ratio: float,
                          b: float) -> tuple[float, float]:
    """(D_x (N m), T_x (N/m)) of the axial coupling; see the module docstring."""
    d = bending_stiffness(youngs_modulus, thickness, poisson_ratio)
    return 16.0 / 21.0 * d, 128.0 / 7.0 * d / b**2


@dataclass(frozen=True)
class Line:
    """A tubing line: laminar resistance R (Pa s/m^3) and inertance I (Pa s^2/m^3), both > 0.

    reynolds_per_flow: Re / |q| = 4 rho / (pi d mu) (s/m^3); the dynamic tiers raise the
    resistance above R by the turbulent friction factor where Re is large (`kernel`);
    0 keeps the line laminar at any flow.
    """

    resistance: float
    inertance: float
    reynolds_per_flow: float = 0.0


@dataclass(frozen=True)
class PumpModel:
    """Cells from inlet to outlet, their laws, the lines, reservoirs and drive (SI).

    laws: the distinct section laws; cell_law: index into laws per cell;
    dx: cell lengths (m); d_x, t_x: coupling coefficients (0 for none);
    leak: the leak-floor conductance (m^4/(Pa s)); p_in, p_out: reservoir
    pressures (Pa, gauge; p_out - p_in is the back-pressure); upwind_width:
    the pressure difference (Pa) over which the face conductance blends from
    one cell's to the other's (a smooth upwind, so Newton sees a smooth
    Jacobian); wall_damping: c_w (Pa s/m), the wall's viscous resistance to
    moving, p_c - p = P(z) + C - c_w dz/dt (0: the elastic wall; only the
    dynamic tiers' stepper, `kernel`, has it).
    """

    laws: tuple[SectionLaw, ...]
    cell_law: np.ndarray
    dx: np.ndarray
    fluid: Fluid
    inlet: Line
    outlet: Line
    drive: Drive
    leak: float
    d_x: float = 0.0
    t_x: float = 0.0
    p_in: float = 0.0
    p_out: float = 0.0
    section_names: tuple[str, ...] = ()
    upwind_width: float = 10.0
    wall_damping: float = 0.0
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def n_cells(self) -> int:
        return len(self.dx)

    def _per_cell(self, attr: str) -> np.ndarray:
        key = "cell_" + attr
        if key not in self._cache:
            self._cache[key] = np.array([getattr(self.laws[k], attr) for k in self.cell_law], float)
        return self._cache[key]

    def coupling_matrix(self) -> sparse.csr_matrix:
        """K with C = K w (Pa/m): T_x D2 - D_x D2 D2 on the cell centres, ghost w = 0."""
        if "K" not in self._cache:
            n = self.n_cells
            x = np.cumsum(self.dx) - self.dx / 2
            xg = np.concatenate([[x[0] - self.dx[0]], x, [x[-1] + self.dx[-1]]])
            d2 = sparse.lil_matrix((n, n))
            for i in range(n):
                hl, hr = xg[i + 1] - xg[i], xg[i + 2] - xg[i + 1]
                cl, cr = 2.0 / (hl * (hl + hr)), 2.0 / (hr * (hl + hr))
                d2[i, i] = -(cl + cr)
                if i > 0:
                    d2[i, i - 1] = cl
                if i < n - 1:
                    d2[i, i + 1] = cr
            d2 = d2.tocsr()
            self._cache["K"] = (self.t_x * d2 - self.d_x * (d2 @ d2)).tocsr()
        return self._cache["K"]

    def area_rate(self) -> np.ndarray:
        return self._per_cell("area_rate")

    def heights(self, volumes: np.ndarray) -> np.ndarray:
        """z_i (m) from V_i (m^3), for states (N,) or (N, M)."""
        a = volumes / (self.dx if volumes.ndim == 1 else self.dx[:, None])
        z0, b, h = self._per_cell("z0"), self._per_cell("b"), self._per_cell("h")
        rate = self.area_rate()
        if volumes.ndim == 2:
            z0, b, h, rate = z0[:, None], b[:, None], h[:, None], rate[:, None]
        return z0 - (2.0 * b * h - a) / rate

    def volumes(self, z: np.ndarray) -> np.ndarray:
        """V_i (m^3) from z_i (m); z (N,) or (N, M)."""
        z0, b, h = self._per_cell("z0"), self._per_cell("b"), self._per_cell("h")
        rate, dx = self.area_rate(), self.dx
        if z.ndim == 2:
            z0, b, h, rate, dx = z0[:, None], b[:, None], h[:, None], rate[:, None], dx[:, None]
        return (2.0 * b * h - rate * (z0 - z)) * dx

    def valve_ratios(self) -> dict[str, float | None]:
        """Per section: its resistance closed (its length over its conductance at touchdown, z_in,
        with the leak floor where that applies) over the larger line's resistance. A section acts as
        a valve where this is >> 1 (the stroke of the other then leaves through the line, not back
        through it); >> is what the default lumen law finds the free tube's corner lobes do not give.
        None for a section that conducts nothing when closed (no leak floor: a perfect valve)."""
        line = max(self.inlet.resistance, self.outlet.resistance)
        names = self.section_names or tuple(f"s{k}" for k in range(len(self.laws)))
        out = {}
        for k, (law, name) in enumerate(zip(self.laws, names)):
            g = float(self._lumen_conductance(law, np.array(law.z_in)))
            length = float(self.dx[self.cell_law == k].sum())
            out[name] = length / g / line if g > 0 else None
        return out

    def _masks(self) -> list[np.ndarray]:
        if "masks" not in self._cache:
            self._cache["masks"] = [self.cell_law == k for k in range(len(self.laws))]
        return self._cache["masks"]

    def wall_pressure(self, z: np.ndarray) -> np.ndarray:
        """P_k(z_i): the section laws per cell (Pa); z (N,) or (M, N)."""
        if len(self.laws) == 1:
            return self.laws[0].pressure(z)
        out = np.empty_like(z)
        for law, m in zip(self.laws, self._masks()):
            out[..., m] = law.pressure(z[..., m])
        return out

    def fluid_pressure(self, t: float, z: np.ndarray) -> np.ndarray:
        """p_i (Pa) at time t for heights z (N,)."""
        w = z - self._per_cell("z0")
        c = self.coupling_matrix() @ w if (self.d_x or self.t_x) else 0.0
        return self.drive.pressure(t) - self.wall_pressure(z) - c

    def conductance(self, z: np.ndarray) -> np.ndarray:
        """G_i (m^4/(Pa s)) per cell: each law's lumen conductance (`SectionLaw.conductance`), plus
        the leak floor where it is the equivalent duct's."""
        g = np.empty_like(np.asarray(z, float))
        for law, m in zip(self.laws, self._masks()):
            g[..., m] = self._lumen_conductance(law, z[..., m])
        return g

    def _lumen_conductance(self, law: SectionLaw, z: np.ndarray) -> np.ndarray:
        """One law's G(z) (m^4/(Pa s)) in this fluid, with the leak floor where its G is the duct's."""
        return law.conductance(z, self.fluid.viscosity) + (0.0 if law.tabulated_conductance else self.leak)

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """dy/dt for y = [V_1..V_N, q_in, q_out, Q_in, Q_out, Qf_in, Qf_out, W_pn, W_hy]."""
        n = self.n_cells
        v, q_in, q_out = y[:n], y[n], y[n + 1]
        z = self.heights(v)
        p = self.fluid_pressure(t, z)
        g = self.conductance(z)
        # upwind face conductance: the gap a flow comes from (see the module docstring)
        dp = p[:-1] - p[1:]
        w = 0.5 * (1.0 + np.tanh(dp / self.upwind_width))
        g_face = w * g[:-1] + (1.0 - w) * g[1:]
        q = dp * g_face / (0.5 * (self.dx[:-1] + self.dx[1:]))
        flux = np.concatenate([[q_in], q, [q_out]])
        dv = flux[:-1] - flux[1:]
        # a flow leaving an end cell crosses its half length; one entering it comes from the line
        r_in = self.inlet.resistance + (0.5 * self.dx[0] / g[0] if q_in < 0.0 else 0.0)
        r_out = self.outlet.resistance + (0.5 * self.dx[-1] / g[-1] if q_out > 0.0 else 0.0)
        dq_in = (self.p_in - p[0] - r_in * q_in) / self.inlet.inertance
        dq_out = (p[-1] - self.p_out - r_out * q_out) / self.outlet.inertance
        pc = float(self.drive.pressure(t))
        out = np.empty(n + N_EXTRA)
        out[:n] = dv
        out[n:] = (dq_in, dq_out, q_in, q_out, max(q_in, 0.0), max(q_out, 0.0),
                   -pc * dv.sum(), self.p_out * q_out - self.p_in * q_in)
        return out

    def invariant(self, y: np.ndarray) -> np.ndarray:
        """sum V - Q_in + Q_out (m^3): constant in exact arithmetic; y (n+8,) or (n+8, M)."""
        n = self.n_cells
        return y[:n].sum(axis=0) - y[n + 2] + y[n + 3]
