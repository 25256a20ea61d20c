"""Monte Carlo yield: the fraction of printed pumps that pump, and the controller window that works.

Samples: R independent scramblings of a Sobol sequence (scipy.stats.qmc,
seeded), n points each, over the tolerance model's inputs (`tolerances`).
Each sample is a design file dict, validated and screened by the one screen
pipeline (`screen.screen_batch_or_errors`, its default section model, the
controller's safety factor 1 so the levels are the switching pressures
themselves). A sample works when it pumps in the nominal design's direction;
one the schema or a section model refuses is a failure (its reason counted).

Yield: the mean of the R replicate yields, with a Student-t 95 % interval
from their spread (randomised QMC: the replicates are independent, each an
unbiased estimate); when every replicate agrees exactly (yield 0 or 1) the
interval is the Wilson score interval of all R n samples taken as
independent, which QMC only tightens.

Controller window for a fraction q: levels (p_high, p_low) such that at
least q of all samples work at them, a sample working at (p_high, p_low)
when p_high reaches its closing level and p_low its opening level; among the
windows that achieve q, the one with the smallest swing p_high - p_low.
"""

from __future__ import annotations

import bisect
import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from typing import TYPE_CHECKING

from ..design import Design
from ..errors import BadInput
from .tolerances import Tolerance, tolerance_model

if TYPE_CHECKING:
    from .yield_surrogate import SurrogateReport

__all__ = ["YieldResult", "tolerance_yield", "evaluate_samples", "controller_window", "SampleOutcome",
           "sobol_points", "yield_estimate"]

CONFIDENCE = 0.95


@dataclass(frozen=True)
class SampleOutcome:
    """Per sample (arrays of length N): works, the switching levels (Pa; nan where none) and why not."""

    works: np.ndarray
    p_high: np.ndarray          #: the chamber pressure that closes both sections
    p_low: np.ndarray           #: the one that reopens both
    right_close: np.ndarray
    right_open: np.ndarray
    left_close: np.ndarray
    left_open: np.ndarray
    failures: Counter = field(default_factory=Counter)
    #: screened samples whose section path stops at its rest height on one side (a section
    #: model's continuation failure, `yield_surrogate.REST_BAND`); None where not known
    stuck: np.ndarray | None = None


@dataclass(frozen=True)
class YieldResult:
    """A yield estimate (see the module docstring); pressures in Pa."""

    design: str
    samples: int
    replicates: int
    seed: int
    section_model: str
    yield_fraction: float
    interval: tuple[float, float]
    fraction_target: float
    window: tuple[float, float] | None     #: (p_high, p_low) for fraction_target; None if unreachable
    nominal_window: tuple[float, float] | None
    quantiles: dict[str, dict[str, float]]
    failures: dict[str, int]
    tolerances: list[Tolerance]
    outcome: SampleOutcome
    screening: "SurrogateReport | None" = None   #: how the samples were screened (method, error)

    def to_dict(self) -> dict:
        kpa = (lambda w: None if w is None else {"p_high_kpa": w[0] / 1e3, "p_low_kpa": w[1] / 1e3})
        return {"design": self.design, "samples": self.samples, "replicates": self.replicates,
                "seed": self.seed, "section_model": self.section_model,
                "yield": self.yield_fraction, "yield_interval": list(self.interval),
                "confidence": CONFIDENCE, "fraction_target": self.fraction_target,
                "controller_window": kpa(self.window), "nominal_window": kpa(self.nominal_window),
                "switching_quantiles_kpa": self.quantiles, "failures": self.failures,
                "tolerances": [{"name": t.name, "factor": t.factor.value, "nominal": t.nominal,
                                "half_width": t.half_width} for t in self.tolerances],
                "method": None if self.screening is None else self.screening.method,
                "screening": None if self.screening is None else self.screening.to_dict()}


def sobol_points(d: int, n: int, replicates: int, seed: int) -> np.ndarray:
    """(replicates, n, d) points in [0, 1): independent Owen-scrambled Sobol sequences."""
    from scipy.stats import qmc

    if d < 1:
        raise BadInput("tolerances", d, "need at least one toleranced input")
    rngs = np.random.SeedSequence(seed).spawn(replicates)
    return np.stack([qmc.Sobol(d, scramble=True, seed=np.random.default_rng(r)).random(n)
                     for r in rngs])


def evaluate_samples(design: Design, model: list[Tolerance], u: np.ndarray,
                     section_model: str | None = None, direction: str | None = None) -> SampleOutcome:
    """Screen every sample u (N, d); see the module docstring.

    direction: the nominal design's pumping direction (None: screened here).
    """
    from .tolerances import SampleDesigns

    nominal = direction if direction is not None else _direction(design, section_model)
    sd = SampleDesigns(design, model)
    from .yield_surrogate import build_designs

    designs, refused = build_designs(sd, u)
    reasons = [refused.get(i) for i in range(len(designs))]
    arrays, screened = screen_rows(designs, section_model, nominal)
    return outcome_of(arrays, [r if r is not None else screened[i] for i, r in enumerate(reasons)])


_ARRAYS = ("p_high", "p_low", "right_close", "right_open", "left_close", "left_open")


def screen_rows(designs: list[Design | None], section_model: str | None,
                nominal: str) -> tuple[dict[str, np.ndarray], list[str | None]]:
    """Exact screens of the given designs (None: not built, skipped) as one batch: the outcome's
    arrays ("works" and the pressures, Pa; nan where none) and each row's failure reason (None
    where it works or was not built)."""
    from ..screen import screen_batch_or_errors

    n = len(designs)
    out = {k: np.full(n, np.nan) for k in _ARRAYS}
    out["works"] = np.zeros(n, bool)
    out["stuck"] = np.zeros(n, bool)
    reasons: list[str | None] = [None] * n
    where = [i for i, d in enumerate(designs) if d is not None]
    if not where:
        return out, reasons
    rows = screen_batch_or_errors([designs[i] for i in where], safety_factor=1.0, section_model=section_model)
    for i, r in zip(where, rows):
        if isinstance(r, Exception):
            reasons[i] = f"cannot be screened: {getattr(r, 'key', type(r).__name__)}"
            continue
        seq, sec = r.section.sequence, r.section
        for key, v in (("p_high", seq.p_high), ("p_low", seq.p_low),
                       ("right_close", sec.kpa(sec.right.p_close)),
                       ("right_open", sec.kpa(sec.right.p_open)),
                       ("left_close", sec.kpa(sec.left.p_close)),
                       ("left_open", sec.kpa(sec.left.p_open))):
            if v is not None:
                out[key][i] = v if key in ("p_high", "p_low") else 1e3 * v
        out["stuck"][i] = stops_at_rest(sec, designs[i].geometry.z0)
        out["works"][i] = seq.peristaltic and seq.direction == nominal
        if not out["works"][i]:
            reasons[i] = "does not pump" if not seq.peristaltic else f"pumps {seq.direction}"
    return out, reasons


def stops_at_rest(section, z0: float) -> bool:
    """Does either section's reached path end at the grid height nearest its rest height z0 (m)?

    The path is traced from rest outward and inward; a wall that holds at rest continues at
    least one step each way (a located fold just past rest ends beyond it), so a path that
    ends at rest is a continuation failure of the section model, not the wall's physics.
    """
    z = section.z
    zk = z[int(np.argmin(np.abs(z - z0)))]
    return any(rng[0] >= zk or rng[1] <= zk for rng in (section.right_range, section.left_range))


def outcome_of(arrays: dict[str, np.ndarray], reasons: list[str | None]) -> SampleOutcome:
    """A SampleOutcome of per-sample arrays and failure reasons (None: none)."""
    return SampleOutcome(works=arrays["works"], failures=Counter(r for r in reasons if r is not None),
                         stuck=arrays.get("stuck"), **{k: arrays[k] for k in _ARRAYS})


def _direction(design: Design, section_model: str | None) -> str:
    from ..screen import screen

    seq = screen(design, safety_factor=1.0, section_model=section_model).section.sequence
    return seq.direction if seq.peristaltic else "left_to_right"


def controller_window(o: SampleOutcome, fraction: float) -> tuple[float, float] | None:
    """(p_high, p_low), Pa, with the smallest swing at which >= fraction of the samples work."""
    if not 0 < fraction <= 1:
        raise BadInput("--fraction", fraction, "must be in (0, 1]")
    n = len(o.works)
    need = math.ceil(fraction * n - 1e-9)
    ok = o.works & np.isfinite(o.p_high) & np.isfinite(o.p_low)
    if ok.sum() < need:
        return None
    hi, lo = o.p_high[ok], o.p_low[ok]
    order = np.argsort(hi, kind="stable")
    lows: list[float] = []          # sorted opening levels of the samples whose closing level <= p_high
    best = None
    for k in order:
        bisect.insort(lows, lo[k])
        if len(lows) >= need:
            p_low = lows[len(lows) - need]          # the need-th largest: that many reopen at p_low
            swing = hi[k] - p_low
            if best is None or swing < best[0]:
                best = (swing, float(hi[k]), float(p_low))
    return None if best is None else (best[1], best[2])


def yield_estimate(works: np.ndarray) -> tuple[float, tuple[float, float]]:
    """(yield, 95 % interval) from works (R, n), one row per independent replicate.

    See the module docstring: Student-t over the R replicate means, or Wilson's
    score interval of all R n outcomes where the replicates agree exactly.
    """
    from scipy import stats

    per_replicate = np.asarray(works, float).mean(axis=1)
    total = works.size
    r = len(per_replicate)
    mean = float(per_replicate.mean())
    spread = float(per_replicate.std(ddof=1)) if r > 1 else 0.0
    if spread > 0:
        h = stats.t.ppf(0.5 + CONFIDENCE / 2, r - 1) * spread / math.sqrt(r)
        return mean, (max(0.0, mean - h), min(1.0, mean + h))
    z = stats.norm.ppf(0.5 + CONFIDENCE / 2)
    centre = (mean + z * z / (2 * total)) / (1 + z * z / total)
    half = z * math.sqrt(mean * (1 - mean) / total + z * z / (4 * total * total)) / (1 + z * z / total)
    return mean, (max(0.0, centre - half), min(1.0, centre + half))


def _concat(parts: list[SampleOutcome]) -> SampleOutcome:
    """One outcome of consecutive chunks' outcomes."""
    failures: Counter = Counter()
    for o in parts:
        failures.update(o.failures)
    arrays = {k: np.concatenate([getattr(o, k) for o in parts])
              for k in ("works", "p_high", "p_low", "right_close", "right_open", "left_close", "left_open")}
    stuck = (None if any(o.stuck is None for o in parts) else np.concatenate([o.stuck for o in parts]))
    return SampleOutcome(failures=failures, stuck=stuck, **arrays)


def _evaluate_chunk(args: tuple) -> SampleOutcome:
    return evaluate_samples(*args)


#: `method="auto"` uses the surrogate from this many samples (below it the training screens and
#: the exact re-screens are a large part of the samples: all exact costs about as much)
AUTO_MIN_SAMPLES = 2048
METHODS = ("auto", "surrogate", "exact")


def tolerance_yield(design: Design, samples: int = 1024, replicates: int = 8, seed: int = 2026,
                    fraction: float = 0.95, section_model: str | None = None,
                    workers: int = 1, method: str = "auto", training: int = 192) -> YieldResult:
    """The design's yield under its tolerance model (see the module docstring).

    workers: local processes (the sweeps' `ChunkPool`); the samples are screened in contiguous
    chunks, each row independent of its chunk, so the result does not depend on it.
    method: "exact" screens every sample; "surrogate" screens `training` of them (and the
    cube's centre and faces), fits a quadratic response surface and screens exactly every
    sample whose verdict it could get wrong (`yield_surrogate`); "auto": the surrogate from
    AUTO_MIN_SAMPLES samples. `YieldResult.screening` says what was done and the error.
    """
    from ..sweep.runner import ChunkPool
    from .yield_surrogate import SurrogateReport, surrogate_samples

    if method not in METHODS:
        raise BadInput("--method", method, f"must be one of {', '.join(METHODS)}")
    if samples < replicates * 2 or replicates < 1:
        raise BadInput("--samples", samples, f"must be at least 2 per replicate ({2 * replicates})")
    if training < replicates:
        raise BadInput("--training", training, f"must be at least --replicates ({replicates})")
    model = tolerance_model(design)
    per = samples // replicates
    u = sobol_points(len(model), per, replicates, seed).reshape(-1, len(model))
    direction = _direction(design, section_model)     # also loads the screen before any fork
    use = method == "surrogate" or (method == "auto" and len(u) >= AUTO_MIN_SAMPLES)
    with ChunkPool(workers) as pool:
        if use:
            o, screening = surrogate_samples(design, model, u, replicates, training, section_model,
                                             direction, pool)
        else:
            o = _concat(pool.map(_evaluate_chunk, [(design, model, u[i], section_model, direction)
                                                   for i in pool.split(len(u))]))
            screening = SurrogateReport(
                method="exact", reason=None if method == "exact" else f"fewer than {AUTO_MIN_SAMPLES} samples",
                exact_screens=len(u), stuck=int(o.stuck.sum()), exact=np.ones(len(u), bool))
    estimate, interval = yield_estimate(o.works.reshape(replicates, per))
    nominal = evaluate_samples(design, model, np.full((1, len(model)), 0.5), section_model, direction)
    q = {}
    for key in ("right_close", "right_open", "left_close", "p_high", "p_low"):
        v = getattr(o, key)[o.works]
        q[key] = ({f"q{int(100 * p):02d}": float(np.quantile(v, p)) / 1e3 for p in (0.05, 0.5, 0.95)}
                  if len(v) else {})
    from ..section.models import resolve_model

    return YieldResult(design=design.name, samples=len(u), replicates=replicates, seed=seed,
                       section_model=resolve_model(section_model or design.section.model).value,
                       yield_fraction=estimate, interval=interval,
                       fraction_target=fraction, window=controller_window(o, fraction),
                       nominal_window=(None if not nominal.works[0] else
                                       (float(nominal.p_high[0]), float(nominal.p_low[0]))),
                       quantiles=q, failures=dict(o.failures), tolerances=model, outcome=o,
                       screening=screening)
