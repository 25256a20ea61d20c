"""The yield's samples through a response surface, screened exactly wherever it could be wrong.

A sample's outcome is a function of its four switching pressures (each
section's closing and opening, Pa): it pumps in the nominal direction where
both margins of the nominal order are positive (`sensitivity.switching_separation`:
the closing margin between the sections' closing pressures, the opening margin
between their opening pressures), and the controller window comes from its
p_high = the later closing and p_low = the earlier opening pressure. So:

1. Every sample's design is built (`tolerances.SampleDesigns`; one the schema refuses
   is a failed build, as in the exact path) and its rest offset taken: the distance
   of its rest height z0 from the nearest height of the screen's grid, in grid steps.
2. Training: the first `training / replicates` points of every replicate (a Sobol
   prefix: balanced) and the 2 d + 1 centre and face points of the cube (u = 1/2, and
   each toleranced axis at 0 and 1 with the others at 1/2: they make the training box
   the whole cube) are screened exactly. The training samples are samples like the
   others: their exact outcome is theirs.
3. A quadratic in the standardized tolerances (`surrogate.fit_quadratic`) is fitted to
   the four pressures of the training points outside the rest band (below), with
   leave-one-out residuals; each margin's error is the same combination of the
   pressures' residuals.
4. Every other sample is predicted, and screened exactly where the prediction could
   be wrong: either margin within `uncertain_band` of zero (K = 4 leave-one-out RMS,
   at least twice the largest leave-one-out residual, and at least twice the largest
   error of VALIDATION trusted predictions screened exactly as a check), outside the
   training box, or inside the rest band with a path that may stop at rest (the rest
   test below).

The rest band (measured, not assumed): the frame's continuation fails at the first
step away from rest when a grid height lies within about 1 % of a step of the rest
height z0 -- the path then ends at the rest height on one side, and the loop's
switching pressures jump (on the baseline: 241 of 10,000 samples, every one with a
rest offset below 0.0108 steps; their right closing pressure 3.8 instead of 18 kPa, or
their right opening +3.8 instead of -2.6 kPa, the 116 that do not pump among them).
That is a property of the section model's discretisation, not of the physics, and no
smooth surface can follow it. But whether a path stops there is decided by its first
two steps alone: the frame traces each path on its own from z0 through its heights in
order, so `screen.rest_departures_batch` (the sample's force curves, then two steps of
each section's path each way) reaches the heights beside rest exactly where the whole
screen does, for about 1 ms instead of 6-7. So every sample with a rest offset below
REST_BAND (2x the largest measured) is given that test, and only those whose path may
stop at rest are screened exactly (on the baseline 241 of the 532-776 in the band:
exactly the stuck ones, tested); the others are predicted like any sample. The fit
leaves out the whole band (its face points keep the nominal's offset).

Where the training cannot support the surface (a training sample refused by the schema
or the section model, or without a switching pressure, outside the rest band; fewer
points than the quadratic needs; no toleranced input) every sample is screened exactly
and the report says why.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..errors import BadInput
from .surrogate import QuadraticSurface, feature_count, fit_quadratic
from .tolerances import SampleDesigns, Tolerance

__all__ = ["SurrogateReport", "REST_BAND", "VALIDATION", "K_UNCERTAIN", "rest_offsets", "margin_weights",
           "face_points", "training_rows", "surrogate_samples"]

#: a sample whose rest height lies within this many grid steps of a grid height is screened
#: exactly (measured: the frame's path stops at rest for offsets up to 0.0108 steps)
REST_BAND = 0.02
#: trusted predictions screened exactly as a check on the surface, spread evenly over them: the
#: leave-one-out residuals can understate a prediction's error (the paper's design: 13 Pa RMS of
#: p_high, one sample's right closing pressure 2.2 kPa off where its exact loop ends at a fold the
#: frame did not locate), so the margins' band widens to twice the worst error these show
VALIDATION = 64
#: a predicted margin within K leave-one-out RMS (or twice the largest leave-one-out residual)
#: of zero is screened exactly (measured on the baseline, 256 training screens: the surface's
#: error over 10,000 exact screens reached 11 RMS on the closing margin, 6.0 kPa, 1.5x its
#: largest leave-one-out residual; the opening margin's 6.7 RMS, 1.2x)
K_UNCERTAIN = 4.0
#: the four pressures' order in the surface's outputs
PRESSURES = ("right_close", "right_open", "left_close", "left_open")


@dataclass(frozen=True)
class SurrogateReport:
    """How a yield's samples were screened (pressures in Pa).

    method: "surrogate" or "exact"; reason: why exact where the surrogate was asked for;
    exact_screens: samples screened exactly (training, at rest, uncertain, outside), of which
    training (in the sample), rest_exact (in the rest band, their path may stop at rest),
    uncertain, outside; rest_band: the samples outside the training in the rest band (each
    given the rest test); extra: screens not in the sample (the centre and face points);
    errors: per output (the four pressures, both margins, p_high, p_low) the leave-one-out RMS
    and max; band: the margins' uncertainty band; exact: (N,) which samples have an exact screen;
    validated: trusted predictions screened exactly as a check (VALIDATION), validation_error: the
    largest margin errors they showed (Pa; inf where one's exact screen has no switching pressure).
    """

    method: str
    reason: str | None
    exact_screens: int
    training: int = 0
    rest_band: int = 0
    rest_exact: int = 0
    uncertain: int = 0
    outside: int = 0
    extra: int = 0
    errors: dict | None = None
    band: dict | None = None
    rest_width: float = 0.0
    stuck: int = 0
    stuck_offset_max: float | None = None
    exact: np.ndarray | None = None
    validated: int = 0
    validation_error: dict | None = None

    def to_dict(self) -> dict:
        kpa = (lambda d: None if d is None else
               {k: ({kk: vv / 1e3 for kk, vv in v.items()} if isinstance(v, dict) else v / 1e3)
                for k, v in d.items()})
        return {"method": self.method, "reason": self.reason, "exact_screens": self.exact_screens,
                "training_in_sample": self.training, "rest_band": self.rest_band,
                "rest_band_screened": self.rest_exact, "uncertain": self.uncertain,
                "outside_training_box": self.outside,
                "extra_training_screens": self.extra, "surrogate_error_kpa": kpa(self.errors),
                "uncertainty_band_kpa": kpa(self.band), "rest_band_steps": self.rest_width,
                "stuck_at_rest": self.stuck, "stuck_offset_max_steps": self.stuck_offset_max,
                "validated": self.validated, "validation_error_kpa": kpa(self.validation_error)}


def rest_offsets(designs: list[Design]) -> np.ndarray:
    """Per design: |z0 - the nearest height of the screen's grid| in grid steps (0 ... 1/2).

    The grid is `magnets.scenes.z_grid`'s (linspace z_in ... z_out, Z_SAMPLES heights), taken for
    all designs in one call (the same heights: tested against z_grid)."""
    from ..screen import Z_SAMPLES

    if not designs:
        return np.zeros(0)
    g = np.array([(d.geometry.z_in, d.geometry.z_out, d.geometry.z0) for d in designs])
    z = np.linspace(g[:, 0], g[:, 1], Z_SAMPLES, axis=1)
    return np.min(np.abs(z - g[:, 2:]), axis=1) / (z[:, 1] - z[:, 0])


def margin_weights(direction: str) -> tuple[np.ndarray, np.ndarray]:
    """The closing and the opening margin as weights on PRESSURES (`switching_separation`)."""
    sign = 1.0 if direction == "left_to_right" else -1.0
    return sign * np.array([1.0, 0.0, -1.0, 0.0]), sign * np.array([0.0, -1.0, 0.0, 1.0])


def face_points(d: int, axes: np.ndarray | None = None) -> np.ndarray:
    """(2 a + 1, d): the cube's centre and, per axis of `axes` (a of them; default all d), that
    axis at 0 and at 1, the others at 1/2."""
    axes = np.arange(d) if axes is None else np.asarray(axes, int)
    out = np.full((2 * len(axes) + 1, d), 0.5)
    for j, i in enumerate(axes):
        out[1 + 2 * j, i], out[2 + 2 * j, i] = 0.0, 1.0
    return out


def training_rows(replicates: int, per: int, training: int) -> np.ndarray:
    """Indices of the training samples: the first training / replicates of each replicate."""
    k = max(1, min(per, training // replicates))
    return np.concatenate([r * per + np.arange(k) for r in range(replicates)])


def uncertain_band(surface: QuadraticSurface, w: np.ndarray) -> float:
    """The half width (Pa) of the margin band where a prediction is not trusted (K_UNCERTAIN)."""
    return float(max(K_UNCERTAIN * surface.loo_rms(w), 2.0 * surface.loo_max(w)))


def fit_pressures(u: np.ndarray, pressures: np.ndarray, axes: np.ndarray) -> QuadraticSurface:
    """The quadratic of the four pressures (N, 4) over u (N, D); BadInput if it cannot be fitted."""
    if len(axes) == 0:
        raise BadInput("tolerances", "all zero", "no toleranced input: nothing to fit")
    need = feature_count(len(axes))
    if len(u) < 1.5 * need:
        raise BadInput("training", len(u), f"the quadratic in {len(axes)} tolerances needs {1.5 * need:.0f} "
                       "usable training screens")
    return fit_quadratic(u, pressures, axes)


def surface_errors(surface: QuadraticSurface, direction: str, y: np.ndarray) -> dict:
    """Leave-one-out RMS and max (Pa) of the pressures, both margins and the window's levels."""
    wc, wo = margin_weights(direction)
    loo_pred = y - surface.loo                       # each point predicted without itself
    out = {}
    for j, k in enumerate(PRESSURES):
        out[k] = {"rms": float(surface.loo_rms()[j]), "max": float(surface.loo_max()[j])}
    out["closing_margin"] = {"rms": float(surface.loo_rms(wc)), "max": float(surface.loo_max(wc))}
    out["opening_margin"] = {"rms": float(surface.loo_rms(wo)), "max": float(surface.loo_max(wo))}
    for key, f in (("p_high", np.maximum), ("p_low", np.minimum)):
        e = f(y[:, 0], y[:, 2]) - f(loo_pred[:, 0], loo_pred[:, 2]) if key == "p_high" else \
            f(y[:, 1], y[:, 3]) - f(loo_pred[:, 1], loo_pred[:, 3])
        out[key] = {"rms": float(np.sqrt(np.mean(e * e))), "max": float(np.max(np.abs(e)))}
    return out


def predicted_outcome_arrays(surface: QuadraticSurface, u: np.ndarray, direction: str,
                             bands: tuple[float, float]) -> tuple[dict, np.ndarray, np.ndarray]:
    """Predicted arrays (the four pressures, p_high, p_low, works) at u (N, D), and the masks of
    samples whose verdict is uncertain (a margin within its band) and of those outside the box."""
    p = surface.predict(u)
    wc, wo = margin_weights(direction)
    mc, mo = p @ wc, p @ wo
    out = {k: p[:, j] for j, k in enumerate(PRESSURES)}
    out["p_high"] = np.maximum(p[:, 0], p[:, 2])
    out["p_low"] = np.minimum(p[:, 1], p[:, 3])
    out["works"] = (mc > 0) & (mo > 0)
    out["reversed"] = (mc < 0) & (mo < 0)
    uncertain = (np.abs(mc) < bands[0]) | (np.abs(mo) < bands[1])
    return out, uncertain, ~surface.inside(u)


def _validation_rows(sure: np.ndarray) -> np.ndarray:
    """Indices into sure of at most VALIDATION trusted predictions, evenly spread over them."""
    idx = np.flatnonzero(sure)
    if idx.size <= VALIDATION:
        return idx
    return idx[np.unique(np.linspace(0, idx.size - 1, VALIDATION).round().astype(int))]


def _validation_error(surface: QuadraticSurface, u: np.ndarray, y: np.ndarray, direction: str) -> dict:
    """The largest error (Pa) of each margin's prediction on exactly screened samples u with
    pressures y (N, 4); inf where a sample has no switching pressure (its verdict cannot be
    predicted by a smooth surface: every prediction is then distrusted)."""
    wc, wo = margin_weights(direction)
    p = surface.predict(u)
    ok = np.all(np.isfinite(y), axis=1)
    if not ok.all():
        return {"closing_margin": float("inf"), "opening_margin": float("inf")}
    return {"closing_margin": float(np.max(np.abs((y - p) @ wc))),
            "opening_margin": float(np.max(np.abs((y - p) @ wo)))}


def build_designs(sd: SampleDesigns, u: np.ndarray) -> tuple[list, dict[int, str]]:
    """Per sample its Design or None, and the reason of each refused row by its index."""
    out: list = []
    refused: dict[int, str] = {}
    for i, x in enumerate(u):
        try:
            out.append(sd.design(x))
        except BadInput as exc:
            out.append(None)
            refused[i] = f"not buildable: {exc.key}"
    return out, refused


def leaves_rest(designs: list[Design], section_model: str | None) -> np.ndarray:
    """(N,) True where every section path of a design's screen leaves its rest height both ways
    (`screen.rest_departures_batch`: two steps of each path traced); False where a path may stop
    there, and for every design where the test itself cannot be run (the screen decides)."""
    from ..errors import InternalError
    from ..screen import rest_departures_batch

    try:
        return rest_departures_batch(designs, section_model=section_model)
    except (BadInput, InternalError):
        return np.zeros(len(designs), bool)


def _screen_needed(designs: list[Design], train: np.ndarray, band: np.ndarray, section_model: str | None,
                   direction: str) -> tuple:
    """Of built designs, the training ones (train) and those in the rest band (band): which of the
    band leave rest (`leaves_rest`; the others True), and the exact screens of the training designs
    and of those whose path may stop at rest: (departs, rows screened, their arrays, reasons)."""
    from .yield_mc import screen_rows

    departs = np.ones(len(designs), bool)
    where = np.flatnonzero(band)
    if where.size:
        departs[where] = leaves_rest([designs[i] for i in where], section_model)
    rows = np.flatnonzero(train | ~departs)
    arrays, reasons = screen_rows([designs[i] for i in rows], section_model, direction)
    return departs, rows, arrays, reasons


def interleaved(workers: int, n: int) -> list[np.ndarray]:
    """n rows dealt to at most `workers` chunks in turn (row i to chunk i mod workers): the
    training prefixes, the face points and the rest band spread evenly over the workers."""
    w = max(1, min(int(workers), n))
    return [np.arange(k, n, w) for k in range(w)]


def _stage_one(args: tuple) -> tuple:
    """A chunk's designs built (failure reasons of those refused), their rest offsets, which of
    those in the rest band leave rest, and the exact screens of its training rows and of its
    rows whose path may stop at rest."""
    design, model, u, train, band_width, section_model, direction = args
    sd = SampleDesigns(design, model)
    designs, refused = build_designs(sd, u)
    built = np.array([d is not None for d in designs], bool)
    offsets = np.full(len(u), np.nan)
    if built.any():
        offsets[built] = rest_offsets([d for d in designs if d is not None])
    sel = np.flatnonzero(built & (train | (offsets < band_width)))
    departs, rows, arrays, reasons = _screen_needed([designs[i] for i in sel], train[sel],
                                                    offsets[sel] < band_width, section_model, direction)
    return built, offsets, sel, departs, sel[rows], arrays, reasons, refused


def _stage_band(args: tuple) -> tuple:
    """The rest test of a chunk of buildable samples in the (widened) rest band, and the exact
    screens of those whose path may stop at rest."""
    design, model, u, section_model, direction = args
    sd = SampleDesigns(design, model)
    n = len(u)
    return _screen_needed([sd.design(x) for x in u], np.zeros(n, bool), np.ones(n, bool), section_model,
                          direction)


def _stage_two(args: tuple) -> tuple:
    """Exact screens of a chunk of buildable samples."""
    from .yield_mc import screen_rows

    design, model, u, section_model, direction = args
    sd = SampleDesigns(design, model)
    return screen_rows([sd.design(x) for x in u], section_model, direction)


def surrogate_samples(design: Design, model: list[Tolerance], u: np.ndarray, replicates: int,
                      training: int, section_model: str | None, direction: str, pool):
    """(SampleOutcome, SurrogateReport) of samples u (N, D) as the module docstring says;
    u holds `replicates` consecutive blocks (the training prefix of each is screened);
    pool: an entered `sweep.runner.ChunkPool`."""
    from .yield_mc import _ARRAYS, outcome_of

    n, dim = u.shape
    per = n // replicates
    sd_axes = SampleDesigns(design, model).axes
    faces = face_points(dim, sd_axes)
    uu = np.concatenate([u, faces])
    total = len(uu)
    train = np.zeros(total, bool)
    train[training_rows(replicates, per, training)] = True
    train[n:] = True
    arrays = {k: np.full(total, np.nan) for k in _ARRAYS}
    arrays["works"] = np.zeros(total, bool)
    arrays["stuck"] = np.zeros(total, bool)
    reasons: list[str | None] = [None] * total
    built, offsets, exact = np.zeros(total, bool), np.full(total, np.nan), np.zeros(total, bool)
    tested = np.zeros(total, bool)         # in the rest band: the rest test was run
    at_rest = np.zeros(total, bool)        # ... and found that the path may stop at rest

    def put(idx: np.ndarray, arr: dict, rs: list) -> None:
        for k in arrays:
            arrays[k][idx] = arr[k]
        for i, r in zip(idx.tolist(), rs):
            reasons[i] = r
        exact[idx] = True

    def put_band(idx: np.ndarray, departs: np.ndarray, band: np.ndarray) -> None:
        tested[idx[band]] = True
        at_rest[idx[band & ~departs]] = True

    band_width = REST_BAND
    chunks = interleaved(pool.workers, total)
    for c, (b, off, sel, departs, rows, arr, rs, refused) in zip(chunks, pool.map(
            _stage_one, [(design, model, uu[c], train[c], band_width, section_model, direction)
                         for c in chunks])):
        built[c], offsets[c] = b, off
        put_band(c[sel], departs, off[sel] < band_width)
        put(c[rows], arr, rs)
        for i, r in refused.items():
            reasons[c[i]] = r
    # the band is measured on the baseline; where this design's stuck paths reach past half of
    # it, it widens to twice the farthest one (those samples tested now, before the fit)
    stuck_off = offsets[exact & arrays["stuck"]]
    while stuck_off.size and 2 * stuck_off.max() > band_width and band_width < 0.5:
        band_width = min(0.5, 2 * float(stuck_off.max()))
        more = np.flatnonzero(built & ~tested & (offsets < band_width))
        if more.size:
            parts = pool.split(more.size)
            for p, (departs, rows, arr, rs) in zip(parts, pool.map(
                    _stage_band, [(design, model, uu[more[p]], section_model, direction) for p in parts])):
                put_band(more[p], departs, np.ones(len(p), bool))
                put(more[p][rows], arr, rs)
        stuck_off = offsets[exact & arrays["stuck"]]
        if not more.size:
            break
    # the fit leaves out the whole band, not only the paths at rest: its face points (those that do
    # not move the grid keep the nominal's rest offset) would otherwise set the surface's corners
    # (measured on the paper's design: its closing pressure's leave-one-out RMS 13 Pa without
    # them, 406 Pa with them)
    in_band = built & (offsets < band_width)
    usable = train & exact & ~in_band
    y = np.stack([arrays[k] for k in PRESSURES], axis=1)
    reason, surface = None, None
    if (train & ~built).any():
        reason = f"{int((train & ~built).sum())} training samples the schema refuses"
    elif not np.all(np.isfinite(y[usable])):
        bad = int((~np.all(np.isfinite(y[usable]), axis=1)).sum())
        reason = f"{bad} training samples without all four switching pressures (refused or never switching)"
    else:
        try:
            surface = fit_pressures(uu[usable], y[usable], sd_axes)
        except BadInput as exc:
            reason = f"no surrogate: {exc.rule}"
    todo = np.flatnonzero(built[:n] & ~exact[:n])
    counts = {"uncertain": 0, "outside": 0}
    errors = band = validation_error = None
    validated = 0
    if surface is not None and todo.size:
        wc, wo = margin_weights(direction)
        bands = (uncertain_band(surface, wc), uncertain_band(surface, wo))
        band = {"closing_margin": bands[0], "opening_margin": bands[1]}
        errors = surface_errors(surface, direction, y[usable])
        pred, uncertain, outside = predicted_outcome_arrays(surface, uu[todo], direction, bands)
        sure = ~(uncertain | outside)
        check = _validation_rows(sure)
        if check.size:
            rows = todo[check]
            parts = pool.split(rows.size)
            for q, (arr, rs) in zip(parts, pool.map(_stage_two, [(design, model, uu[rows[q]], section_model,
                                                                  direction) for q in parts])):
                put(rows[q], arr, rs)
            validation_error = _validation_error(surface, uu[rows], np.stack([arrays[k][rows] for k in PRESSURES],
                                                                             axis=1), direction)
            bands = (max(bands[0], 2.0 * validation_error["closing_margin"]),
                     max(bands[1], 2.0 * validation_error["opening_margin"]))
            band = {"closing_margin": bands[0], "opening_margin": bands[1]}
            validated = int(check.size)
            todo = np.delete(todo, check)                  # screened now: counted as validated
            pred, uncertain, outside = predicted_outcome_arrays(surface, uu[todo], direction, bands)
            sure = ~(uncertain | outside)
        counts = {"uncertain": int((uncertain & ~outside).sum()), "outside": int(outside.sum())}
        keep = todo[sure]
        for k in arrays:
            if k != "stuck":          # False: tested off rest in the band, none expected outside it
                arrays[k][keep] = pred[k][sure]
        other = "right_to_left" if direction == "left_to_right" else "left_to_right"
        for i, w, rv in zip(keep.tolist(), pred["works"][sure], pred["reversed"][sure]):
            reasons[i] = None if w else (f"pumps {other}" if rv else "does not pump")
        todo = todo[~sure]
    elif surface is not None:
        errors = surface_errors(surface, direction, y[usable])
    if todo.size:
        parts = pool.split(todo.size)
        for p, (arr, rs) in zip(parts, pool.map(_stage_two, [(design, model, uu[todo[p]], section_model,
                                                              direction) for p in parts])):
            put(todo[p], arr, rs)
    o = outcome_of({k: v[:n] for k, v in arrays.items()}, reasons[:n])
    ex = exact[:n].copy()
    report = SurrogateReport(
        method="surrogate" if surface is not None else "exact", reason=reason,
        exact_screens=int(ex.sum()), training=int((train[:n] & exact[:n]).sum()) if surface is not None else 0,
        rest_band=int((tested[:n] & ~train[:n]).sum()), rest_exact=int((at_rest[:n] & ~train[:n]).sum()),
        uncertain=counts["uncertain"], outside=counts["outside"], extra=total - n, errors=errors, band=band,
        rest_width=band_width, stuck=int(arrays["stuck"][:n].sum()),
        stuck_offset_max=(float(offsets[:n][arrays["stuck"][:n]].max()) if arrays["stuck"][:n].any() else None),
        exact=ex, validated=validated, validation_error=validation_error)
    return o, report
