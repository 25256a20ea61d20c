"""The finite-element reference for the section law p(z) (scikit-fem, plane strain).

Model (see `geometry` for the frame and the loads): the quarter cross-section
y >= 0 (and z >= 0 for the free tube) with symmetry on y = 0 (u_y = 0) and,
for the free tube, z = 0 (u_z = 0); the clamped strip is the upper wall alone,
u = 0 on y = b/2. Large deformation, plane strain (F_33 = 1).

- Silicone: nearly incompressible neo-Hookean in the mixed displacement-
  pressure form W = mu/2 (J^-2/3 I1 - 3) + q (J - 1) - q^2/(2 kappa),
  kappa = E / (3 (1 - 2 nu)), mu = E / (2 (1 + nu)), I1 = tr C (with C_33 = 1);
  Taylor-Hood Q2/Q1 (biquadratic displacement, bilinear continuous q), which
  is inf-sup stable, so it does not lock as nu -> 1/2. The form follows
  scikit-fem's own nearly incompressible hyperelasticity example (ex36:
  mixed u-p, Newton with the consistent tangent), written for plane strain
  and assembled here with vectorised numpy on scikit-fem's bases.
- Magnet: a stiff inclusion, compressible neo-Hookean with mu_m = 1e4 mu,
  nu_m = 0.3, bonded to the pocket floor only; its sides face the pocket
  walls across the clearance (a gap in the mesh).
- Loads: the chamber pressure p on every exposed outer surface (the outer
  faces, the pocket's gap, the magnet's top and sides), the lumen pressure on
  the lumen faces, both follower loads: on a boundary line of outward normal
  N and tangent T = R^T N (counter-clockwise), traction times current length
  is -p R dx/dS with dx/dS = T + grad(u) T and R the rotation by -90 degrees,
  which is LINEAR in u (its tangent is a constant non-symmetric matrix). The
  net magnet force per length f(z) (+ outward) is a dead vertical load spread
  over the magnet's area; the half model carries f/2.
- Displacement control: the tracked point's vertical displacement is
  prescribed (z - z0) and the chamber pressure p is the extra unknown that
  takes its equation's place (a bordered Newton system), so unstable
  branches are traced. Continuation from z0 outward and inward, the previous
  two solutions extrapolated as the guess, the step halved when Newton fails.
  Where it fails at the smallest step, a pseudo-arc-length continuation (z an
  unknown too, the step along the path's tangent) probes the end: if its
  tangent's z-component changes sign and z then recedes, the end is a FOLD
  (a limit point in z, where the displacement-control matrix is singular);
  if it carries the path past the stall, displacement control resumes; if it
  fails too, the end is a NEWTON_FAILURE, labelled and noted as such (never
  read as a fold; `models` then refuses to screen the design).
- Contacts, frictionless, by node penalties (stiffness 1e3 mu per unit
  length, so penetration ~ 1e-4 of the element size), each switched on over
  a width of CONTACT_SMOOTHING of its clearance (the force grows as pen^2 /
  2w, then linearly), so Newton meets a continuous contact stiffness at a
  contact's onset instead of an on/off jump. The wall's lumen face
  against the mirror plane z = 0 (the lumen closing), the outer face against
  the stop z = stop_height, the side wall against the housing's side face,
  and the pocket walls against the magnet's sides (each pocket-wall node
  paired with the magnet-side node at the same printed height; the magnet
  cannot rotate on the mirror plane y = 0, so its side stays vertical and
  the gap is linear in u). The pocket contact's penalty is per unit length
  of the face (PENALTY_PER_LENGTH), each node weighted by its share of the
  face (`_face_weights`), so the pocket wall's top corner node carries its
  own share of the magnet's push, not a mid-side node's. Where each
  contact first closes is reported in the notes. The rectangular free
  tube's lumen face against itself (`fe_self_contact`, node to segment, the
  same node penalty) only where a model is built with self_contact=True:
  the paths past touchdown (`fe_touchdown`), where the side walls fold into
  the corner lobes. The section curves end at z_in, before any wall meets
  another, and are traced without it (its false pairs in a diverging Newton
  iterate would change which failing step gives way, not any state).
- Mesh: structured Q2 quads, FEMesh.through_thickness across t, refined
  FEMesh.pocket_refinement times within POCKET_ZONE of the pocket wall's top
  corner: there the rotating wall squeezes a lip of silicone up past the
  magnet's top edge, and on too_strong's inward path a 4-element mesh without
  that refinement lets the corner element fold over (at z = 2.13 mm): the
  path then takes another branch, 2 kPa lower down to z_in, where 6
  elements do not.

Everything runs in units of the wall thickness t and of mu, so p(z)/E is
exactly invariant under length scaling (to rounding) and p is exactly
proportional to E.

The circular lumen: a ring quarter of inner radius h and wall t; in the right
section with the CAD's flat-topped land over the crown, its pocket and
magnet (mapped blocks, `_circular_mesh`). Its contacts: the lumen face on the
mirror plane z = 0 (the lumen closing at the crown) and on y = 0 (closing
SIDEWAYS, when the ring flattens crown-up), the stop, the housing's side
face, the magnet against the pocket walls. Its path is traced whole by
pseudo-arc-length continuation (`_arc_path`: unknowns u, q, p and z; metric
the RMS displacement plus p and z, in units of t and mu), because displacement
control of the crown does not find a ring's buckling (Newton stays on the
axisymmetric compression path far past it) and cannot pass the land
section's turn in z. The plain ring (left section) is seeded with a 1 % of t
ovality (`_ovalise`); it compresses as Lame's thick ring at small load, buckles
at the thin-ring pressure 3 D / R^3 and flattens after it (tests). The land
section is not seeded (the land and pocket break the ring's symmetry). With
the example tube of the tests (h = 3.05 mm, t = 1.2 mm, a 3 mm magnet in a
5 mm land) its magnet goes in a few hundredths of t, then the crown with its
land and magnet RISES while the flanks fall in (the ring ovalises crown-up):
the path from rest turns back in z (the test's numbers). With a narrower
land (a 2 mm magnet) the magnet travels inward, but once the walls touch the
mirror plane z = 0 the path is not step- or mesh-converged: whether it
reaches z_in or turns back before it depends on the step (_ARC_MAX_CONTACT)
and the mesh, as at a bifurcation in contact. The magnet-free ring's closing
stage is step-converged (steps of 0.02 and 0.007 agree to 1e-4 of p on
the example tube, measured when this was written; no test holds it).

From the path to p at the requested heights (what the hysteresis tracer
needs): each height takes the path's FIRST ARRIVAL there, counted from z0
outward or inward, refined by displacement control at that height: the branch
a quasi-static pressure sweep follows from rest while p rises along it (a
pressure maximum on a stretch where z is monotone stays in p(z): the tracer
makes that jump itself). Where the path snaps back in z (turns back, then
regains its farthest height), p at the heights steps there from the turn's
pressure to the pressure at which the path regains that height; the
excursion is left out of p(z) and described in the branch's evidence (its
farthest retreat and the largest p on the way: a pressure sweep jumps at
that p if it exceeds the regained one), which the notes and the verdict
carry. Where the path turns back and runs back past z0 (or does not regain
its farthest height within _ARC_PATH_STEPS steps), the branch ends as a FOLD
at its farthest height: the heights beyond are unreached, with a note on
where the path went (and the pressure at which the lumen closes sideways,
if it does before z0). The verdict then refuses a section whose path ends
within a few samples of z0, as for a rectangular fold.

What the mirror planes exclude: the quarter model only admits deformations
even about y = 0 and z = 0 (ovalisation cos n theta, n even). It excludes the
oval at 45 degrees (sin 2 theta), which a uniform ring meets at the same
buckling pressure 3 D / R^3 as the symmetric oval, so for the plain ring the
model gives the buckling pressure but not which of the two ovals a real tube
takes; odd modes (n = 3, critical only at 8 D / R^3) and a sideways sway of
the whole section. No model without the mirror planes has checked this.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import BadInput, InternalError
from .geometry import CrossSection, SectionCurve, SectionGeometry, Support

__all__ = ["FEMesh", "DeformedShape", "fe_section_curve", "fe_deformed_shape",
           "fe_convergence_study", "fe_section_reach", "fe_section_trace", "FETrace", "BranchEnd",
           "PathEnd", "DEFAULT_MESH", "CONTACT_SMOOTHING"]

MAGNET_STIFFNESS_RATIO = 1.0e4     #: mu_magnet / mu_silicone (a stiff inclusion)
MAGNET_POISSON = 0.3
PENALTY = 1.0e3                    #: contact penalty per node, units of mu (per unit length)
PENALTY_PER_LENGTH = 1.0e4         #: the pocket contact's penalty per unit face length, mu / t
_MAX_STEP = 0.25                   #: largest continuation step, units of t
_FIRST_STEP = 0.01                 #: first continuation step from z0, units of t
_MAX_HALVINGS = 10
_ARC_STEPS = 40                    #: pseudo-arc-length steps tried past a displacement-control stall
_ARC_HALVINGS = 8
_RESUME_MARGIN = 1e-3              #: z past the stall (units of t) at which displacement control resumes
_FOLD_DEPTH = 0.005                #: a turn in z receding less (units of t) is a wiggle at a contact's onset
_MAX_PROBES = 20                   #: stalls passed by arc-length per branch before giving up
_SNAP_STEPS = 120                  #: arc steps after a turn in which the path may regain its
                                   #: farthest height (a snap-back, passed) before it is a fold
_SNAP_DEPTH = 0.5                  #: ... and at most this far (units of t) it may recede first: the
                                   #: S-turns met recede 0.009 t and 0.1 t (too_strong), a fold
                                   #: runs back for good (tracing it back to z0 cost minutes)
_NEWTON_MAX = 30
_TOL_U = 1e-10                     #: Newton correction, units of t
CONTACT_SMOOTHING = 0.01           #: penalty switch-on width, fraction of each contact's clearance
_MIN_SMOOTH_CLEARANCE = 0.1        #: ... of at least this clearance (units of t), as frame.py does
OVALITY = 0.01                     #: circular tube without magnet: seed ovality, units of t
_SIDEWAYS = "lumen closing sideways (mirror plane y = 0)"
_ARC_FIRST = 0.002                 #: circular lumen: first arc-length step (W-norm, units of t)
_ARC_MAX = 0.1                     #: ... its largest step
_ARC_MAX_CONTACT = 0.02            #: ... its largest step while a contact is active
_ARC_PATH_STEPS = 400              #: ... steps per branch before the path is called a fold
POCKET_ZONE = 0.5                  #: refined zone beside and below the pocket wall's top, units of t


@dataclass(frozen=True)
class FEMesh:
    """Mesh density: elements through the wall thickness, and their aspect along the wall."""

    through_thickness: int = 4     #: Q2 elements across t (the pocket splits it further)
    aspect: float = 1.0            #: element length along the wall / (t / through_thickness)
    #: elements this many times smaller within POCKET_ZONE of the pocket wall's top corner, where
    #: the magnet's edge squeezes a lip of silicone up past its top (too_strong: with 4 elements
    #: through t and no refinement the corner element folds over at z = 2.13 mm and the inward
    #: path takes another branch, 2 kPa lower at z_in; with 6 it does not)
    pocket_refinement: int = 2

    def __post_init__(self) -> None:
        if not (isinstance(self.through_thickness, (int, np.integer)) and self.through_thickness >= 1):
            raise BadInput("mesh.through_thickness", self.through_thickness, "must be an integer >= 1")
        if not (math.isfinite(self.aspect) and 0.25 <= self.aspect <= 8):
            raise BadInput("mesh.aspect", self.aspect, "must be within [0.25, 8]")
        if not (isinstance(self.pocket_refinement, (int, np.integer)) and 1 <= self.pocket_refinement <= 4):
            raise BadInput("mesh.pocket_refinement", self.pocket_refinement, "must be an integer in 1..4")


DEFAULT_MESH = FEMesh()


@dataclass(frozen=True)
class DeformedShape:
    """Boundary polylines (m) of the quarter model in the current configuration.

    silicone: closed loops (each (n, 2) array of (y, z)), magnet: its loop or
    None; mirror in y (and z for the free tube) for the whole section.
    """

    z: float
    p: float
    silicone: tuple[np.ndarray, ...]
    magnet: np.ndarray | None


# --------------------------------------------------------------------------- mesh


def _subdivide(breaks: list[float], size: float) -> np.ndarray:
    """Breakpoints refined so that no interval exceeds size (units of t)."""
    pts = [breaks[0]]
    for a, b in zip(breaks[:-1], breaks[1:]):
        n = max(1, int(math.ceil((b - a) / size - 1e-9)))
        pts.extend(a + (b - a) * np.arange(1, n + 1) / n)
    return np.array(pts)


def _unique_breaks(vals: list[float], lo: float, hi: float) -> list[float]:
    out: list[float] = []
    for v in sorted(v for v in vals if lo - 1e-12 <= v <= hi + 1e-12):
        if not out or v - out[-1] > 1e-9:
            out.append(v)
    return out


@dataclass
class _Dims:
    """The cross-section in units of t."""

    half_b: float
    h: float
    z0: float
    a: float | None          # magnet half width
    c: float                 # pocket clearance
    floor: float             # pocket floor height
    mag_top: float
    clamped: bool
    circular: bool = False
    land: float | None = None     # circular: half width of the flat land over the magnet


def _dims(geom: SectionGeometry) -> _Dims:
    t = geom.thickness
    m = geom.magnet
    h = geom.half_opening / t
    circ = geom.cross_section is CrossSection.CIRCULAR
    clamped = geom.support is Support.CLAMPED
    if m is None:
        return _Dims(geom.lumen_width / 2 / t, h, geom.z0 / t, None, 0.0, 0.0, 0.0, clamped, circ)
    floor = h + 1.0 - m.pocket_depth / t
    land = None
    if circ:
        land = (geom.land_half_width if geom.land_half_width is not None
                else m.half_width + m.clearance + 0.5 * t) / t
    return _Dims(geom.lumen_width / 2 / t, h, geom.z0 / t, m.half_width / t, m.clearance / t, floor,
                 floor + m.thickness / t, clamped, circ, land)


def _grid_quads(pts: np.ndarray, offset: int) -> np.ndarray:
    """Quads (4, n) of a structured (ni+1, nj+1) point grid, node ids from offset (row-major)."""
    ni, nj = pts.shape[0] - 1, pts.shape[1] - 1
    idx = offset + np.arange((ni + 1) * (nj + 1)).reshape(ni + 1, nj + 1)
    return np.stack([idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(),
                     idx[:-1, 1:].ravel()])


def _merge_blocks(blocks: list[tuple[np.ndarray, bool]]):
    """A conforming quad mesh from structured blocks sharing edge nodes; quads made counter-clockwise."""
    from skfem import MeshQuad

    pts, quads, flags, off = [], [], [], 0
    for grid, is_mag in blocks:
        pts.append(grid.reshape(-1, 2))
        q = _grid_quads(grid, off)
        quads.append(q)
        flags.append(np.full(q.shape[1], is_mag))
        off += grid.shape[0] * grid.shape[1]
    p = np.concatenate(pts)
    key = np.round(p * 1e8).astype(np.int64)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    t = inv.ravel()[np.concatenate(quads, axis=1)]
    p = p[first]
    x, y = p[t, 0], p[t, 1]
    area = 0.5 * np.sum(x * np.roll(y, -1, axis=0) - np.roll(x, -1, axis=0) * y, axis=0)
    t[:, area < 0] = t[::-1, area < 0]
    mag = np.concatenate(flags)
    mesh = MeshQuad(p.T.copy(), t)
    return mesh, np.nonzero(~mag)[0], np.nonzero(mag)[0]


def _n(length: float, size: float) -> int:
    return max(1, int(math.ceil(length / size - 1e-9)))


def _circular_mesh(d: _Dims, fem: FEMesh):
    """Ring quarter of inner radius h, wall 1 (units of t), with the flat land and pocket over the magnet.

    Blocks: vertical columns under the land (bottom on the lumen circle) and a
    transfinite (Coons) patch for the rest of the ring, conforming on y = land.
    """
    h, s_t = d.h, 1.0 / fem.through_thickness
    s_l = s_t * fem.aspect
    ro, top = h + 1.0, h + 1.0
    if d.a is None:
        rb = _unique_breaks([h, d.z0, ro], h, ro)
        r = np.concatenate([[h]] + [_subdivide([a, b], s_t)[1:] for a, b in zip(rb[:-1], rb[1:])])
        th = np.linspace(0.0, math.pi / 2, _n(math.pi / 2 * (h + 0.5), s_l) + 1)
        grid = np.stack([r[None, :] * np.cos(th)[:, None], r[None, :] * np.sin(th)[:, None]], axis=-1)
        return _ovalise(*_merge_blocks([(grid, False)]))
    am, ap, a, zf = d.a, d.a + d.c, d.land, d.floor

    def zb(y):
        return np.sqrt(h * h - y * y)

    zc = math.sqrt(ro * ro - a * a)
    n_ring = max(fem.through_thickness, _n(zc - zb(a), s_t))
    n1 = _n(zf - zb(ap), s_t)
    n2 = _n(top - zf, s_t)
    n3 = _n(top - zc, s_t)
    tot = max(n1 + n2, n_ring + n3)
    n1 += tot - (n1 + n2)
    n3 += tot - (n_ring + n3)
    ys = [_subdivide([0.0, am], s_l), _subdivide([am, ap], s_l), _subdivide([ap, a], s_l)]
    k1 = np.arange(n1 + 1) / n1
    blocks = []
    for yy in ys[:2]:              # silicone under the magnet and under the gap
        z = zb(yy)[:, None] + (zf - zb(yy))[:, None] * k1[None, :]
        blocks.append((np.stack([np.broadcast_to(yy[:, None], z.shape), z], axis=-1), False))
    zm = np.concatenate([[zf]] + [_subdivide([lo, hi], s_t)[1:] for lo, hi in
                                  zip(*(lambda b: (b[:-1], b[1:]))(_unique_breaks([zf, d.z0, d.mag_top],
                                                                                  zf, d.mag_top)))])
    y0 = ys[0]
    blocks.append((np.stack([np.broadcast_to(y0[:, None], (len(y0), len(zm))),
                             np.broadcast_to(zm[None, :], (len(y0), len(zm)))], axis=-1), True))
    # column beside the pocket: left edge (floor, then pocket wall), right edge (ring, then land side)
    zl = np.concatenate([zb(ap) + (zf - zb(ap)) * k1, zf + (top - zf) * np.arange(1, n2 + 1) / n2])
    zr = np.concatenate([zb(a) + (zc - zb(a)) * np.arange(n_ring + 1) / n_ring,
                         zc + (top - zc) * np.arange(1, n3 + 1) / n3])
    sl = (zl - zb(ap)) / (top - zb(ap))
    sr = (zr - zb(a)) / (top - zb(a))
    y3 = ys[2]
    w = (y3 - ap) / (a - ap)
    frac = (1 - w)[:, None] * sl[None, :] + w[:, None] * sr[None, :]
    z3 = zb(y3)[:, None] + (top - zb(y3))[:, None] * frac
    z3[0, : n1 + 1] = zl[: n1 + 1]
    z3[-1, : n_ring + 1] = zr[: n_ring + 1]
    blocks.append((np.stack([np.broadcast_to(y3[:, None], z3.shape), z3], axis=-1), False))
    # the rest of the ring: Coons patch, xi from the land edge to z = 0, eta inner -> outer
    t1, t2 = math.atan2(zb(a), a), math.atan2(zc, a)
    n_arc = _n((h + 0.5) * 0.5 * (t1 + t2), s_l)
    xi = np.arange(n_arc + 1)[:, None] / n_arc
    eta = np.arange(n_ring + 1)[None, :] / n_ring
    cin = h * np.stack([np.cos(t1 * (1 - xi)), np.sin(t1 * (1 - xi))], axis=-1)
    cout = ro * np.stack([np.cos(t2 * (1 - xi)), np.sin(t2 * (1 - xi))], axis=-1)
    left = np.stack([np.full_like(eta, a), zr[None, : n_ring + 1]], axis=-1)
    right = np.stack([h + eta, np.zeros_like(eta)], axis=-1)
    xi3, eta3 = xi[..., None], eta[..., None]
    grid = ((1 - eta3) * cin + eta3 * cout + (1 - xi3) * left + xi3 * right
            - ((1 - xi3) * (1 - eta3) * left[:, :1] + (1 - xi3) * eta3 * left[:, -1:]
               + xi3 * (1 - eta3) * right[:, :1] + xi3 * eta3 * right[:, -1:]))
    grid[0] = left[0]
    blocks.append((grid, False))
    # no ovality seed: the land and pocket already break the ring's symmetry (and the seed would
    # move the pocket wall off the magnet side's printed line, which the pocket contact pairs on)
    return _merge_blocks(blocks)


def _ovalise(mesh, sil, mag):
    """Seed the ovalisation: every node moved out radially by OVALITY (1 + cos 2 theta) / 2.

    A perfect ring under uniform pressure follows the axisymmetric compression
    path far past its buckling pressure (found by Newton from the symmetric
    guess); a 1 % of t ovality, wider than tall with the crown (the tracked
    point) untouched, selects the flattening that a real tube takes.
    """
    from skfem import MeshQuad

    p = mesh.p
    th = np.arctan2(p[1], p[0])
    r = np.hypot(p[0], p[1])
    scale = np.where(r > 0, 1.0 + OVALITY * 0.5 * (1.0 + np.cos(2.0 * th)) / np.maximum(r, 1e-30), 1.0)
    return MeshQuad(p * scale, mesh.t), sil, mag


def _build_mesh(d: _Dims, fem: FEMesh):
    """Structured quad mesh of the quarter (units of t); returns mesh, silicone and magnet element ids."""
    from skfem import MeshQuad

    if d.circular:
        return _circular_mesh(d, fem)

    hb, h = d.half_b, d.h
    top = h + 1.0
    s_t = 1.0 / fem.through_thickness
    s_l = s_t * fem.aspect
    y_max = hb if d.clamped else hb + 1.0
    z_min = h if d.clamped else 0.0
    yb = [0.0, hb, y_max]
    zb = [z_min, h, top, d.z0]
    if d.a is not None:
        yb += [d.a, d.a + d.c]
        zb += [d.floor, d.mag_top, d.z0]
    fine_y = fine_z = (math.inf, math.inf)
    if d.a is not None and fem.pocket_refinement > 1:
        # the pocket wall's top corner: a zone of POCKET_ZONE beside it (y) and below the top (z)
        fine_y = (d.a + d.c, min(d.a + d.c + POCKET_ZONE, hb))
        fine_z = (max(d.mag_top - POCKET_ZONE, d.floor), d.mag_top)
        yb += list(fine_y)
        zb += list(fine_z)
    yb = _unique_breaks(yb, 0.0, y_max)
    zb = _unique_breaks(zb, z_min, max(top, d.mag_top))

    def size(a: float, b: float, thick: bool, fine: tuple[float, float]) -> float:
        # thickness-wise intervals get the fine size, along-wall intervals the longer one
        base = s_t if thick else s_l
        inside = fine[0] - 1e-9 <= a and b <= fine[1] + 1e-9
        return min(base, s_t) / fem.pocket_refinement if inside else base

    ys = [0.0]
    for a, b in zip(yb[:-1], yb[1:]):
        ys.extend(_subdivide([a, b], size(a, b, a >= hb - 1e-9, fine_y))[1:])
    zs = [z_min]
    for a, b in zip(zb[:-1], zb[1:]):
        zs.extend(_subdivide([a, b], size(a, b, a >= h - 1e-9, fine_z))[1:])
    mesh = MeshQuad.init_tensor(np.array(ys), np.array(zs))
    cy, cz = mesh.p[:, mesh.t].mean(axis=1)
    in_wall = (cz < top) & ~((cy < hb) & (cz < h))
    if d.a is not None:
        in_pocket = (cy < d.a + d.c) & (cz > d.floor)
        magnet = (cy < d.a) & (cz > d.floor) & (cz < d.mag_top)
    else:
        in_pocket = np.zeros_like(in_wall)
        magnet = np.zeros_like(in_wall)
    silicone = in_wall & ~in_pocket
    keep = silicone | magnet
    mesh = mesh.remove_elements(np.nonzero(~keep)[0])
    cy, cz = mesh.p[:, mesh.t].mean(axis=1)
    if d.a is not None:
        mag = (cy < d.a) & (cz > d.floor) & (cz < d.mag_top)
    else:
        mag = np.zeros(mesh.t.shape[1], dtype=bool)
    return mesh, np.nonzero(~mag)[0], np.nonzero(mag)[0]


# --------------------------------------------------------------------------- model


@dataclass
class _Model:
    dims: _Dims
    mesh: object
    n_u: int
    n_q: int
    kappa: float
    # element data: grads (nloc, 2, 2, ne, nq), dofs (nloc, ne), weights (ne, nq)
    sil_grad: np.ndarray
    sil_dofs: np.ndarray
    sil_qval: np.ndarray
    sil_qdofs: np.ndarray
    sil_dx: np.ndarray
    mag_grad: np.ndarray | None
    mag_dofs: np.ndarray | None
    mag_dx: np.ndarray | None
    doflocs: np.ndarray
    nodal_dofs: np.ndarray
    fixed_u: np.ndarray
    tracked: int
    q_used: np.ndarray
    b_out: np.ndarray        # reference load vector of unit chamber pressure
    a_out: object            # its follower matrix (sparse)
    b_lum: np.ndarray
    a_lum: object
    m_vec: np.ndarray        # unit dead vertical load on the magnet
    contacts: dict = field(default_factory=dict)   # name -> (dofs, sign, bound)
    pairs: tuple = ()        # (silicone dofs, magnet dofs, gap, face-length weights)
    smooth: dict = field(default_factory=dict)     # contact name -> switch-on width (units of t)
    sil_elems: np.ndarray | None = None
    mag_elems: np.ndarray | None = None
    self_chain: object = None      # the lumen face's chain for its self-contact (`fe_self_contact`)


def _stack_grads(basis) -> np.ndarray:
    return np.stack([basis.basis[i][0].grad for i in range(len(basis.basis))])


def _pressure_load(mesh, eu, facets, n_u):
    """b0 and the follower matrix A of a unit pressure on the given boundary facets."""
    from scipy.sparse import coo_matrix
    from skfem import FacetBasis

    if len(facets) == 0:
        return np.zeros(n_u), coo_matrix((n_u, n_u)).tocsr()
    fb = FacetBasis(mesh, eu, facets=facets, intorder=4)
    nrm = fb.normals                                  # (2, nf, nq), outward
    tan = np.stack([-nrm[1], nrm[0]])                 # counter-clockwise tangent
    vals = np.stack([fb.basis[i][0] for i in range(len(fb.basis))])   # (nloc, 2, nf, nq)
    grads = np.stack([fb.basis[i][0].grad for i in range(len(fb.basis))])   # (nloc, 2, 2, nf, nq)
    dx = fb.dx
    dofs = fb.element_dofs
    # b0_a = -int N . phi_a dS
    b_loc = -np.einsum("aieq,ieq,eq->ae", vals, nrm, dx)
    b0 = np.zeros(n_u)
    np.add.at(b0, dofs, b_loc)
    # A_ab = -int R(grad(phi_b) T) . phi_a dS,  R(v) = (v_z, -v_y)
    gt = np.einsum("biJeq,Jeq->bieq", grads, tan)     # (nloc, 2, nf, nq)
    rgt = np.stack([gt[:, 1], -gt[:, 0]], axis=1)
    a_loc = -np.einsum("aieq,bieq,eq->abe", vals, rgt, dx)
    nl = dofs.shape[0]
    rows = np.broadcast_to(dofs[:, None, :], (nl, nl, dofs.shape[1]))
    cols = np.broadcast_to(dofs[None, :, :], (nl, nl, dofs.shape[1]))
    a = coo_matrix((a_loc.ravel(), (rows.ravel(), cols.ravel())), shape=(n_u, n_u)).tocsr()
    return b0, a


def _face_weights(mesh, eu, facets, n_u: int, dofs: np.ndarray) -> np.ndarray:
    """Each dof's share of its face's length, int phi_i dS (units of t): the face's consistent
    (lumped) quadrature weights, so a penalty per unit length acts on a node in proportion to the
    face it carries (on a Q2 edge of length L a corner node L/6, a mid-side node 2 L/3)."""
    from skfem import FacetBasis

    fb = FacetBasis(mesh, eu, facets=facets, intorder=4)
    vals = np.stack([fb.basis[i][0] for i in range(len(fb.basis))])   # (nloc, 2, nf, nq)
    share = np.einsum("aieq,eq->ae", vals, fb.dx)                    # each dof's component summed
    out = np.zeros(n_u)
    np.add.at(out, fb.element_dofs, share)
    return out[dofs]


def _build_model(geom: SectionGeometry, fem: FEMesh, smoothing: float = CONTACT_SMOOTHING,
                 self_contact: bool = False) -> _Model:
    from skfem import Basis, ElementQuad1, ElementQuad2, ElementVector

    d = _dims(geom)
    mesh, sil, mag = _build_mesh(d, fem)
    eu = ElementVector(ElementQuad2())
    bu = Basis(mesh, eu, intorder=4)
    n_u = bu.N
    bus = Basis(mesh, eu, elements=sil, intorder=4)
    bqs = Basis(mesh, ElementQuad1(), elements=sil, intorder=4)
    nu = geom.poisson_ratio
    # kappa / mu in units of mu: 2 (1 + nu) / (3 (1 - 2 nu))
    kappa = 2.0 * (1.0 + nu) / (3.0 * (1.0 - 2.0 * nu))
    mag_grad = mag_dofs = mag_dx = None
    if len(mag):
        bum = Basis(mesh, eu, elements=mag, intorder=4)
        mag_grad, mag_dofs, mag_dx = _stack_grads(bum), bum.element_dofs, bum.dx
    loc = bu.doflocs
    tol = 1e-9
    hb, h, top = d.half_b, d.h, d.h + 1.0
    all_y = np.concatenate([bu.nodal_dofs[0], bu.facet_dofs[0], bu.interior_dofs[0]])
    all_z = np.concatenate([bu.nodal_dofs[1], bu.facet_dofs[1], bu.interior_dofs[1]])
    fixed = [all_y[np.abs(loc[0, all_y]) < tol]]
    if d.clamped:
        fixed += [all_y[np.abs(loc[0, all_y] - hb) < tol], all_z[np.abs(loc[0, all_z] - hb) < tol]]
    else:
        fixed.append(all_z[np.abs(loc[1, all_z]) < tol])
    fixed_u = np.unique(np.concatenate(fixed))
    hit = np.nonzero((np.abs(loc[0, all_z]) < tol) & (np.abs(loc[1, all_z] - d.z0) < tol))[0]
    if len(hit) != 1:
        raise InternalError(f"FE mesh: no unique node at the tracked point (0, z0) ({len(hit)})")
    tracked = int(all_z[hit[0]])
    # boundary facets: symmetry / clamp (no load), lumen, chamber
    bf = mesh.boundary_facets()
    fy, fz = mesh.p[:, mesh.facets[:, bf]].mean(axis=1)
    on_sym = np.abs(fy) < tol
    if d.clamped:
        on_sym |= np.abs(fy - hb) < tol
    else:
        on_sym |= np.abs(fz) < tol
    if d.circular:
        # the lumen face is the boundary nearer the centre than half the thinnest wall (the floor)
        floor_wall = 1.0 if d.a is None else d.floor - h
        lumen = np.hypot(fy, fz) < h + 0.5 * floor_wall
    else:
        lumen = (np.abs(fz - h) < tol) & (fy < hb) | (np.abs(fy - hb) < tol) & (fz < h)
    lumen &= ~on_sym
    chamber = ~on_sym & ~lumen
    b_out, a_out = _pressure_load(mesh, eu, bf[chamber], n_u)
    b_lum, a_lum = _pressure_load(mesh, eu, bf[lumen], n_u)
    m_vec = np.zeros(n_u)
    if len(mag):
        vals = np.stack([bum.basis[i][0] for i in range(len(bum.basis))])
        loc_m = np.einsum("aeq,eq->ae", vals[:, 1], bum.dx) / bum.dx.sum()
        np.add.at(m_vec, bum.element_dofs, loc_m)
    # contact node sets (units of t): (dofs, axis, sign, bound) with sign * x[axis] <= bound
    contacts = {}
    stop = geom.stop_height / geom.thickness
    if d.circular:
        # every node: the boundary nodes are the extreme ones, so this is exact and simple
        contacts["lumen closing (mirror plane z = 0)"] = (all_z[loc[1, all_z] > tol], 1, -1.0, 0.0)
        # a ring that flattens the other way (its crown up, its flanks in) closes sideways: its
        # side walls meet on the mirror plane y = 0, which no node may cross
        contacts[_SIDEWAYS] = (all_y[loc[0, all_y] > tol], 0, -1.0, 0.0)
        contacts["outer stop"] = (all_z, 1, 1.0, stop)
        contacts["housing side face"] = (all_y, 0, 1.0, h + 1.0 + geom.side_clearance / geom.thickness)
    else:
        lum_z = all_z[(np.abs(loc[1, all_z] - h) < tol) & (loc[0, all_z] <= hb + tol)]
        contacts["lumen closing (mirror plane z = 0)"] = (lum_z, 1, -1.0, 0.0)
        top_face = np.abs(loc[1, all_z] - top) < tol
        if d.a is not None:
            top_face |= np.abs(loc[1, all_z] - d.mag_top) < tol
        contacts["outer stop"] = (all_z[top_face], 1, 1.0, stop)
        if not d.clamped:
            side = all_y[np.abs(loc[0, all_y] - (hb + 1.0)) < tol]
            contacts["housing side face"] = (side, 0, 1.0, hb + 1.0 + geom.side_clearance / geom.thickness)
    self_chain = None
    if self_contact and not d.circular and not d.clamped:
        from .fe_self_contact import lumen_chain

        self_chain = lumen_chain(loc, all_y, all_z, hb, h, tol)
    pairs: tuple = ()
    if d.a is not None and d.c > 0:
        wall = all_y[(np.abs(loc[0, all_y] - (d.a + d.c)) < tol) & (loc[1, all_y] > d.floor + tol)]
        side_m = all_y[(np.abs(loc[0, all_y] - d.a) < tol) & (loc[1, all_y] > d.floor + tol)]
        si, mi = [], []
        for w in wall:
            # the magnet cannot rotate (mirror plane y = 0) and is stiff: its side stays a vertical
            # line, so the nearest side node in height stands for it
            if loc[1, w] <= d.mag_top + tol:
                k = np.argmin(np.abs(loc[1, side_m] - loc[1, w]))
                si.append(w)
                mi.append(side_m[k])
        si = np.array(si, dtype=int)
        face = bf[(np.abs(fy - (d.a + d.c)) < tol) & (fz > d.floor) & (fz < d.mag_top)]
        pairs = (si, np.array(mi, dtype=int), d.c, _face_weights(mesh, eu, face, n_u, si))
    # each contact's smoothing width from its printed clearance (the smallest over its nodes)
    smooth = {}
    for name, (dofs, axis, sign, bound) in contacts.items():
        clear = float(np.min(bound - sign * loc[axis, dofs])) if len(dofs) else 1.0
        smooth[name] = smoothing * max(clear, _MIN_SMOOTH_CLEARANCE)
    if pairs:
        smooth["magnet against pocket wall"] = smoothing * max(d.c, _MIN_SMOOTH_CLEARANCE)
    if self_chain is not None:
        from .fe_self_contact import NAME

        smooth[NAME] = smoothing * _MIN_SMOOTH_CLEARANCE
    q_used = np.unique(bqs.element_dofs)
    qval = np.stack([bqs.basis[i][0] for i in range(len(bqs.basis))])
    return _Model(dims=d, mesh=mesh, n_u=n_u, n_q=bqs.N, kappa=kappa,
                  sil_grad=_stack_grads(bus), sil_dofs=bus.element_dofs, sil_qval=qval,
                  sil_qdofs=bqs.element_dofs, sil_dx=bus.dx, mag_grad=mag_grad,
                  mag_dofs=mag_dofs, mag_dx=mag_dx, doflocs=loc, nodal_dofs=bu.nodal_dofs,
                  fixed_u=fixed_u, tracked=tracked, q_used=q_used, b_out=b_out, a_out=a_out,
                  b_lum=b_lum, a_lum=a_lum, m_vec=m_vec, contacts=contacts, pairs=pairs,
                  smooth=smooth, sil_elems=sil, mag_elems=mag, self_chain=self_chain)


# --------------------------------------------------------------------------- assembly


def _kinematics(grad_u: np.ndarray):
    f = grad_u.copy()
    f[0, 0] += 1.0
    f[1, 1] += 1.0
    jac = f[0, 0] * f[1, 1] - f[0, 1] * f[1, 0]
    # G = F^-T
    g = np.empty_like(f)
    g[0, 0] = f[1, 1] / jac
    g[1, 1] = f[0, 0] / jac
    g[0, 1] = -f[1, 0] / jac
    g[1, 0] = -f[0, 1] / jac
    i1 = np.einsum("iJeq,iJeq->eq", f, f) + 1.0
    return f, jac, g, i1


def _coo(dofs_r: np.ndarray, dofs_c: np.ndarray, vals: np.ndarray):
    nr, nc = dofs_r.shape[0], dofs_c.shape[0]
    ne = dofs_r.shape[1]
    rows = np.broadcast_to(dofs_r[:, None, :], (nr, nc, ne)).ravel()
    cols = np.broadcast_to(dofs_c[None, :, :], (nr, nc, ne)).ravel()
    return rows, cols, vals.ravel()


def _internal(m: _Model, u: np.ndarray, q: np.ndarray):
    """Internal force, pressure-field residual and their tangent (global, sparse)."""
    from scipy.sparse import coo_matrix

    n = m.n_u + m.n_q
    rows, cols, vals = [], [], []
    r = np.zeros(n)
    # silicone, mixed u-q
    gr, dofs, dx = m.sil_grad, m.sil_dofs, m.sil_dx
    grad_u = np.einsum("aiJeq,ae->iJeq", gr, u[dofs])
    qv = np.einsum("aeq,ae->eq", m.sil_qval, q[m.sil_qdofs])
    f, jac, g, i1 = _kinematics(grad_u)
    jm = jac ** (-2.0 / 3.0)
    p_stress = jm * (f - i1 / 3.0 * g) + qv * jac * g
    np.add.at(r, dofs, np.einsum("aiJeq,iJeq,eq->ae", gr, p_stress, dx))
    qd = m.sil_qdofs + m.n_u
    np.add.at(r, qd, np.einsum("aeq,eq,eq->ae", m.sil_qval, jac - 1.0 - qv / m.kappa, dx))
    eye = np.eye(2)
    a4 = (jm * (np.einsum("ik,JL->iJkL", eye, eye)[..., None, None]
                - 2.0 / 3.0 * (np.einsum("iJeq,kLeq->iJkLeq", f, g) + np.einsum("iJeq,kLeq->iJkLeq", g, f))
                + 2.0 / 9.0 * i1 * np.einsum("iJeq,kLeq->iJkLeq", g, g)
                + i1 / 3.0 * np.einsum("iLeq,kJeq->iJkLeq", g, g))
          + qv * jac * (np.einsum("iJeq,kLeq->iJkLeq", g, g) - np.einsum("iLeq,kJeq->iJkLeq", g, g)))
    ag = np.einsum("iJkLeq,bkLeq,eq->biJeq", a4, gr, dx)
    k_uu = np.einsum("aiJeq,biJeq->abe", gr, ag)
    for blk in (_coo(dofs, dofs, k_uu),):
        rows.append(blk[0]), cols.append(blk[1]), vals.append(blk[2])
    k_uq = np.einsum("aiJeq,iJeq,beq,eq->abe", gr, jac * g, m.sil_qval, dx)
    for blk in (_coo(dofs, qd, k_uq), _coo(qd, dofs, np.transpose(k_uq, (1, 0, 2)))):
        rows.append(blk[0]), cols.append(blk[1]), vals.append(blk[2])
    k_qq = -np.einsum("aeq,beq,eq->abe", m.sil_qval, m.sil_qval, dx) / m.kappa
    blk = _coo(qd, qd, k_qq)
    rows.append(blk[0]), cols.append(blk[1]), vals.append(blk[2])
    # magnet, compressible neo-Hookean
    if m.mag_grad is not None:
        gr, dofs, dx = m.mag_grad, m.mag_dofs, m.mag_dx
        mu_m = MAGNET_STIFFNESS_RATIO
        lam = 2.0 * mu_m * MAGNET_POISSON / (1.0 - 2.0 * MAGNET_POISSON)
        f, jac, g, _ = _kinematics(np.einsum("aiJeq,ae->iJeq", gr, u[dofs]))
        lj = np.log(jac)
        p_stress = mu_m * (f - g) + lam * lj * g
        np.add.at(r, dofs, np.einsum("aiJeq,iJeq,eq->ae", gr, p_stress, dx))
        a4 = (mu_m * np.einsum("ik,JL->iJkL", eye, eye)[..., None, None]
              + (mu_m - lam * lj) * np.einsum("iLeq,kJeq->iJkLeq", g, g)
              + lam * np.einsum("iJeq,kLeq->iJkLeq", g, g))
        ag = np.einsum("iJkLeq,bkLeq,eq->biJeq", a4, gr, dx)
        blk = _coo(dofs, dofs, np.einsum("aiJeq,biJeq->abe", gr, ag))
        rows.append(blk[0]), cols.append(blk[1]), vals.append(blk[2])
    k = coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                   shape=(n, n)).tocsr()
    return r, k


def _ramp(pen: np.ndarray, w: float) -> tuple[np.ndarray, np.ndarray]:
    """Smoothed penetration and its derivative: 0 for pen <= 0, pen^2 / (2 w) up to w, then pen - w / 2.

    C1 (the contact stiffness grows linearly from 0 to the penalty over the
    width w) and exactly 0 out of contact: a softplus would push with
    PENALTY w ln 2 already at zero gap, which with this stiff penalty (1e3 mu)
    is larger than the pressure loads for any useful w.
    """
    x = np.maximum(pen, 0.0)
    lin = x >= w
    return np.where(lin, x - 0.5 * w, x * x / (2.0 * w)), np.where(lin, 1.0, x / w)


def _contact(m: _Model, u: np.ndarray):
    """Penalty residual and diagonal/pair tangent of the contacts; and which are active.

    The penalty force is PENALTY * _ramp(penetration, w), w the contact's
    smoothing width (`_Model.smooth`): the switch-on spread over a small
    fraction of its clearance, so Newton meets a continuous contact stiffness
    instead of an active-set jump (active = penetrating).
    """
    from scipy.sparse import coo_matrix

    r = np.zeros(m.n_u)
    rows, cols, vals = [], [], []
    active = {}
    for name, (dofs, axis, sign, bound) in m.contacts.items():
        pen = sign * (m.doflocs[axis, dofs] + u[dofs]) - bound
        active[name] = bool((pen > 0).any())
        near = pen > 0
        force, stiff = _ramp(pen[near], m.smooth[name])
        r[dofs[near]] += PENALTY * force * sign
        rows.append(dofs[near]), cols.append(dofs[near]), vals.append(PENALTY * stiff)
    if m.pairs:
        si, mi, gap0, weight = m.pairs
        gap = gap0 + u[si] - u[mi]
        name = "magnet against pocket wall"
        active[name] = bool((gap < 0).any())
        near = gap < 0
        force, stiff = _ramp(-gap[near], m.smooth[name])
        s, t_, k_n = si[near], mi[near], PENALTY_PER_LENGTH * weight[near]
        np.add.at(r, s, -k_n * force)
        np.add.at(r, t_, k_n * force)
        kk = k_n * stiff
        rows += [s, s, t_, t_]
        cols += [s, t_, s, t_]
        vals += [kk, -kk, -kk, kk]
    if m.self_chain is not None:
        from .fe_self_contact import NAME, chain_positions, self_contact

        x = chain_positions(m.self_chain, m.doflocs, u)
        r_d, r_v, k_r, k_c, k_v, active[NAME] = self_contact(m.self_chain, x, m.smooth[NAME], PENALTY)
        np.add.at(r, r_d, r_v)
        rows.append(k_r), cols.append(k_c), vals.append(k_v)
    k = coo_matrix((np.concatenate(vals) if vals else np.zeros(0),
                    (np.concatenate(rows).astype(int) if rows else np.zeros(0, int),
                     np.concatenate(cols).astype(int) if cols else np.zeros(0, int))),
                   shape=(m.n_u, m.n_u)).tocsr()
    return r, k, active


# --------------------------------------------------------------------------- solver


@dataclass
class _State:
    z: float                 # tracked height, units of t
    u: np.ndarray
    q: np.ndarray
    p: float                 # chamber pressure, units of mu
    active: dict


class _Solver:
    """Newton on the bordered system: u (less the tracked dof), q, and the chamber pressure p."""

    def __init__(self, m: _Model, lumen_p: float, follower: bool):
        self.m = m
        self.lumen_p = lumen_p
        self.follower = follower
        fixed = np.zeros(m.n_u, dtype=bool)
        fixed[m.fixed_u] = True
        eq_u = np.nonzero(~fixed)[0]
        free = fixed.copy()
        free[m.tracked] = True
        free_u = np.nonzero(~free)[0]
        q = m.q_used + m.n_u
        self.rows = np.concatenate([eq_u, q])
        self.cols = np.concatenate([free_u, q])
        self.free_u = free_u

    def _residual(self, s: _State, fm: float):
        m = self.m
        r_int, k = _internal(m, s.u, s.q)
        r_c, k_c, active = _contact(m, s.u)
        g = m.b_out + (m.a_out @ s.u if self.follower else 0.0)
        g_l = m.b_lum + (m.a_lum @ s.u if self.follower else 0.0)
        r = r_int.copy()
        r[:m.n_u] += r_c - s.p * g - self.lumen_p * g_l - fm * m.m_vec
        kuu = k_c
        if self.follower:
            kuu = kuu - s.p * m.a_out - self.lumen_p * m.a_lum
        k = k + _pad(kuu, k.shape)
        return r, k, g, active

    def _bordered(self, k, g):
        """The displacement-control matrix: the free u, q and p columns of the equations' rows."""
        from scipy.sparse import csc_matrix, hstack

        return hstack([k[self.rows][:, self.cols], csc_matrix(_col(-g, self.rows, self.m.n_u))]).tocsc()

    def _dr_dz(self, k, z: float, force_nd) -> np.ndarray:
        """d(residual rows)/dz: the tracked dof's column and the magnet force's change with z."""
        e = 1e-6
        dfdz = (force_nd(z + e) - force_nd(z - e)) / (2 * e)
        col = k[self.rows][:, [self.m.tracked]].toarray().ravel()
        return col - dfdz * _col(self.m.m_vec, self.rows, self.m.n_u).ravel()

    def pack(self, s: _State) -> np.ndarray:
        """The state as the arc-length unknowns (free u, used q, p, z)."""
        return np.concatenate([s.u[self.free_u], s.q[self.m.q_used], [s.p, s.z]])

    def unpack(self, y: np.ndarray, like: _State) -> _State:
        m, nf = self.m, len(self.free_u)
        u, q = like.u.copy(), like.q.copy()
        u[self.free_u] = y[:nf]
        q[m.q_used] = y[nf:-2]
        u[m.tracked] = y[-1] - m.dims.z0
        return _State(float(y[-1]), u, q, float(y[-2]), {})

    def tangent(self, s: _State, force_nd) -> np.ndarray | None:
        """The path's unit tangent d(pack)/ds at a converged state, oriented dz/ds >= 0.

        From the displacement-control system: K_b d(u, q, p)/dz = -dr/dz. Its
        z-component 1 / |d(u, q, p, z)/dz| goes to 0 at a limit point in z.
        """
        from scipy.sparse.linalg import splu

        with np.errstate(all="ignore"):
            _, k, g, _ = self._residual(s, force_nd(s.z))
            try:
                d = splu(self._bordered(k, g)).solve(-self._dr_dz(k, s.z, force_nd))
            except RuntimeError:
                return None
        if not np.all(np.isfinite(d)):
            return None
        t = np.concatenate([d, [1.0]])
        return t / np.linalg.norm(t)

    def arc_newton(self, s: _State, tan: np.ndarray, ds: float, force_nd,
                   weight: np.ndarray | None = None) -> _State | None:
        """Pseudo-arc-length step: the equilibrium at tan . W (y - y(s)) = ds; None if Newton fails.

        weight: the diagonal W of the arc-length metric (None: all ones).
        """
        from scipy.sparse import csr_matrix, hstack, vstack
        from scipy.sparse.linalg import splu

        m, nf = self.m, len(self.free_u)
        y0 = self.pack(s)
        y = y0 + ds * tan
        wt = tan if weight is None else tan * weight
        with np.errstate(all="ignore"):
            for _ in range(_NEWTON_MAX):
                cur = self.unpack(y, s)
                r, k, g, _ = self._residual(cur, force_nd(cur.z))
                if not np.all(np.isfinite(r)):
                    return None
                mat = vstack([hstack([self._bordered(k, g), csr_matrix(self._dr_dz(k, cur.z, force_nd)[:, None])]),
                              csr_matrix(wt[None, :])]).tocsc()
                try:
                    dy = splu(mat).solve(-np.concatenate([r[self.rows], [wt @ (y - y0) - ds]]))
                except RuntimeError:
                    return None
                if not np.all(np.isfinite(dy)):
                    return None
                y = y + dy
                if np.max(np.abs(dy[:nf])) > 1.0:
                    return None
                if (np.max(np.abs(dy[:nf]), initial=0.0) < _TOL_U and abs(dy[-1]) < _TOL_U
                        and abs(dy[-2]) < 1e-9 * max(abs(y[-2]), 1e-6)):
                    cur = self.unpack(y, s)
                    cur.active = _contact(m, cur.u)[2]
                    return cur
        return None

    def path_tangent(self, s: _State, prev: np.ndarray, force_nd, weight: np.ndarray) -> np.ndarray | None:
        """The path's unit tangent (W-norm) at a converged state, continuing the direction prev.

        From the arc-length system bordered by the row W prev (regular at a limit point in z
        or in p, where `tangent`'s displacement-control matrix is singular).
        """
        from scipy.sparse import csr_matrix, hstack, vstack
        from scipy.sparse.linalg import splu

        with np.errstate(all="ignore"):
            _, k, g, _ = self._residual(s, force_nd(s.z))
            mat = vstack([hstack([self._bordered(k, g), csr_matrix(self._dr_dz(k, s.z, force_nd)[:, None])]),
                          csr_matrix((prev * weight)[None, :])]).tocsc()
            rhs = np.zeros(mat.shape[0])
            rhs[-1] = 1.0
            try:
                t = splu(mat).solve(rhs)
            except RuntimeError:
                return None
        if not np.all(np.isfinite(t)):
            return None
        return t / math.sqrt(float(t @ (weight * t)))

    def newton(self, s: _State, fm: float) -> _State | None:
        """Solve at s.z from the guess s (u[tracked] is set here); None if it fails."""
        from scipy.sparse.linalg import splu

        m = self.m
        u = s.u.copy()
        q = s.q.copy()
        p = s.p
        u[m.tracked] = s.z - m.dims.z0
        cur = _State(s.z, u, q, p, {})
        with np.errstate(all="ignore"):
            for _ in range(_NEWTON_MAX):
                r, k, g, active = self._residual(cur, fm)
                if not np.all(np.isfinite(r)):
                    return None
                mat = self._bordered(k, g)
                try:
                    sol = splu(mat).solve(-r[self.rows])
                except RuntimeError:
                    return None
                if not np.all(np.isfinite(sol)):
                    return None
                nf = len(self.free_u)
                du = sol[:nf]
                dq = sol[nf:-1]
                dp = sol[-1]
                cur.u[self.free_u] += du
                cur.q[m.q_used] += dq
                cur.p += dp
                if np.max(np.abs(du)) > 1.0:       # a step of a whole wall thickness: diverging
                    return None
                if np.max(np.abs(du), initial=0.0) < _TOL_U and abs(dp) < 1e-9 * max(abs(cur.p), 1e-6):
                    _, _, act = _contact(m, cur.u)
                    cur.active = act
                    return cur
        return None


def _pad(a, shape):
    """Sparse n_u x n_u block a placed top-left in a matrix of the given shape."""
    from scipy.sparse import coo_matrix

    a = a.tocoo()
    return coo_matrix((a.data, (a.row, a.col)), shape=shape).tocsr()


def _col(g_u: np.ndarray, rows: np.ndarray, n_u: int) -> np.ndarray:
    """The column d r / d p (= -g on the u rows, 0 on the q rows)."""
    out = np.zeros(len(rows))
    is_u = rows < n_u
    out[is_u] = g_u[rows[is_u]]
    return out.reshape(-1, 1)


class PathEnd(enum.Enum):
    """How a branch of the continuation (from z0 outward or inward) ended."""

    COMPLETE = "complete"            #: reached its last requested height
    FOLD = "fold"                    #: a limit point in z: the arc-length path turns back there
    NEWTON_FAILURE = "newton failure"  #: no convergence, and no evidence of a fold


@dataclass(frozen=True)
class BranchEnd:
    """The end of one branch: its label, the last converged height (m) and the evidence."""

    branch: str        #: "outward" (toward z_out) or "inward" (toward z_in)
    kind: PathEnd
    z: float           #: the last converged height on the branch (m): at a FOLD, the turning point
    evidence: str
    p: float = math.nan  #: the chamber pressure there (Pa)


def _probe_end(sol: _Solver, hist: list, force_nd, direction: float, z_limit: float, z0: float):
    """Pseudo-arc-length continuation past a displacement-control stall at hist[-1].

    Returns (kind, state, text): (None, s, text) when the path goes on past the
    stall in z -- directly (a Newton failure of displacement control, not of the
    path) or after a SNAP-BACK (it turns back in z, then regains the stall's
    height within _SNAP_STEPS steps: an S in z, whose heights take their first
    arrival, so p steps there) -- and the caller resumes from s; (FOLD, s_max,
    text) when the path turns back in z (the tangent's z-component changes
    sign: a limit point in z, where the displacement-control matrix is
    singular) and does not regain that height: it recedes by more than _SNAP_DEPTH,
    runs back past z0, or has not regained it within _SNAP_STEPS steps;
    (NEWTON_FAILURE, s_max, text) when the arc-length steps fail too.

    Why the snap-back is followed: too_strong's inward path at 4 elements
    through t turns back at 2.132 mm by 0.16 mm and comes forward again at
    0.7 kPa less (the side wall swinging out), at 6 elements at 1.865 mm, at 2
    elements not at all; ending the curve at the turn made the opening pressure
    depend on the mesh by 16 %.
    """
    s = hist[-1]
    tan = sol.tangent(s, force_nd)
    if tan is None:
        return PathEnd.NEWTON_FAILURE, s, "the tangent system is singular at the last converged state"
    tan = tan * direction            # oriented along the branch (dz/ds > 0 outward, < 0 inward)
    z_stall, best = s.z, s
    seq = ([hist[-2]] if len(hist) > 1 else []) + [s]     # the path's states in order, for the turn
    turn = None
    # first arc step: the distance between the last two converged states, at least 1e-3 t
    ds = max(float(np.linalg.norm(sol.pack(s) - sol.pack(hist[-2]))) if len(hist) > 1 else 0.0, 1e-3)
    k = 0
    w = None         # past the turn: the arc-length metric of `_arc_path` (RMS of the dofs), whose
    #                  steps make headway in z (the plain norm's steps of 0.25 over ~2,000 dofs move
    #                  the wall ~0.006 t: following a fold back 0.5 t took ~120 of them)
    while k < (_ARC_STEPS if turn is None else turn[2] + _SNAP_STEPS):
        k += 1
        for _h in range(_ARC_HALVINGS):
            new = sol.arc_newton(s, tan, ds, force_nd, w)
            if new is not None:
                break
            ds /= 2
        else:
            return (PathEnd.NEWTON_FAILURE, best,
                    f"arc-length continuation fails too (down to steps of {ds:.1e} t; dz/ds = "
                    f"{direction * tan[-1]:+.2g} at its last state)")
        if w is None:
            t_new = sol.tangent(new, force_nd)
            if t_new is not None and t_new @ tan < 0:
                t_new = -t_new           # keep the orientation along the path
        else:
            t_new = sol.path_tangent(new, tan, force_nd, w)
        if t_new is None:
            return PathEnd.NEWTON_FAILURE, best, "the tangent system is singular past the stall"
        seq.append(new)
        if turn is None and direction * t_new[-1] < 0:
            turn = (direction * tan[-1], direction * t_new[-1], k, best.p)
            far = best
            w = _arc_weight(sol)
            t_new = t_new / math.sqrt(float(t_new @ (w * t_new)))
            ds = _ARC_FIRST / 2      # doubled below
        if turn is not None:
            if direction * (new.z - far.z) < 0:
                far = new
        if direction * (new.z - best.z) > 0:
            best = new
        if direction * (new.z - z_stall) > _RESUME_MARGIN or direction * (new.z - z_limit) >= 0:
            if turn is None or direction * (z_stall - far.z) <= _FOLD_DEPTH:
                return None, new, f"displacement control stalled at z = {z_stall:.5g} t; arc-length passed it"
            return None, new, (f"the path snaps back in z at z = {z_stall:.5g} t (p = {turn[3]:.4g} mu): "
                               f"it turns back to z = {far.z:.5g} t (p = {far.p:.4g} mu) and passes "
                               f"z = {z_stall:.5g} t again at p = {new.p:.4g} mu; the heights beyond take "
                               f"their first arrival, so p steps there")
        if turn is not None and (direction * (new.z - z0) < 0
                                 or direction * (z_stall - far.z) > _SNAP_DEPTH):
            best = _turning_point(seq, best, direction)
            return (PathEnd.FOLD, best,
                    f"the arc-length path turns back in z (dz/ds {turn[0]:+.2g} -> {turn[1]:+.2g} at arc "
                    f"step {turn[2]}) and recedes by {direction * (best.z - far.z):.3g} t "
                    + ("past the rest height" if direction * (new.z - z0) < 0 else
                       f"(more than {_SNAP_DEPTH} t)")
                    + f" by step {k}; p = {best.p:.4g} mu at the turning point")
        s, tan = new, t_new
        ds = min(2.0 * ds, _MAX_STEP if w is None else
                 _ARC_MAX_CONTACT if any(new.active.values()) else _ARC_MAX)
    if turn is None:
        return (PathEnd.NEWTON_FAILURE, best,
                f"arc-length continuation neither passes the stall nor turns back in {_ARC_STEPS} steps")
    best = _turning_point(seq, best, direction)
    return (PathEnd.FOLD, best,
            f"the arc-length path turns back in z (dz/ds {turn[0]:+.2g} -> {turn[1]:+.2g} at arc step "
            f"{turn[2]}) and does not regain that height in {_SNAP_STEPS} steps (receding by "
            f"{direction * (best.z - far.z):.3g} t at most); p = {best.p:.4g} mu at the turning point")


def _turning_point(seq: list, best: "_State", direction: float) -> "_State":
    """The fold's turning point from the path's states around its farthest one, `best`.

    Near a limit point z is quadratic in p (z(s) has its extremum there, p(s) is
    linear), so the vertex of the parabola z(p) through best and its two
    neighbours on the path is the turning point to third order in the step;
    the farthest state alone is off by up to one arc step in p (too_strong's
    outward fold: 3.6 % of p between two runs whose steps fell differently).
    Falls back to best where the three points do not bracket a vertex.
    """
    k = next(i for i, st in enumerate(seq) if st is best)
    if k == 0 or k + 1 >= len(seq):
        return best
    (p0, z0), (p1, z1), (p2, z2) = ((st.p, st.z) for st in seq[k - 1:k + 2])
    if p0 == p1 or p1 == p2 or p0 == p2:
        return best
    # Newton form z = z0 + d1 (p - p0) + a (p - p0) (p - p1)
    d1 = (z1 - z0) / (p1 - p0)
    a = ((z2 - z1) / (p2 - p1) - d1) / (p2 - p0)
    if not (direction * a < 0 and math.isfinite(a)):
        return best
    p_top = 0.5 * (p0 + p1) - d1 / (2.0 * a)
    if not (min(p0, p2) <= p_top <= max(p0, p2)):
        return best
    z_top = z0 + d1 * (p_top - p0) + a * (p_top - p0) * (p_top - p1)
    return _State(float(z_top), best.u, best.q, float(p_top), best.active)


def _arc_weight(sol: _Solver) -> np.ndarray:
    """The arc-length metric: RMS of the free displacements and of q, plus p and z (units t, mu)."""
    nf, nq = len(sol.free_u), len(sol.m.q_used)
    return np.concatenate([np.full(nf, 1.0 / nf), np.full(nq, 1.0 / max(nq, 1)), [1.0, 1.0]])


def _arc_path(sol: _Solver, start: _State, force_nd, direction: float, z_end: float, z_back: float):
    """The whole equilibrium path from start by pseudo-arc-length continuation, toward z_end.

    Returns (path states in order, end kind, text). The step (W-norm, `_arc_weight`)
    starts at _ARC_FIRST, doubles after each success up to _ARC_MAX and is halved
    when Newton fails. Ends: COMPLETE once z passes z_end; FOLD when the path turns
    back in z and runs back past z_back (just past z0) or has not
    regained its farthest height within _ARC_PATH_STEPS steps; NEWTON_FAILURE
    when a step fails at every halving.
    """
    w = _arc_weight(sol)
    tan = sol.tangent(start, force_nd)
    if tan is None:
        return [start], PathEnd.NEWTON_FAILURE, "the tangent system is singular at the rest state"
    tan = direction * tan / math.sqrt(float(tan @ (w * tan)))
    path, s, ds = [start], start, _ARC_FIRST
    for _ in range(_ARC_PATH_STEPS):
        for _h in range(_MAX_HALVINGS):
            new = sol.arc_newton(s, tan, ds, force_nd, w)
            if new is not None:
                break
            ds /= 2
        else:
            return path, PathEnd.NEWTON_FAILURE, (f"arc-length continuation fails at z = {s.z:.5g} t "
                                                  f"(steps down to {ds:.1e} t)")
        t_new = sol.path_tangent(new, tan, force_nd, w)
        if t_new is None:
            return path, PathEnd.NEWTON_FAILURE, f"the tangent system is singular at z = {new.z:.5g} t"
        path.append(new)
        if direction * (new.z - z_end) >= -1e-9:
            return path, PathEnd.COMPLETE, ""
        if direction * (new.z - z_back) <= 0:
            return path, PathEnd.FOLD, "it runs back past the rest height z0"
        s, tan = new, t_new
        # in contact the path is stiff and its contact sets many: smaller steps keep it on one path
        ds = min(2.0 * ds, _ARC_MAX_CONTACT if any(new.active.values()) else _ARC_MAX)
    return path, PathEnd.FOLD, f"it has not regained its farthest height in {_ARC_PATH_STEPS} steps"


def _first_arrivals(path: list, direction: float):
    """(index of the first state at each new farthest height, snap-backs) of a path from z0.

    A snap-back is (i_turn, i_back, i_far): the path turns back in z after state
    i_turn, reaches its farthest retreat at i_far and passes z[i_turn] again
    between states i_back - 1 and i_back (i_back None: it never does).
    """
    zs = direction * np.array([st.z for st in path])
    snaps, i = [], 1
    while i < len(zs):
        if zs[i] < zs[i - 1]:
            turn = i - 1
            j = i
            while j < len(zs) and zs[j] <= zs[turn]:
                j += 1
            far = turn + int(np.argmin(zs[turn:j]))
            snaps.append((turn, j if j < len(zs) else None, far))
            i = j + 1
        else:
            i += 1
    return snaps


def _formats(units: tuple[float, float] | None):
    """Formatters of a height and a pressure: mm and kPa from units (t in m, mu in Pa), else in t, mu."""
    if units is None:
        return (lambda z: f"{z:.5g} t"), (lambda p: f"{p:.4g} mu")
    t, mu = units
    return (lambda z: f"{z * t * 1e3:.4f} mm"), (lambda p: f"{p * mu / 1e3:.4g} kPa")


def _arc_trace(sol: _Solver, start: _State, branch: np.ndarray, force_nd, direction: float,
               z_back: float, units: tuple[float, float] | None = None):
    """Converged states at the branch's targets on the path a quasi-static pressure sweep follows.

    The path is traced whole by `_arc_path`; each target height takes the path's
    FIRST ARRIVAL there (counted from z0), refined by displacement control from
    the interpolated state (interpolated if that Newton fails). Where the path
    snaps back in z (turns back, then regains its farthest height), p at the
    heights jumps there from the turn's pressure to the pressure at which the
    path regains that height, and the excursion itself is left out of p(z); each
    snap-back is described in the returned text. Returns (states by target,
    end kind, (last reached z, p there), text, path).
    """
    path, kind, why = _arc_path(sol, start, force_nd, direction, float(branch[-1]), z_back)
    zs = direction * np.array([st.z for st in path])
    far = np.maximum.accumulate(zs)
    out: dict[float, _State] = {}
    for zt in branch:
        k = int(np.searchsorted(far, direction * zt - 1e-12))
        if k >= len(path):
            break
        a, b = path[max(k - 1, 0)], path[k]
        frac = 0.0 if k == 0 or b.z == a.z else float(np.clip((zt - a.z) / (b.z - a.z), 0.0, 1.0))
        guess = _State(float(zt), a.u + frac * (b.u - a.u), a.q + frac * (b.q - a.q),
                       a.p + frac * (b.p - a.p), {})
        st = sol.newton(guess, force_nd(float(zt)))
        w = _arc_weight(sol)
        span = math.sqrt(float(np.sum(w * (sol.pack(b) - sol.pack(a)) ** 2)))
        if st is None or math.sqrt(float(np.sum(w * (sol.pack(st) - sol.pack(guess)) ** 2))) > span + 1e-9:
            # Newton failed or left the bracket (another equilibrium at this height): the
            # interpolated state stands (the secant between two converged path states)
            guess.active = dict(b.active)
            st = guess
        out[float(zt)] = st
    zf, pf = _formats(units)
    texts = []
    for turn, back, i_far in _first_arrivals(path, direction):
        a, f = path[turn], path[i_far]
        if back is None:
            continue
        c = path[back]
        p_max = max(st.p for st in path[turn:back + 1])
        texts.append(f"the path snaps back in z at z = {zf(a.z)} (p = {pf(a.p)}): it turns back to "
                     f"z = {zf(f.z)} (p = {pf(f.p)}) and regains z = {zf(a.z)} at p = {pf(c.p)} "
                     f"(p up to {pf(p_max)} on the way); p at the heights takes the first arrival, so it "
                     f"steps from {pf(a.p)} to {pf(c.p)} at z = {zf(a.z)} and the excursion is not in p(z)")
    if kind is PathEnd.FOLD:
        i_top = int(np.argmax(zs))
        top, last = path[i_top], path[-1]
        side = next((st for st in path if st.active.get(_SIDEWAYS)), None)
        texts.append(f"under a rising pressure the path turns back in z at z = {zf(top.z)} "
                     f"(p = {pf(top.p)}) and {why} (last state z = {zf(last.z)}, p = {pf(last.p)}; p at most "
                     f"{pf(max(st.p for st in path))} on the way): the heights beyond {zf(top.z)} are not "
                     f"reached on the path from rest" + ("" if side is None else
                                                         f"; the lumen closes SIDEWAYS (its side walls meet "
                                                         f"on y = 0) at p = {pf(side.p)}, z = {zf(side.z)}"))
        z_last, p_last = top.z, top.p
    else:
        if kind is PathEnd.NEWTON_FAILURE:
            texts.append(why)
        z_last, p_last = path[-1].z, path[-1].p
    return out, kind, (z_last, p_last), "; ".join(texts), path


def _trace(m: _Model, targets: np.ndarray, force_nd, lumen_p: float, follower: bool,
           units: tuple[float, float] | None = None):
    """Converged states at the targets (units of t), by continuation from z0; force_nd(z) -> f/2.

    Returns (states, first contact heights, {branch: (PathEnd, z_last (t), p there (mu), evidence)}).
    """
    sol = _Solver(m, lumen_p, follower)
    z0 = m.dims.z0
    s0 = _State(z0, np.zeros(m.n_u), np.zeros(m.n_q), 0.0, {})
    start = None
    for frac in (1.0, 0.5, 0.25, 0.125):
        # at z0, ramp the magnet force if the full force is too much for one Newton solve
        guess, ok = s0, True
        for k in range(1, int(round(1 / frac)) + 1):
            guess = sol.newton(guess, force_nd(z0) * k * frac)
            if guess is None:
                ok = False
                break
        if ok:
            start = guess
            break
    if start is None:
        raise _NoRestEquilibrium("FE section: no equilibrium at the printed height z0")
    out: dict[float, _State] = {}
    first: dict[str, float] = {}
    ends: dict[str, tuple] = {}
    for name, branch in (("outward", np.sort(targets[targets > z0])),
                         ("inward", np.sort(targets[targets < z0])[::-1])):
        if branch.size == 0:
            continue
        direction = 1.0 if name == "outward" else -1.0
        if m.dims.circular:
            # a path running back past z0 has turned away from this branch's heights (its states
            # there, at the other sign of p, are not the other branch's): stop it there
            z_back = z0 - direction * _FOLD_DEPTH
            got, kind, last, text, path = _arc_trace(sol, start, branch, force_nd, direction, z_back,
                                                       units)
            out.update(got)
            for st in path:
                for nm, on in st.active.items():
                    if on and nm not in first:
                        first[nm] = st.z
            ends[name] = (kind, *last, text)
            continue
        hist = [start]
        # start small and double after each success: the first steps set the branch (a ring's
        # flattening, not its axisymmetric compression) that the predictor then follows
        cap = _FIRST_STEP
        end = None
        passed = []
        snaps = []     # the snap-backs' descriptions (_probe_end)
        for zt in branch:
            if end is not None:
                break   # the path ended before this height: it stays unreached
            while abs(hist[-1].z - zt) > 1e-12:
                step = float(np.clip(zt - hist[-1].z, -cap, cap))
                cap = min(2.0 * cap, _MAX_STEP)
                for _ in range(_MAX_HALVINGS):
                    zn = hist[-1].z + step
                    if abs(zt - zn) < 1e-9 * max(1.0, abs(zt)):
                        zn = float(zt)
                    guess = _predict(hist, zn)
                    new = sol.newton(guess, force_nd(zn))
                    if new is not None:
                        break
                    step /= 2
                else:
                    kind, new, text = (_probe_end(sol, hist, force_nd, direction, float(branch[-1]), z0)
                                       if len(passed) < _MAX_PROBES else
                                       (PathEnd.NEWTON_FAILURE, hist[-1], "too many stalls on this branch"))
                    if kind is not None:
                        if passed:
                            text += ("; earlier stalls of displacement control at z = "
                                     + ", ".join(f"{x:.5g}" for x in passed) + " t were passed by arc-length")
                        end = (kind, new.z, new.p, text + "".join(f"; {t}" for t in snaps))
                        break
                    passed.append(hist[-1].z)
                    cap = abs(step)
                    if "snaps back" in text:
                        snaps.append(text)
                        hist = []     # no secant predictor across the two sides of the S
                for nm, on in new.active.items():
                    if on and nm not in first:
                        first[nm] = new.z
                hist = (hist + [new])[-2:]
            if end is None:
                out[float(zt)] = hist[-1]
        if end is None:
            end = (PathEnd.COMPLETE, hist[-1].z, hist[-1].p, "; ".join(snaps + ([] if not passed else [
                   "displacement control stalled at z = " + ", ".join(f"{x:.5g}" for x in passed)
                   + " t; arc-length continuation passed each stall (Newton failures or snap-backs, "
                   "not folds)"])))
        ends[name] = end
    for zt in targets[targets == z0]:
        out[float(zt)] = start
    for name, on in start.active.items():
        if on and name not in first:
            first[name] = z0
    return out, first, ends


class _NoRestEquilibrium(InternalError):
    """The magnet force cannot be held at the printed height: no curve at all."""


def _predict(hist: list, zn: float) -> _State:
    """Linear extrapolation of the last two states to zn (the last state alone at the start)."""
    s1 = hist[-1]
    if len(hist) < 2 or hist[-2].z == s1.z:
        return _State(zn, s1.u.copy(), s1.q.copy(), s1.p, {})
    s0 = hist[-2]
    w = (zn - s1.z) / (s1.z - s0.z)
    return _State(zn, s1.u + w * (s1.u - s0.u), s1.q + w * (s1.q - s0.q), s1.p + w * (s1.p - s0.p), {})


# --------------------------------------------------------------------------- public API


def _check(geom: SectionGeometry, z: np.ndarray, f: np.ndarray | None, lumen_pressure: float):
    if geom.cross_section is CrossSection.CIRCULAR:
        if geom.support is Support.CLAMPED:
            raise BadInput("section.support", geom.support.value,
                           "the clamped strip is defined for the rectangular lumen only")
        m, land = geom.magnet, geom.land_half_width
        if m is not None and land is None:   # the default of `_dims`
            land = m.half_width + m.clearance + 0.5 * geom.thickness
        if m is not None and not (m.half_width + m.clearance < land < geom.half_opening):
            raise BadInput("magnets.inner.size_mm", 2 * m.half_width * 1e3,
                           "the FE model of a circular tube needs the magnet land "
                           f"({2 * land * 1e3:.3g} mm wide) narrower than the lumen "
                           f"({2 * geom.half_opening * 1e3:.3g} mm) and wider than the pocket")
    z = np.asarray(z, dtype=float)
    if z.ndim != 1 or z.size == 0 or not np.all(np.isfinite(z)):
        raise BadInput("z", z, "must be a non-empty 1-D array of finite heights (m)")
    span = 1e-9 * geom.thickness
    if np.any(z < geom.z_in - span) or np.any(z > geom.z_out + span):
        raise BadInput("z", z, f"heights must lie within [z_in, z_out] = [{geom.z_in:g}, {geom.z_out:g}] m")
    if f is not None:
        f = np.asarray(f, dtype=float)
        if f.shape != z.shape or not np.all(np.isfinite(f)):
            raise BadInput("magnet_force_per_length", f, "must be finite, one value per height")
    if not math.isfinite(lumen_pressure):
        raise BadInput("lumen_pressure", lumen_pressure, "must be finite (Pa)")
    return z, f


def _as_mesh(mesh: FEMesh | int) -> FEMesh:
    return mesh if isinstance(mesh, FEMesh) else FEMesh(through_thickness=int(mesh))


def _solve(geom: SectionGeometry, z: np.ndarray, f: np.ndarray | None, lumen_pressure: float,
           fem: FEMesh, follower: bool, smoothing: float = CONTACT_SMOOTHING):
    """Model, states at each z (units of t, mu), the first-contact heights and the branch ends."""
    t, mu = geom.thickness, geom.shear_modulus
    m = _build_model(geom, fem, smoothing)
    zn = z / t
    if f is None:
        force = lambda _z: 0.0  # noqa: E731
    else:
        order = np.argsort(zn)
        zs, fs = zn[order], f[order] / (2.0 * mu * t)      # the half model carries f / 2
        force = lambda zz: float(np.interp(zz, zs, fs))   # noqa: E731
    targets = np.unique(zn)
    states, first, ends = _trace(m, targets, force, lumen_pressure / mu, follower, (t, mu))
    return m, states, first, tuple(BranchEnd(k, kind, zl * t, ev, pl * mu)
                                   for k, (kind, zl, pl, ev) in ends.items())


def _gaps(m: _Model, s: _State) -> dict[str, float]:
    """Smallest remaining clearance of each contact (units of t; <= 0 when closed)."""
    out = {}
    for name, (dofs, axis, sign, bound) in m.contacts.items():
        out[name] = float(np.min(bound - sign * (m.doflocs[axis, dofs] + s.u[dofs])))
    if m.pairs:
        si, mi, gap0, _ = m.pairs
        out["magnet against pocket wall"] = float(np.min(gap0 + s.u[si] - s.u[mi]))
    return out


def _notes(geom: SectionGeometry, first: dict, m: _Model, fem: FEMesh, follower: bool,
           states: dict) -> tuple[str, ...]:
    t = geom.thickness
    notes = [f"plane-strain large-deformation neo-Hookean FE (Q2/Q1 mixed u-p), "
             f"{fem.through_thickness} elements through t, {m.n_u + len(m.q_used)} dofs; "
             f"{geom.support.value} support; symmetric quarter model (a sideways, asymmetric collapse "
             f"is excluded by the mirror planes)"]
    if not follower:
        notes.append("chamber pressure as a DEAD load (not normal to the deformed surface)")
    if geom.magnet is not None:
        notes.append("magnet: stiff inclusion (mu x 1e4) bonded to the pocket floor; the 3-D magnet is "
                     "smeared along the channel (force per length = force per magnet / pitch)")
    ends = {"lumen closing (mirror plane z = 0)": geom.z_in, "outer stop": geom.z_out}
    if not states:
        return tuple(notes + ["no equilibrium reached at any requested height"])
    lo, hi = states[min(states)], states[max(states)]
    for name in list(m.contacts) + (["magnet against pocket wall"] if m.pairs else []):
        if name in first:
            zc = first[name] * t
            end = ends.get(name)
            where = f"reached at z = {zc * 1e3:.3f} mm"
            if end is not None and abs(zc - end) <= 0.02 * t:
                notes.append(f"{name}: {where}, at the range end ({end * 1e3:.3f} mm)")
            else:
                notes.append(f"{name}: {where}, inside the range; enforced by a penalty (frictionless)")
        else:
            closest = min(_gaps(m, st)[name] for st in (lo, hi))
            if closest < 0.01:
                notes.append(f"{name}: touches (clearance {closest * t * 1e3:.3f} mm) only at the range end")
            else:
                notes.append(f"{name}: not reached within the computed heights")
    for label, st in (("lowest", lo), ("highest", hi)):
        gaps = ", ".join(f"{k} {v * t * 1e3:.3f} mm" for k, v in _gaps(m, st).items())
        notes.append(f"clearances at the {label} height z = {st.z * t * 1e3:.3f} mm: {gaps}")
    return tuple(notes)


def _pressures(states: dict, z: np.ndarray, geom: SectionGeometry) -> tuple[np.ndarray, np.ndarray]:
    """(p in Pa, reached) at z; p = 0 where the continuation did not reach that height."""
    zn = z / geom.thickness
    if not states:   # no equilibrium even at the first height: nothing reached
        return np.zeros_like(z, dtype=float), np.zeros(z.shape, bool)
    keys = np.array(sorted(states))
    near = keys[np.argmin(np.abs(keys[None, :] - zn[:, None]), axis=1)]
    reached = np.abs(near - zn) <= 1e-9 * np.maximum(1.0, np.abs(zn))
    p = np.array([states[float(k)].p for k in near]) * geom.shear_modulus
    return np.where(reached, p, 0.0), reached


@dataclass(frozen=True)
class FETrace:
    """The FE path at the requested heights: p (Pa, 0 where unreached), reached, notes, branch ends."""

    p: np.ndarray
    reached: np.ndarray
    notes: tuple[str, ...]
    ends: tuple[BranchEnd, ...]

    def end(self, branch: str) -> BranchEnd | None:
        return next((e for e in self.ends if e.branch == branch), None)


def fe_section_trace(geom: SectionGeometry, z: np.ndarray, magnet_force_per_length: np.ndarray | None = None,
                     lumen_pressure: float = 0.0, mesh: FEMesh | int = DEFAULT_MESH, *,
                     smoothing: float = CONTACT_SMOOTHING) -> FETrace:
    """The FE path at heights z (m), where the continuation may end before a height.

    reached is False at the heights beyond a branch's end (counted from z0
    outward or inward); p is 0 there. Each branch's end is labelled (PathEnd):
    FOLD only with evidence (the arc-length path turns back in z), NEWTON_FAILURE
    when neither displacement nor arc-length control converges past it.
    smoothing: the contacts' switch-on width, fraction of each clearance.
    """
    if not (math.isfinite(smoothing) and 0 < smoothing <= 0.2):
        raise BadInput("smoothing", smoothing, "must be within (0, 0.2]")
    z, f = _check(geom, z, magnet_force_per_length, lumen_pressure)
    fem = _as_mesh(mesh)
    try:
        m, states, first, ends = _solve(geom, z, f, lumen_pressure, fem, True, smoothing)
    except _NoRestEquilibrium:
        return FETrace(np.zeros_like(z), np.zeros(z.shape, bool),
                       ("no equilibrium with the magnet held at its printed height z0 under its magnet force",),
                       ())
    p, reached = _pressures(states, z, geom)
    return FETrace(p, reached, _notes(geom, first, m, fem, True, states) + _end_notes(ends, geom), ends)


def fe_section_reach(geom: SectionGeometry, z: np.ndarray, magnet_force_per_length: np.ndarray | None = None,
                     lumen_pressure: float = 0.0, mesh: FEMesh | int = DEFAULT_MESH
                     ) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """(p in Pa, reached, notes) at z: `fe_section_trace` as a tuple (the ends' labels are in the notes)."""
    tr = fe_section_trace(geom, z, magnet_force_per_length, lumen_pressure, mesh)
    return tr.p, tr.reached, tr.notes


def _end_notes(ends: tuple, geom: SectionGeometry) -> tuple[str, ...]:
    """One note per branch that did not simply complete, or that stalled on the way."""
    out = []
    for e in ends:
        where = f"{e.branch} path (toward {'z_out' if e.branch == 'outward' else 'z_in'})"
        if e.kind is PathEnd.FOLD:
            out.append(f"{where} ends at a FOLD at z = {e.z * 1e3:.4f} mm: {e.evidence}")
        elif e.kind is PathEnd.NEWTON_FAILURE:
            out.append(f"{where}: NEWTON FAILURE at z = {e.z * 1e3:.4f} mm, NOT shown to be a fold "
                       f"(the heights beyond are unreached): {e.evidence}")
        elif e.evidence:
            out.append(f"{where}: {e.evidence}")
    return tuple(out)


def fe_section_curve(geom: SectionGeometry, z: np.ndarray, magnet_force_per_length: np.ndarray | None = None,
                     lumen_pressure: float = 0.0, mesh: FEMesh | int = DEFAULT_MESH, *,
                     follower: bool = True, error_estimate: bool = True) -> SectionCurve:
    """Equilibrium chamber pressure p (Pa) at the tracked heights z (m) by the FE reference.

    magnet_force_per_length: the net force on the inner magnet per unit channel
    length at each z (N/m, + outward; None = 0); lumen_pressure (Pa, pushes the
    wall outward); mesh: FEMesh or elements through the thickness.
    rel_error_estimate: max |p(mesh) - p(mesh with half the elements through t)|
    / max |p| over the curve (conservative: the measured convergence is 2.5-5x
    per halving); with error_estimate False it is the stated default 0.01.
    follower False applies the chamber pressure as a dead load (for tests).
    """
    z, f = _check(geom, z, magnet_force_per_length, lumen_pressure)
    fem = _as_mesh(mesh)
    m, states, first, ends = _solve(geom, z, f, lumen_pressure, fem, follower)
    p, reached = _pressures(states, z, geom)
    if not np.all(reached):
        raise InternalError(f"FE section: no equilibrium reached at z = {z[~reached][0] * 1e3:.4g} mm: the "
                            "path folds before it (see fe_section_reach)")
    rel = 0.01
    notes = list(_notes(geom, first, m, fem, follower, states))
    if error_estimate and fem.through_thickness >= 2:
        coarse = FEMesh(max(1, fem.through_thickness // 2), fem.aspect)
        _, st_c, _, _ = _solve(geom, z, f, lumen_pressure, coarse, follower)
        pc, reached_c = _pressures(st_c, z, geom)
        if not np.all(reached_c):
            raise InternalError("FE section: the coarse mesh of the error estimate folds where the "
                                "default mesh does not")
        scale = float(np.max(np.abs(p)))
        rel = float(np.max(np.abs(p - pc)) / scale) if scale > 0 else 0.0
        notes.append(f"error estimate from the mesh with {coarse.through_thickness} elements through t")
    else:
        notes.append("error estimate not computed: 1 % assumed (the default mesh's measured order)")
    return SectionCurve(z=z.copy(), p=p, model="fe", rel_error_estimate=rel, notes=tuple(notes))


def _loops(m: _Model, elems: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, ...]:
    """Closed boundary loops of a set of quad elements, as (n, 2) arrays of xy rows."""
    t = m.mesh.t[:, elems]
    edges = np.concatenate([t[[0, 1]], t[[1, 2]], t[[2, 3]], t[[3, 0]]], axis=1).T
    key = np.sort(edges, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    bnd = edges[cnt[inv.ravel()] == 1]
    nxt = {int(a): int(b) for a, b in bnd}        # quads are counter-clockwise: a unique successor
    loops = []
    while nxt:
        start = next(iter(nxt))
        seq = [start]
        cur = nxt.pop(start)
        while cur != start:
            seq.append(cur)
            cur = nxt.pop(cur)
        seq.append(start)
        loops.append(xy[:, seq].T.copy())
    return tuple(loops)


def fe_deformed_shape(geom: SectionGeometry, z: float, f: float = 0.0, lumen_pressure: float = 0.0,
                      mesh: FEMesh | int = DEFAULT_MESH) -> DeformedShape:
    """The deformed quarter cross-section at tracked height z (m) under magnet force f (N/m)."""
    zz, ff = _check(geom, np.array([float(z)]), np.array([float(f)]), lumen_pressure)
    fem = _as_mesh(mesh)
    m, states, _, _ = _solve(geom, zz, ff, lumen_pressure, fem, True)
    s = states[float(zz[0] / geom.thickness)]
    xy = (m.mesh.p + s.u[m.nodal_dofs]) * geom.thickness
    sil = _loops(m, m.sil_elems, xy)
    mag = _loops(m, m.mag_elems, xy)[0] if len(m.mag_elems) else None
    return DeformedShape(z=float(z), p=s.p * geom.shear_modulus, silicone=sil, magnet=mag)


def fe_convergence_study(geom: SectionGeometry, z: np.ndarray, f: np.ndarray | None = None,
                         levels: tuple[int, ...] = (2, 4, 8)) -> list[tuple[int, int, float, np.ndarray]]:
    """(elements through t, dofs, seconds, p (Pa)) at each mesh level, for a benchmark."""
    z, f = _check(geom, z, f, 0.0)
    out = []
    for n in levels:
        fem = FEMesh(n)
        t0 = time.perf_counter()
        m, states, _, _ = _solve(geom, z, f, 0.0, fem, True)
        out.append((n, int(m.n_u + len(m.q_used)), time.perf_counter() - t0, _pressures(states, z, geom)[0]))
    return out
