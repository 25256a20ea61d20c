"""Far-field force between two z-magnetised magnets: dipole limit and next order.

SI units: moments in A m^2, lengths in m, forces in N. Both moments point
along +z (a negative moment is antiparallel). ``offset`` is the target centre
minus the source centre; every function returns the force ON the target.

Why this module exists: the closed forms in `analytic_cuboid` and
`analytic_cylinder` lose digits at large distance (their terms grow while
the force falls off as d**-4), so far away they switch to the expansion
here, and the array scene uses `far_field_error_bound` to decide which
distant sources it may drop or treat as dipoles.

Expansion used (rigid, uniformly magnetised, centrosymmetric bodies). The
interaction energy is the superposition of point-dipole pairs,
``U = -mu0 M1 M2 / (4 pi) d_z^2 G(R)``, ``G(R) = int int dV1 dV2 / |R + s|``
with ``s = xi_target - xi_source``. Taylor expansion of ``1/|R + s|`` in
``s`` and averaging over both bodies gives, because odd moments of ``s``
vanish,

    F = mu0 m1 m2 / (4 pi) * grad d_z^2 [ 1/R + 1/2 sum_a S_a d_a^2 (1/R) ] + O(d^-8)

with ``S_a = <xi_a^2>_source + <xi_a^2>_target`` the summed second moments
(cuboid of side L: L**2/12; cylinder of radius r: r**2/4 along x and y).
The second term is the "quadrupole-free next order": a uniformly magnetised
centrosymmetric body has no magnetic quadrupole, its first correction is the
octupole, of relative size (size/d)**2.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from mehpp_cad.magnets.constants import MU_0 as mu_0

__all__ = [
    "FAR_FIELD_MAX_ERROR",
    "dipole_force",
    "far_field_force",
    "far_field_error_bound",
    "cuboid_moments",
    "cylinder_moments",
]

#: lower bound of |grad d_z^2 (1/R)| * R**4 / 3 over all directions: the
#: dipole-dipole force magnitude is 3 C / R^4 sqrt(1 - 2 c^2 + 5 c^4), c =
#: cos(theta), whose minimum (at c^2 = 1/5) is sqrt(4/5).
_MIN_ANGULAR = np.sqrt(0.8)
#: the closed forms never switch to the far field where its bound exceeds this
#: (e.g. near a zero of |F|), whatever their own rounding estimate
FAR_FIELD_MAX_ERROR = 1e-2


def _split(offset: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    off = np.asarray(offset, dtype=float)
    if off.shape[-1:] != (3,):
        raise ValueError(f"Input offset must have shape (..., 3); instead received shape {off.shape}")
    x, y, z = off[..., 0], off[..., 1], off[..., 2]
    r2 = x * x + y * y + z * z
    return x, y, z, r2


def dipole_force(m_source: ArrayLike, m_target: ArrayLike, offset: ArrayLike) -> np.ndarray:
    """Force (N) on a z-dipole ``m_target`` at ``offset`` from a z-dipole ``m_source``.

    Parameters
    ----------
    m_source, m_target : float or array-like, broadcastable to ``offset[..., 0]``
        Dipole moments along +z in A m^2 (m = J V / mu0 for a magnet).
    offset : array-like, shape (..., 3)
        Target position minus source position, in m. Must be non-zero.

    Returns
    -------
    ndarray, shape (..., 3)
        ``mu0 m1 m2 / (4 pi) grad d_z^2 (1/R)``
        ``= 3 mu0 m1 m2 / (4 pi R^4) [ rhat (1 - 5 cos^2) + 2 cos zhat ]``;
        on axis this is ``-3 mu0 m1 m2 / (2 pi d^4)``: attraction for parallel
        moments.
    """
    x, y, z, r2 = _split(offset)
    c = mu_0 * np.asarray(m_source, dtype=float) * np.asarray(m_target, dtype=float) / (4.0 * np.pi)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv5 = r2**-2.5
        inv7 = inv5 / r2
        common = 3.0 * inv5 - 15.0 * z * z * inv7
        fx = c * x * common
        fy = c * y * common
        fz = c * (z * common + 6.0 * z * inv5)
    return np.stack([fx, fy, fz], axis=-1)


def far_field_force(
    m_source: ArrayLike, m_target: ArrayLike, offset: ArrayLike, second_moment: ArrayLike
) -> np.ndarray:
    """Dipole force plus the next (octupole, O((size/d)^2)) correction, in N.

    Parameters
    ----------
    m_source, m_target : float or array-like
        Moments along +z in A m^2.
    offset : array-like, shape (..., 3)
        Target centre minus source centre, in m.
    second_moment : array-like, shape (..., 3)
        ``S_a = <xi_a^2>_source + <xi_a^2>_target`` in m^2 (see module doc).

    Returns
    -------
    ndarray, shape (..., 3)
        Force on the target; truncation error O((size/d)^4) relative (see
        `far_field_error_bound` with ``order=4``).
    """
    x, y, z, r2 = _split(offset)
    s = np.asarray(second_moment, dtype=float)
    sx, sy, sz = s[..., 0], s[..., 1], s[..., 2]
    s_tot = sx + sy + sz
    q = sx * x * x + sy * y * y + sz * z * z
    c = mu_0 * np.asarray(m_source, dtype=float) * np.asarray(m_target, dtype=float) / (4.0 * np.pi)
    with np.errstate(divide="ignore", invalid="ignore"):
        i5 = r2**-2.5
        i7 = i5 / r2
        i9 = i7 / r2
        i11 = i9 / r2
        zz = z * z
        out = []
        for xi, si, is_z in ((x, sx, False), (y, sy, False), (z, sz, True)):
            dz_i = 1.0 if is_z else 0.0
            qi = 2.0 * si * xi
            # grad_i d_z^2 (1/R)
            dip = 3.0 * xi * i5 + 6.0 * z * dz_i * i5 - 15.0 * zz * xi * i7
            # grad_i d_z^2 (Q R^-5)
            hq = (
                -10.0 * sz * xi * i7
                - 40.0 * sz * z * dz_i * i7
                + 140.0 * sz * zz * xi * i9
                - 5.0 * qi * i7
                + 35.0 * q * xi * i9
                + 35.0 * qi * zz * i9
                + 70.0 * q * z * dz_i * i9
                - 315.0 * q * zz * xi * i11
            )
            # grad_i d_z^2 (R^-3)
            h3 = 15.0 * xi * i7 + 30.0 * z * dz_i * i7 - 105.0 * zz * xi * i9
            out.append(c * (dip + 1.5 * hq - 0.5 * s_tot * h3))
    return np.stack(out, axis=-1)


def far_field_error_bound(
    radius_source: ArrayLike,
    radius_target: ArrayLike,
    distance: ArrayLike,
    *,
    s2: ArrayLike | None = None,
    s4: ArrayLike | None = None,
    order: int = 2,
) -> np.ndarray:
    """Rigorous upper bound of |F - F_approx| / |F_dipole| for two magnets.

    Parameters
    ----------
    radius_source, radius_target : float or array-like
        Radius (m) of a sphere about each magnet's centre that contains it
        (cuboid: half its space diagonal; cylinder: sqrt(r^2 + (h/2)^2)).
    distance : float or array-like
        Centre-to-centre distance (m).
    s2, s4 : float or array-like, optional
        ``<|s|^2>`` (m^2) and ``<|s|^4>`` (m^4) of ``s = xi_target - xi_source``
        over both volumes (`cuboid_moments`, `cylinder_moments`). Defaults:
        ``r_s^2 + r_t^2`` and ``a^2 s2`` (valid for any shapes, weaker).
    order : {2, 4}
        2: error of `dipole_force`; 4: error of `far_field_force`.

    Returns
    -------
    ndarray
        The bound; ``inf`` where ``distance <= a = radius_source + radius_target``
        (expansion not valid there).

    Notes
    -----
    With ``g = grad d_z^2 (1/R)``: the Taylor remainder of ``<g(R + s)>`` after
    the term of order ``n - 1`` (odd moments of s vanish) is at most
    ``<|s|^n>/n! * max |D^n g|`` over the ball of radius ``a`` about ``R``.
    Every directional derivative of 1/R obeys ``|D^k (1/R)| <= k!/R^(k+1)``
    (Legendre generating function with |P_k| <= 1, and Banach's theorem on
    symmetric forms), and ``|g| >= 3 sqrt(4/5)/d^4``. Hence

    - order 2: ``20/sqrt(4/5) * s2 d^4 / (d - a)^6``
    - order 4: ``70/sqrt(4/5) * s4 d^4 / (d - a)^8``.

    Safe, not tight: measured errors are 30-1000 times smaller.
    """
    r1 = np.asarray(radius_source, dtype=float)
    r2 = np.asarray(radius_target, dtype=float)
    d = np.asarray(distance, dtype=float)
    a = r1 + r2
    m2 = r1 * r1 + r2 * r2 if s2 is None else np.asarray(s2, dtype=float)
    m4 = a * a * m2 if s4 is None else np.asarray(s4, dtype=float)
    gap = d - a
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        if order == 2:
            bound = 20.0 / _MIN_ANGULAR * m2 * d**4 / gap**6
        elif order == 4:
            bound = 70.0 / _MIN_ANGULAR * m4 * d**4 / gap**8
        else:
            raise ValueError(f"Input order must be 2 or 4; instead received {order!r}")
    return np.where(gap > 0.0, bound, np.inf)


def _moments(sig_s: np.ndarray, sig_t: np.ndarray, q_s, q_t):
    """<|s|^2>, <|s|^4> of s = xi_t - xi_s from per-axis second moments (..., 3) and <|xi|^4>."""
    m_s, m_t = np.sum(sig_s, axis=-1), np.sum(sig_t, axis=-1)
    s2 = m_s + m_t
    s4 = q_s + q_t + 2.0 * m_s * m_t + 4.0 * np.einsum("...i,...i->...", sig_s, sig_t)
    return s2, s4


def cuboid_moments(dim_source: ArrayLike, dim_target: ArrayLike) -> tuple[np.ndarray, float, float]:
    """Per-axis summed second moments S (m^2, shape (3,)), <|s|^2>, <|s|^4> for two cuboids.

    ``dim_*`` are full side lengths (m), shape (3,), or (..., 3) for many pairs at once
    (then S is (..., 3) and the two moments (...)). Uniform on [-L/2, L/2]: <x^2> = L^2/12,
    <x^4> = L^4/80; the axes are independent.
    """
    ls = np.asarray(dim_source, dtype=float)
    lt = np.asarray(dim_target, dtype=float)
    sig_s, sig_t = ls * ls / 12.0, lt * lt / 12.0

    def quartic(sig, l):
        return np.sum(l**4 / 80.0, axis=-1) + (np.sum(sig, axis=-1) ** 2 - np.sum(sig * sig, axis=-1))

    s2, s4 = _moments(sig_s, sig_t, quartic(sig_s, ls), quartic(sig_t, lt))
    return sig_s + sig_t, s2, s4


def cylinder_moments(
    d_source: float, h_source: float, d_target: float, h_target: float
) -> tuple[np.ndarray, float, float]:
    """As `cuboid_moments` for two coaxial cylinders of diameters d and heights h (m).

    Disc of radius r: <x^2> = r^2/4, <rho^4> = r^4/3; height: <z^2> = h^2/12,
    <z^4> = h^4/80.
    """
    r_s, r_t = 0.5 * d_source, 0.5 * d_target
    sig_s = np.array([r_s**2 / 4.0, r_s**2 / 4.0, h_source**2 / 12.0])
    sig_t = np.array([r_t**2 / 4.0, r_t**2 / 4.0, h_target**2 / 12.0])

    def quartic(r, h):
        return r**4 / 3.0 + 2.0 * (r * r / 2.0) * (h * h / 12.0) + h**4 / 80.0

    s2, s4 = _moments(sig_s, sig_t, quartic(r_s, h_source), quartic(r_t, h_target))
    return sig_s + sig_t, s2, s4
