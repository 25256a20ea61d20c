"""The per-cycle outputs of a flow run, one dataclass for both tiers (SI inside, user units in to_dict).

Sign: + is towards the outlet. Forward/backward volumes are the integrals of
the positive and negative parts of a line's flow over one cycle; net =
forward - backward; the backflow fraction is backward / forward at the
outlet. Pneumatic work per cycle W = oint p_c d(-V_lumen) (the drive's work on
the tube); hydraulic work oint (p_out q_out - p_in q_in) dt; the hydraulic
efficiency is their ratio (0 at zero back-pressure). Closing time: from the
rising switch to the first instant the section's mean gap is below 5 % of its
printed value; reopening time: from the falling switch to the first instant it
is back above 50 % (None when it does not happen within the cycle).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["FlowResult", "CLOSED_FRACTION", "REOPEN_FRACTION", "section_times", "valve_ratio_text",
           "valve_advice", "VALVE_RATIO_MIN"]

CLOSED_FRACTION = 0.05
REOPEN_FRACTION = 0.5


@dataclass(frozen=True)
class FlowResult:
    """One design's flow at one operating point (SI: m^3, s, Pa, J)."""

    design: str
    tier: str
    frequency: float
    fluid: str
    back_pressure: float
    p_high: float
    p_low: float
    displaced: dict[str, float]           #: section -> stroke volume (max - min)
    net_out: float
    net_in: float
    fwd_out: float
    bwd_out: float
    fwd_in: float
    bwd_in: float
    peak_pressure: float | None           #: max |p| in the lumen over the cycle (dynamic tiers)
    pneumatic_work: float | None
    hydraulic_work: float | None
    closing_time: dict[str, float | None]
    reopening_time: dict[str, float | None]
    periodicity: str
    cycles: int
    steps: int
    run_time: float
    run: object = field(default=None, compare=False, repr=False)   #: the dynamic tiers' `integrate.Run`
    solver_rtol: float | None = None      #: the dynamic tiers' tolerance as run (after any retry)
    #: where the run settled to period 2 or did not settle: the volumes and work are the means over
    #: its last `averaged_cycles` cycles (2, or the last half), whose net outlet volumes span
    #: net_range (min, max); else 0 and None
    averaged_cycles: int = 0
    net_range: tuple[float, float] | None = None
    valve_ratios: dict[str, float] | None = None   #: `PumpModel.valve_ratios` of the model run

    @property
    def mean_flow(self) -> float:
        """Mean flow (m^3/s) = net outlet volume per cycle x frequency."""
        return self.net_out * self.frequency

    @property
    def backflow_fraction(self) -> float | None:
        return None if self.fwd_out <= 0 else self.bwd_out / self.fwd_out

    @property
    def efficiency(self) -> float | None:
        if not self.pneumatic_work or self.hydraulic_work is None or self.pneumatic_work <= 0:
            return None
        return self.hydraulic_work / self.pneumatic_work

    def to_dict(self) -> dict:
        """The JSON of `mehpp simulate` (keys documented in cli/simulate.py)."""
        ul = 1e9
        return {
            "design": self.design, "tier": self.tier, "frequency_hz": self.frequency,
            "fluid": self.fluid, "back_pressure_kpa": self.back_pressure / 1e3,
            "p_high_kpa": self.p_high / 1e3, "p_low_kpa": self.p_low / 1e3,
            "displaced_volume_ul": {k: v * ul for k, v in self.displaced.items()},
            "outlet": {"forward_ul": self.fwd_out * ul, "backward_ul": self.bwd_out * ul,
                       "net_ul": self.net_out * ul},
            "inlet": {"forward_ul": self.fwd_in * ul, "backward_ul": self.bwd_in * ul,
                      "net_ul": self.net_in * ul},
            "net_volume_per_cycle_ul": self.net_out * ul,
            "mean_flow_ml_min": self.mean_flow * 6e7,
            "backflow_fraction": self.backflow_fraction,
            "peak_fluid_pressure_kpa": None if self.peak_pressure is None else self.peak_pressure / 1e3,
            "pneumatic_work_mj": None if self.pneumatic_work is None else self.pneumatic_work * 1e3,
            "hydraulic_efficiency": self.efficiency,
            "closing_time_s": self.closing_time, "reopening_time_s": self.reopening_time,
            "periodicity": self.periodicity, "cycles": self.cycles, "solver_steps": self.steps,
            "run_time_s": self.run_time, "solver_rtol": self.solver_rtol,
            "averaged_cycles": self.averaged_cycles, "valve_ratio": self.valve_ratios,
            "net_volume_range_ul": None if self.net_range is None else [v * ul for v in self.net_range],
        }


def valve_ratio_text(ratios: dict[str, float | None] | None, sep: str = ", ", names: bool = True,
                     digits: int = 3) -> str:
    """The valve ratios (`PumpModel.valve_ratios`) in words: 'left 0.0387, right 0.0884'; a
    section with no leak is 'sealed', no ratios at all 'n/a'."""
    if not ratios:
        return "n/a"
    return sep.join((f"{k} " if names else "") + ("sealed" if v is None else f"{v:.{digits}g}")
                    for k, v in ratios.items())


#: below this valve ratio a closed section is called no valve (`valve_advice`)
VALVE_RATIO_MIN = 1.0


def valve_advice(ratios: dict[str, float | None] | None) -> str | None:
    """A plain sentence where a section is no valve (its ratio below VALVE_RATIO_MIN), else None.

    The ratio is a closed section's resistance over a tubing line's (laminar lines: R = 128 mu L /
    (pi d^4)), so it scales as d^4 / L of the tubing."""
    weak = {k: v for k, v in (ratios or {}).items() if v is not None and v < VALVE_RATIO_MIN}
    if not weak:
        return None
    names = " and ".join(weak)
    return (f"the {names} section{'s are' if len(weak) > 1 else ' is'} no valve (ratio < {VALVE_RATIO_MIN:g}): "
            "closed, a section lets the other section's stroke back through it more easily than a line takes it "
            "out, so expect little net flow; the ratio grows as the tubing's inner diameter^4 / length "
            "(README: The lumen's conductance)")


def section_times(t: np.ndarray, gap_fraction: np.ndarray, half_period: float) -> tuple[float | None, float | None]:
    """(closing, reopening) times of one section from its mean gap / printed gap over a cycle."""
    closed = np.nonzero(gap_fraction < CLOSED_FRACTION)[0]
    closing = float(t[closed[0]]) if closed.size else None
    after = t >= half_period
    reopened = np.nonzero(after & (gap_fraction > REOPEN_FRACTION))[0]
    reopening = float(t[reopened[0]] - half_period) if reopened.size else None
    return closing, reopening
