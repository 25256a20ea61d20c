"""Hydraulic conductances and inertances of the lumen and the tubing (SI).

Lumen: a rectangular duct of width b and height H carries, in fully developed
laminar flow, Q = G (-dp/dx) with (the series solution for the rectangular
duct: Shah & London, Laminar Flow Forced Convection in Ducts, 1978; White,
Viscous Fluid Flow, 3rd ed., 2006, section 3-3)

    G = b H^3 / (12 mu) * [1 - (192 H / (pi^5 b)) sum_{n odd} tanh(n pi b / (2 H)) / n^5],

H <= b (the formula is symmetric in b and H, so the smaller side goes in the
bracket). The bracket is the aspect-ratio correction: 1 for a slit, 0.4217 for
a square. Closed lumen: the flattened rectangular tube keeps a channel in each
of its two corners; each is taken as an equilateral triangle of side c, whose
exact Poiseuille conductance is sqrt(3) c^4 / (320 mu) (the equilateral-triangle
duct solution, White 2006, section 3-3).

Tubing: Hagen-Poiseuille resistance R = 128 mu L / (pi d^4) and the plug-flow
inertance I = rho L / A (A = pi d^2 / 4); the Poiseuille profile's low-frequency
inertance is 4/3 of that, the plug value holds for Womersley numbers above a
few (water, 1.6 mm tubing, 1 Hz: alpha = 1.0, between the two; we take rho L/A).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["duct_shape_factor", "rect_duct_conductance", "corner_leak_conductance",
           "line_resistance", "line_inertance"]

#: sum over odd n >= 5 of 1/n^5 (lambda(5) = (1 - 2^-5) zeta(5) = 1.0045237627, minus n = 1, 3)
_TAIL = 1.0045237627325392 - 1.0 - 1.0 / 243.0


def duct_shape_factor(aspect: np.ndarray) -> np.ndarray:
    """The bracket of the duct formula for aspect = short side / long side in [0, 1].

    Terms n >= 5 take tanh = 1: tanh(5 pi / 2) = 1 - 8e-7, and they carry 1/n^5 <= 3e-4,
    so the bracket is exact to 1e-9.
    """
    a = np.minimum(np.maximum(aspect, 1e-12), 1.0)
    s = np.tanh(np.pi / (2.0 * a)) + np.tanh(3.0 * np.pi / (2.0 * a)) / 243.0 + _TAIL
    return 1.0 - 192.0 * a / np.pi**5 * s


def rect_duct_conductance(width: float, height: np.ndarray, viscosity: float) -> np.ndarray:
    """G = Q / (-dp/dx) (m^4/(Pa s)) of a b x H rectangle; H <= 0 gives 0."""
    h = np.maximum(np.asarray(height, float), 0.0)
    lo, hi = np.minimum(h, width), np.maximum(h, width)
    return hi * lo**3 / (12.0 * viscosity) * duct_shape_factor(lo / hi)


def corner_leak_conductance(corner: float, viscosity: float, channels: int = 2) -> float:
    """The leak floor (m^4/(Pa s)): `channels` equilateral-triangle corner channels of side c."""
    return channels * math.sqrt(3.0) * corner**4 / (320.0 * viscosity)


def line_resistance(diameter: float, length: float, viscosity: float) -> float:
    """Hagen-Poiseuille R = 128 mu L / (pi d^4) (Pa s/m^3)."""
    return 128.0 * viscosity * length / (math.pi * diameter**4)


def line_inertance(diameter: float, length: float, density: float) -> float:
    """I = rho L / A (Pa s^2/m^3), plug flow."""
    return density * length / (math.pi * diameter**2 / 4.0)
