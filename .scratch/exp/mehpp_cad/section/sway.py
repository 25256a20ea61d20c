"""An estimate of the whole tube's 3-D sway toward one wall magnet, which no plane model holds.

In the cross-section the tube is free (it sits in the chamber), so a rigid
vertical shift of the whole section costs no energy there (the symmetry
check holds it: `fe_symmetry`). Yet the magnets pull on it: shifted up by w,
the upper membrane magnet nears its wall magnet and the lower one leaves its
own, so the net pull grows by 2 dF_open/dz w per magnet station, a negative
stiffness per unit channel length k_m = 2 n dF_open/dz / L over a section of
length L with n stations. What holds the shift is the tube itself, bonded at
its collars: a box beam along the channel, clamped at both ends.

Estimate (SI): the beam's first clamped-clamped mode on an elastic
foundation turns unstable at a foundation stiffness of -EI (beta L)^4 / L^4,
beta L = 4.7300 (the first root of cos x cosh x = 1; Euler-Bernoulli), with I
the box's second moment about its horizontal axis; the soft tube's shear
adds a compliance, taken in series as kappa G A_w beta^2 (A_w the two side
walls' area, kappa = 1; exact for a sine mode, an approximation here).
margin = k_crit / k_m: below 1 the whole tube may shift toward one wall until
a wall meets its stop. What it leaves out: the cross-section's own
deformation under the shift, the pressure's and the magnets' lateral
effects, the collars' own compliance, and that the magnets are discrete
stations (smeared here). It is an order-of-magnitude screen, not a model:
measured nowhere yet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import BadInput

__all__ = ["CLAMPED_BETA_L", "SwayMargin", "tube_sway_margin"]

#: the first root of cos x cosh x = 1: a clamped-clamped beam's first mode (Timoshenko & Gere)
CLAMPED_BETA_L = 4.730040744862704


@dataclass(frozen=True)
class SwayMargin:
    """k_bend, k_shear, k_crit (N/m^2: per unit length per unit shift; floats, or arrays (D,) for D
    designs) and, at each height, the magnets' negative stiffness k_magnets (N/m^2) and
    margin = k_crit / k_magnets (1e12 where the pull does not grow as the magnets near: no sway
    limit)."""

    k_bend: float | np.ndarray
    k_shear: float | np.ndarray
    k_crit: float | np.ndarray
    k_magnets: np.ndarray
    margin: np.ndarray


def tube_sway_margin(lumen_width, half_opening, thickness, youngs_modulus, poisson_ratio, length, stations,
                     d_opening_dz: np.ndarray) -> SwayMargin:
    """The sway estimate of a rectangular tube section (m, Pa) with `stations` magnet pairs over
    `length`, at the heights where d_opening_dz (N/m per magnet: the wall magnet's pull's growth
    as the membrane magnet nears it) is given.

    Each dimension, the modulus, nu, length and stations: a number, or an array (D,) of D
    designs' values; d_opening_dz broadcasts against them (one height per design: shape (D,))."""
    vals = (lumen_width, half_opening, thickness, youngs_modulus, length)
    if np.ndim(lumen_width) == 0:
        ok = all(math.isfinite(v) and v > 0 for v in vals) and 0 <= poisson_ratio < 0.5 and stations >= 1
    else:
        arr = np.array(vals, float)
        nu = np.asarray(poisson_ratio, float)
        ok = bool(np.all(np.isfinite(arr) & (arr > 0)) and np.all((0 <= nu) & (nu < 0.5))
                  and np.all(np.asarray(stations) >= 1))
    if not ok:
        raise BadInput("section", vals, "needs positive finite dimensions, modulus and length, "
                       "0 <= nu < 0.5 and at least one magnet station")
    d_open = np.asarray(d_opening_dz, float)
    if not np.all(np.isfinite(d_open)):
        raise BadInput("d_opening_dz", "non-finite", "must be finite")
    if np.ndim(lumen_width) != 0:
        lumen_width, half_opening, thickness, youngs_modulus, length = (np.asarray(v, float) for v in vals)
        poisson_ratio = np.asarray(poisson_ratio, float)
    outer_w, outer_h = lumen_width + 2 * thickness, 2 * (half_opening + thickness)
    inertia = (outer_w * outer_h ** 3 - lumen_width * (2 * half_opening) ** 3) / 12.0
    beta = CLAMPED_BETA_L / length
    k_bend = youngs_modulus * inertia * beta ** 4
    shear_modulus = youngs_modulus / (2 * (1 + poisson_ratio))
    k_shear = shear_modulus * 2 * thickness * outer_h * beta ** 2
    k_crit = 1.0 / (1.0 / k_bend + 1.0 / k_shear)
    k_mag = 2.0 * stations * d_open / length
    with np.errstate(divide="ignore"):
        margin = np.where(k_mag > 0, k_crit / np.where(k_mag > 0, k_mag, 1.0), np.inf)
    # no inf out: a pull that does not grow with the approach has no sway limit, said as a large number
    margin = np.minimum(margin, 1e12)
    return SwayMargin(k_bend=k_bend, k_shear=k_shear, k_crit=k_crit, k_magnets=k_mag, margin=margin)
