"""Is the symmetric solution the one that happens? The FE path's stability against the mirror planes' excluded modes.

The FE (`fe.py`) models a quarter of the cross-section, so it only admits
deformations even about both mirror planes (y = 0, the channel's mid-width,
and z = 0, the lumen's mid-plane). Its walls carry compression, so the tube
might instead collapse sideways or sway toward one stop. For a symmetric
state, the full cross-section's tangent stiffness splits into four
independent blocks by the parity of a perturbation about each plane, and each
block is the quarter's tangent with that parity's conditions on the planes:

- even about a plane: no displacement across it (the model's own condition);
- odd about a plane: no displacement along it, and the pressure field q
  (a scalar, so odd with the mode) zero on it.

Chamber pressure control is the physical loading, so the quarter's tangent
is taken at fixed p, the tracked height free: its lowest eigenvalue in a
block turns negative where that block's mode turns unstable. The even-even
block must then agree with the traced path itself (unstable exactly where
dp/dz > 0 on it: the test), and an odd block that turns negative where the
even-even one is still positive means the tube leaves the symmetric path
there: the quarter model's p(z) is no longer what happens.

What each block holds (scaled as `fe.py`: units of t and mu):
- the silicone's and magnet's tangent, the contacts' (the lumen closing
  contact is between the two walls, so a mode odd about z = 0 does not change
  its gap: it is left out of those blocks), the follower pressure's load
  stiffness (symmetrised: on the whole tube's closed outer contour it is
  symmetric; the quarter's ends at the planes add a small skew part);
- the magnet force's change with the magnet's height: -df/dz on the magnet's
  mean vertical displacement. Even about both planes f = opening - closing
  (both magnets move apart); odd about z = 0 (the two membrane magnets move
  together, the gap between them fixed) only the pull of the wall magnet,
  d(opening)/dz. A mode odd about y = 0 does not move a magnet's centre
  vertically; the magnets' lateral forces (aligning, so stabilising for
  these attracting pairs) are not modelled.
- The rigid motion each odd block admits (a vertical translation odd about
  z = 0, a sideways translation odd about y = 0, a rotation odd about both)
  is held: in the pump the tube is bonded at its ends, and that 3-D restraint
  is outside a plane model. So the check is of the cross-section's own
  deformation modes.

Cost: one FE trace of the section and a dense eigenvalue solve per state and
block (the q field condensed): seconds per state at the default mesh, so this
is a bench study (`mehpp bench --suite symmetry`), small meshes in tests.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace

import numpy as np

from ..errors import BadInput
from .geometry import CrossSection, SectionGeometry

__all__ = ["Parity", "Mode", "MODES", "SymmetryCheck", "fe_symmetry_check"]


class Parity(enum.Enum):
    EVEN = "even"
    ODD = "odd"


@dataclass(frozen=True)
class Mode:
    """A perturbation's parity about the mirror plane y = 0 (mid-width) and z = 0 (mid-lumen)."""

    about_y: Parity
    about_z: Parity

    @property
    def name(self) -> str:
        return f"{self.about_y.value}-{self.about_z.value}"

    @property
    def description(self) -> str:
        return {("even", "even"): "symmetric (the quarter model's own)",
                ("even", "odd"): "the two walls move together (toward one stop)",
                ("odd", "even"): "sideways (the walls sway along the lumen's width)",
                ("odd", "odd"): "twisting (the cross-section shears)"}[(self.about_y.value, self.about_z.value)]


MODES = tuple(Mode(a, b) for a in Parity for b in Parity)
SYMMETRIC = MODES[0]

#: the held rigid motion's stiffness, times the largest diagonal entry of the block
_RIGID_HOLD = 10.0


@dataclass(frozen=True)
class SymmetryCheck:
    """Lowest eigenvalue of each mode's pressure-controlled tangent along the FE's traced path.

    z (m) and p (Pa): the traced states (heights requested and reached, increasing z); lowest:
    mode name -> (K,) lowest eigenvalues (units of mu, scaled by each block's own at the
    state nearest z0, so 1 there); z0 (m) the rest height.
    """

    z: np.ndarray
    p: np.ndarray
    lowest: dict[str, np.ndarray]
    z0: float

    def unstable(self, mode: Mode) -> np.ndarray:
        """(K,) where the mode is unstable (its lowest eigenvalue below 0)."""
        return self.lowest[mode.name] < 0.0

    def leaves_symmetry(self) -> dict[str, np.ndarray]:
        """Per excluded mode, the states where it is unstable while the symmetric one is stable:
        there the tube leaves the quarter model's path."""
        sym_ok = ~self.unstable(SYMMETRIC)
        return {m.name: self.unstable(m) & sym_ok for m in MODES[1:] if m.name in self.lowest}


def _components(m) -> tuple[np.ndarray, np.ndarray]:
    """The u dofs of each displacement component (y, z) of the FE model's basis."""
    from skfem import Basis, ElementQuad2, ElementVector

    bu = Basis(m.mesh, ElementVector(ElementQuad2()), intorder=1)
    comp = [np.concatenate([bu.nodal_dofs[i], bu.facet_dofs[i], bu.interior_dofs[i]]) for i in (0, 1)]
    if bu.N != m.n_u:
        raise AssertionError("the symmetry check's basis differs from the FE model's")
    return comp[0], comp[1]


def _block_dofs(m, mode: Mode, comp_y: np.ndarray, comp_z: np.ndarray):
    """(free u dofs, used q dofs, the admitted rigid motion's kind or None) of a mode's block."""
    tol = 1e-9
    loc = m.doflocs
    fixed = []
    q_loc = m.mesh.p[:, m.q_used]
    q_keep = np.ones(len(m.q_used), bool)
    on_y = (comp_y[np.abs(loc[0, comp_y]) < tol], comp_z[np.abs(loc[0, comp_z]) < tol])
    fixed.append(on_y[0] if mode.about_y is Parity.EVEN else on_y[1])
    if mode.about_y is Parity.ODD:
        q_keep &= np.abs(q_loc[0]) > tol
    if m.dims.clamped:
        hb = m.dims.half_b
        fixed += [comp_y[np.abs(loc[0, comp_y] - hb) < tol], comp_z[np.abs(loc[0, comp_z] - hb) < tol]]
    else:
        on_z = (comp_y[np.abs(loc[1, comp_y]) < tol], comp_z[np.abs(loc[1, comp_z]) < tol])
        fixed.append(on_z[1] if mode.about_z is Parity.EVEN else on_z[0])
        if mode.about_z is Parity.ODD:
            q_keep &= np.abs(q_loc[1]) > tol
    is_fixed = np.zeros(m.n_u, bool)
    is_fixed[np.concatenate(fixed)] = True
    rigid = None
    if not m.dims.clamped and mode is not SYMMETRIC:
        rigid = ("vertical" if mode.about_y is Parity.EVEN else
                 "sideways" if mode.about_z is Parity.EVEN else "rotation")
    return np.nonzero(~is_fixed)[0], m.q_used[q_keep], rigid


def _rigid_motion(m, kind: str, u: np.ndarray, comp_y: np.ndarray, comp_z: np.ndarray) -> np.ndarray:
    """(n_u,) the rigid motion of the deformed section (current positions: a rotation about
    the reference centre of the deformed shape, not of the undeformed one)."""
    r = np.zeros(m.n_u)
    if kind == "vertical":
        r[comp_z] = 1.0
    elif kind == "sideways":
        r[comp_y] = 1.0
    else:
        r[comp_y] = -(m.doflocs[1, comp_y] + u[comp_z])
        r[comp_z] = m.doflocs[0, comp_z] + u[comp_y]
    return r


def _lowest(k_full, n_u: int, free: np.ndarray, q_dofs: np.ndarray, rigid: np.ndarray | None) -> float:
    """The lowest eigenvalue of the block: its u-u tangent with q condensed, rigid motion held."""
    from scipy.linalg import eigh, solve
    from threadpoolctl import threadpool_limits

    k = k_full.toarray() if hasattr(k_full, "toarray") else np.asarray(k_full)
    k = 0.5 * (k + k.T)
    qi = q_dofs + n_u
    # one BLAS thread: on a shared 2-core machine, threads fighting make this 10x slower (measured)
    with threadpool_limits(limits=1, user_api="blas"):
        kuq = k[np.ix_(free, qi)]
        s = k[np.ix_(free, free)] - kuq @ solve(k[np.ix_(qi, qi)], kuq.T, assume_a="sym")
        if rigid is not None:
            r = rigid[free]
            r = r / np.linalg.norm(r)
            s = s + _RIGID_HOLD * float(np.max(np.diag(s))) * np.outer(r, r)
        return float(eigh(s, eigvals_only=True, subset_by_index=[0, 0])[0])


def fe_symmetry_check(geom: SectionGeometry, z: np.ndarray, f_open: np.ndarray | None = None,
                      f_close: np.ndarray | None = None, mesh=None,
                      modes: tuple[Mode, ...] = MODES) -> SymmetryCheck:
    """The lowest eigenvalue of each mode's tangent at the FE's traced states at heights z (m).

    f_open, f_close (N/m, per unit channel length, both > 0 for attraction; None: 0): the pull
    of the wall magnet and of the other membrane magnet on the magnet, so the FE's load is
    f = f_open - f_close. Rectangular lumen only (the circular one is traced by arc length).
    """
    from . import fe

    if geom.cross_section is CrossSection.CIRCULAR:
        raise BadInput("cross_section", geom.cross_section.value, "the symmetry check is for the rectangular lumen")
    z = np.asarray(z, float)
    zero = np.zeros_like(z)
    f_open = zero if f_open is None else np.asarray(f_open, float)
    f_close = zero if f_close is None else np.asarray(f_close, float)
    if geom.magnet is None and (np.any(f_open != 0) or np.any(f_close != 0)):
        raise BadInput("magnet_force_per_length", "non-zero", "must be 0 for a section without a magnet")
    f_net = f_open - f_close
    zz, ff = fe._check(geom, z, f_net, 0.0)
    fem = fe._as_mesh(mesh if mesh is not None else fe.DEFAULT_MESH)
    m, states, _, _ = fe._solve(geom, zz, ff, 0.0, fem, True)
    t, mu = geom.thickness, geom.shear_modulus
    order = np.argsort(zz)
    zs_t = zz[order] / t
    # the FE's load per half model in units of mu t, and its height derivatives (units of mu)
    half = lambda f: f[order] / (2.0 * mu * t)  # noqa: E731
    d_net = np.gradient(half(f_net), zs_t) if len(zs_t) > 1 else np.zeros(1)
    d_open = np.gradient(half(f_open), zs_t) if len(zs_t) > 1 else np.zeros(1)
    comp_y, comp_z = _components(m)
    blocks = {mode: _block_dofs(m, mode, comp_y, comp_z) for mode in modes
              if not (m.dims.clamped and mode.about_z is Parity.ODD)}
    lumen = "lumen closing (mirror plane z = 0)"
    walls_only = replace(m, contacts={lumen: m.contacts[lumen]}, pairs=()) if lumen in m.contacts else None
    sol = fe._Solver(m, 0.0, True)
    rows_z, rows_p, low = [], [], {mode.name: [] for mode in blocks}
    for j, zt in enumerate(zs_t):
        s = states.get(float(zt))
        if s is None:           # not reached (past a fold)
            continue
        fm = float(np.interp(zt, zs_t, half(f_net)))
        _, k, _, _ = sol._residual(s, fm)
        k_lumen = fe._pad(fe._contact(walls_only, s.u)[1], k.shape) if walls_only is not None else None
        rows_z.append(zt * t)
        rows_p.append(s.p * mu)
        for mode, (free, q_dofs, rigid) in blocks.items():
            kk = k
            if mode.about_z is Parity.ODD and k_lumen is not None:
                kk = k - k_lumen
            slope = 0.0 if mode.about_y is Parity.ODD else (d_net[j] if mode.about_z is Parity.EVEN else d_open[j])
            if slope != 0.0:
                mv = m.m_vec
                nz = np.nonzero(mv)[0]
                from scipy.sparse import coo_matrix

                kk = kk - coo_matrix((slope * np.outer(mv[nz], mv[nz]).ravel(),
                                      (np.repeat(nz, nz.size), np.tile(nz, nz.size))), shape=k.shape).tocsr()
            held = None if rigid is None else _rigid_motion(m, rigid, s.u, comp_y, comp_z)
            low[mode.name].append(_lowest(kk, m.n_u, free, q_dofs, held))
    if not rows_z:
        raise BadInput("z", z, "the FE reached none of these heights")
    zr = np.array(rows_z)
    ref = int(np.argmin(np.abs(zr - geom.z0)))
    lowest = {name: np.array(v) / abs(v[ref]) for name, v in low.items()}
    return SymmetryCheck(z=zr, p=np.array(rows_p), lowest=lowest, z0=geom.z0)
