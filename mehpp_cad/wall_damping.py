"""The membrane wall's loss factor: given, measured by a free decay, or none (undamped).

The flow's dynamic tiers give the wall a Kelvin-Voigt dashpot whose loss
factor eta = c omega / k is set at the drive frequency (`flow.setup.FlowSettings`).
A design gives it in `[stiffness]` either as `wall_loss_factor` or as a free
decay measured on the printed membrane: `decay_peaks_mm`, successive peak
amplitudes of the same sign, one period apart (tap the wall of the magnet-free
section, or a printed strip of the same resin, and read its ringing with a
laser displacement sensor or a high-speed camera). Only the ratios of the
peaks matter, so any amplitude unit reads the same.

Free decay. A Kelvin-Voigt oscillator's peaks fall by the logarithmic
decrement delta = ln(x_n / x_{n+1}) = 2 pi zeta / sqrt(1 - zeta^2) per period,
so zeta = delta / sqrt(4 pi^2 + delta^2), and its loss factor at its own
natural frequency is eta = c omega_n / k = 2 zeta. delta is fitted by least
squares to ln x_n against n (every peak counts, not only the first and last).
Assumption: the loss factor measured at the decay's frequency holds at the
drive frequency (an elastomer's loss factor changes slowly with frequency away
from its glass transition; measure near the drive frequency where you can).
A free decay measures eta < 2 (zeta < 1: at and beyond critical damping the
wall does not ring).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .design_schema import MAX_LOSS_FACTOR
from .errors import BadInput

__all__ = ["LossFactorSource", "LossFactor", "MAX_LOSS_FACTOR", "loss_factor_from_decrement",
           "fit_free_decay", "design_loss_factor"]

DECAY_KEY = "stiffness.decay_peaks_mm"


class LossFactorSource(enum.Enum):
    """Where a design's wall loss factor comes from."""

    UNDAMPED = "undamped"       #: neither key given: eta = 0 (no loss data for the resin)
    GIVEN = "given"             #: stiffness.wall_loss_factor
    FREE_DECAY = "free_decay"   #: fitted to stiffness.decay_peaks_mm
    OVERRIDE = "override"       #: the run's own (simulate --wall-loss-factor, a sweep's [flow] table)


@dataclass(frozen=True)
class LossFactor:
    """A wall loss factor (dimensionless) and its origin; for a free decay also the fitted
    logarithmic decrement, the number of peaks and the fit's max |x_fit / x - 1| (0 for 2 peaks)."""

    value: float
    source: LossFactorSource
    log_decrement: float | None = None
    peaks: int = 0
    max_rel_residual: float | None = None

    def describe(self) -> str:
        """One line for reports: the value and where it comes from."""
        if self.source is LossFactorSource.UNDAMPED:
            return "0 (undamped: no loss data given; README: wall damping)"
        if self.source is LossFactorSource.GIVEN:
            return f"{self.value:.3g} (stiffness.wall_loss_factor)"
        if self.source is LossFactorSource.OVERRIDE:
            return f"{self.value:.3g} (set for this run: --wall-loss-factor or the sweep's [flow])"
        return (f"{self.value:.3g} (free decay of {self.peaks} peaks: log decrement "
                f"{self.log_decrement:.3g}, fit residual {100 * self.max_rel_residual:.1f} %)")


def loss_factor_from_decrement(delta: float) -> float:
    """eta = 2 zeta, zeta = delta / sqrt(4 pi^2 + delta^2): a Kelvin-Voigt oscillator's loss factor
    at its natural frequency from its logarithmic decrement delta (> 0) per period."""
    return 2.0 * delta / math.hypot(2.0 * math.pi, delta)


def check_decay_peaks(peaks: Sequence[float], key: str = DECAY_KEY) -> np.ndarray:
    """The peaks as an array; BadInput unless >= 2 finite, positive and strictly decreasing."""
    x = np.asarray(peaks, float).reshape(-1)
    if x.size < 2:
        raise BadInput(key, list(peaks), "needs at least 2 successive peak amplitudes, one period apart")
    if not (np.all(np.isfinite(x)) and np.all(x > 0)):
        raise BadInput(key, x.tolist(), "peak amplitudes must be positive (give each peak's size, "
                       "not its signed position)")
    if not np.all(np.diff(x) < 0):
        raise BadInput(key, x.tolist(), "must decrease strictly from peak to peak (a free decay, "
                       "same-sign peaks one period apart)")
    return x


def fit_free_decay(peaks: Sequence[float]) -> LossFactor:
    """The loss factor of a free decay's successive same-sign peak amplitudes (any unit)."""
    x = check_decay_peaks(peaks)
    n = np.arange(x.size, dtype=float)
    slope, intercept = np.polyfit(n, np.log(x), 1)
    delta = -float(slope)
    fit = np.exp(intercept + slope * n)
    return LossFactor(value=loss_factor_from_decrement(delta), source=LossFactorSource.FREE_DECAY,
                      log_decrement=delta, peaks=int(x.size),
                      max_rel_residual=float(np.max(np.abs(fit / x - 1.0))))


def design_loss_factor(design) -> LossFactor:
    """The design's wall loss factor (`Stiffness.wall_loss_factor` or its `decay_peaks`)."""
    st = design.stiffness
    if st.decay_peaks is not None:
        return fit_free_decay(st.decay_peaks)
    if st.wall_loss_factor is not None:
        return LossFactor(value=float(st.wall_loss_factor), source=LossFactorSource.GIVEN)
    return LossFactor(value=0.0, source=LossFactorSource.UNDAMPED)
