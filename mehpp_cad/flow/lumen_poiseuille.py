"""The exact laminar conductance of a deformed lumen: Poiseuille flow over its cross-section (SI).

Fully developed flow along the channel through a cross-section Omega has the axial
velocity w(y, z) with mu Laplacian(w) = dp/dx, w = 0 on the wall, so the flow is
Q = G (-dp/dx) with

    G = (1 / mu) integral over Omega of phi,    -Laplacian(phi) = 1 in Omega, phi = 0 on the wall

(White, Viscous Fluid Flow, 3rd ed., 2006, section 3-3). The lumen is symmetric about
its two mirror planes (y = 0 through the mid-span, z = 0 midway between the walls),
so phi is solved on the quarter bounded by the wall's lumen face (Dirichlet) and the
mirror planes (phi's normal derivative zero), and G is four times the quarter's.

The quarter is triangulated from the face itself (Delaunay of the face resampled at the
mesh spacing and a triangular lattice inside it, the triangles whose centroid lies
outside dropped, so a concave face or a face lying on the mirror plane in contact
leaves no element there), and phi is solved with quadratic triangles (scikit-fem,
imported here only). Where the face meets the mirror plane the lumen is closed:
the contact zone carries no flow, the lobes beside it do, each its own region of
the mesh. Checked against the rectangular duct's series and the ellipse's closed
form (tests). Used for the lumen's conductance along a section's deformed path.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import BadInput

__all__ = ["MESH_CELLS", "quarter_face_conductance"]

#: default mesh spacing: the quarter's larger extent / MESH_CELLS. On the baseline's deformed
#: lumens (frame, 41 heights a section) 16 cells are within 1.3e-4 of 80 cells, 8 ms a lumen
MESH_CELLS = 16


def _polygon(face: np.ndarray) -> np.ndarray:
    """The quarter's closed boundary (m, counter-clockwise not required): the origin, the face
    from the mid-span (y = 0) to its foot on z = 0, back along z = 0; the face clipped to z >= 0."""
    f = np.column_stack([np.maximum(face[:, 0], 0.0), np.maximum(face[:, 1], 0.0)])
    return np.vstack([[0.0, 0.0], [0.0, f[0, 1]], f, [f[-1, 0], 0.0]])


def _resample(poly: np.ndarray, spacing: float) -> np.ndarray:
    """Points along the closed polyline at most `spacing` apart (its vertices kept)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    pts = []
    for p, q in zip(a, b):
        n = max(int(math.ceil(np.hypot(*(q - p)) / spacing)), 1)
        pts.append(p + (q - p) * np.arange(n)[:, None] / n)
    return np.vstack(pts)


def _inside(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd point-in-polygon test (rows of points)."""
    x, y = points[:, 0:1], points[:, 1:2]
    x0, y0 = poly[:, 0][None, :], poly[:, 1][None, :]
    x1, y1 = np.roll(poly[:, 0], -1)[None, :], np.roll(poly[:, 1], -1)[None, :]
    crosses = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    return np.count_nonzero(crosses & (x < xc), axis=1) % 2 == 1


def _distance(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance of each point to the closed polyline."""
    a, b = poly[None, :, :], np.roll(poly, -1, axis=0)[None, :, :]
    d = b - a
    ll = np.maximum(np.sum(d * d, axis=2), 1e-300)
    s = np.clip(np.sum((points[:, None, :] - a) * d, axis=2) / ll, 0.0, 1.0)
    return np.min(np.hypot(*np.moveaxis(points[:, None, :] - a - s[..., None] * d, 2, 0)), axis=1)


def quarter_face_conductance(face: np.ndarray, viscosity: float = 1.0, cells: int = MESH_CELLS) -> float:
    """G (m^4/(Pa s)) of the whole lumen whose quarter is bounded by the mirror planes and the
    lumen face `face` ((n, 2) points (y, z) in m, from the mid-span at y = 0 to the foot on
    z = 0), for the dynamic viscosity `viscosity` (Pa s); 0 for a face closed everywhere.

    BadInput for a face that is not finite, has fewer than 2 points or does not start on y = 0
    and end on z = 0 (to 1e-9 of its extent)."""
    face = np.asarray(face, float)
    if face.ndim != 2 or face.shape[0] < 2 or face.shape[1] != 2 or not np.all(np.isfinite(face)):
        raise BadInput("lumen face", face.shape, "needs >= 2 finite (y, z) points")
    if not (math.isfinite(viscosity) and viscosity > 0):
        raise BadInput("viscosity", viscosity, "must be a finite viscosity > 0 Pa s")
    if cells < 4:
        raise BadInput("cells", cells, "needs >= 4 mesh cells across the quarter")
    extent = float(np.max(np.abs(face)))
    if extent <= 0 or abs(face[0, 0]) > 1e-9 * extent or abs(face[-1, 1]) > 1e-6 * extent:
        raise BadInput("lumen face", (face[0].tolist(), face[-1].tolist()),
                       "must run from the mid-span (y = 0) to its foot on the mirror plane (z = 0)")
    from ..section.models import polygon_area
    poly = _polygon(face)
    spacing = extent / cells
    if polygon_area(poly) <= 1e-12 * extent**2:
        return 0.0
    boundary = _resample(poly, 0.5 * spacing)
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    rows = np.arange(lo[1], hi[1] + spacing, spacing * math.sqrt(3.0) / 2.0)
    lattice = np.vstack([np.column_stack([xs, np.full_like(xs, r)]) for i, r in enumerate(rows)
                         for xs in [np.arange(lo[0] + 0.5 * spacing * (i % 2), hi[0] + spacing, spacing)]])
    keep = _inside(lattice, poly)
    keep[keep] = _distance(lattice[keep], poly) > 0.5 * spacing
    pts = np.vstack([boundary, lattice[keep]])
    from scipy.spatial import Delaunay
    tri = Delaunay(pts).simplices
    corner = pts[tri]
    area2 = ((corner[:, 1, 0] - corner[:, 0, 0]) * (corner[:, 2, 1] - corner[:, 0, 1])
             - (corner[:, 2, 0] - corner[:, 0, 0]) * (corner[:, 1, 1] - corner[:, 0, 1]))
    tri = tri[_inside(corner.mean(axis=1), poly) & (np.abs(area2) > 1e-12 * spacing**2)]
    if tri.size == 0:
        return 0.0
    used, tri = np.unique(tri, return_inverse=True)
    return 4.0 * _poisson_integral(pts[used], tri.reshape(-1, 3)) / viscosity


def _poisson_integral(points: np.ndarray, triangles: np.ndarray) -> float:
    """integral of phi over the mesh, -Laplacian(phi) = 1, phi = 0 on boundary facets off the
    mirror planes y = 0 and z = 0 (natural there)."""
    import skfem
    from skfem.models.poisson import laplace, unit_load

    mesh = skfem.MeshTri(np.ascontiguousarray(points.T), np.ascontiguousarray(triangles.T))
    basis = skfem.Basis(mesh, skfem.ElementTriP2())
    tol = 1e-12 * float(np.max(np.abs(points)))
    facets = mesh.boundary_facets()
    mid = mesh.p[:, mesh.facets[:, facets]].mean(axis=1)
    wall = facets[(mid[0] > tol) & (mid[1] > tol)]
    a = laplace.assemble(basis)
    f = unit_load.assemble(basis)
    phi = skfem.solve(*skfem.condense(a, f, D=basis.get_dofs(wall)))
    return float(f @ phi)
