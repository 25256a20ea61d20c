"""How strongly the wall couples a magnet's slice to the bare gap beside it: a linear plate cell.

One pitch of the right section's wall (x along the channel, period = pitch; y across the
lumen, width b = lumen width) as a linear Kirchhoff plate of the membrane's thickness,
clamped at the lumen's edges, with the magnet's footprint (length L along x, width w along
y) a rigid pad (its bending stiffness STIFF_PAD times the wall's). By symmetry a quarter:
zero slope across x = 0, x = pitch / 2 and y = 0 (Morley elements, scikit-fem). Under a
uniform pressure and a force on the pad, the pad's deflection gives the cell's stiffness K
(pressure per deflection) and its force lever c (pressure per unit force per pitch at fixed
deflection); the same plate with the pad along the whole pitch is the plane model (K_s, c_s),
without a pad the bare wall (K_g). Where the cell lies between the plane model and the two
other cases of `magnet_length`:

- alpha_stiffness = (K_s - K_c) / ((1 - phi)(K_s - K_g)): the fraction of the centre-tied
  case's softening;
- alpha_force = (c_c - c_s) / (c_s / phi - c_s): the fraction of the independent case's force
  concentration.

Linear theory with a bonded rigid footprint and clamped edges. The pad's corner makes the
plate's moments singular and the fractions converge slowly, from above (baseline
alpha_stiffness 0.275, 0.212, 0.161, 0.144, 0.127 at 8, 16, 32, 48, 96 elements across the
half-width; alpha_force 0.024, 0.020, 0.016, 0.014, 0.013): `coupling` takes two meshes and
extrapolates at order 1 (0.110 and 0.011), its error bar the last step; a slower order would
put the limit lower still, so the extrapolation is an upper estimate of the coupling's cost.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import BadInput

__all__ = ["STIFF_PAD", "CellCoupling", "pad_deflections", "coupling"]

#: the pad's bending stiffness over the wall's (rigid to 1e-3 in the fractions: 1e4 vs 1e5)
STIFF_PAD = 1e4
POISSON = 0.49


def pad_deflections(width: float, thickness: float, pitch: float, pad_length: float, pad_width: float,
                    elements: int = 48, pad_stiffness: float = STIFF_PAD) -> tuple[float, float]:
    """The pad centre's deflection of the quarter cell (lengths in any one unit, E = 1) under a
    unit pressure and under a unit force on the whole pad (one pitch's magnet): (a, b).
    pad_stiffness = 0 gives the bare plate (a clamped strip)."""
    from skfem import Basis, BilinearForm, ElementTriMorley, LinearForm, MeshTri, asm, condense, solve
    from skfem.helpers import dd, ddot, trace

    hx, hy = pitch / 2, width / 2
    nx = max(8, int(round(elements * hx / hy)))
    xs = np.unique(np.concatenate([np.linspace(0, hx, nx + 1), [min(pad_length / 2, hx)]]))
    ys = np.unique(np.concatenate([np.linspace(0, hy, elements + 1), [min(pad_width / 2, hy)]]))
    mesh = MeshTri.init_tensor(xs, ys)
    basis = Basis(mesh, ElementTriMorley())
    d0 = thickness ** 3 / (12 * (1 - POISSON ** 2))
    tol = 1e-9 * hy

    @BilinearForm
    def bending(u, v, p):
        pad = (p.x[0] < pad_length / 2 + tol) & (p.x[1] < pad_width / 2 + tol)
        d = d0 * (1 + pad_stiffness * pad)
        return d * ((1 - POISSON) * ddot(dd(u), dd(v)) + POISSON * trace(dd(u)) * trace(dd(v)))

    @LinearForm
    def pressure(v, p):
        return v

    k = asm(bending, basis)
    f_p = asm(pressure, basis)
    fixed = [basis.get_dofs(mesh.facets_satisfying(s)).facet["u_n"] for s in
             (lambda x: x[0] < tol, lambda x: x[0] > hx - tol, lambda x: x[1] < tol)]
    edge = basis.get_dofs(mesh.facets_satisfying(lambda x: x[1] > hy - tol))
    fixed += [edge.nodal["u"], edge.facet["u_n"]]
    fixed = np.unique(np.concatenate(fixed))
    centre = int(basis.nodal_dofs[0, int(np.argmin(np.sum(mesh.p ** 2, axis=0)))])
    f_f = np.zeros(basis.N)
    f_f[centre] = 0.25                       # a quarter of the pad's unit force
    w_p = solve(*condense(k, f_p, D=fixed))
    w_f = solve(*condense(k, f_f, D=fixed))
    return float(w_p[centre]), float(w_f[centre])


def _fractions(width, thickness, pitch, pad_length, pad_width, elements) -> tuple[float, float]:
    a_s, b_s = pad_deflections(width, thickness, pitch, pitch, pad_width, elements)
    a_c, b_c = pad_deflections(width, thickness, pitch, pad_length, pad_width, elements)
    a_g, _ = pad_deflections(width, thickness, pitch, pitch, pad_width, elements, pad_stiffness=0.0)
    fill = pad_length / pitch
    k_s, k_c, k_g = 1 / a_s, 1 / a_c, 1 / a_g
    c_s, c_c = b_s / a_s, b_c / a_c
    return (k_s - k_c) / ((1 - fill) * (k_s - k_g)), (c_c - c_s) / (c_s / fill - c_s)


@dataclass(frozen=True)
class CellCoupling:
    """alpha_stiffness, alpha_force (see the module docstring), extrapolated in the mesh, and
    their error bars (the extrapolation's last step)."""

    alpha_stiffness: float
    alpha_force: float
    stiffness_error: float
    force_error: float


def coupling(width: float, thickness: float, pitch: float, pad_length: float, pad_width: float,
             elements: int = 48) -> CellCoupling:
    """The plate cell's fractions at `elements` and twice as many across the half-width,
    extrapolated with the observed order 1 (lengths in m or any one unit)."""
    if not (0 < pad_length < pitch) or not (0 < pad_width <= width) or thickness <= 0:
        raise BadInput("magnets.inner", f"{pad_length:.4g} x {pad_width:.4g} at pitch {pitch:.4g}",
                       "the pad must be shorter than its pitch and no wider than the lumen")
    scale = 1.0 / width                    # the plate problem is scale-free: work in units of b
    args = (1.0, thickness * scale, pitch * scale, pad_length * scale, pad_width * scale)
    coarse = np.array(_fractions(*args, elements))
    fine = np.array(_fractions(*args, 2 * elements))
    extrapolated = 2 * fine - coarse
    err = np.abs(extrapolated - fine)
    return CellCoupling(float(extrapolated[0]), float(extrapolated[1]), float(err[0]), float(err[1]))
