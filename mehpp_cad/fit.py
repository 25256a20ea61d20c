"""Fits of magnetic pressure curves to the paper's power law p = k / d^n.

The model uses p_mi = k_mi / (2z)^3 and p_mo = k_mo / (z1 - z)^3. Fits are
least squares on the *relative* error: over the operating range the pressure
changes by an order of magnitude or more, and an absolute fit would match
only the short-distance end where the pressure is largest, while the model's
switching behaviour depends on the whole range.

Units: distances in m, pressures in Pa, k in Pa m^n.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import BadInput

__all__ = ["PowerLawFit", "fit_power_law", "fit_free_exponent"]


@dataclass(frozen=True)
class PowerLawFit:
    """p ~ k / d^n over the sampled distances.

    k: coefficient (Pa m^n); n: exponent (3 for the paper's law);
    max_rel_error: max |fit/p - 1| over the samples; r_squared: 1 - SS_res/SS_tot
    of the pressures; d_min, d_max: the fitted distance range (m).
    """

    k: float
    n: float
    max_rel_error: float
    r_squared: float
    d_min: float
    d_max: float

    def pressure(self, d):
        """The fitted pressure (Pa) at distance(s) d (m)."""
        return self.k / np.asarray(d, dtype=float) ** self.n


def _clean(d, p, name: str) -> tuple[np.ndarray, np.ndarray]:
    d = np.asarray(d, dtype=float).ravel()
    p = np.asarray(p, dtype=float).ravel()
    if d.shape != p.shape or d.size < 2:
        raise BadInput(name, d.size, "needs at least two (distance, pressure) samples of equal length")
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(p))):
        raise BadInput(name, "non-finite", "distances and pressures must be finite")
    if np.any(d <= 0) or np.any(p <= 0):
        raise BadInput(name, "non-positive", "distances and pressures must be positive (attraction)")
    return d, p


def _quality(k: float, n: float, d: np.ndarray, p: np.ndarray) -> tuple[float, float]:
    fit = k / d**n
    rel = float(np.max(np.abs(fit / p - 1.0)))
    ss_tot = float(np.sum((p - p.mean()) ** 2))
    ss_res = float(np.sum((p - fit) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else (1.0 if ss_res == 0 else 0.0)
    return rel, r2


def fit_power_law(d, p, n: float = 3.0, name: str = "pressure curve") -> PowerLawFit:
    """Fit k in p = k / d^n with n fixed, minimising sum (k/(d^n p) - 1)^2.

    With u = 1 / (d^n p) the residuals are k u - 1, so the minimiser is the
    closed form k = sum(u) / sum(u^2): exact, no iteration.
    """
    d, p = _clean(d, p, name)
    u = 1.0 / (d**n * p)
    k = float(np.sum(u) / np.sum(u * u))
    rel, r2 = _quality(k, n, d, p)
    return PowerLawFit(k=k, n=float(n), max_rel_error=rel, r_squared=r2,
                       d_min=float(d.min()), d_max=float(d.max()))


def fit_free_exponent(d, p, name: str = "pressure curve") -> PowerLawFit:
    """Fit k and n in p = k / d^n by least squares in log space.

    log p = log k - n log d is linear; its residuals are log(fit/p), which is
    the relative error to first order, consistent with `fit_power_law`.
    """
    d, p = _clean(d, p, name)
    x, y = np.log(d), np.log(p)
    if np.ptp(x) == 0:
        raise BadInput(name, "one distance", "needs at least two different distances")
    slope, intercept = np.polyfit(x, y, 1)
    n, k = float(-slope), float(np.exp(intercept))
    rel, r2 = _quality(k, n, d, p)
    return PowerLawFit(k=k, n=n, max_rel_error=rel, r_squared=r2,
                       d_min=float(d.min()), d_max=float(d.max()))
