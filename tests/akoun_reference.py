"""Test-only reference: the Akoun-Yonnet 64-term sum in 80-bit arithmetic (np.longdouble).

The package has one implementation of the formula, the compiled float64 kernel
(`mehpp_cad.magnets.cuboid_kernel`); this plain numpy transcription of the
formula in `analytic_cuboid`'s docstring (every one of the 64 terms, no symmetry
shortcut) is the oracle its rounding is measured against, with ~2000 times less
rounding than float64 (it was the package's numpy sum before the kernel).
"""

from __future__ import annotations

import numpy as np
from scipy.constants import mu_0

LD = np.longdouble
_SIGNS = np.array([1.0, -1.0, -1.0, 1.0])
_TOUCH = 1e-13


def _corner_offsets(h_src, h_tgt):
    # order (i, j) = (0,0), (0,1), (1,0), (1,1): (-1)^j A - (-1)^i a
    return np.array([h_tgt - h_src, -h_tgt - h_src, h_tgt + h_src, h_src - h_tgt], dtype=LD)


def akoun_sum_80(hs, ht, off) -> np.ndarray:
    """The sum in scaled units without the J prefactor: hs, ht (3,), off (n, 3) -> (n, 3)
    as float64 (each input taken exactly, computed in 80 bits)."""
    hs, ht, off = (np.asarray(v, float).astype(LD) for v in (hs, ht, off))
    return _akoun_80_ld(hs, ht, off.reshape(-1, 3)).astype(float)


def exact_longdouble(dim_s, dim_t, j_s, j_t, off) -> np.ndarray:
    """The force (N) on the target, (n, 3): the same sum in 80-bit arithmetic."""
    scale = max(np.max(dim_s), np.max(dim_t))
    hs = np.asarray(dim_s, LD) / (2 * LD(scale))
    ht = np.asarray(dim_t, LD) / (2 * LD(scale))
    off80 = np.asarray(off, LD).reshape(-1, 3) / LD(scale)
    raw = _akoun_80_ld(hs, ht, off80)
    return raw.astype(float) * (j_s * j_t / (4 * np.pi * mu_0) * scale * scale)


def _akoun_80_ld(hs, ht, off):
    """akoun_sum_80 on longdouble inputs (no rounding of the scaled inputs to float64)."""
    du, dv, dw = (_corner_offsets(hs[k], ht[k]) for k in range(3))
    sg = _SIGNS.astype(LD)
    sign = sg[:, None, None] * sg[None, :, None] * sg[None, None, :]
    u = off[:, 0, None, None, None] + du[None, :, None, None]
    v = off[:, 1, None, None, None] + dv[None, None, :, None]
    w = off[:, 2, None, None, None] + dw[None, None, None, :]
    side = np.where(off[:, 2] < 0.0, -1.0, 1.0).astype(LD)[:, None, None, None]
    uu, vv, ww = u * u, v * v, w * w
    r = np.sqrt(uu + vv + ww)
    with np.errstate(divide="ignore", invalid="ignore"):
        arg_u = np.where(u > 0.0, (vv + ww) / (r + u), r - u)
        arg_v = np.where(v > 0.0, (uu + ww) / (r + v), r - v)
    log_u = np.log(np.where(arg_u > 0.0, arg_u, 1.0))
    log_v = np.log(np.where(arg_v > 0.0, arg_v, 1.0))
    sgn_w = np.where(w > _TOUCH, 1.0, np.where(w < -_TOUCH, -1.0, side))
    uv = u * v
    at = sgn_w * np.arctan2(uv, r * np.abs(w))
    phi_x = 0.5 * (vv - ww) * log_u + uv * log_v + v * w * at + 0.5 * r * u
    phi_y = 0.5 * (uu - ww) * log_v + uv * log_u + u * w * at + 0.5 * r * v
    phi_z = -u * w * log_u - v * w * log_v + uv * at - r * w
    return np.stack([np.einsum("nijk,ijk->n", phi, sign) for phi in (phi_x, phi_y, phi_z)], axis=-1)
