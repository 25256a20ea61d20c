"""Exact axial force between two coaxial, axially magnetised cylinder magnets.

SI units: diameters, heights and distances in m, polarizations J in T
(M = J/mu0), forces in N. ``dz`` is the target centre minus the source
centre along the common axis; the result is the z force ON the target
(negative = towards -z). Parallel polarizations attract: F < 0 for dz > 0.

Charge model: each magnet is two discs of surface charge sigma = +-M. For
two coaxial discs of radii a (source) and b (target) at signed axial
distance z (target minus source) with charges sigma_1, sigma_2,

    F_z = pi mu0 sigma_1 sigma_2 a b sgn(z) f(|z|),
    f(z) = int_0^inf J1(k a) J1(k b) exp(-k z) / k dk,                  (Bessel)

derived from the Hankel-transform field of a disc,
``H_z = sigma a / 2 int J1(k a) J0(k rho) exp(-k|z|) sgn(z) dk``, integrated over
the target disc. Its far limit reproduces the dipole force
``-3 mu0 m1 m2 / (2 pi d^4)`` with m = J V / mu0 (checked in the tests).
Summing the four face pairs (signs s = +-1, separations z_ij):

    F = (pi a b J_s J_t / mu0) sum_ij s_ij sgn(z_ij) f(|z_ij|)

Two independent evaluations:

1. `cylinder_axial_force` (fast, closed form). ``f(|z|) sgn(z) =
   sgn(z) f(0) - Phi(z)`` with ``f(0) = min(a,b) / (2 max(a,b))``
   (Weber-Schafheitlin) and ``Phi(z) = int_0^z g``, ``g(t) = int J1 J1 e^{-kt} dk``
   the coaxial-loop mutual-inductance kernel. Phi is the closed form of
   R. Ravaud, G. Lemarquand, S. Babic, V. Lemarquand and C. Akyel,
   "Cylindrical magnets and coils: fields, forces, and inductances", IEEE
   Trans. Magn. 46(9):3585-3590 (2010), eq. for the axial force:
   ``2 pi a b Phi(z) = z a2 a3 [K(m) - E(m)/a2 - (1 - z^2/a3^2) Pi(n, m)]``,
   ``a2 = 1 + (a-b)^2/z^2``, ``a3^2 = (a+b)^2 + z^2``, ``m = 4ab/a3^2``,
   ``n = m/(1 - a2)``. Here it is rewritten with Carlson's symmetric
   integrals (scipy.special.elliprf/elliprd/elliprj) so that the z -> 0 and
   a = b limits are finite (the Legendre form has 0 * inf there):
   ``2 pi a b Phi = (4 a b z / a3) [R_D/3 - R_F + p^2 (q^2 + z^2) / (3 q^2 a3^2) R_J]``
   with R_F = R_F(0, 1-m, 1), R_D = R_D(0, 1-m, 1),
   R_J = R_J(0, 1-m, 1, 1 + m z^2/q^2), p = a + b, q = a - b; for q = 0 the
   R_J term equals R_F. Phi is odd and continuous, Phi(0) = 0, so touching
   faces need no special case; the sgn(z) f(0) terms cancel for any
   non-overlapping pair and only matter for overlapping bodies (sgn(0) is
   then taken from the side of the target, sgn(dz), and |z_ij| below 1e-13
   of the largest length counts as 0, so that the rounding residue of
   dz = (h_s + h_t)/2 cannot flip it).
2. `cylinder_axial_force_bessel` (slow cross-check): f(z) by panel-wise
   Gauss-Legendre quadrature of the Bessel integral.

Far away the four terms cancel (result ~ d^-4 while the terms stay O(1)):
`cylinder_axial_force` estimates its rounding error per point and switches
to the far-field expansion (`dipole.far_field_force`) where that is more
accurate (rule in `cylinder_axial_force_with_error`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from mehpp_cad.magnets.constants import MU_0 as mu_0
from scipy.special import elliprd, elliprf, elliprj, j1

from mehpp_cad.errors import BadInput
from mehpp_cad.magnets.dipole import (FAR_FIELD_MAX_ERROR, cylinder_moments, far_field_error_bound,
                                      far_field_force)

__all__ = [
    "cylinder_axial_force",
    "cylinder_axial_force_with_error",
    "cylinder_axial_force_bessel",
    "CYL_ROUNDING_FACTOR",
]

#: rounding model: relative error <= factor * eps * sum_ij |term_ij| / |sum|.
CYL_ROUNDING_FACTOR = 10.0
_EPS = np.finfo(float).eps
#: face separations below this (in units of the largest magnet length) count
#: as touching: dz = (h_s + h_t)/2 rarely gives an exact 0 in floating point,
#: and |f(z) - f(0)| = O(z ln z) is below rounding there.
_TOUCH = 1e-13
#: the Bessel cross-check refuses integrals needing more panels than this
_MAX_PANELS = 2_000_000


def _positive(value: ArrayLike, name: str) -> float:
    v = float(value)
    if not (np.isfinite(v) and v > 0.0):
        raise BadInput(name, value, "must be a positive, finite length in m")
    return v


def _face_pairs(h_s: float, h_t: float, dz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Separations z_ij (target face minus source face), shape (..., 4), and signs s_ij."""
    zt = np.stack([dz + 0.5 * h_t, dz + 0.5 * h_t, dz - 0.5 * h_t, dz - 0.5 * h_t], axis=-1)
    zs = np.array([0.5 * h_s, -0.5 * h_s, 0.5 * h_s, -0.5 * h_s])
    return zt - zs, np.array([1.0, -1.0, -1.0, 1.0])


def _two_pi_ab_phi(a: float, b: float, z: np.ndarray) -> np.ndarray:
    """2 pi a b Phi(z): odd, continuous, zero at z = 0 (see module doc)."""
    p, q = a + b, a - b
    zz = z * z
    a3sq = p * p + zz
    m = 4.0 * a * b / a3sq
    y = (q * q + zz) / a3sq  # = 1 - m, computed without cancellation
    with np.errstate(divide="ignore", invalid="ignore"):
        rf = elliprf(0.0, y, 1.0)
        rd = elliprd(0.0, y, 1.0)
        if q != 0.0:
            rj = elliprj(0.0, y, 1.0, 1.0 + m * zz / (q * q))
            x_term = p * p * (q * q + zz) / (3.0 * q * q * a3sq) * rj
        else:
            x_term = rf
        val = 4.0 * a * b * z / np.sqrt(a3sq) * (rd / 3.0 - rf + x_term)
    return np.where(z == 0.0, 0.0, val)


def _check(d_source, h_source, d_target, h_target, dz):
    a = 0.5 * _positive(d_source, "d_source")
    hs = _positive(h_source, "h_source")
    b = 0.5 * _positive(d_target, "d_target")
    ht = _positive(h_target, "h_target")
    z = np.asarray(dz, dtype=float)
    if not np.all(np.isfinite(z)):
        raise BadInput("dz", dz, "must be finite (m)")
    return a, hs, b, ht, z


def cylinder_axial_force_with_error(
    d_source: float,
    h_source: float,
    d_target: float,
    h_target: float,
    j_source: ArrayLike,
    j_target: ArrayLike,
    dz: ArrayLike,
    *,
    method: str = "auto",
) -> tuple[np.ndarray, np.ndarray]:
    """Axial force (N) on the target and an estimate of its relative error.

    Parameters are those of `cylinder_axial_force`; returns ``(force, rel_error)``
    with the shape of ``dz``.

    Switch-over rule (``method="auto"``), per point: the closed form's
    rounding estimate ``e_cf = CYL_ROUNDING_FACTOR * eps * sum|terms| / |sum|``
    is compared with the rigorous order-4 bound ``e_ff`` of the far-field
    expansion (`far_field_error_bound`); the far field is used where
    ``e_ff < e_cf`` and ``e_ff < 1e-2``. Jumps across the switch are at most
    ``e_cf + e_ff``. For two equal cylinders with h = d the switch happens
    at dz = 75 d with a stated error of 7e-7.
    """
    if method not in ("auto", "exact", "far"):
        raise BadInput("method", method, "must be 'auto', 'exact' or 'far'")
    a, hs, b, ht, z = _check(d_source, h_source, d_target, h_target, dz)
    js = np.asarray(j_source, dtype=float)
    jt = np.asarray(j_target, dtype=float)
    scale = max(a, b, hs, ht)
    zn = z / scale
    an, bn, hsn, htn = a / scale, b / scale, hs / scale, ht / scale
    pref = js * jt / mu_0 * scale * scale

    rad_s, rad_t = np.hypot(a, 0.5 * hs), np.hypot(b, 0.5 * ht)
    second, s2, s4 = cylinder_moments(2.0 * a, hs, 2.0 * b, ht)
    e_ff = far_field_error_bound(rad_s, rad_t, np.abs(z), s2=s2, s4=s4, order=4)
    if method == "far":
        use_far = np.ones(z.shape, dtype=bool)
        force = np.zeros(z.shape)
        err = e_ff
    else:
        zij, sij = _face_pairs(hsn, htn, zn)
        side = np.where(zn < 0.0, -1.0, 1.0)[..., None]
        # |z_ij| <= _TOUCH is touching: dz = (h_s + h_t)/2 leaves a rounding
        # residue of either sign, and the overlap term sgn(z) f(0) must not flip on it
        sgn = np.where(zij > _TOUCH, 1.0, np.where(zij < -_TOUCH, -1.0, side))
        f0 = min(an, bn) / (2.0 * max(an, bn))
        jump = np.pi * an * bn * f0 * sgn
        half_psi = 0.5 * _two_pi_ab_phi(an, bn, zij)
        total = (sij * (jump - half_psi)).sum(axis=-1)
        # both parts of every term count: far away each term f(|z|) = f0 - Phi
        # is itself a difference of O(1) numbers
        size = (np.abs(jump) + np.abs(half_psi)).sum(axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            e_cf = np.where(total != 0.0, CYL_ROUNDING_FACTOR * _EPS * size / np.abs(total), np.inf)
        force = pref * total
        err = e_cf
        use_far = ((e_ff < e_cf) & (e_ff < FAR_FIELD_MAX_ERROR)) if method == "auto" else np.zeros(z.shape, dtype=bool)
    if np.any(use_far):
        m_s = js * np.pi * a * a * hs / mu_0
        m_t = jt * np.pi * b * b * ht / mu_0
        off = np.stack([np.zeros(z.shape), np.zeros(z.shape), z], axis=-1)
        far = far_field_force(m_s, m_t, off, second)[..., 2]
        force = np.where(use_far, far, force)
        err = np.where(use_far, e_ff, err)
    return force, err


def cylinder_axial_force(
    d_source: float,
    h_source: float,
    d_target: float,
    h_target: float,
    j_source: ArrayLike,
    j_target: ArrayLike,
    dz: ArrayLike,
    *,
    method: str = "auto",
) -> np.ndarray:
    """Axial force (N) on a target cylinder magnet from a coaxial source cylinder.

    Parameters
    ----------
    d_source, h_source, d_target, h_target : float
        Diameters and heights (m).
    j_source, j_target : float or array-like broadcastable to ``dz``
        Axial polarizations (T); negative means magnetised along -z.
    dz : float or array-like
        Target centre minus source centre along the axis (m); any value
        (overlap gives the charge-model value).
    method : {"auto", "exact", "far"}, keyword-only
        "auto": elliptic closed form, or the far-field expansion where it is
        the more accurate (rule in `cylinder_axial_force_with_error`).

    Returns
    -------
    ndarray, shape of ``dz``
        z force on the target; parallel polarizations and dz > 0 give F < 0.

    References
    ----------
    Ravaud et al., IEEE Trans. Magn. 46(9):3585-3590 (2010); see module doc.
    """
    return cylinder_axial_force_with_error(
        d_source, h_source, d_target, h_target, j_source, j_target, dz, method=method
    )[0]


def _bessel_integral(a: float, b: float, decay: float, weight, n_gauss: int = 24) -> float:
    """int_0^inf J1(ka) J1(kb) / k * weight(k) dk, |weight| <= exp(-k decay), decay > 0.

    Panels of width min(pi / max(a, b), 1 / decay) (half the fastest
    oscillation, or the decay length), each with n_gauss Gauss-Legendre
    nodes, up to the k where exp(-k decay) < 1e-17 (the integrand is also
    bounded by 1 / (k^2 sqrt(a b)) there).
    """
    width = min(np.pi / max(a, b), 1.0 / decay)
    k_max = (40.0 + np.log(1.0 / decay + 1.0)) / decay
    n_panel = int(np.ceil(k_max / width))
    if n_panel > _MAX_PANELS:
        raise BadInput("dz", decay, "face separation too small for the Bessel quadrature (use 0 or >= 1e-5 of the size)")
    x, wgt = np.polynomial.legendre.leggauss(n_gauss)
    k = np.arange(n_panel)[:, None] * width + 0.5 * width * (x[None, :] + 1.0)
    # J1(ka) J1(kb) / k is regular at k = 0 (~ a b k / 4)
    vals = j1(k * a) * j1(k * b) / k * weight(k)
    return float(0.5 * width * np.sum(vals * wgt[None, :]))


#: below this gap (in units of the largest magnet length) the Bessel form sums
#: the four face pairs one by one instead of the combined, cancellation-free kernel.
_COMBINED_MIN_GAP = 0.05


def cylinder_axial_force_bessel(
    d_source: float,
    h_source: float,
    d_target: float,
    h_target: float,
    j_source: float,
    j_target: float,
    dz: ArrayLike,
) -> np.ndarray:
    """Same force as `cylinder_axial_force` from the Bessel integral (slow cross-check).

    Independent of the elliptic closed form: f(|z_ij|) by quadrature for each
    face pair, f(0) = min(a,b)/(2 max(a,b)) exactly for touching faces.
    Cost grows like 1/min|z_ij| (non-zero separations); intended for tests
    with face separations above ~1e-2 of the radius, or exactly zero.
    """
    a, hs, b, ht, z = _check(d_source, h_source, d_target, h_target, dz)
    scale = max(a, b, hs, ht)
    an, bn, hsn, htn = a / scale, b / scale, hs / scale, ht / scale
    zn = np.atleast_1d(z / scale)
    zij, sij = _face_pairs(hsn, htn, zn)
    f0 = min(an, bn) / (2.0 * max(an, bn))
    out = np.empty(zn.shape)
    for idx in np.ndindex(zn.shape):
        side = -1.0 if zn[idx] < 0.0 else 1.0
        gap = abs(zn[idx]) - 0.5 * (hsn + htn)
        if gap >= _COMBINED_MIN_GAP:
            # sum_ij s_ij sgn e^{-k z_ij} = -sgn(dz) e^{-k gap} (1 - e^{-k hs})(1 - e^{-k ht}):
            # no cancellation between face pairs, accurate at any distance
            def kernel(k, g=gap):
                return np.exp(-k * g) * np.expm1(-k * hsn) * np.expm1(-k * htn)

            out[idx] = -side * _bessel_integral(an, bn, gap, kernel)
            continue
        total = 0.0
        for zp, sp in zip(zij[idx], sij):
            if abs(zp) <= _TOUCH:
                total += sp * side * f0
            else:
                fv = _bessel_integral(an, bn, abs(zp), lambda k, d=abs(zp): np.exp(-k * d))
                total += sp * np.sign(zp) * fv
        out[idx] = total
    out = out * np.pi * an * bn * float(j_source) * float(j_target) / mu_0 * scale * scale
    return out.reshape(np.shape(z))
