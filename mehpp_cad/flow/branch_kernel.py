"""Compiled branch following for the quasi-static tier (numba): every cell along a pressure path.

`follow_branch` (quasistatic.py) is the rule for one cell and one pressure; the
quasi-static cycle applies it to every cell at every path sample (3,200 calls
for the lumped baseline: 0.15 s of Python, most of a sweep's [flow] cost).
`walk_branches` is the same rule, the same arithmetic (the interpolation of
the fine table written as numpy's `interp` computes it), over the whole path
in one call.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["walk_branches"]


@njit(cache=True, nogil=True)
def _interp(x, xp, fp):
    """numpy.interp(x, xp, fp) for increasing xp (its formula: fp[j] + slope (x - xp[j]))."""
    n = xp.size
    if x <= xp[0]:
        return fp[0]
    if x >= xp[n - 1]:
        return fp[n - 1]
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xp[mid] <= x:
            lo = mid
        else:
            hi = mid
    if xp[lo] == x:
        return fp[lo]
    slope = (fp[lo + 1] - fp[lo]) / (xp[lo + 1] - xp[lo])
    return slope * (x - xp[lo]) + fp[lo]


@njit(cache=True, nogil=True)
def _follow(zs, ps, z_in, z_out, z_start, p):
    """`quasistatic.follow_branch` on one law's fine table (zs, ps)."""
    n = zs.size
    i = np.searchsorted(zs, z_start)
    i = min(max(i, 0), n - 1)
    p_here = _interp(z_start, zs, ps)
    if p > p_here:              # pushed inward: the last z' <= z_start with P(z') >= p
        j = i
        while j >= 0 and not (ps[j] >= p):
            j -= 1
        if j < 0:
            return z_in
        if j + 1 <= i and ps[j] != ps[j + 1]:
            return zs[j] + (p - ps[j]) * (zs[j + 1] - zs[j]) / (ps[j + 1] - ps[j])
        return zs[j]
    if p < p_here:              # pulled outward: the first z' >= z_start with P(z') <= p
        j = i
        while j < n and not (ps[j] <= p):
            j += 1
        if j >= n:
            return z_out
        if j - 1 >= i and ps[j] != ps[j - 1]:
            return zs[j - 1] + (p - ps[j - 1]) * (zs[j] - zs[j - 1]) / (ps[j] - ps[j - 1])
        return zs[j]
    return z_start


@njit(cache=True, nogil=True)
def walk_branches(zs, ps, z_in, z_out, law_of, z0, path_p):
    """Heights (n, P) of n cells along the pressures path_p (P,), each from the previous one's
    equilibrium by `_follow`, starting at z0 (n,) for path_p[0]. zs, ps: (L, S) fine tables of
    the L laws; z_in, z_out: (L,); law_of: (n,) each cell's law."""
    n = law_of.size
    out = np.empty((n, path_p.size))
    for c in range(n):
        out[c, 0] = z0[c]
    for k in range(1, path_p.size):
        for c in range(n):
            law = law_of[c]
            out[c, k] = _follow(zs[law], ps[law], z_in[law], z_out[law], out[c, k - 1], path_p[k])
    return out
