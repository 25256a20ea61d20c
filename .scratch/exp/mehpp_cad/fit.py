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
from functools import cached_property

import numpy as np

from .errors import BadInput

__all__ = ["PowerLawFit", "PowerLawFits", "fit_power_law", "fit_free_exponent", "fit_power_law_rows",
           "fit_free_exponent_rows"]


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


@dataclass(frozen=True)
class PowerLawFits:
    """Fits of D curves at once: each field an array (D,) with the meaning of `PowerLawFit`'s."""

    k: np.ndarray
    n: np.ndarray
    max_rel_error: np.ndarray
    r_squared: np.ndarray
    d_min: np.ndarray
    d_max: np.ndarray

    @cached_property
    def _lists(self) -> tuple[list, ...]:
        # Python lists once: indexing them is much cheaper than numpy scalars, row by row
        return tuple(a.tolist() for a in (self.k, self.n, self.max_rel_error, self.r_squared, self.d_min,
                                          self.d_max))

    def row(self, i: int) -> PowerLawFit:
        k, n, rel, r2, lo, hi = self._lists
        return PowerLawFit(k=k[i], n=n[i], max_rel_error=rel[i], r_squared=r2[i], d_min=lo[i], d_max=hi[i])


def _clean(d, p, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(D, P) float arrays of distances and pressures; 1-d input is one row."""
    d = np.asarray(d, dtype=float)
    p = np.asarray(p, dtype=float)
    if d.ndim <= 1:
        d, p = d.reshape(1, -1), p.reshape(1, -1)
    if d.shape != p.shape or d.ndim != 2 or d.shape[1] < 2:
        raise BadInput(name, d.shape[-1] if d.ndim else d.size,
                       "needs at least two (distance, pressure) samples of equal length")
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(p))):
        raise BadInput(name, "non-finite", "distances and pressures must be finite")
    if np.any(d <= 0) or np.any(p <= 0):
        raise BadInput(name, "non-positive", "distances and pressures must be positive (attraction)")
    return d, p


def _quality(k: np.ndarray, n, d: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """max |fit/p - 1| and R^2 = 1 - SS_res/SS_tot of the pressures, row-wise."""
    fit = k[:, None] / d ** np.asarray(n, dtype=float).reshape(-1, 1)
    rel = np.max(np.abs(fit / p - 1.0), axis=1)
    ss_tot = np.sum((p - p.mean(axis=1, keepdims=True)) ** 2, axis=1)
    ss_res = np.sum((p - fit) ** 2, axis=1)
    flat = ss_tot == 0
    r2 = np.where(flat, np.where(ss_res == 0, 1.0, 0.0), 1.0 - ss_res / np.where(flat, 1.0, ss_tot))
    return rel, r2


def fit_power_law_rows(d, p, n: float = 3.0, name: str = "pressure curve") -> PowerLawFits:
    """Fit k in p = k / d^n with n fixed, row by row over (D, P), minimising sum (k/(d^n p) - 1)^2.

    With u = 1 / (d^n p) the residuals are k u - 1, so the minimiser is the
    closed form k = sum(u) / sum(u^2): exact, no iteration.
    """
    d, p = _clean(d, p, name)
    u = 1.0 / (d**n * p)
    k = np.sum(u, axis=1) / np.sum(u * u, axis=1)
    rel, r2 = _quality(k, n, d, p)
    return PowerLawFits(k=k, n=np.full(len(k), float(n)), max_rel_error=rel, r_squared=r2,
                        d_min=d.min(axis=1), d_max=d.max(axis=1))


def fit_free_exponent_rows(d, p, name: str = "pressure curve") -> PowerLawFits:
    """Fit k and n in p = k / d^n row by row, by least squares in log space.

    log p = log k - n log d is linear; its residuals are log(fit/p), which is
    the relative error to first order, consistent with `fit_power_law_rows`.
    The line's slope and intercept in closed form (the normal equations).
    """
    d, p = _clean(d, p, name)
    x, y = np.log(d), np.log(p)
    xm, ym = x.mean(axis=1, keepdims=True), y.mean(axis=1, keepdims=True)
    sxx = np.sum((x - xm) ** 2, axis=1)
    if np.any(sxx == 0):
        raise BadInput(name, "one distance", "needs at least two different distances")
    slope = np.sum((x - xm) * (y - ym), axis=1) / sxx
    n, k = -slope, np.exp(ym[:, 0] - slope * xm[:, 0])
    rel, r2 = _quality(k, n, d, p)
    return PowerLawFits(k=k, n=n, max_rel_error=rel, r_squared=r2, d_min=d.min(axis=1), d_max=d.max(axis=1))


def fit_power_law(d, p, n: float = 3.0, name: str = "pressure curve") -> PowerLawFit:
    """`fit_power_law_rows` for one curve (1-d d and p)."""
    return fit_power_law_rows(np.ravel(d), np.ravel(p), n, name).row(0)


def fit_free_exponent(d, p, name: str = "pressure curve") -> PowerLawFit:
    """`fit_free_exponent_rows` for one curve (1-d d and p)."""
    return fit_free_exponent_rows(np.ravel(d), np.ravel(p), name).row(0)
