"""Mesh checks on the exported STL of every printable part (trimesh, mm).

No CAD library here: the checks read only the mesh and plain expected
numbers (`PartSpec`), so they judge what the printer will get.

Checks (each a `CheckResult`; any failure fails the build):

- watertight, winding_consistent;
- one_body: exactly one shell of positive volume;
- no_internal_voids: no shell of negative volume (a closed void inside the
  part, which would trap liquid resin);
- volume: positive and within 0.5 % of the CAD solid's volume;
- fits_build_volume: the bounding box fits the printer's build volume with
  the part's axes in any of the 6 axis permutations (axis-aligned
  orientations only);
- min_wall: thickness from rays cast inward along the inverted face normal
  from points on the surface (every face centroid, area-weighted samples,
  and a grid on every pocket's faces). The ray starts a hair inside the face;
  a ray whose first hit is grazing (|cos| < 0.2) or enters the solid is
  dropped. The reported min is the 3rd smallest ray (two rays may be
  artefacts), so a wall thinner than the limit over any real area fails;
- geometry: magnet pockets found on the mesh (horizontal floor patches that
  are visible from outside and have higher surfaces on all four sides),
  their count, x, y, outline and the magnet centre height they give, plus
  named surface heights found by rays (lumen ceiling, stop surface ...),
  each against the design within the tessellation tolerance, and named
  passages (lumen, port bore, fluid bore) that a ray must traverse unhit.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["CheckResult", "PocketSpec", "Probe", "Passage", "PartSpec", "load_mesh", "run_checks",
           "find_pockets", "ray_height", "wall_thickness", "CHECK_NAMES", "KTH_SMALLEST"]

CHECK_NAMES = ("watertight", "winding_consistent", "one_body", "no_internal_voids", "volume",
               "fits_build_volume", "min_wall", "geometry")
#: the min wall is the k-th smallest ray thickness
KTH_SMALLEST = 3
_VOLUME_RTOL = 0.005


@dataclass(frozen=True)
class CheckResult:
    """One check on one part: passed, a measured value, the limit, a message."""

    name: str
    passed: bool
    value: Any = None
    limit: Any = None
    detail: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {"passed": self.passed, "value": self.value, "limit": self.limit,
                "detail": self.detail}


@dataclass(frozen=True)
class PocketSpec:
    """Expected magnet pockets of one family on a part (mm).

    xs: pocket centres along x (y = 0); z_centre: the upper magnet's centre
    height (the lower magnets at -z_centre); footprint: pocket (x, y) size.
    """

    role: str
    xs: tuple[float, ...]
    z_centre: float
    magnet_thickness: float
    footprint: tuple[float, float]
    depth: float


@dataclass(frozen=True)
class Probe:
    """A named surface height found by a ray: the first hit from origin along direction."""

    name: str
    origin: tuple[float, float, float]
    direction: tuple[float, float, float]
    expected_z: float


@dataclass(frozen=True)
class Passage:
    """A named open passage: a ray from origin along direction must leave the part unhit."""

    name: str
    origin: tuple[float, float, float]
    direction: tuple[float, float, float]


@dataclass(frozen=True)
class PartSpec:
    """What a part's mesh must satisfy (mm, mm^3)."""

    part: str
    cad_volume: float
    min_wall: float
    build_volume: tuple[float, float, float]
    tolerance: float
    pockets: PocketSpec | None = None
    probes: tuple[Probe, ...] = ()
    passages: tuple[Passage, ...] = ()
    n_samples: int = 1000
    max_centroids: int = 1500


def load_mesh(stl: bytes):
    """A trimesh from STL bytes, vertices merged (mm)."""
    import trimesh

    mesh = trimesh.load(io.BytesIO(stl), file_type="stl", process=True)
    return mesh


# ---------------------------------------------------------------- rays

def _first_hits(mesh, origins: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance to and face of the nearest hit beyond 1e-9 per ray (inf / -1 if none)."""
    dist = np.full(len(origins), np.inf)
    face = np.full(len(origins), -1)
    if len(origins) == 0:
        return dist, face
    tri, ray, loc = mesh.ray.intersects_id(origins, dirs, multiple_hits=False,
                                           return_locations=True)
    if len(tri) == 0:
        return dist, face
    d = np.einsum("ij,ij->i", loc - origins[ray], dirs[ray])
    ok = d > 1e-9
    tri, ray, d = tri[ok], ray[ok], d[ok]
    order = np.lexsort((d, ray))
    tri, ray, d = tri[order], ray[order], d[order]
    first = np.ones(len(ray), bool)
    first[1:] = ray[1:] != ray[:-1]
    dist[ray[first]] = d[first]
    face[ray[first]] = tri[first]
    return dist, face


def ray_height(mesh, origin, direction) -> float | None:
    """z of the first surface hit from origin along direction, or None."""
    o = np.asarray([origin], float)
    v = np.asarray([direction], float)
    v /= np.linalg.norm(v)
    dist, _ = _first_hits(mesh, o, v)
    if not np.isfinite(dist[0]):
        return None
    return float(o[0, 2] + dist[0] * v[0, 2])


def wall_thickness(mesh, points: np.ndarray, normals: np.ndarray,
                   offset: float = 1e-3) -> np.ndarray:
    """Wall thickness (mm) by rays cast inward from surface points; NaN if dropped."""
    points = np.asarray(points, float)
    n = np.asarray(normals, float)
    n = n / np.linalg.norm(n, axis=1)[:, None]
    origins = points - n * offset
    dirs = -n
    dist, face = _first_hits(mesh, origins, dirs)
    out = np.full(len(points), np.nan)
    hit = face >= 0
    cos = np.zeros(len(points))
    cos[hit] = np.einsum("ij,ij->i", mesh.face_normals[face[hit]], dirs[hit])
    good = hit & (cos > 0.2)  # leaves the solid through a face, not grazing it
    out[good] = dist[good] + offset
    return out


# ---------------------------------------------------------------- pockets

@dataclass(frozen=True)
class Patch:
    """A connected flat horizontal patch of faces (mm)."""

    sign: int                 # +1: outward normal +z, -1: -z
    z: float
    bbox: tuple[float, float, float, float]  # x0, x1, y0, y1
    area: float
    faces: np.ndarray

    @property
    def centre(self) -> tuple[float, float]:
        x0, x1, y0, y1 = self.bbox
        return ((x0 + x1) / 2, (y0 + y1) / 2)


def horizontal_patches(mesh, sign: int) -> list[Patch]:
    """Connected patches of faces whose outward normal is sign * z."""
    import trimesh

    sel = np.nonzero(mesh.face_normals[:, 2] * sign > 1 - 1e-6)[0]
    if len(sel) == 0:
        return []
    zc = mesh.triangles_center[:, 2]
    adj = mesh.face_adjacency
    inside = np.zeros(len(mesh.faces), bool)
    inside[sel] = True
    keep = inside[adj[:, 0]] & inside[adj[:, 1]] & (np.abs(zc[adj[:, 0]] - zc[adj[:, 1]]) < 1e-6)
    comps = trimesh.graph.connected_components(adj[keep], nodes=sel, min_len=1)
    out = []
    for comp in comps:
        comp = np.sort(np.asarray(comp))
        v = mesh.vertices[mesh.faces[comp]].reshape(-1, 3)
        out.append(Patch(sign, float(v[:, 2].mean()),
                         (float(v[:, 0].min()), float(v[:, 0].max()),
                          float(v[:, 1].min()), float(v[:, 1].max())),
                         float(mesh.area_faces[comp].sum()), comp))
    out.sort(key=lambda p: (p.sign, p.z, p.bbox))
    return out


@dataclass(frozen=True)
class FoundPocket:
    """A pocket measured on the mesh (mm)."""

    sign: int
    x: float
    y: float
    floor_z: float
    size_x: float
    size_y: float
    rim_z: float
    faces: np.ndarray


def find_pockets(mesh, step: float = 0.25) -> list[FoundPocket]:
    """Recesses opening along +-z: flat floors seen from outside, higher surfaces on all 4 sides.

    step (mm): how far beyond the floor's outline the rim is probed; must be
    less than the wall around a pocket (>= the soft minimum wall, 0.6 mm).
    """
    found = []
    top = float(mesh.bounds[1, 2]) + 1.0
    bottom = float(mesh.bounds[0, 2]) - 1.0
    for sign in (1, -1):
        start = top if sign > 0 else bottom
        for p in horizontal_patches(mesh, sign):
            if sign * p.z <= 0:
                continue
            xc, yc = p.centre
            x0, x1, y0, y1 = p.bbox
            probes = [(xc, yc), (x0 - step, yc), (x1 + step, yc), (xc, y0 - step), (xc, y1 + step)]
            hits = [ray_height(mesh, (x, y, start), (0, 0, -sign)) for x, y in probes]
            if hits[0] is None or abs(hits[0] - p.z) > 1e-6:
                continue  # not visible from outside: not a pocket floor
            if any(h is None or sign * (h - p.z) < 1e-3 for h in hits[1:]):
                continue  # open on a side: a step or a face, not a pocket
            rim = float(min(sign * h for h in hits[1:3]) * sign)  # the rim along x
            found.append(FoundPocket(sign, xc, yc, p.z, x1 - x0, p.bbox[3] - p.bbox[2], rim,
                                     p.faces))
    found.sort(key=lambda q: (-q.sign, q.x))
    return found


# ---------------------------------------------------------------- checks

def _sample_points(mesh, spec: PartSpec, pockets: list[FoundPocket]):
    """Surface points and their normals for the wall-thickness rays."""
    import trimesh

    # face centroids first (all of them up to max_centroids, else a fixed subset)
    faces = np.arange(len(mesh.faces))
    if len(faces) > spec.max_centroids:
        faces = np.sort(np.random.default_rng(0).choice(faces, spec.max_centroids, replace=False))
    pts = [mesh.triangles_center[faces]]
    nrm = [mesh.face_normals[faces]]
    if spec.n_samples:
        p, f = trimesh.sample.sample_surface(mesh, spec.n_samples, seed=0)
        pts.append(p)
        nrm.append(mesh.face_normals[f])
    # every pocket: its floor and walls, at barycentric points off the edges
    bary = np.array([[0.6, 0.2, 0.2], [0.2, 0.6, 0.2], [0.2, 0.2, 0.6], [1 / 3, 1 / 3, 1 / 3]])
    c = mesh.triangles_center
    for q in pockets:
        hx, hy = q.size_x / 2 + 0.05, q.size_y / 2 + 0.05
        zl, zh = sorted((q.floor_z, q.rim_z))
        sel = np.nonzero((np.abs(c[:, 0] - q.x) <= hx) & (np.abs(c[:, 1] - q.y) <= hy)
                         & (c[:, 2] >= zl - 1e-6) & (c[:, 2] <= zh + 1e-6))[0]
        tri = mesh.triangles[sel]
        for b in bary:
            pts.append(np.einsum("j,ijk->ik", b, tri))
            nrm.append(mesh.face_normals[sel])
    return np.vstack(pts), np.vstack(nrm)


def _geometry(mesh, spec: PartSpec, pockets: list[FoundPocket]) -> CheckResult:
    tol = spec.tolerance + 1e-5
    measured: dict[str, Any] = {}
    errors: list[str] = []
    worst = 0.0
    ps = spec.pockets
    if ps is not None:
        expected = [(s, x) for s in (1, -1) for x in ps.xs]
        if len(pockets) != len(expected):
            errors.append(f"found {len(pockets)} {ps.role} magnet pockets, expected {len(expected)}")
        centres = []
        matched = set()
        for q in pockets:
            z_c = q.floor_z + q.sign * ps.magnet_thickness / 2
            xs = np.asarray(ps.xs)
            i = int(np.argmin(np.abs(xs - q.x)))
            if (q.sign, i) in matched:
                errors.append(f"two {ps.role} pockets match the magnet at x = {xs[i]:.3f}")
            matched.add((q.sign, i))
            dev = {"x": q.x - xs[i], "y": q.y, "z": z_c - q.sign * ps.z_centre,
                   "size_x": q.size_x - ps.footprint[0],
                   "depth": q.sign * (q.rim_z - q.floor_z) - ps.depth}
            # the outline across y is only bounded: a disc's tessellated outline may
            # come out up to a chord short, never wider
            dev_y = q.size_y - ps.footprint[1]
            lim = {"x": tol, "y": tol, "z": tol, "size_x": 2 * tol, "depth": 2 * tol}
            for k, v in dev.items():
                worst = max(worst, abs(v))
                if abs(v) > lim[k]:
                    errors.append(f"{ps.role} pocket at x = {q.x:.3f}, {'upper' if q.sign > 0 else 'lower'}: "
                                  f"{k} off by {v:+.4f} mm")
            if dev_y > 2 * tol:
                errors.append(f"{ps.role} pocket at x = {q.x:.3f}: {dev_y:+.4f} mm wider than its footprint")
            centres.append({"side": "upper" if q.sign > 0 else "lower", "x": round(q.x, 5),
                            "y": round(q.y, 5), "magnet_centre_z": round(z_c, 5),
                            "floor_z": round(q.floor_z, 5),
                            "outline": [round(q.size_x, 5), round(q.size_y, 5)]})
        measured[f"{ps.role}_pockets"] = centres
    for pr in spec.probes:
        z = ray_height(mesh, pr.origin, pr.direction)
        measured[pr.name] = None if z is None else round(z, 6)
        if z is None:
            errors.append(f"{pr.name}: no surface found from {pr.origin} along {pr.direction}")
            continue
        worst = max(worst, abs(z - pr.expected_z))
        if abs(z - pr.expected_z) > tol:
            errors.append(f"{pr.name} at z = {z:.4f} mm, design {pr.expected_z:.4f} mm")
    for pa in spec.passages:
        z = ray_height(mesh, pa.origin, pa.direction)
        measured[pa.name] = "open" if z is None else "blocked"
        if z is not None:
            errors.append(f"{pa.name} is blocked (ray from {pa.origin} along {pa.direction} hits "
                          "the part)")
    return CheckResult("geometry", not errors, measured, round(tol, 6),
                       "; ".join(errors) if errors else f"max deviation {worst:.2g} mm")


def run_checks(mesh, spec: PartSpec) -> dict[str, CheckResult]:
    """All mesh checks of one part; returns name -> CheckResult (see module docstring)."""
    res: dict[str, CheckResult] = {}
    wt = bool(mesh.is_watertight)
    res["watertight"] = CheckResult("watertight", wt, wt, True,
                                    "" if wt else "mesh has open edges (holes)")
    wc = bool(mesh.is_winding_consistent)
    res["winding_consistent"] = CheckResult("winding_consistent", wc, wc, True,
                                            "" if wc else "face winding is inconsistent")
    shells = mesh.split(only_watertight=False)
    vols = sorted((float(s.volume) for s in shells), reverse=True)
    positive = [v for v in vols if v > 0]
    negative = [v for v in vols if v < 0]
    res["one_body"] = CheckResult("one_body", len(positive) == 1 and len(shells) >= 1, len(positive), 1,
                                  f"{len(shells)} shell(s), volumes {[round(v, 3) for v in vols]} mm^3")
    res["no_internal_voids"] = CheckResult(
        "no_internal_voids", not negative, len(negative), 0,
        "" if not negative else f"{len(negative)} closed void shell(s), "
        f"{[round(-v, 3) for v in negative]} mm^3 of trapped resin")
    vol = float(mesh.volume)
    rel = (vol - spec.cad_volume) / spec.cad_volume if spec.cad_volume else float("inf")
    ok = vol > 0 and abs(rel) <= _VOLUME_RTOL
    res["volume"] = CheckResult("volume", ok, round(vol, 4), round(spec.cad_volume, 4),
                                f"mesh vs CAD {rel * 100:+.3f} % (limit 0.5 %)")
    ext = sorted(float(e) for e in mesh.extents)
    room = sorted(spec.build_volume)
    fits = all(e <= r for e, r in zip(ext, room))
    res["fits_build_volume"] = CheckResult(
        "fits_build_volume", fits, [round(e, 3) for e in ext], [round(r, 3) for r in room],
        "sorted extents vs sorted build volume (any axis-aligned orientation)")
    pockets = find_pockets(mesh) if spec.pockets is not None else []
    pts, nrm = _sample_points(mesh, spec, pockets)
    th = wall_thickness(mesh, pts, nrm)
    good = np.sort(th[np.isfinite(th)])
    if len(good) >= KTH_SMALLEST:
        wmin = float(good[KTH_SMALLEST - 1])
        stats = {"min": round(wmin, 4), "raw_min": round(float(good[0]), 4),
                 "median": round(float(np.median(good)), 4), "rays": int(len(th)),
                 "dropped": int(len(th) - len(good))}
        pocket_min = None
        if pockets:
            # rays from the pocket floors, straight through the floor
            fp = np.vstack([mesh.vertices[mesh.faces[q.faces]].mean(axis=1) for q in pockets])
            fn = np.vstack([mesh.face_normals[q.faces] for q in pockets])
            floor_th = wall_thickness(mesh, fp, fn)
            floor_th = floor_th[np.isfinite(floor_th)]
            if len(floor_th):
                pocket_min = round(float(floor_th.min()), 4)
        stats["pocket_floor_min"] = pocket_min
        # the mesh may sit up to one tessellation tolerance inside the CAD surface
        ok = wmin >= spec.min_wall - spec.tolerance
        res["min_wall"] = CheckResult("min_wall", ok, stats, spec.min_wall,
                                      f"min {wmin:.3f} mm, median {stats['median']:.3f} mm, "
                                      f"limit {spec.min_wall:g} mm")
    else:
        res["min_wall"] = CheckResult("min_wall", False, None, spec.min_wall,
                                      "too few valid rays to measure the wall")
    res["geometry"] = _geometry(mesh, spec, pockets)
    return res
