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
- The sum is compiled (`cuboid_kernel.akoun_rows`, the formula's one
  implementation): rows of points, each row its own pair of cuboids
  (`cuboid_force_rows`, a chunk's tolerance samples in one call), with exact
  shortcuts for coincident corners and zero lateral offsets (its docstring).
  An 80-bit evaluation of the plain 64 terms is the tests' reference.
- Far away the 64 terms (each ~ d^2 ln d) cancel to a result ~ d^-4: the
  relative rounding error grows like eps (d/L)^6 ln(d/L). `cuboid_force_with_error`
  estimates it per point and switches to `dipole.far_field_force` (dipole +
  octupole correction, error O((L/d)^4)) where that expansion's rigorous
  error bound is the smaller of the two: see `cuboid_force_with_error`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from mehpp_cad.magnets.constants import MU_0 as mu_0

from mehpp_cad.errors import BadInput
from mehpp_cad.magnets.dipole import (FAR_FIELD_MAX_ERROR, cuboid_moments, far_field_error_bound,
                                      far_field_force)

__all__ = ["cuboid_force", "cuboid_force_with_error", "cuboid_force_rows", "CLOSED_FORM_ROUNDING_FACTOR"]

#: rounding model of the closed form: relative error <= factor * eps * T / |F|,
#: T = 64 rho^2 (2 + |ln rho|), rho the largest corner distance (scaled
#: units). Calibrated against an 80-bit (np.longdouble) evaluation of the same
#: sum (tests/akoun_reference.py): the observed error stays below 1/5 of this
#: estimate (tested, for the plain sum and for each of the kernel's shortcuts).
CLOSED_FORM_ROUNDING_FACTOR = 1.0

_EPS = np.finfo(float).eps


def _half_sides(dim: ArrayLike, name: str, rows: int | None = None) -> np.ndarray:
    """Half sides (3,), or (rows, 3) where rows is given."""
    d = np.asarray(dim, dtype=float)
    want = (3,) if rows is None else (rows, 3)
    if d.shape != want or not np.all(np.isfinite(d)) or not np.all(d > 0.0):
        raise BadInput(name, dim if rows is None else f"shape {d.shape}",
                       f"must be {'3' if rows is None else f'({rows}, 3)'} positive, finite side lengths in m")
    return 0.5 * d


def _closed_form(hs: np.ndarray, ht: np.ndarray, off_scaled: np.ndarray) -> np.ndarray:
    """The 64-term sum (scaled units) without the J prefactor: hs, ht (R, 3) half sides,
    off_scaled (R, P, 3); returns (R, P, 3). The compiled kernel `cuboid_kernel.akoun_rows`."""
    from .cuboid_kernel import akoun_rows

    out = np.empty(off_scaled.shape)
    akoun_rows(np.ascontiguousarray(hs, dtype=float), np.ascontiguousarray(ht, dtype=float),
               np.ascontiguousarray(off_scaled, dtype=float), out)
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
    One row of `cuboid_force_rows`.
    """
    hs = _half_sides(dim_source, "dim_source")[None, :]
    ht = _half_sides(dim_target, "dim_target")[None, :]
    off = _offsets(offset)
    batch = off.shape[:-1]
    js = np.broadcast_to(np.asarray(j_source, dtype=float), batch).reshape(1, -1)
    jt = np.broadcast_to(np.asarray(j_target, dtype=float), batch).reshape(1, -1)
    force, err = _rows(hs, ht, js, jt, off.reshape(1, -1, 3), method)
    return force.reshape(batch + (3,)), err.reshape(batch)


def cuboid_force_rows(
    dim_source: ArrayLike,
    dim_target: ArrayLike,
    j_source: ArrayLike,
    j_target: ArrayLike,
    offset: ArrayLike,
    *,
    method: str = "auto",
) -> tuple[np.ndarray, np.ndarray]:
    """`cuboid_force_with_error` for R rows of points, each row its own pair of cuboids.

    dim_source, dim_target: (R, 3) full side lengths (m); j_source, j_target:
    polarizations (T), (R,) or broadcastable to (R, P); offset: (R, P, 3) m.
    Returns (force (R, P, 3) N, rel_error (R, P)); each row is
    `cuboid_force_with_error` of its own cuboids at its P offsets, bit for bit
    (one compiled call for all rows: a chunk's new geometries at once).
    """
    off = _offsets(offset)
    if off.ndim != 3:
        raise BadInput("offset", f"shape {off.shape}", "must have shape (R, P, 3), in m")
    rows, points = off.shape[:2]
    hs = _half_sides(dim_source, "dim_source", rows)
    ht = _half_sides(dim_target, "dim_target", rows)

    def per_point(j, name):
        j = np.asarray(j, dtype=float)
        j = j[:, None] if j.ndim == 1 else j
        try:
            return np.broadcast_to(j, (rows, points))
        except ValueError:
            raise BadInput(name, f"shape {j.shape}", f"must broadcast to ({rows},) or ({rows}, {points})") from None

    return _rows(hs, ht, per_point(j_source, "j_source"), per_point(j_target, "j_target"), off, method)


def _offsets(offset: ArrayLike) -> np.ndarray:
    off = np.asarray(offset, dtype=float)
    if off.shape[-1:] != (3,) or not np.all(np.isfinite(off)):
        raise BadInput("offset", offset, "must be finite, with shape (..., 3) in m")
    return off


def _rows(hs: np.ndarray, ht: np.ndarray, js: np.ndarray, jt: np.ndarray, off: np.ndarray,
          method: str) -> tuple[np.ndarray, np.ndarray]:
    """The force (R, P, 3) and its error (R, P): half sides hs, ht (R, 3), J (R, P), offsets (R, P, 3)."""
    if method not in ("auto", "exact", "far"):
        raise BadInput("method", method, "must be 'auto', 'exact' or 'far'")
    scale = (np.maximum(hs.max(axis=1), ht.max(axis=1)) * 2.0)[:, None]
    prefactor = js * jt / (4.0 * np.pi * mu_0)

    dist = np.sqrt(np.einsum("rpi,rpi->rp", off, off))
    vol_s, vol_t = (8.0 * hs.prod(axis=1))[:, None], (8.0 * ht.prod(axis=1))[:, None]
    rad_s, rad_t = np.linalg.norm(hs, axis=1)[:, None], np.linalg.norm(ht, axis=1)[:, None]
    second, s2, s4 = cuboid_moments(2.0 * hs, 2.0 * ht)
    e_ff = far_field_error_bound(rad_s, rad_t, dist, s2=s2[:, None], s4=s4[:, None], order=4)

    use_far = np.full(dist.shape, method == "far")
    force = np.zeros(off.shape)
    err = np.full(dist.shape, np.inf)
    if method != "far":
        f_cf = _closed_form(hs / scale, ht / scale, off / scale[:, :, None])
        rho = dist / scale + (rad_s + rad_t) / scale
        t_scale = 64.0 * rho * rho * (2.0 + np.abs(np.log(rho)))
        norm = np.sqrt(np.einsum("rpi,rpi->rp", f_cf, f_cf))
        with np.errstate(divide="ignore"):
            e_cf = np.where(norm > 0.0, CLOSED_FORM_ROUNDING_FACTOR * _EPS * t_scale / norm, np.inf)
        force = f_cf * (prefactor * scale * scale)[:, :, None]
        err = e_cf
        if method == "auto":
            use_far = (e_ff < e_cf) & (e_ff < FAR_FIELD_MAX_ERROR)
    if np.any(use_far):
        ms = np.broadcast_to(js * vol_s / mu_0, dist.shape)[use_far]
        mt = np.broadcast_to(jt * vol_t / mu_0, dist.shape)[use_far]
        sec = np.broadcast_to(second[:, None, :], off.shape)[use_far]
        force[use_far] = far_field_force(ms, mt, off[use_far], sec)
        err[use_far] = e_ff[use_far]
    return force, err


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
