"""The frame model: a geometrically exact plane beam of the tube wall's mid-surface (SI).

Simo-Reissner beam (extensible, shear-deformable, finite rotations) in plane
strain: per unit channel length the wall of thickness t has bending stiffness
D = E t^3 / (12 (1 - nu^2)) (`membrane.bending_stiffness`), axial stiffness
EA = E t / (1 - nu^2) and shear stiffness k G t with k = 5/6. Strains at a
section of reference arc length s, with r the mid-line position and phi the
section's angle: eps = t.r' - 1, gam = n.r', kap = phi'; stored energy per
length W = W_ax(eps) + (kGA gam^2 + D kap^2) / 2 with the stretching law
W_ax neo-Hookean (plane-strain incompressible, EA/8 (lam^2 + lam^-2 - 2),
lam = 1 + eps: the FE reference's material; 13 % softer than Hooke at
lam = 1.1) or linear (EA eps^2 / 2). Linear elements with one-point (reduced)
integration: free of shear locking, converging as h^2 (tested).

Model of the quarter cross-section (`geometry` gives the frame):

- FREE_TUBE: the mid-line from the upper wall's mid-span (y = 0, z = h + t/2)
  to the corner (a joint at y = b/2 + t/2) and down the side wall to the
  mirror plane z = 0; symmetry at both ends (mid-span: u_y = 0, rotation 0;
  foot: u_z = 0, rotation 0). The corner is the solid t x t block where the
  walls meet: the mid-lines' last t/2 inside it are CORNER_RIGIDITY = 2 times
  stiffer (half of the block rigid; a zero-size joint is 7 % soft, a fully
  rigid block 8 % stiff against the FE on the baseline). CLAMPED: the upper
  wall from y = 0 to y = b/2, clamped there.
- Magnet station: the bonded magnet is a rigid segment which by symmetry only
  translates vertically, so it is the mid-span end of the beam. The pocket
  floor (t - pocket_depth thick, its mid-plane pocket_depth / 2 below the
  wall's, joined to the wall by rigid links) is one element from FLOOR_HINGE
  floor thicknesses inside the magnet's edge (a bonded layer is not rigid
  right at the inclusion's edge) to the pocket wall at half_width +
  clearance; then the full wall. The pocket wall's face meets the magnet's
  side once the clearance closes: frictionless penalty contact of the
  magnet's top edge against that face and of the face's floor corner against
  the magnet's side, stiffness CONTACT_STIFFNESS = 1 E per unit penetration
  (the rubber corner's own indentation compliance is of that order),
  smoothed over 1 % of the clearance. FLOOR_HINGE, CONTACT_STIFFNESS and
  CORNER_RIGIDITY are calibrated on the baseline's FE curves (scikit-fem,
  `fe.py`), not derived: the bench measures how well they carry over.
- Loads: chamber pressure p on the outer face (offset t/2 from the mid-line)
  and lumen pressure on the inner face, both follower loads: each element
  carries the pressure on the chord of its face, so the face's length differs
  from the mid-line's by the bending (1 -+ kap t/2), and the corner adds its
  faces' t/2 overhangs. The magnet's top is taken flush with the outer face
  (as in the shipped designs), so the loaded outer face stays at t/2.
  The net magnet force per length f (+ outward) is a dead vertical force on
  the rigid segment, f/2 in the half model.
- Displacement control: the tracked height z (the rigid segment's, or the
  mid-span section's, vertical position z0 + u_z; rotation 0 there, so the
  point at z0 moves with the mid-line) is prescribed and p is the unknown, so
  unstable branches are traced; Newton on the bordered block-tridiagonal
  system (the chain's nodes couple only to their neighbours), continuation
  from z0 (undeformed, f ramped in with z) inward and outward through the
  requested heights, the step halved where Newton fails.

Also the side wall against the housing's side face (penalty 100 E, free tube).

Folds: a path that stops between two heights (a limit point in z) is re-traced to its turning
point (`frame_section_folds`), which the verdict's loop ends at.

Not modelled: the lumen closing contact (curves end at z_in), the stop,
through-thickness strain and thinning, 3-D end restraint. Validity: the
wall beside the magnet should be a few thicknesses wide (a beam); below
SHORT_WALL thicknesses the curve carries a warning note.

Batched: a leading design axis; designs of one topology (support, magnet,
clearance) share the element count and are traced in one call of the compiled
kernel (`frame_kernel`, numba, cached on disk), which follows each design on
its own, so a row's result does not depend on its batch. That kernel is the
only implementation of the residual, tangent, Newton and continuation above.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import BadInput, InternalError
from ..lru import BoundedCache
from ..membrane import bending_stiffness
from .geometry import CrossSection, SectionCurve, SectionGeometry, Support

__all__ = ["AxialLaw", "DEFAULT_ELEMENTS", "SHEAR_COEFFICIENT", "FRAME_REL_ERROR", "clear_row_cache",
           "frame_section_curves", "frame_section_curve", "frame_deformed_midline", "frame_deformed_midlines",
           "frame_contact_force", "frame_section_reach", "frame_section_folds", "frame_section_prefix",
           "FrameReach",
           "FOLD_Z_TOL"]

DEFAULT_ELEMENTS = 24          #: elements on the quarter mid-line (the gap element included)
SHEAR_COEFFICIENT = 5.0 / 6.0  #: k in k G t (rectangular section)
#: the model's error bar on p relative to the pressure scale: a placeholder until
#: `mehpp bench --suite section` measures it against the FE. Measured (max |dp| over
#: the travel / max |p_FE|): baseline free tube 1.2 % without, 4.3 % with the magnet
#: (1.0 % under the baseline's own magnet forces); 8 random designs 1.3-2.6 % without,
#: 2.4-6.9 % with a magnet, and 26 % for a magnet leaving a wall of 1.3 t beside it
FRAME_REL_ERROR = 0.1
# calibrated on the baseline's FE (see the module docstring)
CONTACT_STIFFNESS = 1.0        #: pocket contact penalty, units of E per unit penetration
CONTACT_SMOOTHING = 0.01       #: softplus width as a fraction of the clearance
FLOOR_HINGE = 0.65             #: floor length inside the magnet's edge free to bend, / floor thickness
HOUSING_STIFFNESS = 100.0      #: side wall vs housing penalty, units of E per unit penetration
HOUSING_SMOOTHING = 0.01       #: its softplus width, fraction of the side clearance
CORNER_RIGIDITY = 2.0          #: stiffness factor of the corner block's mid-line elements
SHORT_WALL = 2.5               #: free wall beside the magnet, in thicknesses, below which to warn
MAX_STEP = 0.05                #: continuation sub-step, fraction of the lumen width b
_NEWTON_MAX = 12               #: 98 % of converging solves take <= 9 (those failing at folds ran all 25)
_DIVERGED = 1.0                #: a Newton update above this (units of b) has left the branch
_NEWTON_TOL = 1e-10            #: on the update (or the next one, predicted), units of b (and of the pressure scale)
_RETRIES = 4                   #: sub-step halvings before giving up
_BRANCH_JUMP = 2.0             #: Newton's correction / the predictor's step above which a step is refused
# fold location (`frame_section_folds`): a path that stops between two heights is re-traced
# with FOLD_REFINE - 1 heights spread evenly over the gap between its last reached height and
# the first one it missed, round after round (each round narrows the gap FOLD_REFINE times),
# until that gap is below FOLD_Z_TOL wall thicknesses
FOLD_Z_TOL = 1e-5              #: the located fold's bracket in z, in wall thicknesses
FOLD_REFINE = 32               #: the gap's subdivisions per round
FOLD_MAX_ROUNDS = 8            #: 32^8: any gap shrinks below the tolerance long before
#: a fold's signature at the end of the refined path: the parabola z(p) through its last three
#: points has its vertex (dz/dp = 0) ahead within FOLD_NEAR brackets (the kernel's Newton stalls a
#: few brackets short of the fold: up to 4 on 60 random designs; a smooth end puts the vertex
#: 1e4-1e6 brackets away or behind), and the slope dp/dz over the last step is at least
#: FOLD_STEEPENING times the one over the grid step before the gap (near a fold dp/dz ~
#: (z_fold - z)^-1/2, so it grows ~ (grid step / bracket)^1/2: 8-150 measured; at a smooth point
#: where Newton merely fails it stays put: 1.0-1.1)
FOLD_NEAR = 100.0
FOLD_STEEPENING = 4.0




class FrameDomain(enum.Enum):
    """Where a design's right section lies for the frame: a beam model of its walls holds
    (BEAM: the wall beside the magnet at least SHORT_WALL thicknesses wide, or no magnet) or not
    (SHORT_WALL: a squat block between the pocket and the corner). The bench measures the
    frame's error in each (`mehpp bench --suite section`)."""

    BEAM = "beam"
    SHORT_WALL = "short_wall"


def free_wall_thicknesses(g: SectionGeometry) -> float | None:
    """The wall beside the magnet, from the pocket wall to the lumen's edge, in wall thicknesses
    ((b/2 - magnet half width - clearance) / t); None without a magnet."""
    m = g.magnet
    if m is None:
        return None
    return (g.lumen_width / 2 - m.half_width - m.clearance) / g.thickness


def short_wall_thicknesses(g: SectionGeometry) -> float | None:
    """`free_wall_thicknesses` where the section is in the SHORT_WALL domain (a rectangular lumen's
    wall beside the magnet under SHORT_WALL thicknesses; the circular one has no pocket wall), else None."""
    free = free_wall_thicknesses(g)
    short = g.cross_section is CrossSection.RECTANGULAR and free is not None and free < SHORT_WALL
    return free if short else None


def frame_domain(g: SectionGeometry) -> FrameDomain:
    """The section's `FrameDomain`."""
    return FrameDomain.BEAM if short_wall_thicknesses(g) is None else FrameDomain.SHORT_WALL


def design_domain(design) -> FrameDomain:
    """A design's `FrameDomain`: its right section's (as `geometry.section_geometry` builds it)."""
    from .geometry import section_geometry

    return frame_domain(section_geometry(design, with_magnet=True))


def design_domains(designs) -> list[FrameDomain]:
    """`design_domain` of each design, computed once per distinct (cross-section, lumen width, wall
    thickness, inner magnet width and pocket clearance): what it depends on (a sweep's chunk shares
    a few)."""
    memo: dict = {}
    out = []
    for d in designs:
        key = (d.channel.cross_section, d.geometry.lumen_width, d.channel.membrane_thickness,
               d.inner.width, d.inner.pocket_clearance)
        dom = memo.get(key)
        if dom is None:
            dom = memo[key] = design_domain(d)
        out.append(dom)
    return out


class AxialLaw(enum.Enum):
    """The wall's stretching law (bending and shear stay linear in kap and gam)."""

    NEO_HOOKEAN = "neo_hookean"  #: plane-strain incompressible neo-Hookean, as the FE reference
    LINEAR = "linear"            #: N = EA eps (the classical Reissner beam)


# ----------------------------------------------------------------- the batched mesh

@dataclass(frozen=True)
class _Mesh:
    """Quarter mid-line of D designs of one topology, dimensionless (lengths / b, stress / E)."""

    x: np.ndarray        # (D, N, 2) node reference positions
    alpha: np.ndarray    # (D, E) element angle
    l0: np.ndarray       # (D, E) element length
    ea: np.ndarray       # (D, E)
    ga: np.ndarray       # (D, E)
    ei: np.ndarray       # (D, E)
    ecc: np.ndarray      # (D, E) offset of the element's axis from the nodes, along d
    tau: np.ndarray      # (D,) t/2, the faces' offset from the mid-line
    hw: np.ndarray       # (D,) the magnet's half width (0 without a magnet)
    hw_rigid: np.ndarray  # (D,) the rigid segment's half width (node 0's y)
    corner: int | None   # node index of the corner (free tube)
    clamped: bool
    neo_hookean: bool    # the stretching law (else linear in eps)
    contact: bool        # pocket wall vs magnet at node 1
    mag_top: np.ndarray  # (D,) magnet top edge height as printed (contact)
    eta_floor: np.ndarray  # (D,) pocket floor corner's offset along the director (contact)
    width: np.ndarray    # (D,) softplus width (contact)
    y_house: np.ndarray  # (D,) the housing's side face (free tube)
    trib: np.ndarray     # (D, N) side-wall length each node carries against the housing
    w_house: np.ndarray  # (D,) softplus width of the housing contact
    z0: np.ndarray       # (D,) tracked height as printed
    zc: np.ndarray       # (D,) mid-line height of the upper wall as printed


def _check_geometry(g: SectionGeometry) -> None:
    if g.cross_section is not CrossSection.RECTANGULAR:
        raise BadInput("channel.cross_section", g.cross_section.value,
                       "the frame model covers the rectangular lumen only")
    for key, v in (("lumen_width", g.lumen_width), ("half_opening", g.half_opening),
                   ("thickness", g.thickness), ("youngs_modulus", g.youngs_modulus)):
        if not (math.isfinite(v) and v > 0):
            raise BadInput(f"section.{key}", v, "must be positive and finite")
    if not (0 <= g.poisson_ratio < 0.5):
        raise BadInput("section.poisson_ratio", g.poisson_ratio, "must be in [0, 0.5)")
    m = g.magnet
    if m is not None:
        if not (m.half_width > 0 and m.clearance >= 0 and 0 <= m.pocket_depth < g.thickness):
            raise BadInput("magnets.inner", m, "needs a positive width, clearance >= 0 and a "
                           "pocket shallower than the wall")
        if m.half_width + m.clearance >= g.lumen_width / 2:
            raise BadInput("magnets.inner.size_mm", 2e3 * m.half_width,
                           "the magnet and its clearance must fit within the lumen width")


def _topology(g: SectionGeometry) -> tuple[Support, bool, bool]:
    has_mag = g.magnet is not None
    return g.support, has_mag, has_mag and g.magnet.clearance > 0  # type: ignore[union-attr]


def _split(elements: int, support: Support, gap: bool) -> tuple[int, int, int, int]:
    """Elements in the gap, the upper wall, the corner block and the side wall (per topology)."""
    n_gap = 1 if gap else 0
    if support is Support.CLAMPED:
        return n_gap, elements - n_gap, 0, 0
    rest = elements - n_gap - 2
    n_up = max(2, round(0.6 * rest))
    return n_gap, n_up, 2, max(2, rest - n_up)


def _build_mesh(geoms: Sequence[SectionGeometry], elements: int, law: "AxialLaw") -> _Mesh:
    """The quarter mid-line of each design: node positions and element properties (/ b, / E).

    Free tube: the corner is the solid t x t block where the walls meet, so the
    mid-lines' last t/2 inside it (one element on each side of the corner node)
    are made CORNER_RIGIDITY times stiffer: a rigid joint of the block's size,
    not of zero size at the mid-lines' intersection.

    Array operations over the design axis (the designs share the topology, so
    the shapes), with the same arithmetic as `_build_mesh_rowwise`, design by
    design: equal to it bit for bit (tested).
    """
    support, has_mag, gap = _topology(geoms[0])
    n_gap, n_up, n_corner, n_side = _split(elements, support, gap)
    free = support is Support.FREE_TUBE
    dn = len(geoms)
    b = np.array([g.lumen_width for g in geoms])
    t = np.array([g.thickness for g in geoms])
    h = np.array([g.half_opening for g in geoms])
    nu = np.array([g.poisson_ratio for g in geoms])
    z0 = np.array([g.z0 for g in geoms])
    side = np.array([g.side_clearance for g in geoms])
    if has_mag:
        mags = [g.magnet for g in geoms]
        m_hw = np.array([m.half_width for m in mags])  # type: ignore[union-attr]
        m_th = np.array([m.thickness for m in mags])  # type: ignore[union-attr]
        m_pd = np.array([m.pocket_depth for m in mags])  # type: ignore[union-attr]
        m_cl = np.array([m.clearance for m in mags])  # type: ignore[union-attr]
        hw = m_hw / b
    else:
        hw = np.zeros(dn)
    zc = (h + t / 2) / b
    hinge = FLOOR_HINGE * (t - m_pd) / b if gap else np.zeros(dn)
    ys = [(hw - hinge)[:, None]]
    n_el = n_gap + n_up + (n_corner + n_side if free else 0)
    thick = np.empty((dn, n_el))
    stiff = np.ones((dn, n_el))
    ecc = np.zeros((dn, n_el))
    if gap:
        ecc[:, 0] = -m_pd / (2 * b)
        ys.append((hw + m_cl / b)[:, None])
        thick[:, 0] = (t - m_pd) / b
    ys.append(np.linspace(ys[-1][:, 0], 0.5, n_up + 1, axis=1)[:, 1:])
    thick[:, n_gap:n_gap + n_up] = (t / b)[:, None]
    yy = np.concatenate(ys, axis=1)
    pts = np.stack([yy, np.broadcast_to(zc[:, None], yy.shape)], axis=2)
    if free:
        y_c = 0.5 + t / (2 * b)
        zs = np.concatenate([(h / b)[:, None], np.linspace(h / b, 0.0, n_side + 1, axis=1)[:, 1:]], axis=1)
        corner_pt = np.stack([y_c, zc], axis=1)[:, None, :]
        side_pts = np.stack([np.broadcast_to(y_c[:, None], zs.shape), zs], axis=2)
        pts = np.concatenate([pts, corner_pt, side_pts], axis=1)
        thick[:, n_gap + n_up:] = (t / b)[:, None]
        stiff[:, n_gap + n_up:n_gap + n_up + n_corner] = CORNER_RIGIDITY
    seg = np.diff(pts, axis=1)
    trib = np.zeros(pts.shape[:2])
    if free:   # the side wall's nodes, from the corner down, share its length
        k0 = n_gap + n_up + 1
        side_len = np.hypot(seg[:, k0:, 0], seg[:, k0:, 1])
        trib[:, k0:-1] += 0.5 * side_len
        trib[:, k0 + 1:] += 0.5 * side_len
    d_flex = np.array([bending_stiffness(1.0, 1.0, v) for v in nu])[:, None]  # D / (E t^3)
    nu2 = nu[:, None]
    if has_mag:
        mag_top = (h + t - m_pd + m_th) / b
        eta_floor = (t / 2 - m_pd) / b
        width = np.where(m_cl == 0, 1.0, CONTACT_SMOOTHING * m_cl / b)
    else:
        mag_top, eta_floor, width = np.zeros(dn), np.zeros(dn), np.ones(dn)
    return _Mesh(
        x=pts, alpha=np.arctan2(seg[..., 1], seg[..., 0]), l0=np.hypot(seg[..., 0], seg[..., 1]),
        ea=stiff * thick / (1 - nu2**2), ga=stiff * SHEAR_COEFFICIENT * thick / (2 * (1 + nu2)),
        ei=stiff * d_flex * thick**3, ecc=ecc, tau=t / (2 * b), hw=hw, hw_rigid=hw - hinge,
        mag_top=mag_top, eta_floor=eta_floor, width=width,
        y_house=0.5 + (t + side) / b, trib=trib,
        w_house=HOUSING_SMOOTHING * np.maximum(side, 0.1 * t) / b, z0=z0 / b, zc=zc,
        corner=(n_gap + n_up + 1) if free else None, clamped=not free,
        neo_hookean=law is AxialLaw.NEO_HOOKEAN, contact=gap)


def _build_mesh_rowwise(geoms: Sequence[SectionGeometry], elements: int, law: "AxialLaw") -> _Mesh:
    """`_build_mesh` design by design (the reference its arrays are tested against).

    Free tube: the corner is the solid t x t block where the walls meet, so the
    mid-lines' last t/2 inside it (one element on each side of the corner node)
    are made CORNER_RIGIDITY times stiffer: a rigid joint of the block's size,
    not of zero size at the mid-lines' intersection.
    """
    support, _, gap = _topology(geoms[0])
    n_gap, n_up, n_corner, n_side = _split(elements, support, gap)
    free = support is Support.FREE_TUBE
    rows = []
    for g in geoms:
        b, t, h, nu = g.lumen_width, g.thickness, g.half_opening, g.poisson_ratio
        zc = (h + t / 2) / b
        m = g.magnet
        hw = 0.0 if m is None else m.half_width / b
        hinge = 0.0 if not gap else FLOOR_HINGE * (t - m.pocket_depth) / b  # type: ignore[union-attr]
        ys = [np.array([hw - hinge])]
        thick, ecc, stiff = [], [], []
        if gap:
            ecc.append(np.full(1, -m.pocket_depth / (2 * b)))  # type: ignore[union-attr]
            ys.append(np.array([hw + m.clearance / b]))  # type: ignore[union-attr]
            thick.append(np.full(1, (t - m.pocket_depth) / b))  # type: ignore[union-attr]
            stiff.append(np.ones(1))
        ys.append(np.linspace(ys[-1][0], 0.5, n_up + 1)[1:])
        thick.append(np.full(n_up, t / b))
        stiff.append(np.ones(n_up))
        pts = np.stack([np.concatenate(ys), np.full(1 + n_gap + n_up, zc)], axis=1)
        if free:
            y_c = 0.5 + t / (2 * b)
            zs = np.concatenate([[h / b], np.linspace(h / b, 0.0, n_side + 1)[1:]])
            pts = np.concatenate([pts, [[y_c, zc]], np.stack([np.full(n_side + 1, y_c), zs], axis=1)])
            thick.append(np.full(n_corner + n_side, t / b))
            stiff.append(np.r_[np.full(n_corner, CORNER_RIGIDITY), np.ones(n_side)])
        tt = np.concatenate(thick)
        kk = np.concatenate(stiff)
        seg = np.diff(pts, axis=0)
        trib = np.zeros(len(pts))
        if free:   # the side wall's nodes, from the corner down, share its length
            k0 = n_gap + n_up + 1
            side_len = np.hypot(seg[k0:, 0], seg[k0:, 1])
            trib[k0:-1] += 0.5 * side_len
            trib[k0 + 1:] += 0.5 * side_len
        d_flex = bending_stiffness(1.0, 1.0, nu)  # D / (E t^3)
        rows.append(dict(
            x=pts, alpha=np.arctan2(seg[:, 1], seg[:, 0]), l0=np.hypot(seg[:, 0], seg[:, 1]),
            ecc=np.concatenate([np.concatenate(ecc) if ecc else np.zeros(0),
                                np.zeros(len(tt) - len(ecc))]),
            ea=kk * tt / (1 - nu**2), ga=kk * SHEAR_COEFFICIENT * tt / (2 * (1 + nu)),
            ei=kk * d_flex * tt**3, tau=t / (2 * b), hw=hw, hw_rigid=hw - hinge,
            mag_top=0.0 if m is None else (h + t - m.pocket_depth + m.thickness) / b,
            eta_floor=0.0 if m is None else (t / 2 - m.pocket_depth) / b,
            width=1.0 if m is None or m.clearance == 0 else CONTACT_SMOOTHING * m.clearance / b,
            y_house=0.5 + (t + g.side_clearance) / b, trib=trib,
            w_house=HOUSING_SMOOTHING * max(g.side_clearance, 0.1 * t) / b,
            z0=g.z0 / b, zc=zc))
    st = {k: np.array([r[k] for r in rows], dtype=float) for k in rows[0]}
    return _Mesh(corner=(n_gap + n_up + 1) if free else None,
                 clamped=not free, neo_hookean=law is AxialLaw.NEO_HOOKEAN, contact=gap, **st)


# ----------------------------------------------------------------- the compiled kernel

def _kernel_args(mesh: _Mesh) -> tuple:
    """The mesh as the kernel's arguments (frame_kernel.trace's first 14)."""
    from . import frame_kernel as fk

    sc = np.empty((mesh.x.shape[0], fk.N_SCALARS))
    for col, v in ((fk.TAU, mesh.tau), (fk.HW, mesh.hw), (fk.HW_RIGID, mesh.hw_rigid),
                   (fk.MAG_TOP, mesh.mag_top), (fk.ETA_FLOOR, mesh.eta_floor), (fk.WIDTH, mesh.width),
                   (fk.Y_HOUSE, mesh.y_house), (fk.W_HOUSE, mesh.w_house)):
        sc[:, col] = v
    prm = np.empty(fk.N_PARAMS)
    for col, v in ((fk.K_HOUSE, HOUSING_STIFFNESS), (fk.K_CONTACT, CONTACT_STIFFNESS),
                   (fk.NEWTON_MAX, _NEWTON_MAX), (fk.DIVERGED, _DIVERGED), (fk.NEWTON_TOL, _NEWTON_TOL),
                   (fk.RETRIES, _RETRIES), (fk.BRANCH_JUMP, _BRANCH_JUMP), (fk.MAX_STEP, MAX_STEP)):
        prm[col] = v
    arrays = (mesh.x, mesh.alpha, mesh.l0, mesh.ea, mesh.ga, mesh.ei, mesh.ecc, sc, mesh.trib)
    return tuple(np.ascontiguousarray(a, dtype=np.float64) for a in arrays) + (
        -1 if mesh.corner is None else int(mesh.corner), bool(mesh.neo_hookean), bool(mesh.contact),
        prm, bool(mesh.clamped))


def _sub_mesh(mesh: _Mesh, sel: np.ndarray) -> _Mesh:
    kw = {k: (v[sel] if isinstance(v, np.ndarray) else v) for k, v in mesh.__dict__.items()}
    return _Mesh(**kw)


@dataclass(frozen=True)
class _States:
    """Continuation states of R rows (dimensionless, `frame_kernel.trace`'s start and end states):
    u, du (R, N, 3) the displacements and the secant predictor, s (R, 3) (p / E, offset, force)."""

    u: np.ndarray
    du: np.ndarray
    s: np.ndarray

    @classmethod
    def rest(cls, rows: int, nodes: int) -> "_States":
        """The undeformed state at z0, f = 0 (where every path starts)."""
        return cls(np.zeros((rows, nodes, 3)), np.zeros((rows, nodes, 3)), np.zeros((rows, 3)))

    def take(self, sel) -> "_States":
        """The rows sel (a list or an index array: copies)."""
        return _States(self.u[sel], self.du[sel], self.s[sel])


def _trace(mesh: _Mesh, path: np.ndarray, fpath: np.ndarray, pl: np.ndarray,
           pscale: np.ndarray, keep_u: bool = True, start: _States | None = None
           ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray, tuple[_States, _States]]:
    """Follow each design from its start state (None: the undeformed state at z0, f = 0) through
    the tracked offsets path (D, K) (monotone away from the start, dimensionless), f ramped in
    with z.

    Returns p (D, K), u (D, K, N, 3) (None unless keep_u), the contact force (D, K) and the
    states after each row's last requested height reached and after the one before it (the start
    state where fewer were reached); where a row's continuation fails (the branch folds), its p
    from there on is NaN. Each row is traced on its own (`frame_kernel.trace`: sub-steps of at
    most MAX_STEP, Newton on the bordered block-tridiagonal system, the step halved up to
    _RETRIES times where Newton fails or jumps to another branch), so a row does not depend on
    its batch, and a row resumed from a height's end state continues as it would have (bit for
    bit).
    """
    from . import frame_kernel as fk

    dn, kk = path.shape
    nn = mesh.x.shape[1]
    ps, lams = np.full((dn, kk), np.nan), np.zeros((dn, kk))
    us = np.zeros((dn, kk, nn, 3)) if keep_u else np.zeros((dn, 0, nn, 3))   # the kernel skips u
    counts = np.zeros((dn, 4))
    start = _States.rest(dn, nn) if start is None else start
    u_end, du_end, s_end = np.empty((dn, 2, nn, 3)), np.empty((dn, 2, nn, 3)), np.empty((dn, 2, 3))
    fk.trace(*_kernel_args(mesh), np.ascontiguousarray(path, dtype=np.float64),
             np.ascontiguousarray(fpath, dtype=np.float64), np.ascontiguousarray(pl, dtype=np.float64),
             np.ascontiguousarray(pscale, dtype=np.float64), ps, us, lams, counts,
             *(np.ascontiguousarray(a, dtype=np.float64) for a in (start.u, start.du, start.s)),
             u_end, du_end, s_end)
    ends = (_States(u_end[:, 0], du_end[:, 0], s_end[:, 0]), _States(u_end[:, 1], du_end[:, 1], s_end[:, 1]))
    return ps, (us if keep_u else None), lams, ends


#: traced rows (p and contact force, dimensionless) by their exact dimensionless inputs
_ROWS = BoundedCache(8192)
_MESH_ROW_FIELDS = ("x", "alpha", "l0", "ea", "ga", "ei", "ecc", "tau", "hw", "hw_rigid", "mag_top",
                    "eta_floor", "width", "y_house", "trib", "w_house")


def _row_keys(mesh: _Mesh, path: np.ndarray, fpath: np.ndarray, pl: np.ndarray,
              pscale: np.ndarray, lengths: np.ndarray) -> list[bytes]:
    """Each row's exact dimensionless inputs as bytes (with the kernel's constants and flags)."""
    dn, kk = path.shape
    cols = [np.asarray(getattr(mesh, f), float).reshape(dn, -1) for f in _MESH_ROW_FIELDS]
    # a row's heights and forces past its length are padding (not its input): zeros in the key,
    # which ends with the length itself
    pad = np.arange(kk)[None, :] >= np.asarray(lengths)[:, None]
    cols += [pl[:, None], pscale[:, None], np.where(pad, 0.0, path), np.where(pad, 0.0, fpath),
             np.asarray(lengths, float)[:, None]]
    table = np.ascontiguousarray(np.concatenate(cols, axis=1))
    prm = _kernel_args(_sub_mesh(mesh, np.arange(1)))[12]
    head = np.array([-1 if mesh.corner is None else mesh.corner, mesh.neo_hookean, mesh.contact,
                     mesh.clamped, *prm], dtype=float).tobytes()
    raw, w = table.tobytes(), 8 * table.shape[1]
    return [head + raw[i * w:(i + 1) * w] for i in range(dn)]


def _trace_cached(mesh: _Mesh, path: np.ndarray, fpath: np.ndarray, pl: np.ndarray,
                  pscale: np.ndarray, lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray, list]:
    """`_trace`'s p and contact force, each distinct row traced once per process, and per row
    the state after the last requested height but one that it reached, where it stops before
    its last (None where it reaches every height): where `_locate_ends` resumes it.

    The problem is dimensionless (lengths / b, stresses / E), so designs that
    differ only in E (or a right section's magnet strength where its force is
    zero, or a left section's magnets) give identical rows: `_trace` follows
    each row on its own, so a row's result depends on its inputs alone and
    reusing it is exact (bit for bit). Rows are keyed by those inputs' bytes; lengths
    (D,): each row's requested heights (the rest of path is padding, which the kernel
    does not move along, so it is not part of the key; p there is NaN).
    """
    keys = _row_keys(mesh, path, fpath, pl, pscale, lengths)
    dn, kk = path.shape
    ps, lams = np.full((dn, kk), np.nan), np.zeros((dn, kk))
    resume: list = [None] * dn
    todo: dict[bytes, list[int]] = {}
    for i, k in enumerate(keys):
        hit = _ROWS.get(k)
        if hit is None:
            todo.setdefault(k, []).append(i)
        else:
            n = len(hit[0])
            ps[i, :n], lams[i, :n] = hit[0], hit[1]
            resume[i] = hit[2]
    if todo:
        first = np.array([rows[0] for rows in todo.values()])
        p_new, _, lam_new, (_, before_last) = _trace(_sub_mesh(mesh, first), path[first], fpath[first],
                                                     pl[first], pscale[first], keep_u=False)
        n_new = lengths[first]
        whole = np.all(np.isfinite(p_new) | (np.arange(kk)[None, :] >= n_new[:, None]), axis=1).tolist()
        for j, (k, rows) in enumerate(todo.items()):
            n = int(n_new[j])
            pj, lj = p_new[j, :n].copy(), lam_new[j, :n].copy()
            pj.setflags(write=False)
            lj.setflags(write=False)
            state = None if whole[j] else before_last.take([j])
            _ROWS.put(k, (pj, lj, state))
            ps[rows, :n], lams[rows, :n] = pj, lj
            for i in rows:
                resume[i] = state
    return ps, lams, resume


def clear_row_cache() -> None:
    """Forget the traced rows (`_trace_cached`) and their located ends (`_locate_ends`)."""
    _ROWS.clear()
    _ENDS.clear()


#: located path ends (offset, p / E, kind) by the rows' exact inputs (`_row_keys`)
_ENDS = BoundedCache(8192)


def _vertex(zs: np.ndarray, qs: np.ndarray) -> tuple[float, float, float]:
    """The parabola z(q) through three points: its vertex (z*, q*) and its curvature d2z/dq2.

    In Python floats around one 3 x 3 `np.linalg.solve` (a verdict calls it once per located
    fold): the arithmetic of the array version it replaced, operation for operation (x**2 of an
    array is x * x, of a scalar libm's pow, as numpy's are)."""
    q0, q1, q2 = (float(v) for v in qs)
    d0, d1, d2 = q0 - q2, q1 - q2, q2 - q2
    if d0 != d0 or d1 != d1 or d2 != d2:          # NaN: np.max of |q - q[-1]| would be NaN
        return math.nan, math.nan, math.nan
    scale = max(abs(d0), abs(d1), abs(d2))
    if not scale > 0:
        return math.nan, math.nan, math.nan
    x0, x1, x2 = d0 / scale, d1 / scale, d2 / scale
    try:
        c2, c1, c0 = np.linalg.solve(np.array([[x0 * x0, x0, 1.0], [x1 * x1, x1, 1.0], [x2 * x2, x2, 1.0]]),
                                     np.asarray(zs, float)).tolist()
    except np.linalg.LinAlgError:        # two points at one pressure: no parabola z(q)
        return math.nan, math.nan, math.nan
    if c2 == 0:
        return math.nan, math.nan, 0.0
    xv = -c1 / (2 * c2)
    return c0 + c1 * xv + c2 * xv**2, q2 + scale * xv, 2 * c2 / scale**2


def _classify_end(zs: np.ndarray, qs: np.ndarray, slope_grid: float, bracket: float
                  ) -> tuple[float, float, "PathEnd"]:
    """(z*, q*, kind) of a refined path's end: zs its reached offsets (moving away from 0), qs = p / pscale,
    slope_grid |dq/dz| over the last requested step reached. FOLD where the end has a fold's signature
    (see FOLD_NEAR, FOLD_STEEPENING), else NEWTON_FAILURE with NaN."""
    from .fe import PathEnd

    if len(zs) < 3 or not math.isfinite(slope_grid):
        return math.nan, math.nan, PathEnd.NEWTON_FAILURE
    s = 1.0 if zs[-1] > 0 else -1.0                 # the direction the branch moves in z
    za, zb, zc = (s * float(v) for v in zs[-3:])
    if not (zb - za > 0 and zc - zb > 0 and math.isfinite(slope_grid)):
        return math.nan, math.nan, PathEnd.NEWTON_FAILURE     # repeated heights: no slope
    zv, qv, curv = _vertex(zs[-3:], qs[-3:])
    ahead = s * (zv - zs[-1])
    slope_end = abs((qs[-1] - qs[-2]) / (zs[-1] - zs[-2]))
    fold = (math.isfinite(zv) and s * curv < 0 and -1e-3 * bracket <= ahead <= FOLD_NEAR * bracket
            and (qv - qs[-1]) * (qs[-1] - qs[-2]) >= 0 and slope_end >= FOLD_STEEPENING * slope_grid)
    if not fold:
        return math.nan, math.nan, PathEnd.NEWTON_FAILURE
    return max(s * zv, s * zs[-1]) * s, qv, PathEnd.FOLD


def _locate_ends(mesh: _Mesh, path: np.ndarray, fpath: np.ndarray, pl: np.ndarray, pscale: np.ndarray,
                 ps: np.ndarray, lengths: np.ndarray, resume: list, want: np.ndarray | None = None,
                 f_start: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, list]:
    """Where each row's path stops before its last requested height: (offset, p / E, kind) per row
    (want (R,): the rows to locate, None: all; the others NaN, kind None).

    ps (R, K): `_trace`'s p / E (NaN from a row's first unreached height); lengths (R,): each row's
    requested heights; resume (R,): per row that stops, its state after the last requested height
    but one that it reached (`_trace`'s second end state, a `_States` of one row). A row that stops
    is continued from that state (batched; the kernel follows each row on its own, and resumed from
    a height's end state it continues as the row traced from z0 through the same heights would,
    bit for bit) with FOLD_REFINE - 1 heights spread evenly over its gap, the magnet force linear
    in z there as the kernel ramps it between heights; each round keeps the heights reached,
    continues from the state after the last of them and narrows the gap to one subdivision, until
    it is below FOLD_Z_TOL wall thicknesses. (Re-tracing each round from z0 instead gives the same
    numbers at 2.3-4x the kernel time on the bench grid's folding chunks.)
    The end is then classified (`_classify_end`): a FOLD's point is the vertex of z(p) through the
    last three points, which is within the bracket of the last reached one. Rows that reach every
    height: COMPLETE, NaN. Rows that stop before their second height are continued from their
    start state (rest, offset 0) over the gap to the first height they missed, the force there
    linear from f_start (R,) (the magnet force at offset 0 interpolated from both of the design's
    paths, dimensionless; None: the row's first force) to the row's forces, so that a fold between
    z0 and a path's first height is located too (random34 of bench section, whose outward fold
    lies 0.06 mm past z0 and 0.08 mm before its first outward height: 21.48 kPa at 7.008 mm, the
    FE's 21.51 kPa at 7.005 mm); one that reaches none then is a NEWTON_FAILURE (the verdict
    refuses it).
    """
    from .fe import PathEnd

    nr = path.shape[0]
    zf, qf = np.full(nr, np.nan), np.full(nr, np.nan)
    want = np.ones(nr, bool) if want is None else want
    kinds: list = [PathEnd.COMPLETE if w else None for w in want.tolist()]
    n_ok = np.sum(np.isfinite(ps) & (np.arange(ps.shape[1])[None, :] < lengths[:, None]), axis=1)
    todo = np.flatnonzero((n_ok < lengths) & want).tolist()
    for r in todo:
        kinds[r] = PathEnd.NEWTON_FAILURE
    if not todo:
        return zf, qf, kinds
    keys = _row_keys(_sub_mesh(mesh, np.array(todo)), path[todo], fpath[todo], pl[todo], pscale[todo],
                     lengths[todo])
    f0 = fpath[:, 0].copy() if f_start is None else np.asarray(f_start, float)
    # an early stop's fold depends on the force at z0 too (not part of the row's own inputs)
    keys = [k + (f0[r:r + 1].tobytes() if n_ok[r] < 2 else b"") for r, k in zip(todo, keys)]
    live = []
    for r, key in zip(todo, keys):
        hit = _ENDS.get(key)
        if hit is None:
            live.append((r, key))
        else:
            zf[r], qf[r], kinds[r] = hit
    if not live:
        return zf, qf, kinds
    rows = np.array([r for r, _ in live])
    if any(resume[r] is None for r in rows):
        raise InternalError("frame model: a stopping path without its state to resume from")
    tol = FOLD_Z_TOL * 2 * mesh.tau[rows]                 # t / b: offsets are in units of b
    n0 = n_ok[rows]
    # the first round re-traces the last requested step reached as well as the gap: arriving at the
    # last height by one whole step, the secant predictor is too poor near a fold for any step
    # past it to converge (measured: on 4 of the 24 folds of 60 random designs none did)
    # (a row that stops before its second height resumes from its start state, the rest state at
    # offset 0: `_trace`'s second end state where fewer than two heights were reached)
    state = _States(*(np.concatenate([getattr(resume[r], k) for r in rows]) for k in ("u", "du", "s")))
    zs = [list(path[r, :max(n - 1, 0)]) for r, n in zip(rows, n0)]
    qs = [list(ps[r, :max(n - 1, 0)] / pscale[r]) for r, n in zip(rows, n0)]
    slope_grid = np.full(rows.size, np.nan)       # |dq/dz| over the last requested step reached
    for i, (r, n) in enumerate(zip(rows, n0)):
        if n < 2:
            continue                 # none reached: taken from the refined path's first step below
        prev = np.flatnonzero(path[r, :n - 1] != path[r, n - 1])   # a repeated height is no step
        if prev.size:
            k = prev[-1]
            slope_grid[i] = abs((ps[r, n - 1] - ps[r, k]) / pscale[r] / (path[r, n - 1] - path[r, k]))
    sgn = np.sign(path[rows, lengths[rows] - 1])     # its direction (a first height may be z0 itself)
    lo = np.array([path[r, n - 2] if n >= 2 else 0.0 for r, n in zip(rows, n0)])
    hi = path[rows, n0].copy()
    early = n0 < 2
    sub = _sub_mesh(mesh, rows)
    for _ in range(FOLD_MAX_ROUNDS):
        act = np.flatnonzero(np.abs(hi - lo) > tol)
        if act.size == 0:
            break
        w = np.arange(1, FOLD_REFINE) / FOLD_REFINE
        new_z = lo[act, None] + (hi - lo)[act, None] * w[None, :]
        # the force as the kernel ramps it: linear in z between the requested heights (and from
        # offset 0, where a row stopped before its second height)
        def force(i: int, zq: np.ndarray) -> np.ndarray:
            r, n = rows[i], lengths[rows[i]]
            zp, fp = sgn[i] * path[r, :n], fpath[r, :n]
            if early[i] and zp[0] > 0:
                zp, fp = np.r_[0.0, zp], np.r_[f0[r], fp]
            return np.interp(sgn[i] * zq, zp, fp)

        new_f = np.stack([force(i, new_z[j]) for j, i in enumerate(act)])
        got, _, _, (last, _) = _trace(_sub_mesh(sub, act), new_z, new_f, pl[rows[act]], pscale[rows[act]],
                                      keep_u=False, start=state.take(act))
        state.u[act], state.du[act], state.s[act] = last.u, last.du, last.s
        for j, i in enumerate(act):
            reach = np.isfinite(got[j])
            nk = int(np.argmin(reach)) if not reach.all() else reach.size
            zs[i] += list(new_z[j, :nk])
            qs[i] += list(got[j, :nk] / pscale[rows[i]])
            lo[i] = zs[i][-1] if nk else lo[i]
            hi[i] = new_z[j, nk] if nk < FOLD_REFINE - 1 else hi[i]
    for i, (r, key) in enumerate(live):
        if early[i] and len(zs[i]) >= 2:
            # a fold before the second requested height: the path's slope away from it is that
            # of the refined path's first step (the one after it includes the force's ramp from rest)
            slope_grid[i] = abs((qs[i][1] - qs[i][0]) / (zs[i][1] - zs[i][0]))
        z_end, q_end, kind = _classify_end(np.array(zs[i]), np.array(qs[i]), float(slope_grid[i]),
                                           abs(hi[i] - lo[i]))
        zf[r], qf[r], kinds[r] = z_end, q_end * pscale[r], kind
        _ENDS.put(key, (zf[r], qf[r], kind))
    return zf, qf, kinds


def _pressure_scale(geoms: Sequence[SectionGeometry]) -> np.ndarray:
    """p scale / E: the linear clamped strip's pressure at a travel of one thickness."""
    return np.array([(384.0 / 12.0) * (g.thickness / g.lumen_width) ** 4 for g in geoms])


def _solve(geoms: Sequence[SectionGeometry], z: np.ndarray, f: np.ndarray | None,
           lumen_pressure: float, elements: int, law: AxialLaw, keep_u: bool = False,
           locate: bool | Callable[[np.ndarray], np.ndarray] = False, steps: int | None = None
           ) -> tuple[np.ndarray, list[np.ndarray | None], np.ndarray, list[tuple[_Mesh, int]], tuple | None]:
    """p (D, P) in Pa, per design u (P, N, 3) (None unless keep_u), contact force (D, P)
    in N/m, per design its batch mesh and row (for pictures), and with locate the path
    ends: (folds (D, 2, 2) as `frame_section_folds`, kinds [(outward, inward) PathEnd] per
    design), else None. locate may be a function of reached (D, P) (every path traced) that
    returns the (D,) designs whose ends to locate: the others keep NaN folds and kinds None.
    Without u the rows come from `_trace_cached` (each distinct dimensionless row traced
    once). steps: trace only the first `steps` heights of each path, outward and inward (p NaN
    at the others; `frame_section_prefix`)."""
    if steps is not None and (keep_u or locate or int(steps) != steps or steps < 1):
        raise BadInput("steps", steps, "must be an integer >= 1, without keep_u or locate")
    geoms = list(geoms)
    if not geoms:
        raise BadInput("geoms", geoms, "needs at least one design")
    z = np.asarray(z, dtype=float)
    if z.ndim != 2 or z.shape[0] != len(geoms) or z.shape[1] == 0:
        raise BadInput("z", z.shape, f"must have shape ({len(geoms)}, P) with P >= 1")
    f = np.zeros_like(z) if f is None else np.asarray(f, dtype=float)
    if f.shape != z.shape:
        raise BadInput("magnet_force_per_length", f.shape, f"must have the shape of z {z.shape}")
    if not (np.all(np.isfinite(z)) and np.all(np.isfinite(f)) and math.isfinite(lumen_pressure)):
        raise BadInput("z", "non-finite", "heights, forces and the lumen pressure must be finite")
    if int(elements) != elements or elements < 8:
        raise BadInput("elements", elements, "must be an integer >= 8")
    for i, g in enumerate(geoms):
        _check_geometry(g)
        if g.magnet is None and np.any(f[i] != 0):
            raise BadInput("magnet_force_per_length", float(np.max(np.abs(f[i]))),
                           "must be 0 for a section without a magnet")
    dn, pn = z.shape
    p_out = np.full((dn, pn), np.nan)
    u_out: list = [None] * dn
    lam_out = np.zeros((dn, pn))
    where: list = [None] * dn
    folds = np.full((dn, 2, 2), np.nan)
    kinds: list = [None] * dn
    groups: dict = {}
    traced: list = []
    for i, g in enumerate(geoms):
        groups.setdefault(_topology(g), []).append(i)
    for members in groups.values():
        gs = [geoms[i] for i in members]
        mesh = _build_mesh(gs, int(elements), AxialLaw(law))
        b = np.array([g.lumen_width for g in gs])
        e = np.array([g.youngs_modulus for g in gs])
        zz = (z[members] / b[:, None]) - mesh.z0[:, None]          # tracked offsets
        ff = f[members] / (e * b)[:, None]
        pl = np.full(len(gs), lumen_pressure) / e
        # both branches as one batch: inward (offsets < 0) and outward (>= 0)
        order = np.argsort(zz, axis=1, kind="stable")
        zs = np.take_along_axis(zz, order, axis=1)
        # the magnet force at z0 (offset 0), linear between the heights either side
        f0 = np.array([np.interp(0.0, zs[k], ff[k][order[k]]) for k in range(len(gs))])
        n_in = np.sum(zs < 0, axis=1)
        k_in, k_out = max(int(n_in.max()), 1), max(int((pn - n_in).max()), 1)
        m = len(gs)
        # row d: the inward heights from z0 down, row m + d: the outward ones up, each padded
        # with its last height (a row without heights: zeros, no slots)
        j = np.arange(max(k_in, k_out))[None, :]
        n_row = np.r_[n_in, pn - n_in][:, None]
        col = np.r_[np.broadcast_to(np.maximum(n_in[:, None] - 1 - j, 0), (m, j.size)),
                    np.broadcast_to(np.minimum(n_in[:, None] + j, pn - 1), (m, j.size))]
        seq = np.take_along_axis(np.r_[order, order], col, axis=1)
        at = np.r_[np.arange(m), np.arange(m)][:, None]
        some = n_row > 0
        path = np.where(some, zz[at, seq], 0.0)
        fpath = np.where(some, ff[at, seq], 0.0)
        slot = np.where(j < n_row, seq, -1)
        if steps is not None:
            # each row is traced on its own through its heights in order: its first heights do
            # not depend on those after them (the same numbers bit for bit)
            path, fpath, slot = path[:, :steps], fpath[:, :steps], slot[:, :steps]
        both = _sub_mesh(mesh, np.r_[np.arange(m), np.arange(m)])
        args = (both, path, fpath, np.r_[pl, pl], np.r_[_pressure_scale(gs), _pressure_scale(gs)])
        lengths = np.sum(slot >= 0, axis=1)
        if steps is not None:
            pss, _, lss, _ = _trace(*args, keep_u=False)     # not cached: a prefix is not a row's path
        elif keep_u:
            pss, uss, lss, (_, before_last) = _trace(*args)
            resume = [before_last.take([r]) for r in range(2 * m)]
        else:
            pss, lss, resume = _trace_cached(*args, lengths)
        mem = np.asarray(members)
        if locate:
            traced.append((mem, mesh, b, e, args, pss, lengths, resume, f0))
        # each row's heights back into its design's columns
        r_at, k_at = np.nonzero(slot >= 0)
        d_at = r_at % m
        p_out[mem[d_at], slot[r_at, k_at]] = pss[r_at, k_at] * e[d_at]
        lam_out[mem[d_at], slot[r_at, k_at]] = lss[r_at, k_at] * e[d_at] * b[d_at]
        for d, gi in enumerate(members):
            if keep_u:
                uu = np.empty((pn,) + uss.shape[2:])
                for row in (d, m + d):
                    sel = slot[row] >= 0
                    uu[slot[row, sel]] = uss[row, sel]
                u_out[gi] = uu
            where[gi] = (mesh, d)
    if locate:
        # the ends are located once every path is traced, so that `locate` can choose the designs
        # from all of their paths (a design's two sections are in different topology groups)
        want = np.ones(dn, bool) if locate is True else np.asarray(locate(np.isfinite(p_out)), bool)
        for mem, mesh, b, e, args, pss, lengths, resume, f0 in traced:
            m = len(mem)
            sel = want[mem]
            z_end, q_end, k_end = _locate_ends(*args, pss, lengths, resume, np.r_[sel, sel], np.r_[f0, f0])
            for col, rows in ((0, slice(m, 2 * m)), (1, slice(0, m))):      # outward, inward
                folds[mem, col, 0] = (mesh.z0 + z_end[rows]) * b
                folds[mem, col, 1] = q_end[rows] * e
            for d, gi in enumerate(mem.tolist()):
                if sel[d]:
                    kinds[gi] = (k_end[m + d], k_end[d])
    return p_out, u_out, lam_out, where, ((folds, kinds) if locate else None)


# ----------------------------------------------------------------- public API

def frame_section_curves(geoms: Sequence[SectionGeometry], z: np.ndarray,
                         magnet_force_per_length: np.ndarray | None = None,
                         lumen_pressure: float = 0.0,
                         elements: int = DEFAULT_ELEMENTS,
                         law: AxialLaw = AxialLaw.NEO_HOOKEAN) -> np.ndarray:
    """Equilibrium chamber pressures p (Pa), shape (D, P), of D sections at tracked heights z.

    geoms: D section geometries (SI); z: (D, P) tracked heights (m), any order;
    magnet_force_per_length: (D, P) net magnet force per unit channel length on
    the inner magnet at those heights (N/m, + outward; None = 0; must be None or 0
    for a section without a magnet); lumen_pressure (Pa, + pushes the wall out).
    Each design is traced from z0 outward through its requested heights, so the
    forces should be sampled densely enough that the path between them is smooth.
    """
    p = _solve(geoms, z, magnet_force_per_length, lumen_pressure, elements, law)[0]
    if not np.all(np.isfinite(p)):
        d, k = np.argwhere(~np.isfinite(p))[0]
        raise InternalError(f"frame model: no equilibrium reached at z = {float(np.asarray(z)[d, k]) * 1e3:.4g} mm "
                            f"of design {d}: the branch folds before it (see frame_section_reach)")
    return p


def frame_section_reach(geoms: Sequence[SectionGeometry], z: np.ndarray,
                        magnet_force_per_length: np.ndarray | None = None,
                        lumen_pressure: float = 0.0, elements: int = DEFAULT_ELEMENTS,
                        law: AxialLaw = AxialLaw.NEO_HOOKEAN) -> tuple[np.ndarray, np.ndarray]:
    """(p, reached): `frame_section_curves` where the continuation may end early.

    reached (D, P) is False at heights beyond the first one (counted from z0
    outward or inward) where no equilibrium could be continued: the branch
    folds (e.g. the tube collapses around a magnet held by its outer magnet);
    p is 0 there, so it carries no NaN.
    """
    p = _solve(geoms, z, magnet_force_per_length, lumen_pressure, elements, law)[0]
    reached = np.isfinite(p)
    return np.where(reached, p, 0.0), reached


def frame_section_prefix(geoms: Sequence[SectionGeometry], z: np.ndarray,
                         magnet_force_per_length: np.ndarray | None = None,
                         lumen_pressure: float = 0.0, steps: int = 2, elements: int = DEFAULT_ELEMENTS,
                         law: AxialLaw = AxialLaw.NEO_HOOKEAN) -> np.ndarray:
    """reached (D, P) of `frame_section_reach` at the first `steps` heights of each design's path
    outward and inward from z0 (False at every other height: not traced), for the price of those
    steps. Each path is traced from z0 through its heights in order, each row on its own, so what
    it reaches of its first heights does not depend on the heights after them: the same as the
    whole path's (tested bit for bit)."""
    p = _solve(geoms, z, magnet_force_per_length, lumen_pressure, elements, law, steps=steps)[0]
    return np.isfinite(p)


@dataclass(frozen=True)
class FrameReach:
    """`frame_section_reach` with the located path ends (SI).

    p, reached (D, P) as `frame_section_reach`; folds (D, 2, 2): where design d's outward
    (row 0) or inward (row 1) path ends at a fold between two requested heights, its turning
    point (z m, p Pa), else NaN; ends: per design (outward, inward) `fe.PathEnd`, COMPLETE
    (every height reached), FOLD, or NEWTON_FAILURE (the path stops without a fold's signature,
    or before its first height); None for a design `frame_section_folds` was asked not to locate.
    """

    p: np.ndarray
    reached: np.ndarray
    folds: np.ndarray
    ends: tuple


def frame_section_folds(geoms: Sequence[SectionGeometry], z: np.ndarray,
                        magnet_force_per_length: np.ndarray | None = None,
                        lumen_pressure: float = 0.0, elements: int = DEFAULT_ELEMENTS,
                        law: AxialLaw = AxialLaw.NEO_HOOKEAN,
                        locate: Callable[[np.ndarray], np.ndarray] | None = None) -> FrameReach:
    """`frame_section_reach` and the turning point of each path that folds between two heights.

    Displacement control cannot pass a limit point in z (dp/dz is infinite there), so a path
    that folds stops at the last requested height before it. Each such path is re-traced with
    heights inserted in the gap, round after round (`_locate_ends`), until its last reached
    height is within FOLD_Z_TOL = 1e-5 wall thicknesses of the first it misses; the fold is the
    vertex of the parabola z(p) through the last three points (near a fold z_fold - z is
    quadratic in p - p_fold, so the last point reached, 1e-5 t short in z, is ~0.1 % low in p).
    Measured on the baseline's right section (tests/test_section_frame_folds.py): p within 2e-5 and
    z within 4e-8 t of the fold located to 1e-7 t, and within 1.7e-4 of p of a square-root-law
    fit to a dense trace 1e-5 t apart. The magnet force between two requested heights is linear in
    z, as the kernel ramps it (and as the FE interpolates it). A path that stops without a fold's
    signature (the vertex not ahead within the bracket, dp/dz not steepening: `_classify_end`) is a
    NEWTON_FAILURE with NaN. A frame fold may be a snap-back that the FE's arc length passes (the
    frame cannot see past it).

    locate: None (every design's ends), or a function of reached (D, P), called once every path
    is traced, that returns the (D,) designs whose ends are wanted (the verdict's: those it does
    not refuse); the others get NaN folds and ends None, without the re-traces. Each row is
    located on its own, so a located end does not depend on which others are.
    """
    p, _, _, _, ends = _solve(geoms, z, magnet_force_per_length, lumen_pressure, elements, law,
                              locate=True if locate is None else locate)
    folds, kinds = ends
    reached = np.isfinite(p)
    return FrameReach(p=np.where(reached, p, 0.0), reached=reached, folds=folds, ends=tuple(kinds))


def frame_section_curve(geom: SectionGeometry, z: np.ndarray, f: np.ndarray | None = None,
                        lumen_pressure: float = 0.0,
                        elements: int = DEFAULT_ELEMENTS,
                        law: AxialLaw = AxialLaw.NEO_HOOKEAN) -> SectionCurve:
    """p(z) of one section by the frame model (the batch of one), as a SectionCurve."""
    z = np.asarray(z, dtype=float).ravel()
    ff = None if f is None else np.asarray(f, dtype=float).ravel()[None, :]
    p, _, lam, _, _ = _solve([geom], z[None, :], ff, lumen_pressure, elements, law)
    if not np.all(np.isfinite(p)):
        k = int(np.flatnonzero(~np.isfinite(p[0]))[0])
        raise InternalError(f"frame model: no equilibrium reached at z = {z[k] * 1e3:.4g} mm: the branch "
                            "folds before it (see frame_section_reach)")
    notes = ["frame: geometrically exact shear-deformable beam of the wall's mid-line, plane strain"]
    if geom.magnet is not None and geom.magnet.clearance > 0:
        touch = lam[0] > 1e-3 * np.max(np.abs(lam[0])) if np.any(lam[0] > 0) else lam[0] > 0
        # report the magnet-pocket contact only where it carries a real force
        real = lam[0] > 1e-6 * geom.youngs_modulus * geom.thickness
        if np.any(real & touch):
            zc = z[real & touch]
            notes.append(f"the pocket wall touches the magnet for z in [{zc.min() * 1e3:.3g}, "
                         f"{zc.max() * 1e3:.3g}] mm")
    short = short_wall_thicknesses(geom)
    if short is not None:
        # measured: a 12.3 mm magnet in a 16.1 mm lumen (free wall 1.3 t) is 12-30 % soft vs the FE
        notes.append(f"the wall beside the magnet is only {short:.2g} thicknesses "
                     "wide: a beam model is poor there (the FE is up to 30 % stiffer)")
    return SectionCurve(z=z.copy(), p=p[0], model="frame", rel_error_estimate=FRAME_REL_ERROR,
                        notes=tuple(notes))


def frame_contact_force(geom: SectionGeometry, z: np.ndarray, f: np.ndarray | None = None,
                        lumen_pressure: float = 0.0, elements: int = DEFAULT_ELEMENTS,
                        law: AxialLaw = AxialLaw.NEO_HOOKEAN) -> np.ndarray:
    """The magnet-pocket contact force per unit length (N/m, one side) at heights z."""
    z = np.asarray(z, dtype=float).ravel()
    ff = None if f is None else np.asarray(f, dtype=float).ravel()[None, :]
    return _solve([geom], z[None, :], ff, lumen_pressure, elements, law)[2][0]


def frame_deformed_midlines(geom: SectionGeometry, z: np.ndarray, f: np.ndarray | None = None,
                            lumen_pressure: float = 0.0, elements: int = DEFAULT_ELEMENTS,
                            law: AxialLaw = AxialLaw.NEO_HOOKEAN) -> list[tuple[np.ndarray, np.ndarray] | None]:
    """The deformed quarter mid-line (y, z) in m at each tracked height z (m; f the magnet force
    per length there, N/m), traced from rest as the section curves are (from z0 inward and
    outward through the heights); None at a height the path does not reach.

    Each mid-line starts at the mid-span (y = 0); with a magnet the rigid segment runs
    straight to y = half_width.
    """
    zz = np.asarray(z, dtype=float).ravel()
    ff = None if f is None else np.asarray(f, dtype=float).ravel()[None, :]
    p, us, _, where, _ = _solve([geom], zz[None, :], ff, lumen_pressure, elements, law, keep_u=True)
    mesh, d = where[0]
    out: list[tuple[np.ndarray, np.ndarray] | None] = []
    for k in range(zz.size):
        if not math.isfinite(p[0, k]):
            out.append(None)
            continue
        r = (mesh.x[d] + us[0][k][:, :2]) * geom.lumen_width
        if mesh.hw_rigid[d] > 0:
            r = np.concatenate([[[0.0, r[0, 1]]], r])
        out.append((r[:, 0].copy(), r[:, 1].copy()))
    return out


def frame_deformed_midline(geom: SectionGeometry, z: float, f: float | None = None,
                           lumen_pressure: float = 0.0,
                           elements: int = DEFAULT_ELEMENTS,
                           law: AxialLaw = AxialLaw.NEO_HOOKEAN) -> tuple[np.ndarray, np.ndarray]:
    """`frame_deformed_midlines` at one height z (m); BadInput where the path from rest does not
    reach it (a fold lies before it, or at it: a located fold point is a limit the trace does
    not land on)."""
    line = frame_deformed_midlines(geom, np.array([float(z)]), None if f is None else np.array([float(f)]),
                                   lumen_pressure, elements, law)[0]
    if line is None:
        raise BadInput("z", round(float(z) * 1e3, 6), "the frame's equilibrium path from rest does not reach "
                       "this height (mm): a fold lies before it")
    return line
