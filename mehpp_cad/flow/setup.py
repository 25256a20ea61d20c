"""A `PumpModel` from a design, its section verdict and the flow settings (SI inside).

The right (magnet) and left (magnet-free) sections' laws are the verdict's
sampled curves p_right(z), p_left(z) over their reached paths, ending at a
located fold where the section model's path folds (`SectionVerdict.path`, the
path the screen's loops run on; the section model is a black box here);
the left section is upstream (the inlet reservoir is on its side), as the
verdict's left_to_right direction means. Drive levels default to the
verdict's controller levels p_high, p_low.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, replace

import numpy as np

from ..design import Design
from ..errors import BadInput
from ..section.geometry import CrossSection, section_geometry
from ..verdict import SectionVerdict
from ..wall_damping import MAX_LOSS_FACTOR, LossFactor, LossFactorSource, design_loss_factor
from .drive import Drive
from .duct import corner_leak_conductance, line_inertance, line_resistance
from .fluids import Fluid, fluid as fluid_preset
from .network import Line, PumpModel, coupling_coefficients
from .wall import SectionLaw

__all__ = ["LumenLaw", "Tubing", "FlowSettings", "pump_model", "section_laws", "contact_stiffness", "DEFAULT_CELL_LENGTH",
           "COARSE_CELL_LENGTH", "default_cells", "cells_settings", "check_settings", "check_tubing_mm",
           "TUBING_BOUNDS_MM"]

#: the cells tier's default cell length (m): on the baseline (20 + 30 mm sections, 32 + 48 cells)
#: the net volume per cycle is within 0.3 % of 48 + 72 and 64 + 96 cells' (bench simulate); coarser
#: chains do not resolve the wall's bending boundary layers at the collars and the junction, about
#: (D_x / |dP/dz|)^(1/4) ~ 1-5 mm long (16 + 24 cells: 4 % low; 8 + 12: 15 % high)
DEFAULT_CELL_LENGTH = 0.625e-3
#: the cells tier's cell length where many runs are needed (the report's curves, sweeps' flow
#: columns): twice the default, under half its CPU, its net volume per cycle within a few per cent
#: of the default's stroke and its ranking of designs the default's (bench flow_tiers,
#: "cells-coarse"); the one-state tiers are far from both
COARSE_CELL_LENGTH = 2 * DEFAULT_CELL_LENGTH


def default_cells(design: Design, cell_length: float = DEFAULT_CELL_LENGTH) -> tuple[int, int]:
    """(left, right) cell counts of the cells tier: each section cut into cells of at most cell_length."""
    ch = design.channel
    return (max(1, math.ceil(ch.left_length / cell_length - 1e-9)),
            max(1, math.ceil(ch.right_length / cell_length - 1e-9)))


def cells_settings(design: Design, settings: "FlowSettings | None" = None,
                   cell_length: float = DEFAULT_CELL_LENGTH) -> "FlowSettings":
    """settings (default `FlowSettings()`) with the cells tier's counts for this design: each
    section cut into cells of at most cell_length (m)."""
    left, right = default_cells(design, cell_length)
    return replace(FlowSettings() if settings is None else settings, cells_left=left, cells_right=right)


#: the tubing sizes the user may give (mm): (low, high, why), for `check_tubing_mm`. The inner
#: diameter runs from micro-bore tubing to 1-inch hose (the pump's own fluid barbs,
#: housing.fluid_barb_od_mm = 5 mm, take about 4 mm); each line's length from a stub over the hose
#: barb (barb_length_mm is 8 mm) to 5 m (the lines are rigid in the model: a longer soft line is
#: outside it anyway)
TUBING_BOUNDS_MM = {"inner_diameter": (0.5, 25.0, "micro-bore tubing to 1-inch hose"),
                    "length": (10.0, 5000.0, "a stub over the hose barb to a 5 m line")}


def check_tubing_mm(key: str, value: float, size: str) -> float:
    """A tubing size (mm) within TUBING_BOUNDS_MM[size] ("inner_diameter" or "length"); returns it,
    or BadInput(key, value, rule) naming the range and why."""
    low, high, why = TUBING_BOUNDS_MM[size]
    if not (math.isfinite(value) and low <= value <= high):
        raise BadInput(key, value, f"must be from {low:g} to {high:g} mm ({why})")
    return value


class LumenLaw(enum.Enum):
    """How the flow takes the lumen's hydraulic conductance (README: The lumen's shape)."""

    #: the exact Poiseuille conductance of the section model's deformed lumen (frame and FE laws;
    #: the linear model keeps its duct), held at its touchdown value past touchdown: the corner
    #: lobes stay open (no squeeze of them, no fold of the side walls: a leak bound from above)
    DEFORMED = "deformed"
    #: an equivalent rectangle of the lumen's area, closed at touchdown but for the corner-channel
    #: leak floor: the valves seal at touchdown (the FE's lumen does not: a leak bound from below)
    SEALED = "sealed"


@dataclass(frozen=True)
class Tubing:
    """Inlet and outlet lines (m): inner diameter and length of each."""

    inner_diameter: float = 4.0e-3
    inlet_length: float = 0.2
    outlet_length: float = 0.2

    def __post_init__(self) -> None:
        for key in ("inner_diameter", "inlet_length", "outlet_length"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v > 0):
                raise BadInput(f"tubing.{key}", v, "must be a finite length > 0")


@dataclass(frozen=True)
class FlowSettings:
    """Everything the flow model needs besides the design (SI: Hz, s, Pa, m).

    cells_left, cells_right: cells per section (1, 1 is the lumped tier; None: cells of at most
    DEFAULT_CELL_LENGTH, the cells tier's converged default, `default_cells`);
    p_high, p_low: drive levels (None: the verdict's controller levels);
    corner: side of each corner leak channel (None: a quarter of the wall
    thickness, an estimate of the rounded-corner channel a flattened
    rectangular tube keeps; no section model resolves it yet).
    coupling: the axial bending coupling between cells (N-cell tier).
    wall_loss_factor: eta of a Kelvin-Voigt wall in the dynamic tiers, c_w =
    eta k_w / (2 pi f) with k_w = |dP/dz| of the magnet-free wall at its printed
    height (so the wall dissipates the fraction eta of a drive-frequency cycle's
    elastic energy, as a loss factor means). None (default): the design's
    (`wall_damping.design_loss_factor`: its stiffness.wall_loss_factor or free
    decay, else 0, undamped, for want of loss data on Silicone 40A); the net
    volume depends on it (README).
    lumen: the lumen's conductance law (`LumenLaw`).
    """

    frequency: float = 1.0
    rise_time: float = 0.02
    fluid: Fluid = fluid_preset("water")
    back_pressure: float = 0.0
    tubing: Tubing = Tubing()
    p_high: float | None = None
    p_low: float | None = None
    cells_left: int | None = None
    cells_right: int | None = None
    corner: float | None = None
    coupling: bool = True
    wall_loss_factor: float | None = None
    lumen: LumenLaw = LumenLaw.DEFORMED


def contact_stiffness(youngs_modulus: float, thickness: float) -> float:
    """k_c = E / t (Pa/m): the membrane pressed through its thickness at a contact.

    A wall driven past a contact (the opposite wall at z_in, the housing stop at
    z_out) by d compresses the silicone layer of thickness t by d: a strain d / t,
    a contact pressure E d / t (uniaxial, the layer free to bulge sideways; a
    laterally confined layer would be stiffer). The magnet and the resin stop
    are rigid next to it. Replaces the numerical 1000 x max |dP/dz| of `wall`.
    """
    return youngs_modulus / thickness


def section_laws(design: Design, verdict: SectionVerdict, lumen: LumenLaw = LumenLaw.DEFORMED
                 ) -> tuple[SectionLaw, SectionLaw]:
    """(left, right) tabulated wall laws over the verdict's reached paths (`SectionVerdict.path`:
    the grid heights with the located fold points), contacts k_c = E / t, and each lumen's area
    rate dA/dz: the linear model's clamped-strip shape, else the secant of the frame's deformed
    lumen over the path's reached grid heights (`section.models.lumen_area_rate`; for the FE's
    laws too: the frame's and the FE's deformed lumens agree to a few per cent of the rest
    area, README), and, for those, the deformed lumen's conductance at those heights
    (`section.models.lumen_conductances`: within 3 % of the FE's deformed lumen's on the
    baseline)."""
    from ..section.models import SectionModel, lumen_area_rate, lumen_conductances

    g = section_geometry(design, with_magnet=False)
    if g.cross_section is not CrossSection.RECTANGULAR:
        raise BadInput("channel.cross_section", g.cross_section.value,
                       "mehpp simulate supports rectangular lumens only (the circular lens is not modelled yet)")

    def law(side: str) -> SectionLaw:
        # the verdict's reached path: where the section model's path folds before a contact
        # (verdict.notes) it ends at the located fold point, which then acts as that contact (the
        # wall is held there), so the simulated switching pressures are the screen's
        z, p = verdict.path(side)
        area_rate, table = None, None
        if verdict.model is not SectionModel.LINEAR:
            # over the reached grid heights, not to a located fold: near a fold the lumen's area
            # changes steeply (the tube's sides drawn in around the magnet), so a secant to it
            # would depend on where each model's fold falls
            lo, hi = verdict.right_range if side == "right" else verdict.left_range
            grid = verdict.z[(verdict.z >= lo) & (verdict.z <= hi)]
            gs = section_geometry(design, with_magnet=side == "right")
            force = _magnet_force(design, grid) if side == "right" else None
            area_rate = lumen_area_rate(gs, grid, force)
            if lumen is LumenLaw.DEFORMED:
                g_mu, reached = lumen_conductances(gs, grid, force)
                table = (grid[reached], g_mu[reached])
        return SectionLaw(z, p, z0=g.z0, z_in=float(z[0]), z_out=float(z[-1]),
                          b=g.lumen_width, h=g.half_opening,
                          contact_stiffness=contact_stiffness(g.youngs_modulus, g.thickness),
                          area_per_height=area_rate, conductance_table=table)

    return law("left"), law("right")


def _magnet_force(design: Design, z: np.ndarray) -> np.ndarray:
    """The inner magnets' net force per unit channel length (N/m) at heights z (m), as the section
    curves take it (`verdict.net_force_per_length` on the force engine's curves)."""
    from ..screen import magnet_curves
    from ..verdict import net_force_at

    return net_force_at(design, magnet_curves(design), z)


def check_settings(s: FlowSettings) -> None:
    """The settings' cell counts (None: the design's default), wall loss factor and back-pressure
    in range; BadInput names the field (`pump_model` calls it first; a command line calls it
    before the work)."""
    for key in ("cells_left", "cells_right"):
        v = getattr(s, key)
        if v is not None and not (isinstance(v, int) and 1 <= v <= 400):
            raise BadInput(key, v, "must be an integer from 1 to 400")
    eta = s.wall_loss_factor
    if eta is not None and not (math.isfinite(eta) and 0.0 <= eta <= MAX_LOSS_FACTOR):
        raise BadInput("wall_loss_factor", eta, f"must be a number from 0 to {MAX_LOSS_FACTOR:g}")
    if not math.isfinite(s.back_pressure):
        raise BadInput("back_pressure", s.back_pressure, "must be finite")


def wall_loss_factor(design: Design, settings: FlowSettings) -> LossFactor:
    """The loss factor a run uses: the settings' (OVERRIDE) where given, else the design's."""
    if settings.wall_loss_factor is not None:
        return LossFactor(value=float(settings.wall_loss_factor), source=LossFactorSource.OVERRIDE)
    return design_loss_factor(design)


def pump_model(design: Design, verdict: SectionVerdict, settings: FlowSettings = FlowSettings(),
               laws: tuple[SectionLaw, SectionLaw] | None = None) -> PumpModel:
    """The cell chain of a design: left cells then right cells, lines, reservoirs, drive.

    laws: (left, right) to replace the verdict's (tests use ideal or magnet-free sections).
    """
    s = settings
    if s.cells_left is None or s.cells_right is None:
        left, right = default_cells(design)
        s = replace(s, cells_left=left if s.cells_left is None else s.cells_left,
                    cells_right=right if s.cells_right is None else s.cells_right)
    check_settings(s)
    left, right = section_laws(design, verdict, s.lumen) if laws is None else laws
    p_high = s.p_high if s.p_high is not None else verdict.sequence.p_high
    p_low = s.p_low if s.p_low is not None else verdict.sequence.p_low
    if p_high is None or p_low is None:
        raise BadInput("drive", design.name, "the design has no controller levels (it does not pump "
                       "in the screen); give p_high and p_low")
    ch = design.channel
    cells = np.array([0] * s.cells_left + [1] * s.cells_right)
    dx = np.concatenate([np.full(s.cells_left, ch.left_length / s.cells_left),
                         np.full(s.cells_right, ch.right_length / s.cells_right)])
    t = s.tubing
    mu, rho = s.fluid.viscosity, s.fluid.density
    re_q = 4.0 * rho / (math.pi * t.inner_diameter * mu)     # Re per unit flow
    inlet = Line(line_resistance(t.inner_diameter, t.inlet_length, mu),
                 line_inertance(t.inner_diameter, t.inlet_length, rho), re_q)
    outlet = Line(line_resistance(t.inner_diameter, t.outlet_length, mu),
                  line_inertance(t.inner_diameter, t.outlet_length, rho), re_q)
    corner = s.corner if s.corner is not None else 0.25 * ch.membrane_thickness
    d_x, t_x = 0.0, 0.0
    if s.coupling and len(dx) > 2:
        geo = section_geometry(design, with_magnet=False)
        d_x, t_x = coupling_coefficients(geo.youngs_modulus, geo.thickness, geo.poisson_ratio,
                                         geo.lumen_width)
    k_wall = abs(float(left.slope(np.array(left.z0))))
    damping = wall_loss_factor(design, s).value * k_wall / (2.0 * math.pi * s.frequency)
    return PumpModel(laws=(left, right), cell_law=cells, dx=dx, fluid=s.fluid, inlet=inlet,
                     outlet=outlet, drive=Drive(p_high, p_low, s.frequency, s.rise_time),
                     leak=corner_leak_conductance(corner, mu), d_x=d_x, t_x=t_x,
                     p_in=0.0, p_out=s.back_pressure, section_names=("left", "right"),
                     wall_damping=damping)
