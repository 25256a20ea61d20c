"""The non-dimensional equilibrium-pressure model p*(z) of the MEHPP.

    p*(z) = 1 - z + a_mo / (z1 - z)^3 - a_mi / (8 z^3)

Units: heights (z, z1, z_in, z_out) in units of the membrane's natural height
z0; pressure in units of k_e * z0; a_mi = k_mi / (k_e z0^4) and
a_mo = k_mo / (k_e z0^4) are dimensionless. z is the height of the inner
magnet's centre: 2 z is the distance between the inner pair, z1 - z the
distance from an inner to its outer magnet.

Sign convention: the chamber pressure p pushes the membrane inward (toward
smaller z); p*(z) is the pressure that holds the free membrane at z. An
equilibrium is stable where dp*/dz < 0.

Every function is vectorised: arguments are numpy-broadcast against each other,
so many (a_mi, a_mo) pairs can be evaluated in one call. Scalars in give Python
floats out. Bad inputs raise `BadInput` naming the parameter; no NaN or inf is
returned (see `p_star` for the one saturation rule).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .errors import BadInput

__all__ = [
    "p_star",
    "dp_star_dz",
    "g_minimiser",
    "a_crit",
    "a_mo_crit_outer_only",
    "margin",
    "is_monotonic",
    "Extrema",
    "extrema",
    "validate_bounds",
    "p_star_kernel",
    "dp_star_dz_kernel",
    "p_star_antiderivative",
]

#: relative tolerance on a / a_crit inside which the two extrema are reported
#: as one double root (an inflection) instead of two nearly coincident roots
DOUBLE_ROOT_RTOL = 1e-12

_BIG = float(np.finfo(float).max)


# --------------------------------------------------------------------------- validation

def _array(name: str, value: ArrayLike) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise BadInput(name, value, "must be a number or an array of numbers") from None
    if not np.all(np.isfinite(arr)):
        raise BadInput(name, _show(value), "must be finite")
    return arr


def _show(value: Any) -> Any:
    arr = np.asarray(value)
    return arr.item() if arr.size == 1 else value


def _nonneg(name: str, value: ArrayLike) -> np.ndarray:
    arr = _array(name, value)
    if np.any(arr < 0):
        raise BadInput(name, _show(arr[arr < 0].flat[0]), "must be >= 0")
    return arr


def _positive(name: str, value: ArrayLike) -> np.ndarray:
    arr = _array(name, value)
    if np.any(arr <= 0):
        raise BadInput(name, _show(arr[arr <= 0].flat[0]), "must be > 0")
    return arr


def _out(arr: np.ndarray) -> Any:
    """Scalar arrays become Python floats/bools, others stay arrays."""
    return arr.item() if arr.ndim == 0 else arr


def validate_bounds(z1: float, z_in: float, z_out: float) -> None:
    """Check 0 < z_in < z_out < z1 (all finite, units of z0); raise BadInput naming the culprit."""
    for name, v in (("z1", z1), ("z_in", z_in), ("z_out", z_out)):
        if not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(float(v)):
            raise BadInput(name, v, "must be a finite number")
    if z_in <= 0:
        raise BadInput("z_in", z_in, "must be > 0 (inner contact height, units of z0)")
    if z_out <= z_in:
        raise BadInput("z_out", z_out, f"must be > z_in = {z_in}")
    if z1 <= z_out:
        raise BadInput("z1", z1, f"must be > z_out = {z_out} (the outer magnet sits beyond the stop)")


def _z_in_domain(z: np.ndarray, z1: np.ndarray) -> None:
    if np.any(z <= 0) or np.any(z >= z1):
        bad = np.broadcast_to(z, np.broadcast(z, z1).shape)[(z <= 0) | (z >= z1)].flat[0]
        raise BadInput("z", float(bad), "must lie in the open interval (0, z1)")


# --------------------------------------------------------------------------- the curve

def p_star_kernel(z, a_mi, a_mo, z1):
    """p*(z) without validation, for callers that keep 0 < z < z1 and a >= 0 by construction."""
    return 1.0 - z + a_mo / (z1 - z) ** 3.0 - a_mi / (8.0 * z**3.0)


def dp_star_dz_kernel(z, a_mi, a_mo, z1):
    """dp*/dz without validation (see `p_star_kernel`)."""
    return -1.0 + 3.0 * a_mo / (z1 - z) ** 4.0 + 3.0 * a_mi / (8.0 * z**4.0)


def p_star_antiderivative(z, a_mi, a_mo, z1):
    """An antiderivative of p*: z - z^2/2 + a_mo/(2 (z1 - z)^2) + a_mi/(16 z^2) (no validation)."""
    return z - 0.5 * z * z + a_mo / (2.0 * (z1 - z) ** 2.0) + a_mi / (16.0 * z * z)


def p_star(z: ArrayLike, a_mi: ArrayLike, a_mo: ArrayLike, z1: ArrayLike) -> Any:
    """Equilibrium pressure p*(z) (units k_e z0) at height z (units z0), 0 < z < z1.

    Values beyond +-1.8e308 (z within ~1e-100 of 0 or z1) saturate at the
    largest float instead of becoming inf.
    """
    z, a_mi, a_mo, z1 = _array("z", z), _nonneg("a_mi", a_mi), _nonneg("a_mo", a_mo), _positive("z1", z1)
    _z_in_domain(z, z1)
    with np.errstate(over="ignore", divide="ignore"):
        p = p_star_kernel(z, a_mi, a_mo, z1)
    # inf - inf cannot occur: each magnet term only blows up at its own end
    return _out(np.clip(p, -_BIG, _BIG))


def dp_star_dz(z: ArrayLike, a_mi: ArrayLike, a_mo: ArrayLike, z1: ArrayLike) -> Any:
    """dp*/dz = -1 + 3 a_mo/(z1 - z)^4 + 3 a_mi/(8 z^4); negative means a stable equilibrium."""
    z, a_mi, a_mo, z1 = _array("z", z), _nonneg("a_mi", a_mi), _nonneg("a_mo", a_mo), _positive("z1", z1)
    _z_in_domain(z, z1)
    with np.errstate(over="ignore", divide="ignore"):
        d = dp_star_dz_kernel(z, a_mi, a_mo, z1)
    return _out(np.clip(d, -_BIG, _BIG))


def g_minimiser(ratio: ArrayLike, z1: ArrayLike) -> Any:
    """z* = z1 / (1 + (8 r)^(1/5)): where g(z) = 3r/(z1-z)^4 + 3/(8z^4) is smallest (r = a_mo/a_mi)."""
    r, z1 = _nonneg("ratio", ratio), _positive("z1", z1)
    return _out(z1 / (1.0 + (8.0 * r) ** 0.2))


def a_crit(ratio: ArrayLike, z1: ArrayLike) -> Any:
    """The a_mi above which p*(z) is monotonic (increasing) on (0, z1); ratio = a_mo / a_mi.

    Derivation. With a_mo = r a_mi, dp*/dz = -1 + a_mi g(z) where
    g(z) = 3r/(z1 - z)^4 + 3/(8 z^4). g is a sum of two convex functions, so it
    is convex on (0, z1) and tends to +inf at both ends (for r > 0). Setting
    g'(z) = 12 r/(z1 - z)^5 - 12/(8 z^5) = 0 gives ((z1 - z)/z)^5 = 8 r, i.e.
    (z1 - z)/z = s with s = (8 r)^(1/5), so z* = z1/(1 + s). Using r = s^5/8,
    g(z*) = (3/z*^4)(r/s^4 + 1/8) = 3 (1 + s)/(8 z*^4) = 3 (1 + s)^5/(8 z1^4).
    p* is monotonic iff a_mi g(z) >= 1 everywhere, iff a_mi >= 1/g(z*):

        a_crit = 8 z1^4 / (3 (1 + (8 r)^(1/5))^5).

    Below a_crit, dp*/dz has two zeros, one in (0, z*) and one in (z*, z1); at
    a_crit they merge into a double root (an inflection) at z*.

    Paper case r = 1, z1 = 1.5: a_crit = 13.5/(1 + 8^(1/5))^5 = 0.1339754486...,
    i.e. 0.133975 to 6 digits. The paper quotes 0.1341, 0.09 % higher (the 4th
    significant digit). The stated model does not give it: it would need
    z1 = 1.50035 (with r = 1) or r = 0.99846 (with z1 = 1.5), and a brute
    scan (a in steps of 1e-4, z in steps of 0.01, "p* increasing on the grid")
    gives 0.1340. Near a_crit the curve is extremely flat around z* (dp/dz
    and d2p/dz2 both vanish there), so the threshold is hard to see; the most
    plausible reading is that 0.1341 was taken off a plotted family of curves
    or a coarse search and rounded up. The difference has no design
    consequence; this code uses the closed form.

    Limits. ratio = 0 (no outer magnets): s = 0, a_crit = 8 z1^4/3; then
    g = 3/(8 z^4) is decreasing and its infimum is approached as z -> z1, so for
    a_mi < a_crit there is one extremum (a maximum) at z = (3 a_mi/8)^(1/4).
    Pure outer magnets (a_mi = 0) cannot be expressed as a ratio; their
    threshold is on a_mo: see `a_mo_crit_outer_only` (= lim r a_crit as r -> inf).
    """
    r, z1 = _nonneg("ratio", ratio), _positive("z1", z1)
    return _out(8.0 * z1**4 / (3.0 * (1.0 + (8.0 * r) ** 0.2) ** 5))


def a_mo_crit_outer_only(z1: ArrayLike) -> Any:
    """With a_mi = 0: the a_mo above which p* is monotonic on (0, z1), = z1^4/3.

    dp*/dz = -1 + 3 a_mo/(z1 - z)^4 is increasing in z, smallest as z -> 0.
    """
    z1 = _positive("z1", z1)
    return _out(z1**4 / 3.0)


def margin(a_mi: ArrayLike, ratio: ArrayLike, z1: ArrayLike) -> Any:
    """a_crit / a_mi: > 1 means extrema exist (the design card's pass criterion a_mi < a_crit).

    a_mi must be > 0: the margin of a magnet-free membrane is unbounded, and
    this function never returns inf -- it raises BadInput("a_mi", ...) instead.
    For a_mi below ~1e-308 a_crit the quotient saturates at the largest float.
    """
    a = _array("a_mi", a_mi)
    if np.any(a <= 0):
        raise BadInput("a_mi", _show(a[a <= 0].flat[0]), "must be > 0 for a margin (a_crit / a_mi)")
    with np.errstate(over="ignore"):
        return _out(np.minimum(np.asarray(a_crit(ratio, z1)) / a, _BIG))


def is_monotonic(a_mi: ArrayLike, a_mo: ArrayLike, z1: ArrayLike) -> Any:
    """True where p*(z) has no interior extremum on (0, z1) (a double root counts as monotonic)."""
    a_mi, a_mo, z1 = np.broadcast_arrays(_nonneg("a_mi", a_mi), _nonneg("a_mo", a_mo), _positive("z1", z1))
    return _out(extrema(a_mi, a_mo, z1).count_strict == 0)


# --------------------------------------------------------------------------- extrema

@dataclass(frozen=True)
class Extrema:
    """Zeros of dp*/dz on (0, z1), arrays of the broadcast input shape.

    The local maximum (if any) is always left of the local minimum. Where an
    extremum is absent its z and p hold a finite placeholder (z* = the
    minimiser of g, or z1/2 when a_mi or a_mo is 0, and p* there) and
    `has_max`/`has_min` are False -- never NaN.
    At a double root (|a_mi/a_crit - 1| <= DOUBLE_ROOT_RTOL) `inflection` is
    True, has_max/has_min are False and z_max = z_min = z*.
    """

    z_max: np.ndarray
    p_max: np.ndarray
    has_max: np.ndarray
    z_min: np.ndarray
    p_min: np.ndarray
    has_min: np.ndarray
    inflection: np.ndarray

    @property
    def count(self) -> np.ndarray:
        """Number of zeros of dp*/dz: 0, 1 (a single extremum or the double root) or 2."""
        return self.has_max.astype(int) + self.has_min.astype(int) + self.inflection.astype(int)

    @property
    def count_strict(self) -> np.ndarray:
        """Number of true extrema (a double root is not one)."""
        return self.has_max.astype(int) + self.has_min.astype(int)

    def as_list(self, index: tuple[int, ...] = ()) -> list[dict[str, Any]]:
        """The extrema of one parameter set as [{z, p, kind}], sorted by z; kind max/min/inflection."""
        out: list[dict[str, Any]] = []
        if bool(np.asarray(self.inflection)[index]):
            out.append({"z": float(np.asarray(self.z_max)[index]), "p": float(np.asarray(self.p_max)[index]),
                        "kind": "inflection"})
        if bool(np.asarray(self.has_max)[index]):
            out.append({"z": float(np.asarray(self.z_max)[index]), "p": float(np.asarray(self.p_max)[index]),
                        "kind": "max"})
        if bool(np.asarray(self.has_min)[index]):
            out.append({"z": float(np.asarray(self.z_min)[index]), "p": float(np.asarray(self.p_min)[index]),
                        "kind": "min"})
        return sorted(out, key=lambda e: e["z"])


def extrema(a_mi: ArrayLike, a_mo: ArrayLike, z1: ArrayLike) -> Extrema:
    """Locate the zeros of dp*/dz on (0, z1) to ~1e-15 relative; see `Extrema`.

    Cases: a_mi, a_mo > 0: two roots below a_crit (max in (0, z*), min in
    (z*, z1)), a double root at a_crit, none above. a_mo = 0: one max at
    (3 a_mi/8)^(1/4) if that is < z1. a_mi = 0: one min at z1 - (3 a_mo)^(1/4)
    if that is > 0. Both zero: none (dp*/dz = -1).
    """
    a_mi, a_mo, z1 = np.broadcast_arrays(_nonneg("a_mi", a_mi), _nonneg("a_mo", a_mo), _positive("z1", z1))
    shape = a_mi.shape
    # row by row in the compiled kernel (imported here: numba loads on first use)
    from .loops_kernel import extrema_rows

    out = extrema_rows(*(np.ascontiguousarray(x, dtype=float).ravel() for x in (a_mi, a_mo, z1)),
                       DOUBLE_ROOT_RTOL)

    def col(j, kind=float):
        return out[:, j].astype(kind).reshape(shape)

    return Extrema(z_max=col(0), p_max=col(1), has_max=col(2, bool), z_min=col(3), p_min=col(4),
                   has_min=col(5, bool), inflection=col(6, bool))
