"""A section past touchdown, by the FE: the corner lobes that stay open, and the side walls' fold (SI).

The section curves end at z_in, where the wall's mid-span meets the mirror plane;
the flow model takes the lumen as sealed there. It is not: the side walls hold the
corners up, and the lumen keeps two lobes beside the contact. The FE's
displacement control of the mid-span cannot go further (the node is pinned on
the mirror plane, so the pressure does not follow it), so this traces the same
model (`fe.py`: its mesh, contacts and continuation, unchanged) with the tracked
degree of freedom moved to the vertical displacement of a node of the lumen face
at LOBE_NODE of the half width from mid-span. Its height falls monotonically
from rest through touchdown while the contact spreads and the lobes close.
Further on, the side walls, compressed by the chamber pressure, fold into the
lobes (a limit point: about 20 kPa on the baseline's magnet-free section). The
model here adds the lumen face's self-contact (`fe_self_contact`), without which
the folding side wall passes through the upper wall and the lumen's measures read
a self-crossing face (stop 25 read 0.04 % of the open conductance there; with the
contact the coarse test mesh gives 0.3-0.5 %). At finer meshes the lobe node's path
turns back at the fold (it runs back up past its rest height), and the trace ends
there as a FOLD: the state the wall snaps to is not reached by this control.

Per traced state: the chamber pressure, the whole lumen's area (from the deformed
boundary), the mid-span's tracked height, and the lumen's exact laminar hydraulic
conductance times the viscosity, G mu (`flow.lumen_poiseuille`, Poiseuille flow over
the deformed cross-section). The reference for the flow's lumen conductance (tests);
not run by the screen or the flow.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..errors import BadInput
from . import fe
from .fe_self_contact import chain_positions, deepest_penetration
from .geometry import CrossSection, SectionGeometry, Support
from .models import polygon_area

__all__ = ["LOBE_NODE", "TouchdownPath", "touchdown_path", "deformed_lumen"]

LOBE_NODE = 0.8      #: the tracked lumen-face node, fraction of the lumen's half width from mid-span


@dataclass(frozen=True)
class TouchdownPath:
    """States along the traced path, in the order of falling node height (m, Pa, m^2, m^4)."""

    node_height: np.ndarray       #: the tracked lumen-face node's height above the mirror plane
    mid_height: np.ndarray        #: the section's usual tracked height (the mid-span's), z
    p: np.ndarray                 #: equilibrium chamber pressure
    area: np.ndarray              #: the whole lumen's cross-section area
    conductance: np.ndarray       #: G mu (m^4), exact Poiseuille (divide by the viscosity, Pa s)
    touching: np.ndarray          #: the mid-span on the mirror plane (z at z_in or below)
    self_penetration: np.ndarray  #: the lumen face's deepest penetration into itself (m; 0: none)
    notes: tuple[str, ...] = ()


def _lumen_face(m, u: np.ndarray, t: float) -> np.ndarray:
    """The deformed lumen face (n, 2) in m, from the mid-span to the side wall's inner foot:
    the silicone's boundary chain between the nodes at reference (0, h) and (b/2, 0)."""
    ref, xy = m.mesh.p, m.mesh.p + u[m.nodal_dofs]
    loop = max(fe._loops(m, m.sil_elems, np.vstack([xy, ref])), key=len)[:-1]   # rows: x, y, ref x, ref y
    d = m.dims
    a = int(np.argmin(np.hypot(loop[:, 2], loop[:, 3] - d.h)))
    b = int(np.argmin(np.hypot(loop[:, 2] - d.half_b, loop[:, 3])))
    n = len(loop)
    chains = [loop[[(a + k) % n for k in range((b - a) % n + 1)]],
              loop[[(a - k) % n for k in range((a - b) % n + 1)]]]
    # the lumen's side of the wall encloses the smaller area with the origin
    face = min(chains, key=lambda c: polygon_area(np.vstack([[0.0, 0.0], c[:, :2]])))
    return face[:, :2] * t


def _area_and_conductance(face: np.ndarray) -> tuple[float, float]:
    from ..flow.lumen_poiseuille import quarter_face_conductance

    area = 4.0 * polygon_area(np.vstack([[0.0, 0.0], face, [face[-1, 0], 0.0]]))
    return area, quarter_face_conductance(_on_mirror_planes(face))


def _on_mirror_planes(face: np.ndarray) -> np.ndarray:
    """The face with its end nodes put exactly on the mirror planes (y = 0, z = 0), where the
    FE's symmetry conditions hold them to its solver's tolerance."""
    face = face.copy()
    face[0, 0], face[-1, 1] = 0.0, 0.0
    return face


def deformed_lumen(geom: SectionGeometry, z: float, f: float = 0.0,
                   mesh: fe.FEMesh = fe.DEFAULT_MESH) -> tuple[float, float]:
    """(area m^2, conductance G mu m^4) of the FE's deformed lumen at the section's usual
    tracked height z (m) under net magnet force f (N/m): the measures of `TouchdownPath`; BadInput
    where the FE's path from rest does not reach z."""
    zz, ff = fe._check(geom, np.array([float(z)]), np.array([float(f)]), 0.0)
    m, states, _, _ = fe._solve(geom, zz, ff, 0.0, fe._as_mesh(mesh), True)
    state = states.get(float(zz[0] / geom.thickness))
    if state is None:
        raise BadInput("z", round(float(z) * 1e3, 6), "the FE's equilibrium path from rest does not reach this "
                       "height (mm): a fold lies before it")
    return _area_and_conductance(_lumen_face(m, state.u, geom.thickness))


def touchdown_path(geom: SectionGeometry, node_heights: np.ndarray,
                   mesh: fe.FEMesh = fe.DEFAULT_MESH, magnet_force_per_length: float = 0.0) -> TouchdownPath:
    """The rectangular free tube's states with its lumen-face node at LOBE_NODE of the half width
    taken from rest down to `node_heights` (m above the mirror plane), by the FE with the lumen
    face's self-contact (`fe_self_contact`).

    magnet_force_per_length (N/m, + outward): the net magnet force, held constant along the path.
    Past touchdown the magnet sits at z_in, so f(z_in) there is exact; before touchdown the states
    are those of that constant force, not the magnet curve's (a magnet-free section: 0, exact).
    BadInput for a circular lumen or the clamped strip (their lumens close otherwise), a force on
    a magnet-free section, or heights outside (0, the node's rest height h)."""
    if geom.cross_section is not CrossSection.RECTANGULAR or geom.support is not Support.FREE_TUBE:
        raise BadInput("section", "circular / clamped", "the touchdown path is defined for the "
                       "rectangular free tube only")
    f = float(magnet_force_per_length)
    if not np.isfinite(f) or (geom.magnet is None and f != 0.0):
        raise BadInput("magnet_force_per_length", f, "must be finite, and 0 for a section without a magnet")
    t = geom.thickness
    heights = np.sort(np.asarray(node_heights, float).ravel())[::-1]
    if heights.size == 0 or not np.all(np.isfinite(heights)) or heights[-1] <= 0 \
            or heights[0] >= geom.half_opening:
        raise BadInput("node_heights", heights, f"must lie in (0, h = {geom.half_opening:g}) m")
    m = fe._build_model(geom, fe._as_mesh(mesh), self_contact=True)
    d, loc = m.dims, m.doflocs
    on_face = np.flatnonzero(np.abs(loc[1] - d.h) < 1e-9)
    y_node = loc[0, on_face][np.argmin(np.abs(loc[0, on_face] - LOBE_NODE * d.half_b))]
    at = np.flatnonzero((np.abs(loc[0] - y_node) < 1e-12) & (np.abs(loc[1] - d.h) < 1e-12))
    z_dof = int(at[1])              # the node's (y, z) dofs come in that order, as the mid-span's
    lobe = dataclasses.replace(m, tracked=z_dof, dims=dataclasses.replace(d, z0=float(d.h)))
    f_nd = f / (2.0 * geom.shear_modulus * t)          # the half model's share, units of mu t
    states, _, ends = fe._trace(lobe, heights / t, lambda _z: f_nd, 0.0, True, (t, geom.shear_modulus))
    keys = sorted(states, reverse=True)
    measures = np.array([_area_and_conductance(_lumen_face(m, states[k].u, t)) for k in keys]).reshape(-1, 2)
    mid = np.array([(d.z0 + states[k].u[m.tracked]) * t for k in keys])
    pen = np.array([deepest_penetration(m.self_chain, chain_positions(m.self_chain, loc, states[k].u))
                    for k in keys]) * t
    notes = tuple(f"{name} path: {kind.value} at node height {zl * t * 1e3:.3f} mm ({text})"
                  for name, (kind, zl, _pl, text) in ends.items())
    return TouchdownPath(node_height=np.array(keys) * t, mid_height=mid,
                         p=np.array([states[k].p for k in keys]) * geom.shear_modulus,
                         area=measures[:, 0], conductance=measures[:, 1],
                         touching=mid <= geom.z_in + 1e-6 * t, self_penetration=pen, notes=notes)
