"""The pump's verdict from the section mechanics: wall law p(z) -> loops -> sequence -> controller.

For each design: the net magnet force per unit channel length on the upper
membrane magnet, f(z) = (opening - closing force per magnet) / pitch (N/m,
outward positive; from the force engine's array curves), enters the chosen
section model (`section.models`) as a load on the magnet inclusion, which
gives the right section's equilibrium chamber pressure p_R(z); the left
section (no magnets, no pockets) gives p_L(z). Each curve's hysteresis loop
(`loops.sampled_loops`: a spline through the samples, vectorised across
designs; the tracer `hysteresis_loop` for the plotted path) gives the
closing and opening pressures, and `sequence_arrays` the peristaltic
verdict and the controller's two levels. Where a model's equilibrium path
folds before a contact (the tube collapsing around a magnet that its wall
magnet holds), the loop runs on the reached heights and the note says that
the switching pressure at that end is a bound; where the model locates the
fold (the FE: its arc-length turning point; the frame: its re-traced gap,
`frame.frame_section_folds`), the loop ends at that point, so a fold's
pressure does not depend on where the height grid falls.

Pressure scale. Loops are traced on p / (k_s z0), z / z0 with k_s the secant
stiffness of the right section's wall without magnet forces (the magnet
sitting in its pocket as an inclusion) over the closing travel,
k_s = p_el(z_in) / (z0 - z_in): the linear spring that agrees with the
section model at lumen closure, for the membrane that carries the magnets.
It defines the paper's a = k/(k_s z0^4) when the screen compares the
paper's criterion with the section model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Sequence

import numpy as np

from .design import Design
from .errors import BadInput, InternalError, raise_first_error
from .hysteresis import Loop, SampledCurve, SequenceArrays, SequenceVerdict, hysteresis_loop, sequence_arrays
from .loops import LoopArrays, LoopSummary, sampled_loops
from .section.geometry import CrossSection, SectionGeometry, Support, section_geometry
from .section.models import (SectionModel, resolve_model, section_prefix_reach, section_reach,
                             section_reach_folds)

__all__ = ["SectionVerdict", "VerdictTable", "section_verdicts", "section_verdicts_or_errors",
           "section_verdict_table", "section_verdict", "rest_departures",
           "net_force_per_length", "net_force_at", "calibrated_modulus"]


@dataclass(frozen=True)
class SectionVerdict:
    """One design's verdict from its section curves (SI: m, Pa).

    z: tracked heights; p_right, p_left: equilibrium chamber pressures (0 where
    not reached); right, left: the loops' numbers in units of
    pressure_scale = k_secant z0 (heights in z0); sequence: the two-section
    verdict with the controller levels (Pa); right_range, left_range: the
    heights (m) the model's path reached (all of [z_in, z_out] unless it
    folds); notes: what a user must know about those ends; right_folds,
    left_folds: the located fold points (z m, p Pa) that end a path between
    two heights (the FE's or the frame's), part of its loop (`path`).
    """

    model: SectionModel
    support: Support
    z: np.ndarray
    p_right: np.ndarray
    p_left: np.ndarray
    k_secant: float
    pressure_scale: float
    right: LoopSummary
    left: LoopSummary
    sequence: SequenceVerdict
    right_range: tuple[float, float]
    left_range: tuple[float, float]
    notes: tuple[str, ...]
    right_folds: tuple[tuple[float, float], ...] = ()
    left_folds: tuple[tuple[float, float], ...] = ()

    def path(self, side: str) -> tuple[np.ndarray, np.ndarray]:
        """The reached path of the 'right' or 'left' section: heights (m) and pressures (Pa),
        the reached grid heights with the located fold points that end it."""
        if side == "right":
            return _reached_path(self.z, self.p_right, self.right_range, self.right_folds)
        return _reached_path(self.z, self.p_left, self.left_range, self.left_folds)

    def kpa(self, p_star: float | None) -> float | None:
        """A loop pressure (units of pressure_scale) in kPa."""
        return None if p_star is None else p_star * self.pressure_scale / 1e3

    def _traced(self, side: str) -> Loop:
        z, p = self.path(side)
        zs = z / self._z0
        return hysteresis_loop(SampledCurve(zs, p / self.pressure_scale), float(zs[0]), float(zs[-1]))

    @property
    def _z0(self) -> float:
        """z0 (m): pressure_scale = k_secant z0."""
        return self.pressure_scale / self.k_secant

    @cached_property
    def right_loop(self) -> Loop:
        """The right section's traced cycle (units z0, pressure_scale), for plots and tables."""
        return self._traced("right")

    @cached_property
    def left_loop(self) -> Loop:
        """The left section's traced cycle."""
        return self._traced("left")


def net_force_per_length(design: Design, closing: np.ndarray, opening: np.ndarray) -> np.ndarray:
    """f = (opening - closing) / pitch, N/m, from the mean force per magnet (N, attraction > 0)."""
    return (np.asarray(opening, float) - np.asarray(closing, float)) / design.inner.pitch


def net_force_at(design: Design, curves, z: np.ndarray) -> np.ndarray:
    """`net_force_per_length` (N/m) of the force curves `curves` (a `screen.MagnetCurves`) at
    heights z (m), linear between the curves' samples."""
    return np.interp(z, curves.z, net_force_per_length(design, curves.closing, curves.opening))


def calibrated_modulus(design: Design, model: str | SectionModel | None = None) -> float:
    """E (Pa) fitted to the design's calibration points through its section model."""
    from .section.calibration import fit_modulus

    st = design.stiffness
    if st.calibration_pressure is None or st.calibration_deflection is None:
        raise BadInput("stiffness.calibration_pressure_kpa", None, "the design has no calibration points")
    left = section_geometry(design, with_magnet=False)
    return fit_modulus(_model_for(design, model), left, st.calibration_pressure,
                       st.calibration_deflection).youngs_modulus


def _geometries(design: Design, model: SectionModel) -> tuple[SectionGeometry, SectionGeometry]:
    """(right, left) sections; with calibration points, at the modulus fitted through the model."""
    st = design.stiffness
    right, left = section_geometry(design, with_magnet=True), section_geometry(design, with_magnet=False)
    if st.calibration_pressure is None or st.calibration_deflection is None:
        return right, left
    e_fit = calibrated_modulus(design, model)
    return (section_geometry(design, True, youngs_modulus=e_fit),
            section_geometry(design, False, youngs_modulus=e_fit))


#: a grid height closer than this fraction of its height step to a located fold beyond it gives
#: way to the fold (a spline through two points a hair apart in z would make a spike; dropping the
#: fold instead, as before, ended the loop at the grid height: too_strong's outward fold 1.9 um
#: past a grid height at 2 elements through t closed at 49.70 kPa there, at 51.98 kPa at the fold)
FOLD_MIN_GAP = 0.05


def _reached_path(z: np.ndarray, p: np.ndarray, rng: tuple[float, float],
                  folds: tuple[tuple[float, float], ...]) -> tuple[np.ndarray, np.ndarray]:
    """(z, p) of the grid heights within rng with the fold points added, in increasing z; a grid
    height within FOLD_MIN_GAP of its step from a fold beyond it is left out (the fold ends the path)."""
    sel = (z >= rng[0]) & (z <= rng[1])
    zg, pg = z[sel], p[sel]
    order = np.argsort(zg)
    zg, pg = zg[order], pg[order]
    keep = np.ones(len(zg), bool)
    for zf, _ in folds:
        if len(zg) >= 3 and zf > zg[-1] and zf - zg[-1] < FOLD_MIN_GAP * (zg[-1] - zg[-2]):
            keep[-1] = False
        if len(zg) >= 3 and zf < zg[0] and zg[0] - zf < FOLD_MIN_GAP * (zg[1] - zg[0]):
            keep[0] = False
    zs = np.concatenate([zg[keep], [f[0] for f in folds]])
    ps = np.concatenate([pg[keep], [f[1] for f in folds]])
    order = np.argsort(zs)
    return zs[order], ps[order]


def _used_folds(z: np.ndarray, lo: int, hi: int, folds: np.ndarray) -> tuple[tuple[float, float], ...]:
    """The located fold points (`section_reach_folds`' rows: outward, inward) that lie between the last
    reached height and the next one."""
    out = []
    (zo, po), (zi, pi) = folds
    if hi < len(z) - 1 and math.isfinite(zo) and math.isfinite(po) and z[hi] < zo < z[hi + 1]:
        out.append((float(zo), float(po)))
    if lo > 0 and math.isfinite(zi) and math.isfinite(pi) and z[lo - 1] < zi < z[lo]:
        out.append((float(zi), float(pi)))
    return tuple(out)


def _reached_ranges(z: np.ndarray, reached: np.ndarray, z0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per row of (D, P) heights z: indices (lo, hi) of the contiguous reached samples around
    the sample nearest the rest height z0 (D,), and whether that range can be screened (the
    nearest sample reached and at least 4 samples)."""
    D, P = z.shape
    k0 = np.argmin(np.abs(z - z0[:, None]), axis=1)
    j = np.arange(P)
    gap_below = ~reached & (j < k0[:, None])
    gap_above = ~reached & (j > k0[:, None])
    # lo - 1: the last unreached sample below k0 (lo = 0 if none); hi + 1: the first above
    lo = np.where(gap_below.any(axis=1), P - np.argmax(gap_below[:, ::-1], axis=1), 0)
    hi = np.where(gap_above.any(axis=1), np.argmax(gap_above, axis=1) - 1, P - 1)
    ok = reached[np.arange(D), k0] & (hi - lo + 1 >= 4)
    return lo, hi, ok


def _unreached_error(name: str, model: SectionModel) -> BadInput:
    hint = "a stiffer wall or weaker magnets" if model is SectionModel.FE else \
        "section.model = \"fe\", a stiffer wall or weaker magnets"
    return BadInput("section.model", model.value, f"the {name} section's equilibrium path ends within a "
                    "few samples of the rest height (the wall cannot hold its magnet near rest): this "
                    f"model cannot screen it (try {hint})")


def _fold_notes(name: str, z: np.ndarray, p: np.ndarray, lo: int, hi: int,
                folds: tuple[tuple[float, float], ...] = ()) -> list[str]:
    out = []
    for end, k, nxt, what, bound in ((hi < len(z) - 1, hi, hi + 1, "outer stop", "at least"),
                                     (lo > 0, lo, lo - 1, "lumen closure", "at most")):
        if not end:
            continue
        text = (f"{name} section: the wall's equilibrium path folds between z = {z[k] * 1e3:.3g} and "
                f"{z[nxt] * 1e3:.3g} mm, before the {what} (the tube collapses around the magnet there); ")
        at = [f for f in folds if min(z[k], z[nxt]) < f[0] < max(z[k], z[nxt])]
        if at:
            text += (f"the loop ends at the fold's turning point, z = {at[0][0] * 1e3:.4g} mm, "
                     f"p = {at[0][1] / 1e3:.3g} kPa")
        else:
            text += (f"the loop ends at z = {z[k] * 1e3:.3g} mm, p = {p[k] / 1e3:.3g} kPa, so a "
                     f"switching pressure there is a bound ({bound} that value)")
        out.append(text)
    return out


def _model_for(design: Design, model: str | SectionModel | None) -> SectionModel:
    """The design's section model; `auto` on a circular lumen is the linear ring (the fast frame
    model covers the rectangular lumen only; the FE covers both but is selected explicitly for a
    circular one, also in `mehpp run`: see `cli.run_cmd.verdict_model`)."""
    name = model if model is not None else design.section.model
    if name == "auto" and design.channel.cross_section != "rectangular":
        return SectionModel.LINEAR
    return resolve_model(name)


def _model_groups(models: list[SectionModel], overrides: list, right_geo: list[SectionGeometry]):
    """(model, indices, k_e overrides or None) for each model among the designs."""
    for m in dict.fromkeys(models):
        idx = [i for i, mi in enumerate(models) if mi is m]
        k = None
        if m is SectionModel.LINEAR and any(overrides[i] is not None for i in idx):
            from .section.linear import linear_stiffness

            k = np.array([overrides[i] if overrides[i] is not None else linear_stiffness(right_geo[i])
                          for i in idx])
        yield m, idx, k


def _secants(models: list[SectionModel], right_geo: list[SectionGeometry], overrides: list,
             designs: Sequence[Design], errors: dict[int, Exception],
             notes: dict[int, list[str]], frame: bool | None = None) -> np.ndarray:
    """k_s = p_el(z_in) / (z0 - z_in) of each right section's wall without magnet forces (Pa/m);
    NaN, with the reason in errors, where the model cannot give it. frame: True for the frame
    model's designs only, False for the others only, None for all (NaN for those left out).

    Where the magnet-free path folds before the lumen closes and the model locates the fold
    (z_f, p_f), k_s is the secant to it, p_f / (z0 - z_f), and notes[i] says so: the bare wall
    buckles there (too_strong at 6 elements through t: z_f = 1.45 mm, z_in = 1.1 mm, p_f = 18.6 kPa
    where 4 elements reach z_in at 19.8 kPa), which must not refuse a design whose magnet-loaded
    sections trace whole; k_s is only the loops' pressure scale and the paper's k_e.
    """
    k_s = np.full(len(models), np.nan)
    for m, idx, k in _model_groups(models, overrides, right_geo):
        if frame is not None and (m is SectionModel.FRAME) is not frame:
            continue
        geos = [right_geo[i] for i in idx]
        heights = np.array([[g.z_in] for g in geos])
        p, ok, folds = section_reach_folds(m, geos, heights, None, k_e=k)
        for j, i in enumerate(idx):
            z_end, p_end = geos[j].z_in, p[j, 0]
            z_fold, p_fold = folds[j, 1]
            if not ok[j, 0] and math.isfinite(z_fold) and geos[j].z_in < z_fold < geos[j].z0:
                z_end, p_end = z_fold, p_fold
                notes.setdefault(i, []).append(
                    f"the right section's wall without magnet forces folds at z = {z_fold * 1e3:.4g} mm "
                    f"(p = {p_fold / 1e3:.4g} kPa) before the lumen closes at {geos[j].z_in * 1e3:.4g} mm: "
                    "the secant stiffness k_s (the pressure scale, the paper's k_e) is taken to the fold")
            elif not ok[j, 0]:
                why = ""
                if m is SectionModel.FE and geos[j].cross_section is CrossSection.CIRCULAR:
                    from .section.models import fe_path_notes

                    why = "".join(f"; the FE: {t}" for t in fe_path_notes(geos[j], heights[j]))
                errors[i] = BadInput("section.model", m.value, f"design {designs[i].name}: the wall's "
                                     "equilibrium path folds before the lumen closes even without magnet "
                                     f"forces; this model cannot screen it{why}")
                continue
            ks = p_end / (geos[j].z0 - z_end)
            if math.isfinite(ks) and ks <= 0:
                # a tube whose side walls go in first (a lumen taller than it is wide): pressure
                # lifts the magnet's wall, so it moves inward only under suction
                g = geos[j]
                errors[i] = BadInput("section.model", m.value, f"design {designs[i].name}: the wall "
                                     "without magnet forces moves inward only under suction (p = "
                                     f"{p_end / 1e3:.3g} kPa at z = {z_end * 1e3:.4g} mm): chamber pressure "
                                     "closes this tube another way (its side walls go in first; the "
                                     f"lumen is {2 * g.half_opening * 1e3:.3g} mm tall and "
                                     f"{g.lumen_width * 1e3:.3g} mm wide), so this model cannot screen it")
            elif not math.isfinite(ks):
                errors[i] = InternalError(f"section model {m.value} gave a non-finite wall stiffness "
                                          f"{ks} Pa/m for design {designs[i].name}")
            else:
                k_s[i] = ks
    return k_s


def _short_wall_note(model: SectionModel, geom: SectionGeometry) -> list[str]:
    """The frame's warning where its beam model of the wall beside the magnet does not hold
    (`frame.FrameDomain.SHORT_WALL`); nothing for the other models or domains."""
    if model is not SectionModel.FRAME:
        return []
    from .section.frame import SHORT_WALL, short_wall_thicknesses

    short = short_wall_thicknesses(geom)
    if short is None:
        return []
    return [f"the wall beside the magnet is {short:.2g} wall thicknesses wide (under "
            f"{SHORT_WALL:g}): a squat block, which the frame's beam model does not hold; its error bar is "
            "that of the bench's designs like it (section.model = \"fe\" or --section fe for this design)"]


def _sway_note(design: Design, geom: SectionGeometry, z: np.ndarray, opening: np.ndarray,
               z_end: float) -> list[str]:
    """The 3-D sway estimate's warning of one design (`_sway_notes` with a batch of one)."""
    z = np.asarray(z, float)
    inc = np.array([len(z) >= 2 and bool(np.all(np.diff(z) > 0))])
    return _sway_notes([design], [geom], z[None, :], np.asarray(opening, float)[None, :], [z_end], inc)[0]


def _sway_notes(designs: Sequence[Design], geoms: Sequence[SectionGeometry], z: np.ndarray,
                opening: np.ndarray, z_end: Sequence[float], increasing: np.ndarray) -> list[list[str]]:
    """The 3-D sway estimate's warning of each design where the right section's path ends beyond
    its margin (`section.sway`: the whole tube shifting toward one wall magnet, held only by its
    collars), over rows of heights z (n, P) (m; `increasing`: z increases strictly along the row)
    and the magnets' opening forces (n, P) (N). The pull's slope at z_end is np.interp of
    np.gradient along each row, computed for all rows at once (`_row_gradient`, `_row_interp`:
    the same arithmetic, tested equal)."""
    out: list[list[str]] = [[] for _ in designs]
    rows = [j for j, g in enumerate(geoms)
            if g.cross_section is CrossSection.RECTANGULAR and g.support is Support.FREE_TUBE
            and g.magnet is not None and z.shape[1] >= 2 and increasing[j]]
    if not rows:
        return out
    from .section.sway import tube_sway_margin

    zr = z[rows]
    slope = _row_interp(np.array([z_end[j] for j in rows], float), zr, _row_gradient(opening[rows], zr))
    g = [geoms[j] for j in rows]
    r = tube_sway_margin(*(np.array([getattr(x, a) for x in g], float) for a in
                           ("lumen_width", "half_opening", "thickness", "youngs_modulus", "poisson_ratio")),
                         np.array([designs[j].channel.right_length for j in rows], float),
                         np.array([designs[j].inner.count for j in rows]), slope)
    for k in np.flatnonzero(r.margin < 1.0).tolist():
        j = rows[k]
        out[j] = [f"3-D sway estimate: at the right section's path end (z = {z_end[j] * 1e3:.3g} mm) the wall "
                  f"magnets' pull on the whole tube grows {1 / float(r.margin[k]):.2g}x faster with a shift than "
                  "the tube, bonded at its collars, resists it: the tube may shift bodily toward one wall "
                  "magnet, which this plane model does not hold (an order-of-magnitude estimate, README: "
                  "symmetry)"]
    return out


def _row_gradient(f: np.ndarray, x: np.ndarray) -> np.ndarray:
    """np.gradient(f[i], x[i]) of each row i (n, P >= 2; first-order edges), in one set of array
    operations: a row with equal steps takes numpy's uniform-spacing formula, the others its
    non-uniform one, so each row is what np.gradient gives for it alone (tested bit for bit)."""
    f = np.asarray(f, float)
    dx = np.diff(x, axis=1)
    out = np.empty_like(f)
    if f.shape[1] > 2:
        uniform = np.all(dx == dx[:, :1], axis=1)
        dx1, dx2 = dx[:, :-1], dx[:, 1:]
        a = -(dx2) / (dx1 * (dx1 + dx2))
        b = (dx2 - dx1) / (dx1 * dx2)
        c = dx1 / (dx2 * (dx1 + dx2))
        out[:, 1:-1] = a * f[:, :-2] + b * f[:, 1:-1] + c * f[:, 2:]
        if uniform.any():
            u = np.flatnonzero(uniform)
            out[u, 1:-1] = (f[u, 2:] - f[u, :-2]) / (2. * dx[u, :1])
    out[:, 0] = (f[:, 1] - f[:, 0]) / dx[:, 0]
    out[:, -1] = (f[:, -1] - f[:, -2]) / dx[:, -1]
    return out


def _row_interp(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """np.interp(x[i], xp[i], fp[i]) of each row i (xp increasing along each row), as numpy's C
    loop computes it: the end values outside and at the last point, fp[j] where x equals xp[j],
    else slope * (x - xp[j]) + fp[j] (tested bit for bit)."""
    n, m = xp.shape
    rows = np.arange(n)
    j = np.clip((xp <= x[:, None]).sum(axis=1) - 1, 0, m - 1)
    lo = np.minimum(j, m - 2) if m > 1 else j
    hi = np.minimum(lo + 1, m - 1)
    x0, x1, y0, y1 = xp[rows, lo], xp[rows, hi], fp[rows, lo], fp[rows, hi]
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = (y1 - y0) / (x1 - x0)
        res = slope * (x - x0) + y0
        nan = np.isnan(res)
        if nan.any():   # numpy's fallbacks for a non-finite slope
            alt = slope * (x - x1) + y1
            res = np.where(nan, np.where(np.isnan(alt) & (y0 == y1), y0, alt), res)
    res = np.where(xp[rows, j] == x, fp[rows, j], res)
    res = np.where(x >= xp[:, -1], fp[:, -1], res)
    return np.where(x < xp[:, 0], fp[:, 0], res)


def section_verdicts(designs: Sequence[Design], z: np.ndarray, closing: np.ndarray,
                     opening: np.ndarray, model: str | SectionModel | None = None,
                     safety_factor: float = 1.2) -> list[SectionVerdict]:
    """Verdicts of D designs whose magnet curves (D, P) are sampled at heights z (D, P).

    model None: each design's own `section.model`. Designs are grouped by
    model and each group's section curves come from one batched call; the
    loops and the sequence are vectorised across all designs. A design the
    model cannot screen raises its error (the first one) for the batch; see
    `section_verdicts_or_errors` to keep the others.
    """
    out = section_verdicts_or_errors(designs, z, closing, opening, model, safety_factor)
    return raise_first_error(out)


def section_verdicts_or_errors(designs: Sequence[Design], z: np.ndarray, closing: np.ndarray,
                               opening: np.ndarray, model: str | SectionModel | None = None,
                               safety_factor: float = 1.2) -> list[SectionVerdict | Exception]:
    """`section_verdicts`, with each design the model cannot screen as its error (BadInput,
    or InternalError for a model's bug) in its place, so a sweep's chunk keeps the rest."""
    table, outcome = section_verdict_table(designs, z, closing, opening, model, safety_factor)
    return [o if isinstance(o, Exception) else table.verdict(o) for o in outcome]  # type: ignore[union-attr]


@dataclass(frozen=True, eq=False)
class VerdictTable:
    """The section verdicts of the designs a batch screens, as arrays over them (row j):
    what `SectionVerdict` holds, without the objects (`verdict(j)` builds one). A sweep's
    columns come from these arrays (`screen.screen_columns`).

    z, p_right, p_left: (n, P); k_secant, pressure_scale: (n,); right, left: the loops
    (`loops.LoopArrays`); sequence: `hysteresis.SequenceArrays`; ranges, notes, folds: lists.
    """

    models: list[SectionModel]
    supports: list[Support]
    z: np.ndarray
    p_right: np.ndarray
    p_left: np.ndarray
    k_secant: np.ndarray
    pressure_scale: np.ndarray
    right: LoopArrays
    left: LoopArrays
    sequence: SequenceArrays
    right_range: list[tuple[float, float]]
    left_range: list[tuple[float, float]]
    notes: list[tuple[str, ...]]
    right_folds: list[tuple[tuple[float, float], ...]]
    left_folds: list[tuple[tuple[float, float], ...]]

    def __len__(self) -> int:
        return len(self.models)

    @cached_property
    def _scalars(self) -> tuple[list, list]:
        return self.k_secant.tolist(), self.pressure_scale.tolist()

    def verdict(self, j: int) -> SectionVerdict:
        """Row j as a SectionVerdict."""
        k_s, scale = self._scalars
        return SectionVerdict(model=self.models[j], support=self.supports[j], z=self.z[j], p_right=self.p_right[j],
                              p_left=self.p_left[j], k_secant=k_s[j], pressure_scale=scale[j],
                              right=self.right.row(j), left=self.left.row(j), sequence=self.sequence.verdict(j),
                              right_range=self.right_range[j], left_range=self.left_range[j], notes=self.notes[j],
                              right_folds=self.right_folds[j], left_folds=self.left_folds[j])


def _section_inputs(designs: Sequence[Design], closing: np.ndarray, opening: np.ndarray,
                    model: str | SectionModel | None) -> tuple[list, list, list, list, np.ndarray]:
    """Per design its section model, k_e override, right and left geometries, and the net
    magnet force per length (D, P) on its right section: what the verdict's section curves take."""
    closing, opening = np.atleast_2d(closing), np.atleast_2d(opening)
    models = [_model_for(d, model) for d in designs]
    overrides = [d.stiffness.k_e for d in designs]
    # a k_e override only defines a linear spring
    models = [SectionModel.LINEAR if k is not None else m for m, k in zip(models, overrides)]
    geos = [_geometries(d, m) for d, m in zip(designs, models)]
    f = np.stack([net_force_per_length(d, c, o) for d, c, o in zip(designs, closing, opening)])
    return models, overrides, [g[0] for g in geos], [g[1] for g in geos], f


def rest_departures(designs: Sequence[Design], z: np.ndarray, closing: np.ndarray, opening: np.ndarray,
                    model: str | SectionModel | None = None) -> np.ndarray:
    """(D,) True where both sections' paths, as `section_verdict_table` traces them, leave the
    height of z (D, P, increasing) nearest the rest height z0 on both sides: each reaches the
    heights just below and just above it (so its reached range extends past it both ways). False
    where a path may stop there (a continuation failure at its first step away from rest), or
    where the model can tell only from its whole path (the FE).

    Only the first two steps of each path are traced (`section.models.section_prefix_reach`),
    from the same inputs: a path reaches those heights exactly where its whole trace does.
    """
    z = np.atleast_2d(np.asarray(z, float))
    models, _, right_geo, left_geo, f = _section_inputs(designs, closing, opening, model)
    n_z = z.shape[1]
    z0 = np.array([g.z0 for g in right_geo])
    k0 = np.argmin(np.abs(z - z0[:, None]), axis=1)
    usable = (k0 > 0) & (k0 < n_z - 1) & np.all(np.diff(z, axis=1) > 0, axis=1)
    out = np.zeros(len(designs), bool)
    for m in dict.fromkeys(models):
        idx = np.array([i for i, mi in enumerate(models) if mi is m])
        zi = z[idx]
        reached = section_prefix_reach(m, [right_geo[i] for i in idx] + [left_geo[i] for i in idx],
                                       np.concatenate([zi, zi]), np.concatenate([f[idx], np.zeros_like(zi)]))
        if reached is None:
            continue
        ks = np.clip(k0[idx, None] + np.arange(-1, 2)[None, :], 0, n_z - 1)
        n = len(idx)
        rows = np.arange(n)[:, None]
        out[idx] = usable[idx] & reached[:n][rows, ks].all(axis=1) & reached[n:][rows, ks].all(axis=1)
    return out


def section_verdict_table(designs: Sequence[Design], z: np.ndarray, closing: np.ndarray,
                          opening: np.ndarray, model: str | SectionModel | None = None,
                          safety_factor: float = 1.2) -> tuple[VerdictTable | None, list[int | Exception]]:
    """`section_verdicts_or_errors` as a table: (the verdicts of the designs it screens, or None
    if none; each design's row in the table or its error).

    With the frame, a design pays only for what its row shows: one that its secant refuses gets
    no section curves, and folds are located only for designs whose two paths reach the range
    around z0 that the loops need (`_reached_ranges`); every number of a row is the same as
    with all of them traced and located (each row of the frame is traced on its own)."""
    D = len(designs)
    z = np.atleast_2d(np.asarray(z, float))
    closing, opening = np.atleast_2d(closing), np.atleast_2d(opening)
    models, overrides, right_geo, left_geo, f = _section_inputs(designs, closing, opening, model)
    p_right, p_left = np.zeros_like(z), np.zeros_like(z)
    path_notes: dict[int, list[str]] = {}
    reach_right, reach_left = np.ones(z.shape, bool), np.ones(z.shape, bool)
    folds_right, folds_left = np.full((D, 2, 2), np.nan), np.full((D, 2, 2), np.nan)
    z0 = np.array([g.z0 for g in right_geo])
    errors: dict[int, Exception] = {}
    # the frame's secants first: a frame design that its secant refuses needs no section curves
    # (that error is its row either way)
    k_s = _secants(models, right_geo, overrides, designs, errors, path_notes, frame=True)
    for m, idx, k in _model_groups(models, overrides, right_geo):
        locate = None
        if m is SectionModel.FRAME:
            idx = [i for i in idx if i not in errors]
            if not idx:
                continue
            # the frame re-traces a fold only for a design whose sections both reach the range
            # the verdict needs around z0 (the test below): the others are refused, folds unused
            zr, z0r, nr = z[idx], z0[idx], len(idx)

            def locate(reached: np.ndarray, zr=zr, z0r=z0r, nr=nr) -> np.ndarray:
                keep = _reached_ranges(zr, reached[:nr], z0r)[2] & _reached_ranges(zr, reached[nr:], z0r)[2]
                return np.concatenate([keep, keep])
        zi = z[idx]
        # one batched call: the right sections with their magnet forces and the left sections
        p, ok, located = section_reach_folds(
            m, [right_geo[i] for i in idx] + [left_geo[i] for i in idx], np.concatenate([zi, zi]),
            np.concatenate([f[idx], np.zeros_like(zi)]), k_e=None if k is None else np.concatenate([k, k]),
            locate=locate)
        n = len(idx)
        p_right[idx], p_left[idx] = p[:n], p[n:]
        reach_right[idx], reach_left[idx] = ok[:n], ok[n:]
        folds_right[idx], folds_left[idx] = located[:n], located[n:]
        if m is SectionModel.FE:
            from .section.models import fe_path_notes

            # the circular lumen's FE account of its path (a snap-back or turn-back in z), so that
            # what the heights' p leaves out is said, not dropped (its curves come from the cache);
            # a rectangular fold is described by _fold_notes
            for j, i in enumerate(idx):
                if right_geo[i].cross_section is not CrossSection.CIRCULAR:
                    continue
                path_notes[i] = ([f"right section (FE): {t}" for t in fe_path_notes(right_geo[i], zi[j], f[i])]
                                 + [f"left section (FE): {t}" for t in fe_path_notes(left_geo[i], zi[j])])
    # the other models' secants after their curves, as before (an FE curve may raise: which error a
    # design gets must not change)
    k_s = np.where([m is SectionModel.FRAME for m in models], k_s,
                   _secants(models, right_geo, overrides, designs, errors, path_notes, frame=False))
    ranges: dict[int, tuple[tuple[int, int], tuple[int, int]]] = {}
    (r_lo, r_hi, r_ok), (l_lo, l_hi, l_ok) = (_reached_ranges(z, reach_right, z0),
                                              _reached_ranges(z, reach_left, z0))
    for i in range(D):
        if i in errors:
            continue
        if r_ok[i] and l_ok[i]:
            ranges[i] = ((int(r_lo[i]), int(r_hi[i])), (int(l_lo[i]), int(l_hi[i])))
            continue
        exc = _unreached_error("right" if not r_ok[i] else "left", models[i])
        extra = path_notes.get(i)
        errors[i] = exc if not extra else BadInput(exc.key, exc.value, f"{exc.rule}; {'; '.join(extra)}")
    good = np.array(sorted(ranges), dtype=int)
    outcome: list[int | Exception] = [errors.get(i) for i in range(D)]  # type: ignore[misc]
    if good.size == 0:
        return None, outcome
    for j, i in enumerate(good.tolist()):
        outcome[i] = j
    scale = k_s[good] * z0[good]
    # rows without a located fold use none (most rows; the linear and frame models locate none)
    fold_r = np.isfinite(folds_right).any(axis=(1, 2))
    fold_l = np.isfinite(folds_left).any(axis=(1, 2))
    used = {i: (_used_folds(z[i], *ranges[i][0], folds_right[i]) if fold_r[i] else (),
                _used_folds(z[i], *ranges[i][1], folds_left[i]) if fold_l[i] else ())
            for i in good}
    inc = np.all(np.diff(z, axis=1) > 0, axis=1)
    right, r_rng = _side_loops(z, p_right, good, [ranges[i][0] for i in good], [used[i][0] for i in good],
                               inc, z0, scale)
    left, l_rng = _side_loops(z, p_left, good, [ranges[i][1] for i in good], [used[i][1] for i in good],
                              inc, z0, scale)
    seq = sequence_arrays(right.p_close, right.p_open, left.p_close, left.p_open, scale, scale, safety_factor)
    sway = _sway_notes([designs[i] for i in good], [right_geo[i] for i in good], z[good], opening[good],
                       [r[1] for r in r_rng], inc[good])
    notes = []
    for j, i in enumerate(good):
        (rl, rh), (ll, lh) = ranges[i]
        fr, fl = used[i]
        notes.append(tuple(_fold_notes("right", z[i], p_right[i], rl, rh, fr)
                           + _fold_notes("left", z[i], p_left[i], ll, lh, fl) + path_notes.get(i, [])
                           + sway[j] + _short_wall_note(models[i], right_geo[i])))
    table = VerdictTable(models=[models[i] for i in good], supports=[right_geo[i].support for i in good],
                         z=z[good], p_right=p_right[good], p_left=p_left[good], k_secant=k_s[good],
                         pressure_scale=scale, right=right, left=left, sequence=seq, right_range=r_rng,
                         left_range=l_rng, notes=notes, right_folds=[used[i][0] for i in good],
                         left_folds=[used[i][1] for i in good])
    return table, outcome


def _side_loops(z: np.ndarray, p: np.ndarray, good: np.ndarray, ranges: list[tuple[int, int]],
                folds: list[tuple], increasing: np.ndarray, z0: np.ndarray, scale: np.ndarray):
    """The loops of one side (right or left) of the rows `good` of (D, P) heights z and pressures p:
    (their `LoopArrays`, in the order of good, and each row's reached range (m)), on the path of its
    reached heights lo..hi (`ranges`) with its located fold points (`folds`, `_reached_path`), in
    units z0 and scale (the j-th good row's).

    Where z increases strictly and no fold point is used, the path is the slice lo..hi as it is:
    rows with the same slice go to `sampled_loops` as one block. The other rows go one call per
    path length. `sampled_loops` works elementwise along the design axis (its spline too), so a
    row's loop does not depend on the rows beside it (local, Dask and resumed tables identical).
    """
    n = len(good)
    rng: list[tuple[float, float] | None] = [None] * n
    fields = ("p_close", "p_open", "loop_area", "classification", "zero_pressure_state", "n_jumps")
    parts: list[tuple[list[int], LoopArrays]] = []
    sliced: dict[tuple[int, int], list[int]] = {}
    by_length: dict[int, list[tuple[int, np.ndarray, np.ndarray]]] = {}
    for j, i in enumerate(good):
        lo, hi = ranges[j]
        if increasing[i] and not folds[j]:
            sliced.setdefault((lo, hi), []).append(j)
        else:
            zr, pr = _reached_path(z[i], p[i], (z[i, lo], z[i, hi]), folds[j])
            by_length.setdefault(len(zr), []).append((j, zr, pr))
    for (lo, hi), js in sliced.items():
        rows = good[js]
        parts.append((js, sampled_loops(z[rows, lo:hi + 1] / z0[rows, None], p[rows, lo:hi + 1] / scale[js, None])))
        first, last = z[rows, lo].tolist(), z[rows, hi].tolist()
        for k, j in enumerate(js):
            rng[j] = (first[k], last[k])
    for group in by_length.values():
        js = [g[0] for g in group]
        parts.append((js, sampled_loops(np.stack([zr / z0[good[j]] for j, zr, _ in group]),
                                        np.stack([pr / scale[j] for j, _, pr in group]))))
        for j, zr, _ in group:
            rng[j] = (float(zr[0]), float(zr[-1]))
    if len(parts) == 1 and parts[0][0] == list(range(n)):
        return parts[0][1], rng  # type: ignore[return-value]
    cols = {}
    for name in fields:
        col = np.empty(n, dtype=getattr(parts[0][1], name).dtype)
        for js, block in parts:
            col[js] = getattr(block, name)
        cols[name] = col
    return LoopArrays(**cols), rng  # type: ignore[return-value]


def section_verdict(design: Design, z: np.ndarray, closing: np.ndarray, opening: np.ndarray,
                    model: str | SectionModel | None = None,
                    safety_factor: float = 1.2) -> SectionVerdict:
    """The verdict of one design: `section_verdicts` with a batch of one."""
    return section_verdicts([design], z, closing, opening, model, safety_factor)[0]
