"""The wall of one cell: the section law p(z) as a table, the contacts, the lumen's shape (SI).

Section law. Each section's equilibrium transmural pressure P(z) = p_chamber -
p_fluid (Pa) at the tracked height z (m) is taken as a black box from the
section verdict (`verdict.section_verdicts`), sampled over [z_in, z_out], and
interpolated by a monotone piecewise cubic (PCHIP, Fritsch & Carlson 1980), so
no spurious extrema appear between samples. Contacts are penalty springs of
stiffness k_c beyond the stops: P(z) = P(z_in) + k_c (z_in - z) below z_in
(the opposite wall pushes back) and P(z_out) - k_c (z - z_out) above z_out
(the housing's stop holds the wall); k_c is `CONTACT_FACTOR` times the
section's largest |dP/dz|, so a contact penetrates by 1/CONTACT_FACTOR of the
travel a comparable pressure change would cause.

Lumen shape. The lumen's area is affine in the tracked height,

    A(z) = 2 b h - a (z0 - z),

so the cell volume is a linear function of the state and every linear
integrator conserves it to rounding. The area rate a = dA/dz is the section
model's: for the frame and the FE the secant of the frame's deformed lumen
over the section's path (`section.models.lumen_area_rate`: a full swing
displaces the deformed shape's volume exactly), for the linear model its
clamped-strip shape s(y) = (1 - (2y/b)^2)^2 with both walls mirrored,
a = 2 b phi, phi = mean of s = 8/15 (the default). The fluid sees an
equivalent rectangle of width b and height H(z) = (A(z) - A(z_in)) / b =
(a / b) (z - z_in) (volume-consistent; zero at closure), plus the
corner-channel leak floor (`duct.corner_leak_conductance`). The residual area
A(z_in) is constant and pumps nothing.

Lumen conductance. Where the law carries a conductance table (the frame's and the
FE's laws: `section.models.lumen_conductances`, the exact Poiseuille conductance of
the frame's deformed lumen at the path's heights), G(z) is that table, interpolated
by PCHIP in log G and held at its end values beyond them, so past touchdown
(z < z_in, the contact spring) the lumen keeps its touchdown conductance: the corner
lobes a free tube leaves open. Otherwise (the linear model's clamped strip) G is the
equivalent rectangle's duct conductance of the gap H(z) plus the leak floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator

from ..errors import BadInput
from .duct import rect_duct_conductance

__all__ = ["SHAPE_MEAN", "CONTACT_FACTOR", "SectionLaw"]

SHAPE_MEAN = 8.0 / 15.0     #: phi, mean of the clamped-strip shape (1 - eta^2)^2 over eta in [-1, 1]
CONTACT_FACTOR = 1.0e3      #: k_c / max |dP/dz|


@dataclass(frozen=True)
class SectionLaw:
    """One section's tabulated wall law and lumen (SI: m, Pa).

    z, p: samples of P(z) over [z_in, z_out] (increasing z); b: lumen width;
    h: half opening as printed; z0: tracked height as printed;
    contact_stiffness: k_c (Pa/m) of both contacts (None: CONTACT_FACTOR x max |dP/dz|);
    area_per_height: the lumen's dA/dz (m; None: the clamped strip's 2 b phi);
    conductance_table: (heights m, G mu m^4) of the deformed lumen (None: the equivalent duct).
    """

    z: np.ndarray
    p: np.ndarray
    z0: float
    z_in: float
    z_out: float
    b: float
    h: float
    contact_stiffness: float | None = None
    area_per_height: float | None = None
    conductance_table: tuple[np.ndarray, np.ndarray] | None = None

    def __post_init__(self) -> None:
        z, p = np.asarray(self.z, float), np.asarray(self.p, float)
        if z.ndim != 1 or z.shape != p.shape or len(z) < 2 or np.any(np.diff(z) <= 0):
            raise BadInput("section law", z.shape, "needs >= 2 samples at increasing heights")
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(p))):
            raise BadInput("section law", "non-finite", "samples must be finite")
        object.__setattr__(self, "_pchip", PchipInterpolator(z, p, extrapolate=True))
        object.__setattr__(self, "_dpchip", self._pchip.derivative())
        slope = np.max(np.abs(np.diff(p) / np.diff(z)))
        k = self.contact_stiffness
        if k is not None and not (math.isfinite(k) and k > 0):
            raise BadInput("contact_stiffness", k, "must be a finite stiffness > 0 Pa/m")
        object.__setattr__(self, "k_contact", CONTACT_FACTOR * max(slope, 1.0) if k is None else float(k))
        a = self.area_per_height
        if a is not None and not (math.isfinite(a) and 0 < a <= 4.0 * self.b):
            raise BadInput("area_per_height", a, f"must be a finite dA/dz in (0, 4 b = {4.0 * self.b:g}] m")
        if self.conductance_table is not None:
            gz, gg = (np.asarray(x, float) for x in self.conductance_table)
            if gz.ndim != 1 or gz.shape != gg.shape or len(gz) < 2 or np.any(np.diff(gz) <= 0) \
                    or not (np.all(np.isfinite(gz)) and np.all(np.isfinite(gg)) and np.all(gg > 0)):
                raise BadInput("conductance_table", gz.shape, "needs >= 2 finite conductances > 0 at "
                               "increasing heights")
            object.__setattr__(self, "_log_g", PchipInterpolator(gz, np.log(gg), extrapolate=False))

    def pressure(self, z: np.ndarray) -> np.ndarray:
        """P(z) (Pa) with the penalty contacts outside [z_in, z_out]."""
        z = np.asarray(z, float)
        zc = np.minimum(np.maximum(z, self.z_in), self.z_out)
        pp = self._pchip
        i = np.minimum(np.maximum(np.searchsorted(pp.x, zc, side="right") - 1, 0), len(pp.x) - 2)
        d = zc - pp.x[i]
        c = pp.c
        inner = ((c[0, i] * d + c[1, i]) * d + c[2, i]) * d + c[3, i]
        k = self.k_contact
        return inner + k * np.maximum(self.z_in - z, 0.0) - k * np.maximum(z - self.z_out, 0.0)

    def slope(self, z: np.ndarray) -> np.ndarray:
        """dP/dz (Pa/m), the penalty's -k_c outside the stops."""
        z = np.asarray(z, float)
        inside = (z >= self.z_in) & (z <= self.z_out)
        return np.where(inside, self._dpchip(np.clip(z, self.z_in, self.z_out)), -self.k_contact)

    def fine_table(self, samples: int = 1601) -> tuple[np.ndarray, np.ndarray]:
        """(z, P(z)) on a fine uniform grid over [z_in, z_out], computed once (for path following)."""
        cache = self.__dict__.setdefault("_fine", {})
        if samples not in cache:
            zs = np.linspace(self.z_in, self.z_out, samples)
            cache[samples] = (zs, self.pressure(zs))
        return cache[samples]

    @property
    def area_rate(self) -> float:
        """dA/dz (m): the lumen area per unit tracked height (the clamped strip's 2 b phi unless
        the law was given its section model's)."""
        return 2.0 * self.b * SHAPE_MEAN if self.area_per_height is None else float(self.area_per_height)

    @property
    def gap_rate(self) -> float:
        """dH/dz = dA/dz / b: the equivalent duct height per unit tracked height."""
        return self.area_rate / self.b

    def area(self, z: np.ndarray) -> np.ndarray:
        """A(z) (m^2), linear in z."""
        return 2.0 * self.b * self.h - self.area_rate * (self.z0 - np.asarray(z, float))

    def height_of_area(self, a: np.ndarray) -> np.ndarray:
        """z(A), the inverse of `area`."""
        return self.z0 - (2.0 * self.b * self.h - np.asarray(a, float)) / self.area_rate

    @property
    def tabulated_conductance(self) -> bool:
        """True where G(z) comes from the deformed lumen's table (no leak floor added)."""
        return self.conductance_table is not None

    def conductance(self, z: np.ndarray, viscosity: float) -> np.ndarray:
        """G(z) (m^4/(Pa s)) of the lumen for the viscosity (Pa s): the table's (held at its ends),
        else the equivalent duct's (without the leak floor, which the pump model adds)."""
        z = np.asarray(z, float)
        if self.conductance_table is None:
            return rect_duct_conductance(self.b, self.gap(z), viscosity)
        lg = self._log_g
        return np.exp(lg(np.clip(z, lg.x[0], lg.x[-1]))) / viscosity

    def gap(self, z: np.ndarray) -> np.ndarray:
        """H(z) = (dA/dz / b) (z - z_in) >= 0 (m): the equivalent duct height."""
        return np.maximum(self.gap_rate * (np.asarray(z, float) - self.z_in), 0.0)
