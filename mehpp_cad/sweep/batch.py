"""Screen many designs at once: the steps of `screen.screen`, vectorised across designs.

`screen_rows(designs)` returns, for each design, the flattened `ScreenResult.to_dict()`
(see `flatten`) that `screen(design)` would give, to rounding (tested to 1e-9
relative on random designs). What is shared and what is vectorised:

- force curves: `magnet_curves` runs the real array scene
  (`magnets.scenes.array_forces`) once per magnet *geometry* -- shapes, sizes,
  count, pitch and the heights z_in, z_out, z1 -- with unit polarizations,
  kept in a per-process LRU cache. Every force in the scene is
  proportional to J_source J_target (closed forms and far-field bounds alike;
  the far-term drop rule compares forces of one part, so its decisions do not
  depend on J), so the closing curve of a design is J_in^2 times the cached
  one and the opening curve J_in J_out times. Sweeping grades, membrane
  modulus, lumen width or printer reuses the curves.
- fits p = k/d^3 (closed form k = sum u / sum u^2 on relative error), the
  free-exponent fits (log-space least squares, closed form), a_mi, a_mo,
  a_crit: numpy over the chunk.
- the right section's loop for the power law: from `model.extrema` and p*
  at the contacts, following `hysteresis._Tracer`'s rules (see `_loops`):
  with the default pressure range (beyond every switching pressure) the
  reported cycle is the periodic one, whose switching pressures are always
  p* at a contact or at an extremum; the loop area is the closed path
  integral with p*'s antiderivative; landing points of jumps on a branch by
  vectorised bisection.
- the left section (no magnets, p* = 1 - z) and the two-section sequence in
  closed form.

Fallback to `screen()` per design: non-closed-form geometry (mixed shapes,
cylinder arrays with more than one magnet, which `auto` computes by surface
quadrature), `hifi=True`, a force method other than "auto", an inflection
(a = a_crit to 1e-12) inside the contact range, a piece pattern of p* that
does not match the extrema (rounding at a double root), or non-positive
pressures (the fit would reject them: screen raises the BadInput).
"""

from __future__ import annotations

import dataclasses
import json
import math
from types import SimpleNamespace
from typing import Any, Sequence

import numpy as np

from .. import model
from ..design import Design
from ..lru import BoundedCache
from ..screen import Z_SAMPLES

__all__ = ["screen_rows", "flatten", "curve_cache_info", "clear_curve_cache", "batch_applies"]

#: (closing, opening, method, estimate) per magnet geometry, at J = 1 T
_CURVES = BoundedCache(4096)


def flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested to_dict -> {"right.p_close_kpa": ..}; lists become JSON text."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        elif isinstance(v, (list, tuple)):
            out[key] = json.dumps(list(v))
        else:
            out[key] = v
    return out


def curve_cache_info() -> dict[str, int]:
    """Hits, misses and size of the per-process force-curve cache."""
    return _CURVES.info()


def clear_curve_cache() -> None:
    _CURVES.clear()


def batch_applies(design: Design) -> bool:
    """True when the closed forms cover every pair of the design's array."""
    mi, mo = design.inner, design.outer
    if mi.shape == mo.shape == "cuboid":
        return True
    return mi.shape == mo.shape == "cylinder" and mi.count == 1


def _geometry_key(design: Design) -> tuple:
    g, mi, mo = design.geometry, design.inner, design.outer
    return (mi.shape, mi.dimensions, mo.shape, mo.dimensions, mi.count, mi.pitch,
            float(g.z_in), float(g.z_out), float(g.z1))


def _unit_curves(design: Design, rtol: float) -> tuple[np.ndarray, np.ndarray, str, float]:
    """(closing, opening) force curves of the design's geometry at J = 1 T, cached."""
    key = _geometry_key(design) + (float(rtol),)
    hit = _CURVES.get(key)
    if hit is not None:
        return hit
    from ..magnets.engine import clear_cache
    from ..screen import magnet_curves

    # the engine's cache rounds lengths to 1 pm: a near-identical geometry computed
    # earlier would be returned instead; emptying it keeps the curves a pure
    # function of the exact geometry (identical tables however points are chunked)
    clear_cache()

    unit = dataclasses.replace(
        design, inner=dataclasses.replace(design.inner, polarization=1.0),
        outer=dataclasses.replace(design.outer, polarization=1.0))
    c = magnet_curves(unit, "auto", rtol)
    value = (np.asarray(c.closing, float), np.asarray(c.opening, float), c.method,
             float(c.rel_error_estimate))
    return _CURVES.put(key, value)


def _screen_row(design: Design, rtol: float, hifi: bool) -> dict[str, Any]:
    from ..magnets.engine import clear_cache
    from ..screen import screen

    clear_cache()  # see _unit_curves: a pure function of the design
    return flatten(screen(design, method="auto", rtol=rtol, hifi=hifi).to_dict())


def screen_rows(designs: Sequence[Design], rtol: float = 1e-3, hifi: bool = False,
                safety_factor: float = 1.2) -> list[dict[str, Any]]:
    """Flattened screen results of many designs, in order; see the module docstring.

    A design that screen() rejects raises its BadInput here as well: callers
    that must not stop (the sweep) screen such designs one by one.
    """
    n = len(designs)
    rows: list[dict[str, Any] | None] = [None] * n
    todo = []
    for i, d in enumerate(designs):
        if hifi or not batch_applies(d):
            rows[i] = _screen_row(d, rtol, hifi)
        else:
            todo.append(i)
    if todo:
        fast = _batch([designs[i] for i in todo], rtol, safety_factor)
        for i, row in zip(todo, fast):
            rows[i] = row if row is not None else _screen_row(designs[i], rtol, False)
    return rows  # type: ignore[return-value]


# --------------------------------------------------------------------------- forces across designs

def _pair(shape: str, dims_s: tuple, dims_t: tuple, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form force (N, 3) at J = 1 T and its relative error (N,), as engine._analytic."""
    if shape == "cuboid":
        from ..magnets.analytic_cuboid import cuboid_force_with_error

        f, err = cuboid_force_with_error(dims_s, dims_t, 1.0, 1.0, offsets)
        return np.asarray(f, float).reshape(-1, 3), np.asarray(err, float).reshape(-1)
    from ..magnets.analytic_cylinder import cylinder_axial_force_with_error

    fz, err = cylinder_axial_force_with_error(dims_s[0], dims_s[1], dims_t[0], dims_t[1], 1.0, 1.0,
                                              offsets[:, 2])
    out = np.zeros((len(offsets), 3))
    out[:, 2] = np.asarray(fz, float).reshape(-1)
    return out, np.asarray(err, float).reshape(-1)


def _group_curves(reps: list[Design], rtol: float) -> list[tuple[np.ndarray, np.ndarray, str, float]]:
    """`magnet_curves(d, "auto", rtol)` at J = 1 for designs of one magnet family, vectorised.

    Mirrors `magnets.scenes._array_pass` with closed forms: the nearest pairs
    set the reference forces, far terms are dropped by the same rule (their
    rigorous bound summed, in increasing order, up to drop_tol = rtol / 10),
    and the error estimates are combined the same way; only the mean curves
    are formed. `auto`'s refinement passes change nothing for closed forms.
    """
    from ..magnets.scenes import far_bound

    unit = [dataclasses.replace(d, inner=dataclasses.replace(d.inner, polarization=1.0),
                                outer=dataclasses.replace(d.outer, polarization=1.0)) for d in reps]
    mi, mo = unit[0].inner, unit[0].outer
    n, pitch = mi.count, mi.pitch
    dims_i, dims_o = tuple(float(v) for v in mi.dimensions), tuple(float(v) for v in mo.dimensions)
    D, P = len(unit), Z_SAMPLES
    z = np.empty((D, P))
    z1 = np.empty(D)
    for i, d in enumerate(unit):
        g = d.geometry
        z[i] = np.linspace(g.z_in, g.z_out, Z_SAMPLES)
        z1[i] = g.z1
    drop_tol = rtol / 10
    k = np.arange(n)
    c = n // 2
    w_central = np.array([sum(1 for j in range(n) if abs(c - j) == kk) for kk in k], float)
    w_mean = np.where(k == 0, 1.0, 2.0 * (n - k) / n)
    w_max = np.maximum(w_central, w_mean)
    families = [("membrane", mi, dims_i, 2 * z, "membrane"),
                ("upper wall", mo, dims_o, z - z1[:, None], "wall"),
                ("lower wall", mo, dims_o, z + z1[:, None], "wall")]

    def forces(dims_s, dz, ks):
        off = np.zeros((D, len(ks), P, 3))
        off[..., 0] = np.asarray(ks, float)[None, :, None] * pitch
        off[..., 2] = dz[:, None, :]
        f, err = _pair(mi.shape, dims_s, dims_i, off.reshape(-1, 3))
        return f.reshape(D, len(ks), P, 3), err.reshape(D, len(ks), P)

    results = {name: np.zeros((D, n, P)) for name, *_ in families}
    ests: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {"membrane": [], "wall": []}
    ref = {}
    for name, spec, dims, dz, part in families[:2]:
        f0, e0 = forces(dims, dz, [0])
        results[name][:, 0] = f0[:, 0, :, 2]
        ref[part] = np.abs(f0[:, 0, :, 2])
        est0 = np.maximum(np.max(e0.reshape(D, -1), axis=1, initial=0.0), 1e-16)
        ests[part].append((est0, ref[part] * w_max[0]))

    # the drop rule, design by design (a few candidates each)
    rel = {}
    for name, spec, dims, dz, part in families:
        for kk in k:
            if name != "lower wall" and kk == 0:
                continue
            dist = np.hypot(kk * pitch, dz)
            rel[(name, int(kk))] = np.max(w_max[kk] * far_bound(spec, mi, dist) / ref[part], axis=1)
    part_of = {f[0]: f[4] for f in families}
    keep = {name: np.ones((D, n), bool) for name in results}
    total = {"membrane": np.zeros(D), "wall": np.zeros(D)}
    for i in range(D):
        cands = sorted((float(r[i]), name, kk) for (name, kk), r in rel.items())
        tot = {"membrane": 0.0, "wall": 0.0}
        for r, name, kk in cands:
            part = part_of[name]
            if not math.isfinite(r) or tot[part] + r > drop_tol:
                continue
            tot[part] += r
            keep[name][i, kk] = False
        total["membrane"][i], total["wall"][i] = tot["membrane"], tot["wall"]

    for name, spec, dims, dz, part in families:
        ks = [int(kk) for kk in k if name == "lower wall" or kk > 0]
        if not ks:
            continue
        f, err = forces(dims, dz, ks)
        kept = keep[name][:, ks]                                   # (D, len(ks))
        fz = f[..., 2]
        results[name][:, ks] = np.where(kept[:, :, None], fz, 0.0)
        norm = np.linalg.norm(f, axis=-1)
        scale = ref[part][:, None, :]
        with np.errstate(invalid="ignore", divide="ignore"):
            e = np.where(norm > 0, err * norm / np.maximum(norm, scale), err)
        e = np.where(kept[:, :, None], e, 0.0)
        est = np.maximum(np.max(e.reshape(D, -1), axis=1, initial=0.0), 1e-16)
        est = np.where(kept.any(axis=1), est, 0.0)
        scale_abs = np.maximum(np.abs(fz), scale)
        s = np.sum(np.where(kept[:, :, None], w_max[ks][None, :, None] * scale_abs, 0.0), axis=1)
        ests[part].append((est, s))

    def curve(part: str) -> tuple[np.ndarray, np.ndarray]:
        names = [f[0] for f in families if f[4] == part]
        fz = sum(np.einsum("k,dkp->dp", w_mean, results[nm]) for nm in names)
        err = sum(e[:, None] * s for e, s in ests[part]) + total[part][:, None] * ref[part]
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(np.abs(fz) > 0, err / np.abs(fz), np.inf)
        return fz, np.maximum(np.max(r, axis=1), 1e-15)

    fm, em = curve("membrane")
    fw, ew = curve("wall")
    est = np.maximum(em, ew)
    return [(-fm[i], fw[i], "analytic", float(est[i])) for i in range(D)]


def _family_key(d: Design) -> tuple:
    mi, mo = d.inner, d.outer
    return (mi.shape, mi.dimensions, mo.shape, mo.dimensions, mi.count, mi.pitch)


def _prefetch_curves(designs: Sequence[Design], rtol: float) -> None:
    """Fill the curve cache for every geometry of `designs` not in it, vectorised per family."""
    missing: dict[tuple, Design] = {}
    for d in designs:
        key = _geometry_key(d) + (float(rtol),)
        if key not in _CURVES and key not in missing:
            missing[key] = d
    groups: dict[tuple, list[tuple[tuple, Design]]] = {}
    for key, d in missing.items():
        groups.setdefault(_family_key(d), []).append((key, d))
    for members in groups.values():
        curves = _group_curves([d for _, d in members], rtol)
        for (key, _), value in zip(members, curves):
            _CURVES.put(key, (np.asarray(value[0]), np.asarray(value[1]), value[2], value[3]))
            _CURVES.misses += 1  # computed here rather than looked up one by one


# --------------------------------------------------------------------------- the vectorised path

def _fits(d: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
    """fit_power_law(n=3) and fit_free_exponent row-wise; d, p of shape (D, P)."""
    u = 1.0 / (d**3 * p)
    k = np.sum(u, axis=1) / np.sum(u * u, axis=1)
    out = {"k": k}
    out["rel"], out["r2"] = _quality(k, 3.0, d, p)
    x, y = np.log(d), np.log(p)
    xm, ym = x.mean(axis=1, keepdims=True), y.mean(axis=1, keepdims=True)
    slope = np.sum((x - xm) * (y - ym), axis=1) / np.sum((x - xm) ** 2, axis=1)
    intercept = ym[:, 0] - slope * xm[:, 0]
    fn, fk = -slope, np.exp(intercept)
    out["free_n"], out["free_k"] = fn, fk
    out["free_rel"], _ = _quality(fk, fn, d, p)
    out["d_min"], out["d_max"] = d.min(axis=1), d.max(axis=1)
    return out


def _quality(k, n, d, p):
    k = np.asarray(k)[:, None]
    n = np.asarray(n)[:, None] if np.ndim(n) else n
    fit = k / d**n
    rel = np.max(np.abs(fit / p - 1.0), axis=1)
    ss_tot = np.sum((p - p.mean(axis=1, keepdims=True)) ** 2, axis=1)
    ss_res = np.sum((p - fit) ** 2, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r2 = np.where(ss_tot > 0, 1.0 - ss_res / np.where(ss_tot > 0, ss_tot, 1.0),
                      np.where(ss_res == 0, 1.0, 0.0))
    return rel, r2


def _p(z, a_mi, a_mo, z1):
    return 1.0 - z + a_mo / (z1 - z) ** 3 - a_mi / (8.0 * z**3)


def _dp(z, a_mi, a_mo, z1):
    return -1.0 + 3.0 * a_mo / (z1 - z) ** 4 + 3.0 * a_mi / (8.0 * z**4)


def _antiderivative(z, a_mi, a_mo, z1):
    return z - 0.5 * z * z + a_mo / (2.0 * (z1 - z) ** 2) + a_mi / (16.0 * z * z)


def _root_decreasing(target, lo, hi, a_mi, a_mo, z1):
    """z in [lo, hi] with p*(z) = target, p* decreasing there (vectorised bisection)."""
    lo, hi = lo.copy(), hi.copy()
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        above = _p(mid, a_mi, a_mo, z1) > target   # root lies right of mid
        new_lo, new_hi = np.where(above, mid, lo), np.where(above, hi, mid)
        if np.array_equal(new_lo, lo) and np.array_equal(new_hi, hi):
            break
        lo, hi = new_lo, new_hi
    return 0.5 * (lo + hi)


def _loops(a_mi, a_mo, z1, z_in, z_out) -> dict[str, np.ndarray]:
    """The right section's periodic cycle for the power law, vectorised.

    Pieces of p* on [z_in, z_out] (I increasing, D decreasing = stable) and the
    tracer's rules (raise from the outer stop, lower from inner contact):
      D:   closes smoothly at p(z_in), opens at p(z_in); no jump.
      I:   closes by a jump at p(z_out), opens by a jump at p(z_in): latching.
      ID:  closes at p(z_max) (branch end -> inner), opens at p(z_in).
      DI:  closes at p(z_in) if p(z_in) >= p(z_out) (lands on the branch) else
           at p(z_out); opens at p(z_in); jump from the branch end at p(z_min).
      IDI: closes at p(z_max) if p(z_max) >= p(z_out) else at p(z_out); opens at
           p(z_in); latching iff both jumps are contact to contact
           (p(z_max) < p(z_out) and p(z_min) > p(z_in)).
    `ok` is False where the case is not covered (fallback to screen()).
    """
    ext = model.extrema(a_mi, a_mo, z1)
    zM, zm = np.asarray(ext.z_max), np.asarray(ext.z_min)
    M_in = np.asarray(ext.has_max) & (z_in < zM) & (zM < z_out)
    m_in = np.asarray(ext.has_min) & (z_in < zm) & (zm < z_out)
    infl_in = np.asarray(ext.inflection) & (z_in < zM) & (zM < z_out)
    # M and m in range, the max left of the min (always, see model.Extrema)
    zM_ = np.where(M_in, zM, z_in)
    zm_ = np.where(m_in, zm, z_out)
    pi, po = _p(z_in, a_mi, a_mo, z1), _p(z_out, a_mi, a_mo, z1)
    pM, pm = _p(zM_, a_mi, a_mo, z1), _p(zm_, a_mi, a_mo, z1)

    def dec(a, b):
        return _dp(0.5 * (a + b), a_mi, a_mo, z1) < 0

    none = ~M_in & ~m_in
    pat_D = none & dec(z_in, z_out)
    pat_I = none & ~pat_D
    pat_ID = M_in & ~m_in
    pat_DI = ~M_in & m_in
    pat_IDI = M_in & m_in
    ok = ~infl_in
    # the tracer reads the piece directions at the midpoints: they must match the pattern
    ok &= np.where(pat_ID, ~dec(z_in, zM_) & dec(zM_, z_out), True)
    ok &= np.where(pat_DI, dec(z_in, zm_) & ~dec(zm_, z_out), True)
    ok &= np.where(pat_IDI, ~dec(z_in, zM_) & dec(zM_, zm_) & ~dec(zm_, z_out), True)

    p_open = pi.copy()
    p_close = np.select([pat_D, pat_I, pat_ID, pat_DI, pat_IDI],
                        [pi, po, pM, np.where(pi >= po, pi, po), np.where(pM >= po, pM, po)])
    latching = pat_I | (pat_IDI & (pM < po) & (pm > pi))
    cls = np.where(pat_D, "no_hysteresis", np.where(latching, "latching", "hysteresis_interior_branch"))

    # loop area: the closed integral of p dz along the cycle
    P = lambda z: _antiderivative(z, a_mi, a_mo, z1)  # noqa: E731
    area = np.zeros_like(pi)
    # I
    area = np.where(pat_I, (pi - po) * (z_out - z_in), area)
    # ID: raise along piece 1 to z_max, jump to inner; lower: jump from z_in at p(z_in)
    r_id = _root_decreasing(pi, zM_, z_out * np.ones_like(pi), a_mi, a_mo, z1)
    land_id = po <= pi
    a_id = (P(zM_) - P(z_out) + pM * (z_in - zM_)
            + np.where(land_id, pi * (r_id - z_in) + P(z_out) - P(r_id), pi * (z_out - z_in)))
    area = np.where(pat_ID, a_id, area)
    # DI: raise: jump from z_out at p(z_out) onto piece 0 (or inner); lower along piece 0
    r_di = _root_decreasing(po, z_in * np.ones_like(pi), zm_, a_mi, a_mo, z1)
    land_di = pi >= po
    a_di = (np.where(land_di, po * (r_di - z_out) + P(z_in) - P(r_di), po * (z_in - z_out))
            + P(zm_) - P(z_in) + pm * (z_out - zm_))
    area = np.where(pat_DI, a_di, area)
    # IDI
    r1 = _root_decreasing(po, zM_, zm_, a_mi, a_mo, z1)
    r2 = _root_decreasing(pi, zM_, zm_, a_mi, a_mo, z1)
    up_land, down_land = pM >= po, pm <= pi
    a_idi = (np.where(up_land, po * (r1 - z_out) + P(zM_) - P(r1) + pM * (z_in - zM_),
                      po * (z_in - z_out))
             + np.where(down_land, pi * (r2 - z_in) + P(zm_) - P(r2) + pm * (z_out - zm_),
                        pi * (z_out - z_in)))
    area = np.where(pat_IDI, a_idi, area)
    # a jump landing exactly on a contact (equal switching pressures) changes the
    # tracer's jump kinds: leave those measure-zero cases to screen()
    ok &= ~((pat_ID & (po == pi)) | (pat_DI & (pi == po)) | (pat_IDI & ((pM == po) | (pm == pi))))
    zero = np.where(p_close <= 0, "closed", np.where(p_open > 0, "open", "bistable"))
    return {"p_close": p_close, "p_open": p_open, "classification": cls, "area": np.abs(area),
            "zero_state": zero, "ok": ok}


_TIE = "both sections switch at the same pressure: no ordering, no net flow"
_REVERSED = ("the section that closes first opens last: the stroke's flow is reversed on "
             "depressurising, no net flow")


def _reason(first: str, second: str) -> str:
    return (f"{first} closes first and opens first: closing, {second} then squeezes the fluid "
            f"out on its far side; opening, {first} refills from its side while {second} is "
            f"still closed: net flow {first} to {second}")


def _sequence(rc: float, ro: float, lc: float, lo: float, scale: float, sf: float) -> dict[str, Any]:
    """two_section_sequence for one design (physical pressures, Pa); mirrors its rules."""
    close_order = ["left", "right"] if lc <= rc else ["right", "left"]
    open_order = ["left", "right"] if lo >= ro else ["right", "left"]
    tie = lc == rc or lo == ro
    peristaltic = (not tie) and close_order[0] == open_order[0]
    direction = "none"
    if peristaltic:
        direction = "left_to_right" if close_order[0] == "left" else "right_to_left"
    reason = _TIE if tie else (_reason(*close_order) if peristaltic else _REVERSED)
    p_c, p_o = max(lc, rc), min(lo, ro)
    c, h = 0.5 * (p_c + p_o), 0.5 * (p_c - p_o)
    if h <= 0:
        h = 0.05 * max(abs(c), scale)
    return {"peristaltic": peristaltic, "direction": direction, "closing_order": close_order,
            "opening_order": open_order, "reason": reason,
            "p_high": c + sf * h, "p_low": c - sf * h}


def _batch(designs: Sequence[Design], rtol: float, sf: float) -> list[dict[str, Any] | None]:
    from ..fit import PowerLawFit
    from ..membrane import membrane_stiffness
    from ..screen import screen_warnings, summary_dict

    D = len(designs)
    _prefetch_curves(designs, rtol)
    geo = [d.geometry for d in designs]
    z = np.empty((D, Z_SAMPLES))
    closing = np.empty((D, Z_SAMPLES))
    opening = np.empty((D, Z_SAMPLES))
    methods, ests = [], np.empty(D)
    area = np.empty(D)
    z1 = np.empty(D)
    for i, (d, g) in enumerate(zip(designs, geo)):
        z[i] = np.linspace(g.z_in, g.z_out, Z_SAMPLES)
        cm, co, used, est = _unit_curves(d, rtol)
        ji, jo = d.inner.polarization, d.outer.polarization
        closing[i] = (ji * ji) * cm
        opening[i] = (ji * jo) * co
        methods.append(used)
        ests[i] = est
        area[i] = d.inner.pitch * g.lumen_width
        z1[i] = g.z1
    p_mi = closing / area[:, None]
    p_mo = opening / area[:, None]
    d_mi = 2 * z
    d_mo = z1[:, None] - z
    good = (np.all(p_mi > 0, axis=1) & np.all(p_mo > 0, axis=1) & np.all(d_mo > 0, axis=1)
            & np.all(np.isfinite(p_mi), axis=1) & np.all(np.isfinite(p_mo), axis=1))
    safe_mi = np.where(good[:, None], p_mi, 1.0)
    safe_mo = np.where(good[:, None], p_mo, 1.0)
    with np.errstate(all="ignore"):
        fmi = _fits(d_mi, safe_mi)
        fmo = _fits(np.where(good[:, None], d_mo, 1.0), safe_mo)
    stiff = [membrane_stiffness(d) for d in designs]
    k_e = np.array([s.k_e for s in stiff])
    z0 = np.array([g.z0 for g in geo])
    a_mi = fmi["k"] / (k_e * z0**4)
    a_mo = fmo["k"] / (k_e * z0**4)
    nd_zin = np.array([g.z_in / g.z0 for g in geo])
    nd_zout = np.array([g.z_out / g.z0 for g in geo])
    nd_z1 = np.array([g.z1 / g.z0 for g in geo])
    good &= (a_mi > 0) & np.isfinite(a_mi) & (a_mo >= 0) & np.isfinite(a_mo)
    a_mi_s, a_mo_s = np.where(good, a_mi, 1.0), np.where(good, a_mo, 1.0)
    a_crit = np.asarray(model.a_crit(a_mo_s / a_mi_s, nd_z1), dtype=float)
    loops = _loops(a_mi_s, a_mo_s, nd_z1, nd_zin, nd_zout)
    good &= loops["ok"]
    scale = k_e * z0
    left_p = 1.0 - nd_zin   # p* of the magnet-free section at z_in: it closes and opens there

    out: list[dict[str, Any] | None] = []
    for i, d in enumerate(designs):
        if not good[i]:
            out.append(None)
            continue
        s = float(scale[i])
        rc, ro = float(loops["p_close"][i]), float(loops["p_open"][i])
        lp = float(left_p[i])
        seq = _sequence(s * rc, s * ro, s * lp, s * lp, s, sf)
        fits = {}
        for name, f in (("mi", fmi), ("mo", fmo)):
            cube = PowerLawFit(k=float(f["k"][i]), n=3.0, max_rel_error=float(f["rel"][i]),
                               r_squared=float(f["r2"][i]), d_min=float(f["d_min"][i]),
                               d_max=float(f["d_max"][i]))
            free = PowerLawFit(k=float(f["free_k"][i]), n=float(f["free_n"][i]),
                               max_rel_error=float(f["free_rel"][i]), r_squared=0.0,
                               d_min=cube.d_min, d_max=cube.d_max)
            fits[name] = (cube, free)
        st = stiff[i]
        row = summary_dict(
            d, st, float(area[i]), fits=fits,
            a_mi=float(a_mi[i]), a_mo=float(a_mo[i]), a_crit=float(a_crit[i]),
            right=(rc, ro, float(loops["area"][i])), left=(lp, lp),
            classification=str(loops["classification"][i]),
            zero_pressure_state=str(loops["zero_state"][i]),
            pressure_scale=s, sequence=seq, safety_factor=sf,
            force_method=methods[i], force_rel_error_estimate=float(ests[i]),
            warnings=screen_warnings(*(SimpleNamespace(cube=c, free=fr) for c, fr in
                                       (fits["mi"], fits["mo"])), st),  # type: ignore[arg-type]
        )
        out.append(flatten(row))
    return out
