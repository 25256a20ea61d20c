"""Frequency sweep and pump curve: `simulate` at many operating points, and what they show.

Frequency sweep: mean flow against frequency; the optimum (the sampled
maximum over the points that settled to a periodic cycle) and the first
frequency at which the right (magnet) section no longer reopens within the
cycle. Pump curve: net flow against back-pressure; the stall pressure is the
linear interpolation of the first sign change of the net volume. Both need a
dynamic tier and refuse the quasi-static one (its mean flow is proportional
to frequency and it has no back-pressure).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from ..design import Design
from ..errors import BadInput
from ..verdict import SectionVerdict
from .api import Tier, simulate
from .integrate import Periodicity
from .metrics import FlowResult
from .setup import FlowSettings

__all__ = ["SweepSummary", "frequency_sweep", "pump_curve", "optimum", "stall_pressure",
           "no_reopening_frequency", "is_periodic"]


@dataclass(frozen=True)
class SweepSummary:
    """Points and what they show (SI: Hz, Pa); None where the sampled range does not show it."""

    points: list[FlowResult]
    optimum_frequency: float | None = None
    no_reopening_frequency: float | None = None
    stall_pressure: float | None = None


def optimum(freqs: Sequence[float], flows: Sequence[float],
            periodic: Sequence[bool] | None = None) -> float | None:
    """The sampled frequency (Hz) of the largest mean flow among the periodic points.

    periodic: per point, whether it settled to one periodic cycle (None: all did). A
    point that did not settle (period_2, not_reached) reports its last cycle's flow,
    not the pump's, so it is never the optimum. None if no periodic point pumps forward.
    """
    freqs, flows = np.asarray(freqs, float), np.asarray(flows, float)
    keep = np.ones(flows.shape, bool) if periodic is None else np.asarray(periodic, bool)
    if not np.any(keep) or np.max(flows[keep]) <= 0:
        return None
    freqs, flows = freqs[keep], flows[keep]
    return float(freqs[int(np.argmax(flows))])


def is_periodic(point: FlowResult) -> bool:
    """Whether a point settled to one periodic cycle (integrate.Periodicity.PERIODIC)."""
    return point.periodicity == Periodicity.PERIODIC.value


def stall_pressure(back: Sequence[float], net: Sequence[float]) -> float | None:
    """Back-pressure (Pa) where the net volume first changes sign (linear interpolation)."""
    back, net = np.asarray(back, float), np.asarray(net, float)
    order = np.argsort(back)
    back, net = back[order], net[order]
    for i in range(len(net) - 1):
        if net[i] > 0 >= net[i + 1]:
            return float(back[i] + net[i] * (back[i + 1] - back[i]) / (net[i] - net[i + 1]))
    return None


def no_reopening_frequency(points: Sequence[FlowResult], section: str = "right") -> float | None:
    """The lowest sampled frequency at which the section does not reopen within the cycle."""
    late = [p.frequency for p in points if p.reopening_time.get(section) is None]
    return min(late) if late else None


def _check(values: Sequence[float], key: str) -> None:
    if len(values) < 2:
        raise BadInput(key, list(values), "needs at least two points")


def frequency_sweep(design: Design, settings: FlowSettings, frequencies: Sequence[float], tier: Tier,
                    verdict: SectionVerdict | None = None, **kw) -> SweepSummary:
    """Mean flow at each frequency (Hz); the rise time is capped at a fifth of each period.
    A dynamic tier only; the optimum is over the periodic points (`optimum`)."""
    _check(frequencies, "--frequency-sweep")
    if tier is Tier.QUASI_STATIC:
        raise BadInput("--frequency-sweep", list(frequencies),
                       "needs a dynamic tier (--tier lumped or cells); the quasi-static tier has no "
                       "frequency dependence (its flow is proportional to frequency)")
    pts = []
    for f in frequencies:
        s = replace(settings, frequency=f, rise_time=min(settings.rise_time, 0.2 / f))
        pts.append(simulate(design, s, tier, verdict=verdict, **kw))
    return SweepSummary(points=pts, optimum_frequency=optimum(frequencies, [p.mean_flow for p in pts],
                                                              [is_periodic(p) for p in pts]),
                        no_reopening_frequency=no_reopening_frequency(pts))


def pump_curve(design: Design, settings: FlowSettings, back_pressures: Sequence[float], tier: Tier,
               verdict: SectionVerdict | None = None, **kw) -> SweepSummary:
    """Net flow at each back-pressure (Pa); a dynamic tier only."""
    _check(back_pressures, "--pump-curve")
    if tier is Tier.QUASI_STATIC:
        raise BadInput("--pump-curve", list(back_pressures),
                       "needs a dynamic tier (--tier lumped or cells)")
    pts = [simulate(design, replace(settings, back_pressure=p), tier, verdict=verdict, **kw)
           for p in back_pressures]
    return SweepSummary(points=pts, stall_pressure=stall_pressure(back_pressures, [p.net_out for p in pts]))
