"""Force on a magnet by magpylib's meshed force computation (getFT).

magpylib.getFT cuts the target into about `cells` uniformly magnetised cells,
takes the field gradient at each cell centre by finite differences and sums
F = (grad B) . m over the cells. getFT supports paths: the target is given
all P positions as its path, so a whole force curve is one call. Its error
falls slowly with the cell count (midpoint rule in the volume, about
cells^(-2/3)), which is why it is the reference-free baseline, not the default.

SI units throughout: lengths m, polarization T, force N.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from .surface_charge import relative_difference

__all__ = ["make_target", "mesh_force", "mesh_force_estimate"]


def make_target(shape: str, dims: Sequence[float], polarization: float,
                positions: np.ndarray | Sequence[float] = (0.0, 0.0, 0.0)) -> Any:
    """A magpylib Cuboid or Cylinder magnetised along z, on a path of positions (m)."""
    import magpylib as magpy

    pos = np.asarray(positions, dtype=float)
    if shape == "cuboid":
        return magpy.magnet.Cuboid(dimension=tuple(float(v) for v in dims),
                                   polarization=(0.0, 0.0, float(polarization)), position=pos)
    if shape == "cylinder":
        return magpy.magnet.Cylinder(dimension=tuple(float(v) for v in dims),
                                     polarization=(0.0, 0.0, float(polarization)), position=pos)
    raise ValueError(f"shape must be 'cuboid' or 'cylinder'; instead received {shape!r}")


def _step(dims: Sequence[float]) -> float:
    # magpylib's advice: eps = 1e-5 x characteristic size of the system
    return 1e-5 * float(min(dims))


def mesh_force(sources: Any, shape: str, dims: Sequence[float], polarization: float,
               positions: np.ndarray, cells: int = 512) -> np.ndarray:
    """Force (N) on a z-magnetised target at each of P positions, (P, 3).

    sources: a magpylib source or list of static sources; shape/dims/
    polarization describe the target (see surface_charge.surface_force).
    cells: getFT's meshing (target number of cells).
    """
    import magpylib as magpy

    pos = np.atleast_2d(np.asarray(positions, dtype=float))
    if cells < 1:
        raise ValueError(f"cells must be at least 1; instead received {cells}")
    target = make_target(shape, dims, polarization, pos)
    srcs = sources if isinstance(sources, (list, tuple)) else [sources]
    F, _ = magpy.getFT(list(srcs), target, meshing=int(cells), eps=_step(dims), squeeze=False)
    # shape (s, p, t, 3): sum the sources, one target
    return np.asarray(F).sum(axis=0)[:, 0, :].reshape(len(pos), 3)


def mesh_force_estimate(sources: Any, shape: str, dims: Sequence[float], polarization: float,
                        positions: np.ndarray, cells: int = 512,
                        scale: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """mesh_force at `cells` and a relative error estimate for it.

    The estimate is max over positions of |F(cells) - F(cells/8)| / |F(cells)|
    (half the cell size along each side), floored at 1e-15: the error of the
    coarser result, an over-estimate for the finer one, at 1/8 extra cost.
    scale: optional (P,) N floor for the denominator (see relative_difference).
    """
    f_hi = mesh_force(sources, shape, dims, polarization, positions, cells)
    f_lo = mesh_force(sources, shape, dims, polarization, positions, max(1, cells // 8))
    return f_hi, relative_difference(f_hi, f_lo, scale)
