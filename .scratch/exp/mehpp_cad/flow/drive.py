"""The pneumatic drive: a square wave between two chamber pressures with linear ramps (SI).

One period T = 1/f starts at p_low: a ramp up of duration `rise_time` to
p_high, a hold to T/2, a ramp down of the same duration, a hold to T. The
four corners are the switch times the integrator never steps across.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import BadInput

__all__ = ["Drive"]


@dataclass(frozen=True)
class Drive:
    """Square-wave chamber pressure (Pa) at frequency (Hz) with linear ramps of rise_time (s)."""

    p_high: float
    p_low: float
    frequency: float
    rise_time: float

    def __post_init__(self) -> None:
        for key, v in (("p_high", self.p_high), ("p_low", self.p_low)):
            if not math.isfinite(v):
                raise BadInput(f"drive.{key}", v, "must be finite")
        if not self.p_high > self.p_low:
            raise BadInput("drive.p_high", self.p_high, f"must exceed p_low = {self.p_low}")
        if not (math.isfinite(self.frequency) and self.frequency > 0):
            raise BadInput("frequency", self.frequency, "must be a finite number > 0 Hz")
        if not (math.isfinite(self.rise_time) and 0 < self.rise_time < 0.5 / self.frequency):
            raise BadInput("rise_time", self.rise_time,
                           f"must be > 0 and below half the period ({0.5 / self.frequency:.4g} s)")

    @property
    def period(self) -> float:
        return 1.0 / self.frequency

    def corners(self) -> np.ndarray:
        """The switch times within one period, [0, rise, T/2, T/2 + rise, T] (s)."""
        T, r = self.period, self.rise_time
        return np.array([0.0, r, T / 2, T / 2 + r, T])

    def pressure(self, t: np.ndarray | float) -> np.ndarray | float:
        """p_c(t) (Pa); a float for a float t (the integrator's hot path)."""
        if isinstance(t, float):
            T, r = self.period, self.rise_time
            tau = t % T
            if tau < T / 2:
                return self.p_low + (self.p_high - self.p_low) * min(tau / r, 1.0)
            return self.p_high - (self.p_high - self.p_low) * min((tau - T / 2) / r, 1.0)
        T, r = self.period, self.rise_time
        tau = np.mod(np.asarray(t, float), T)
        up = self.p_low + (self.p_high - self.p_low) * np.clip(tau / r, 0.0, 1.0)
        down = self.p_high - (self.p_high - self.p_low) * np.clip((tau - T / 2) / r, 0.0, 1.0)
        return np.where(tau < T / 2, up, down)

    def rate(self, t: np.ndarray | float) -> np.ndarray:
        """dp_c/dt (Pa/s), one-sided inside each segment."""
        T, r = self.period, self.rise_time
        tau = np.mod(np.asarray(t, float), T)
        s = (self.p_high - self.p_low) / r
        return np.where(tau < r, s, np.where((tau >= T / 2) & (tau < T / 2 + r), -s, 0.0))
