"""Magnet scenes of a design: the pairs and the full right-section array.

Assembly (see design.py for the heights). Every magnet is polarised along +z
as assembled. Going up the z-axis at one x position:

    lower wall magnet   centre -z1   N face up (+z), facing the lower membrane's S face
    lower membrane      centre -z    N face up, facing the upper membrane's S face
    --- mid-plane z = 0 (lumen) ---
    upper membrane      centre +z    S face down, N face up facing the wall's S face
    upper wall magnet   centre +z1   S face down

So each membrane magnet's N face faces the S face of the wall magnet behind
it (they attract: the wall pulls the membrane open, the k_mo term), and the
upper membrane magnet's S face faces the lower one's N face across the lumen
(they attract: the lumen is pulled shut, the k_mi term).

Scenes (all force curves are over heights z of the membrane magnets; upper
ones at +z, lower ones mirrored at -z, all moving together):

- `inner_pair`: membrane magnet at +z and its mirror at -z (distance 2 z);
- `inner_outer_pair`: membrane magnet at z and its wall magnet at z1
  (distance z1 - z);
- `array_forces`: every membrane and wall magnet at the design's x positions;
  the z-force on the central upper membrane magnet and the mean over all upper
  membrane magnets, split into the part from membrane magnets and the part
  from wall magnets.

Every curve is computed in one vectorised engine call per family of offsets
(closed form, or one getB call for all quadrature nodes of all positions).
What is skipped, and why it is safe:

- co-planar magnets (upper membrane on upper membrane, and likewise) exert no
  z-force on each other: mirroring the pair in its own mid-plane keeps both
  magnetisations (axial vectors along the mirror normal) and flips F_z;
- the lower half's forces are the mirror image of the upper half's
  (F_z(lower) = -F_z(upper)) and are not computed;
- the z-force of a source at lateral offset -k p equals that at +k p (the
  mirror x -> -x flips both magnetisations, so the force is mirrored: F_z
  unchanged, F_x reversed and cancelling in the sums), so the array
  needs only the n offsets k p, k = 0..n-1, weighted by how often they occur
  (central magnet: #{j : |c - j| = k}; mean over magnets: n for k = 0,
  2 (n - k) otherwise, divided by n);
- a far source term is dropped when the rigorous far-field bound
  |F| <= 6 C / R^4 (1 + far_field_error_bound(order=2)), C = mu0 m_s m_t /
  (4 pi), summed over all dropped terms with their weights, stays below
  drop_tol times the nearest pair's force at every z (default drop_tol =
  rtol / 10); the dropped bound is reported and enters the error estimate;
- curves are cached by the engine (same geometry and distances -> the same
  array).

SI units: m, T, N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..design import Design, MagnetSpec
from ..errors import BadInput
from .engine import ForceCurve, offset_forces, offset_forces_rows

__all__ = [
    "far_bound",
    "ArrayForces",
    "z_grid",
    "build_scene",
    "inner_pair",
    "inner_outer_pair",
    "array_forces",
    "array_forces_batch",
]


def _dims(m: MagnetSpec) -> tuple[float, ...]:
    return tuple(float(v) for v in m.dimensions)


def _ro(a) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.setflags(write=False)
    return a


def z_grid(design: Design, n: int = 41) -> np.ndarray:
    """n heights z (m) from z_in to z_out, inclusive."""
    g = design.geometry
    return np.linspace(g.z_in, g.z_out, int(n))


def _heights(design: Design, z) -> np.ndarray:
    z = np.atleast_1d(np.asarray(z if z is not None else z_grid(design), dtype=float)).ravel()
    if z.size == 0 or not np.all(np.isfinite(z)) or np.any(z <= 0):
        raise BadInput("z", z.tolist(), "heights must be finite and positive (m)")
    return z


def build_scene(design: Design, z: float) -> dict:
    """magpylib objects of the right section with the membrane magnets at height z (m).

    Returns {"upper_membrane", "lower_membrane", "upper_wall", "lower_wall"}:
    each a magpylib Collection of the design's magnets at its x positions, all
    polarised along +z (see the module docstring for which face faces which).
    """
    import magpylib as magpy

    from .mesh_ft import make_target

    z1 = design.geometry.z1
    out = {}
    for name, spec, height in (("upper_membrane", design.inner, z), ("lower_membrane", design.inner, -z),
                               ("upper_wall", design.outer, z1), ("lower_wall", design.outer, -z1)):
        mags = [make_target(spec.shape, _dims(spec), spec.polarization, (x, 0.0, height))
                for x in spec.x_positions]
        out[name] = magpy.Collection(*mags)
    return out


def inner_pair(design: Design, z=None, method: str = "auto", rtol: float = 1e-3) -> ForceCurve:
    """Force between an upper membrane magnet at +z and its mirror at -z.

    Returns a ForceCurve with x = z (m, kind "z"), force = the attraction
    across the lumen (N, positive: pulls the upper magnet down; = -F_z on it)
    at centre distance 2 z. The screen fits k_mi from force = k_mi / (2 z)^3
    (times the area factor it uses).
    """
    z = _heights(design, z)
    mi = design.inner
    off = np.zeros((z.size, 3))
    off[:, 2] = 2 * z
    f, used, est = offset_forces(mi.shape, _dims(mi), mi.shape, _dims(mi), mi.polarization,
                                 mi.polarization, off, method, rtol)
    fz = _ro(f[:, 2])
    return ForceCurve(x=_ro(z), force=_ro(-fz), fz=fz, method=used, rel_error_estimate=est, kind="z")


def inner_outer_pair(design: Design, z=None, method: str = "auto", rtol: float = 1e-3) -> ForceCurve:
    """Force between a membrane magnet at z and its wall magnet at z1.

    Returns a ForceCurve with x = z (m, kind "z"), force = the attraction
    towards the wall (N, positive: pulls the membrane magnet up; = +F_z on
    it) at centre distance z1 - z. The screen fits k_mo from
    force = k_mo / (z1 - z)^3 (times its area factor).
    """
    z = _heights(design, z)
    mi, mo = design.inner, design.outer
    off = np.zeros((z.size, 3))
    off[:, 2] = z - design.geometry.z1
    f, used, est = offset_forces(mo.shape, _dims(mo), mi.shape, _dims(mi), mo.polarization,
                                 mi.polarization, off, method, rtol)
    fz = _ro(f[:, 2])
    return ForceCurve(x=_ro(z), force=_ro(fz), fz=fz, method=used, rel_error_estimate=est, kind="z")


@dataclass(frozen=True)
class ArrayForces:
    """Forces on the upper membrane magnets of the full right-section array.

    z: (P,) heights (m). Four ForceCurves (x = z, kind "z"):
    central_membrane / mean_membrane: from all membrane magnets (only the lower
      ones contribute, see the module docstring), force = attraction towards
      the mid-plane = -F_z, on the central magnet / averaged over the upper
      membrane magnets (-> k_mi);
    central_wall / mean_wall: from all wall magnets (upper ones pull up, lower
      ones pull down), force = +F_z, net pull towards the upper wall (-> k_mo).
    central_index: index into MagnetSpec.x_positions of the central magnet
      (count // 2; for an even count both middle magnets are equivalent).
    dropped: the source terms left out, as "family k=.. (weight ..)", and
    drop_bound: their summed rigorous bound relative to the nearest pair's
      force (max over z), included in each curve's rel_error_estimate.
    """

    z: np.ndarray
    central_membrane: ForceCurve
    mean_membrane: ForceCurve
    central_wall: ForceCurve
    mean_wall: ForceCurve
    central_index: int
    dropped: tuple[str, ...]
    drop_bound: float


def _radius(m: MagnetSpec) -> tuple[float, float]:
    """Circumscribed-sphere radius and mean squared radius (m, m^2)."""
    d = _dims(m)
    if m.shape == "cuboid":
        return 0.5 * math.sqrt(sum(v * v for v in d)), sum(v * v for v in d) / 12
    r, h = d[0] / 2, d[1]
    return math.sqrt(r * r + h * h / 4), r * r / 2 + h * h / 12


@dataclass(frozen=True)
class _Rows:
    """One magnet role (inner or outer) of D designs of one shape: sizes (D, k) m, J (D,) T,
    volume (D,) m^3, circumscribed radius (D,) m and mean squared radius (D,) m^2."""

    shape: str
    dims: np.ndarray
    j: np.ndarray
    volume: np.ndarray
    radius: np.ndarray
    msr: np.ndarray

    @staticmethod
    def of(specs: Sequence[MagnetSpec]) -> "_Rows":
        radius, msr = np.array([_radius(m) for m in specs], dtype=float).reshape(-1, 2).T
        return _Rows(shape=specs[0].shape, dims=np.array([_dims(m) for m in specs], dtype=float),
                     j=np.array([m.polarization for m in specs], dtype=float),
                     volume=np.array([m.volume for m in specs], dtype=float), radius=radius, msr=msr)


def far_bound(src: MagnetSpec, tgt: MagnetSpec, dist: np.ndarray) -> np.ndarray:
    """Rigorous bound of |F| (N) between two magnets at centre distance dist (m)."""
    dist = np.asarray(dist, dtype=float)
    return _far_bound_rows(_Rows.of([src]), _Rows.of([tgt]), dist.reshape(1, -1)).reshape(dist.shape)


def _far_bound_rows(src: _Rows, tgt: _Rows, dist: np.ndarray) -> np.ndarray:
    """`far_bound` of D magnet pairs at distances dist (D, P) m, row d for pair d."""
    from .constants import MU_0 as mu_0

    from .dipole import far_field_error_bound

    m_s = (np.abs(src.j) * src.volume / mu_0)[:, None]
    m_t = (np.abs(tgt.j) * tgt.volume / mu_0)[:, None]
    # <|s|^2> of s = xi_target - xi_source over both volumes: the two mean
    # squared radii add (independent, centred)
    eb = far_field_error_bound(src.radius[:, None], tgt.radius[:, None], dist,
                               s2=(src.msr + tgt.msr)[:, None], order=2)
    return 6 * mu_0 * m_s * m_t / (4 * math.pi) / dist**4 * (1 + eb)


def array_forces(design: Design, z=None, method: str = "auto", rtol: float = 1e-3,
                 drop_tol: float | None = None) -> ArrayForces:
    """Forces on the upper membrane magnets of the whole array, over heights z (m).

    method: as in engine.offset_forces, applied to each family of offsets
    (one vectorised call per family). With "auto" the summed curves meet
    rtol: if their combined estimate exceeds it (many terms, or a net wall
    force smaller than its parts), the terms are recomputed with a tighter
    per-term tolerance (at most 4 passes; the estimate is reported either
    way; closed forms need no second pass). drop_tol: the allowed relative
    size of the dropped far terms (default rtol / 10; 0 keeps every source).
    See ArrayForces. One row of `array_forces_batch`.
    """
    z = _heights(design, z)
    return array_forces_batch([design], z[None, :], method, rtol, drop_tol)[0]


def _family(d: Design) -> tuple:
    """What the rows of one batched pass share: the magnets' shapes and the inner count (each
    row has its own sizes, polarizations, pitch and heights)."""
    return (d.inner.shape, d.outer.shape, d.inner.count)


def array_forces_batch(designs: Sequence[Design], z, method: str = "auto", rtol: float = 1e-3,
                       drop_tol: float | None = None) -> list[ArrayForces]:
    """`array_forces` of D designs at once: z is (D, P), row d the heights (m) of design d.

    Designs with the same magnet shapes and count share each engine call
    (offsets of all their rows together, each row with its own magnets: one
    compiled closed-form call for a chunk of tolerance samples, every one a new
    geometry); the far-term drop rule and the estimates are row by row, so a
    design's forces do not depend on the designs it is computed with.
    """
    z = np.asarray(z, dtype=float)
    if z.ndim != 2 or z.shape[0] != len(designs) or z.shape[1] == 0 \
            or not np.all(np.isfinite(z)) or np.any(z <= 0):
        raise BadInput("z", f"shape {z.shape}", "heights must be (D, P), finite and positive (m)")
    if not (rtol > 0 and math.isfinite(rtol)):
        raise BadInput("rtol", rtol, "must be a finite number > 0")
    drop_tol = rtol / 10 if drop_tol is None else float(drop_tol)
    out: list[ArrayForces | None] = [None] * len(designs)
    groups: dict[tuple, list[int]] = {}
    for i, d in enumerate(designs):
        groups.setdefault(_family(d), []).append(i)
    for idx in groups.values():
        members = [designs[i] for i in idx]
        for i, res in zip(idx, _array_family(members, z[idx], method, rtol, drop_tol)):
            out[i] = res
    return out  # type: ignore[return-value]


def _array_family(designs: list[Design], z: np.ndarray, method: str, rtol: float,
                  drop_tol: float) -> list[ArrayForces]:
    """array_forces for designs of one family (`_family`); auto's extra passes row by row where needed."""
    n = designs[0].inner.count
    c = n // 2
    k = np.arange(n)
    w_central = np.array([sum(1 for j in range(n) if abs(c - j) == kk) for kk in k], float)
    w_mean = np.where(k == 0, 1.0, 2.0 * (n - k) / n)
    z1 = np.array([d.geometry.z1 for d in designs])
    out = _array_pass(designs, z, z1, method, rtol, drop_tol, c, w_central, w_mean)
    if method != "auto":
        return out
    for i, res in enumerate(out):
        term_rtol = rtol
        for _ in range(3):
            worst = max(getattr(res, f).rel_error_estimate for f in
                        ("central_membrane", "mean_membrane", "central_wall", "mean_wall"))
            # a closed form's result does not depend on the tolerance: another pass changes nothing
            if worst < rtol or res.mean_membrane.method == res.mean_wall.method == "analytic":
                break
            term_rtol *= 0.5 * rtol / worst
            res = _array_pass([designs[i]], z[i:i + 1], z1[i:i + 1], method, term_rtol, drop_tol, c,
                              w_central, w_mean)[0]
        out[i] = res
    return out


def _array_pass(designs: list[Design], z: np.ndarray, z1: np.ndarray, method: str, rtol: float,
                drop_tol: float, c: int, w_central: np.ndarray, w_mean: np.ndarray) -> list[ArrayForces]:
    """One evaluation of array_forces for rows of one family with a per-term tolerance rtol."""
    mi, mo = _Rows.of([d.inner for d in designs]), _Rows.of([d.outer for d in designs])
    n = designs[0].inner.count
    pitch = np.array([d.inner.pitch for d in designs], dtype=float)
    D, P = z.shape
    k = np.arange(n)
    w_max = np.maximum(w_central, w_mean)
    everyone = np.arange(D)

    # family: (name, source magnets, vertical offset target - source (D, P), part)
    families = [("membrane", mi, 2 * z, "membrane"),
                ("upper wall", mo, z - z1[:, None], "wall"),
                ("lower wall", mo, z + z1[:, None], "wall")]
    results = {name: np.zeros((D, n, P)) for name, *_ in families}  # fz per k (0 where dropped)
    # per part: (estimate (D,), the force scale it multiplies (D, P)) of each engine call
    ests: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {"membrane": [], "wall": []}
    methods: list[list[str]] = [[] for _ in range(D)]

    def run(rows, spec, dz, ks, scale=None):
        off = np.zeros((len(rows), len(ks), P, 3))
        off[..., 0] = np.asarray(ks, float)[None, :, None] * pitch[rows][:, None, None]
        off[..., 2] = dz[:, None, :]
        sc = None if scale is None else np.tile(scale, (1, len(ks)))
        f, used, est = offset_forces_rows(spec.shape, spec.dims[rows], mi.shape, mi.dims[rows], spec.j[rows],
                                          mi.j[rows], off.reshape(len(rows), -1, 3), method, rtol, sc)
        for r, u in zip(rows, used):
            methods[r].append(u)
        return f[..., 2].reshape(len(rows), len(ks), P), est

    def spread(rows, est, s):
        e_full, s_full = np.zeros(D), np.zeros((D, P))
        e_full[rows], s_full[rows] = est, s
        return e_full, s_full

    # the nearest pairs first: they set the scale for dropping and for estimates
    ref = {}
    for name, spec, dz, part in families[:2]:
        f0, est0 = run(everyone, spec, dz, [0])
        results[name][:, 0] = f0[:, 0]
        ref[part] = np.abs(f0[:, 0])
        ests[part].append((est0, ref[part] * w_max[0]))

    # candidate terms and their bounds relative to the part's reference force, per row
    cands = sorted((name, int(kk)) for name, *_ in families for kk in k if name == "lower wall" or kk > 0)
    spec_of = {f[0]: f for f in families}
    rel = np.empty((D, len(cands)))
    for col, (name, kk) in enumerate(cands):
        _, spec, dz, part = spec_of[name]
        with np.errstate(divide="ignore", invalid="ignore"):
            rel[:, col] = np.max(w_max[kk] * _far_bound_rows(spec, mi, np.hypot(kk * pitch[:, None], dz))
                                 / ref[part], axis=1)
    # the drop rule per part: smallest bounds first while their sum stays <= drop_tol (a
    # stable sort, so ties go in (name, k) order)
    dropped = np.zeros((D, len(cands)), bool)
    total = {}
    for part in ("membrane", "wall"):
        cols = np.array([i for i, (name, _) in enumerate(cands) if spec_of[name][3] == part], int)
        r = rel[:, cols]
        order = np.argsort(r, axis=1, kind="stable")
        rs = np.take_along_axis(r, order, axis=1)
        take = np.logical_and.accumulate(np.isfinite(rs) & (np.cumsum(rs, axis=1) <= drop_tol), axis=1)
        drop_part = np.zeros_like(take)
        np.put_along_axis(drop_part, order, take, axis=1)
        dropped[:, cols] = drop_part
        total[part] = np.sum(np.where(take, rs, 0.0), axis=1)

    for name, spec, dz, part in families:
        cols = [i for i, (nm, _) in enumerate(cands) if nm == name]
        ks_all = np.array([cands[i][1] for i in cols], int)
        if not len(cols):
            continue
        kept = ~dropped[:, cols]
        patterns: dict[bytes, list[int]] = {}
        for d in range(D):
            patterns.setdefault(kept[d].tobytes(), []).append(d)
        for rows_list in patterns.values():
            rows = np.array(rows_list)
            ks = ks_all[kept[rows[0]]]
            if not len(ks):
                continue
            f, est = run(rows, spec, dz[rows], ks, scale=ref[part][rows])
            results[name][rows[:, None], ks[None, :]] = f
            scale_abs = np.maximum(np.abs(f), ref[part][rows][:, None, :])
            ests[part].append(spread(rows, est, (w_max[ks][None, :, None] * scale_abs).sum(axis=1)))

    def curve(part: str, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        names = [f[0] for f in families if f[3] == part]
        # an explicit sum over k (not a matmul): the same operations for a row whatever D is
        fz = np.zeros((D, P))
        for nm in names:
            for kk in k:
                fz = fz + weights[kk] * results[nm][:, kk]
        # each term's error <= its estimate x max(|F_k|, ref); summed with the
        # weights, plus the dropped terms' bound
        err = sum(e[:, None] * s for e, s in ests[part]) + total[part][:, None] * ref[part]
        with np.errstate(divide="ignore", invalid="ignore"):
            rel_err = np.where(np.abs(fz) > 0, err / np.abs(fz), np.inf)
        return fz, np.maximum(np.max(rel_err, axis=1), 1e-15)

    parts = {(part, which): curve(part, w) for part in ("membrane", "wall")
             for which, w in (("central", w_central), ("mean", w_mean))}
    out = []
    for d in range(D):
        used = "+".join(dict.fromkeys(methods[d]))
        zd = _ro(z[d])

        def fc(part, which, d=d, used=used, zd=zd):
            fz, est = parts[(part, which)]
            sign = -1.0 if part == "membrane" else 1.0
            return ForceCurve(x=zd, force=_ro(sign * fz[d]), fz=_ro(fz[d]), method=used,
                              rel_error_estimate=float(est[d]), kind="z")

        order = sorted((rel[d, i], cands[i]) for i in range(len(cands)) if dropped[d, i])
        out.append(ArrayForces(
            z=zd, central_membrane=fc("membrane", "central"), mean_membrane=fc("membrane", "mean"),
            central_wall=fc("wall", "central"), mean_wall=fc("wall", "mean"), central_index=c,
            dropped=tuple(f"{nm} k={kk} (weight central {w_central[kk]:g}, mean {w_mean[kk]:g})"
                          for _, (nm, kk) in order),
            drop_bound=float(max(total["membrane"][d], total["wall"][d]))))
    return out
