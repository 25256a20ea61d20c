"""Exact force between two parallel, z-magnetised cuboid magnets (Akoun & Yonnet).

SI units: side lengths and offsets in m, polarizations J in T (M = J/mu0),
forces in N. Both cuboids have edges along x, y, z and are uniformly
magnetised along +z (a negative J is antiparallel). ``offset`` is the
target centre minus the source centre; the force returned is the force ON
the target (Newton's third law: swapping the roles negates it).

Formula: G. Akoun and J.-P. Yonnet, "3D analytical calculation of the forces
exerted between two cuboidal magnets", IEEE Trans. Magn. 20(5):1962-1964
(1984). Each magnet is two uniformly charged faces (sigma = +-J on its top
and bottom); the force between two parallel charged rectangles is a sum over
their 16 corner combinations of a closed-form potential, so the magnet pair
is a 64-term sum:

    F = J_s J_t / (4 pi mu0) * sum_{i,j,k,l,p,q} (-1)^(i+j+k+l+p+q) phi(u_ij, v_kl, w_pq)
    u_ij = alpha + (-1)^j A - (-1)^i a      (likewise v with beta, B, b; w with gamma, C, c)
    phi_x = (v^2 - w^2)/2 ln(r - u) + u v ln(r - v) + v w atan(u v / (r w)) + r u / 2
    phi_y = (u^2 - w^2)/2 ln(r - v) + u v ln(r - u) + u w atan(u v / (r w)) + r v / 2
    phi_z = -u w ln(r - u) - v w ln(r - v) + u v atan(u v / (r w)) - r w

with (a, b, c), (A, B, C) the source and target half sides, (alpha, beta,
gamma) the offset and r = sqrt(u^2 + v^2 + w^2).

Numerics, and why:

- Removable singularities take their physical limits: ``ln(r - u)`` is
  evaluated as ``ln((v^2 + w^2)/(r + u))`` for u > 0 (no cancellation), and
  set to 0 where its coefficient vanishes (v = w = 0); the atan term is
  ``sgn(w) atan2(u v, r |w|)``, with ``sgn(0)`` taken from the side the target
  is on (``sign(gamma)``): a touching face pair is the limit w -> 0+ of a
  target approaching from above (from below for gamma < 0). |w| < 1e-13 of
  the largest side counts as 0 (rounding residue of gamma = c + C). No NaN
  or inf.
- Lengths are scaled by the largest side before summing, so the terms are of
  order one at contact.
- Very different sizes lose digits too: terms scale with the larger magnet,
  the force with the smaller one's volume (a 0.1 mm cube on a 50 mm cube:
  about 1e-5 relative, measured against 80-bit arithmetic). The returned
  error estimate covers this.
- Far away the 64 terms (each ~ d^2 ln d) cancel to a result ~ d^-4: the
  relative rounding error grows like eps (d/L)^6 ln(d/L). `cuboid_force_with_error`
  estimates it per point and switches to `dipole.far_field_force` (dipole +
  octupole correction, error O((L/d)^4)) where that expansion's rigorous
  error bound is the smaller of the two: see `cuboid_force_with_error`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.constants import mu_0

from mehpp_cad.errors import BadInput
from mehpp_cad.magnets.dipole import (FAR_FIELD_MAX_ERROR, cuboid_moments, far_field_error_bound,
                                      far_field_force)

__all__ = ["cuboid_force", "cuboid_force_with_error", "CLOSED_FORM_ROUNDING_FACTOR"]

#: rounding model of the closed form: relative error <= factor * eps * T / |F|,
#: T = 64 rho^2 (2 + |ln rho|), rho the largest corner distance (scaled
#: units). Calibrated against an 80-bit (np.longdouble) evaluation of the same
#: sum: the observed error stays below 1/5 of this estimate (tested).
CLOSED_FORM_ROUNDING_FACTOR = 1.0

_EPS = np.finfo(float).eps
_SIGNS = np.array([1.0, -1.0, -1.0, 1.0])
_CHUNK = 512
#: |w| below this (in units of the largest side) counts as touching faces
_TOUCH = 1e-13


def _half_sides(dim: ArrayLike, name: str) -> np.ndarray:
    d = np.asarray(dim, dtype=float)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or not np.all(d > 0.0):
        raise BadInput(name, dim, "must be 3 positive, finite side lengths in m")
    return 0.5 * d


def _corner_offsets(h_src: float, h_tgt: float, dtype) -> np.ndarray:
    # order (i, j) = (0,0), (0,1), (1,0), (1,1): (-1)^j A - (-1)^i a
    return np.array([h_tgt - h_src, -h_tgt - h_src, h_tgt + h_src, h_src - h_tgt], dtype=dtype)


def _akoun_sum(hs: np.ndarray, ht: np.ndarray, off: np.ndarray) -> np.ndarray:
    """The 64-term sum (scaled units), shape (n, 3), without the J prefactor.

    Dtype-generic (float64 or longdouble) so tests can check the rounding model.
    """
    dt = off.dtype
    du = _corner_offsets(hs[0], ht[0], dt)
    dv = _corner_offsets(hs[1], ht[1], dt)
    dw = _corner_offsets(hs[2], ht[2], dt)
    sg = _SIGNS.astype(dt)
    sign = sg[:, None, None] * sg[None, :, None] * sg[None, None, :]
    u = off[:, 0, None, None, None] + du[None, :, None, None]
    v = off[:, 1, None, None, None] + dv[None, None, :, None]
    w = off[:, 2, None, None, None] + dw[None, None, None, :]
    side = np.where(off[:, 2] < 0.0, -1.0, 1.0).astype(dt)[:, None, None, None]
    uu, vv, ww = u * u, v * v, w * w
    r = np.sqrt(uu + vv + ww)
    with np.errstate(divide="ignore", invalid="ignore"):
        arg_u = np.where(u > 0.0, (vv + ww) / (r + u), r - u)
        arg_v = np.where(v > 0.0, (uu + ww) / (r + v), r - v)
    # where the argument is 0 its coefficient is 0 too: log -> 0 is the limit
    log_u = np.log(np.where(arg_u > 0.0, arg_u, 1.0))
    log_v = np.log(np.where(arg_v > 0.0, arg_v, 1.0))
    # |w| <= _TOUCH is a touching face pair: a rounding residue of either sign
    # (e.g. from gamma = c + C) must not flip the atan term's branch
    sgn_w = np.where(w > _TOUCH, 1.0, np.where(w < -_TOUCH, -1.0, side))
    uv = u * v
    at = sgn_w * np.arctan2(uv, r * np.abs(w))
    phi_x = 0.5 * (vv - ww) * log_u + uv * log_v + v * w * at + 0.5 * r * u
    phi_y = 0.5 * (uu - ww) * log_v + uv * log_u + u * w * at + 0.5 * r * v
    phi_z = -u * w * log_u - v * w * log_v + uv * at - r * w
    fx = np.einsum("nijk,ijk->n", phi_x, sign)
    fy = np.einsum("nijk,ijk->n", phi_y, sign)
    fz = np.einsum("nijk,ijk->n", phi_z, sign)
    return np.stack([fx, fy, fz], axis=-1)


def _closed_form(hs, ht, off_scaled, dtype=float):
    n = off_scaled.shape[0]
    out = np.empty((n, 3), dtype=dtype)
    for start in range(0, n, _CHUNK):
        sl = slice(start, start + _CHUNK)
        out[sl] = _akoun_sum(hs, ht, off_scaled[sl].astype(dtype))
    return out


def cuboid_force_with_error(
    dim_source: ArrayLike,
    dim_target: ArrayLike,
    j_source: ArrayLike,
    j_target: ArrayLike,
    offset: ArrayLike,
    *,
    method: str = "auto",
) -> tuple[np.ndarray, np.ndarray]:
    """Force (N) on the target cuboid and an estimate of its relative error.

    Parameters are those of `cuboid_force`. Returns ``(force, rel_error)``,
    shapes (..., 3) and (...): ``rel_error`` bounds ``|F - F_true| / |F|``
    (vector norm).

    Switch-over rule (``method="auto"``), per point: with
    ``e_cf = CLOSED_FORM_ROUNDING_FACTOR * eps * T / |F_cf|`` (rounding estimate
    of the closed form, see the constant) and ``e_ff`` =
    `far_field_error_bound` (order 4, rigorous) of `far_field_force`, the far
    field is used where ``e_ff < e_cf`` and ``e_ff < 1e-2``, else the closed
    form. The returned error is the one of the branch used, so across the
    switch the two results differ by at most ``e_cf + e_ff``, i.e. twice the
    error at the switch. For two equal cubes of side L the switch happens at
    d = 35 L with a stated error of 3e-5 (the actual errors there are about
    1e-5 for the closed form and 2e-7 for the far field: the bound is safe,
    not tight).
    ``method="exact"`` forces the closed form, ``"far"`` the far field.
    """
    hs = _half_sides(dim_source, "dim_source")
    ht = _half_sides(dim_target, "dim_target")
    if method not in ("auto", "exact", "far"):
        raise BadInput("method", method, "must be 'auto', 'exact' or 'far'")
    off = np.asarray(offset, dtype=float)
    if off.shape[-1:] != (3,) or not np.all(np.isfinite(off)):
        raise BadInput("offset", offset, "must be finite, with shape (..., 3) in m")
    js = np.asarray(j_source, dtype=float)
    jt = np.asarray(j_target, dtype=float)
    batch = off.shape[:-1]
    flat = off.reshape(-1, 3)
    scale = float(max(hs.max(), ht.max())) * 2.0
    prefactor = np.broadcast_to(js * jt / (4.0 * np.pi * mu_0), batch).reshape(-1)

    dist = np.sqrt(np.einsum("ni,ni->n", flat, flat))
    vol_s, vol_t = 8.0 * hs.prod(), 8.0 * ht.prod()
    rad_s, rad_t = float(np.linalg.norm(hs)), float(np.linalg.norm(ht))
    second, s2, s4 = cuboid_moments(2.0 * hs, 2.0 * ht)
    e_ff = far_field_error_bound(rad_s, rad_t, dist, s2=s2, s4=s4, order=4)

    if method == "far":
        use_far = np.ones(flat.shape[0], dtype=bool)
    else:
        use_far = np.zeros(flat.shape[0], dtype=bool)
    force = np.zeros_like(flat)
    err = np.full(flat.shape[0], np.inf)

    if method != "far":
        f_cf = _closed_form(hs / scale, ht / scale, flat / scale)
        rho = dist / scale + (rad_s + rad_t) / scale
        t_scale = 64.0 * rho * rho * (2.0 + np.abs(np.log(rho)))
        norm = np.sqrt(np.einsum("ni,ni->n", f_cf, f_cf))
        with np.errstate(divide="ignore"):
            e_cf = np.where(norm > 0.0, CLOSED_FORM_ROUNDING_FACTOR * _EPS * t_scale / norm, np.inf)
        force = f_cf * (prefactor * scale * scale)[:, None]
        err = e_cf
        if method == "auto":
            use_far = (e_ff < e_cf) & (e_ff < FAR_FIELD_MAX_ERROR)
    if np.any(use_far):
        m_s = js * vol_s / mu_0
        m_t = jt * vol_t / mu_0
        ms = np.broadcast_to(m_s, batch).reshape(-1)[use_far]
        mt = np.broadcast_to(m_t, batch).reshape(-1)[use_far]
        force[use_far] = far_field_force(ms, mt, flat[use_far], second)
        err[use_far] = e_ff[use_far]
    return force.reshape(batch + (3,)), err.reshape(batch)


def cuboid_force(
    dim_source: ArrayLike,
    dim_target: ArrayLike,
    j_source: ArrayLike,
    j_target: ArrayLike,
    offset: ArrayLike,
    *,
    method: str = "auto",
) -> np.ndarray:
    """Force (N) on a target cuboid magnet from a source cuboid magnet.

    Parameters
    ----------
    dim_source, dim_target : array-like, shape (3,)
        Full side lengths (x, y, z) of each cuboid, in m.
    j_source, j_target : float or array-like broadcastable to ``offset[..., 0]``
        Polarizations along +z in T (negative: magnetised along -z).
    offset : array-like, shape (..., 3)
        Target centre minus source centre, in m. Any value is accepted
        (overlapping bodies give the charge-model value, which is not a
        physical force).
    method : {"auto", "exact", "far"}, keyword-only
        "auto": closed form, or the far-field expansion where it is the more
        accurate (rule in `cuboid_force_with_error`).

    Returns
    -------
    ndarray, shape (..., 3)
        Force on the target. Two coaxial magnets with parallel polarizations
        separated along z attract: F_z < 0 for offset z > 0.

    References
    ----------
    Akoun & Yonnet, IEEE Trans. Magn. 20(5):1962-1964 (1984); formula in the
    module docstring.
    """
    return cuboid_force_with_error(dim_source, dim_target, j_source, j_target, offset, method=method)[0]
