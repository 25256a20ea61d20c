"""Which tolerance moves the verdict most: first-order and total Sobol indices (SALib).

The output is the switching separation (Pa): the smaller of the two margins
that make the pump pump in its nominal direction, the gap between the
sections' closing pressures and the gap between their opening pressures,
signed so that a sample whose order flips is negative. The inputs are the
tolerance model's, grouped by `tolerances.Factor` (SALib groups: an index
per factor, so the count of model runs is N (G + 2) with G groups,
Saltelli's scheme without second-order terms). Estimators: Saltelli (2010)
first order and Jansen total, as SALib's `sobol.analyze` implements them,
with bootstrap 95 % intervals.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..design import Design
from ..errors import BadInput
from .tolerances import Tolerance, tolerance_model
from .yield_mc import SampleOutcome, evaluate_samples

__all__ = ["SobolIndices", "sobol_indices", "switching_separation", "verdict_separation",
           "tolerance_sensitivity"]


@dataclass(frozen=True)
class SobolIndices:
    """Per group: first-order S1, total ST and their bootstrap half widths; runs: model evaluations."""

    names: tuple[str, ...]
    first: np.ndarray
    total: np.ndarray
    first_conf: np.ndarray
    total_conf: np.ndarray
    runs: int
    filled: int = 0          #: runs with no separation (not screenable), set to the worst one seen

    def to_dict(self) -> dict:
        return {"runs": self.runs, "filled": self.filled,
                "indices": [{"factor": n, "S1": float(a), "S1_conf": float(b), "ST": float(c),
                             "ST_conf": float(d)}
                            for n, a, b, c, d in zip(self.names, self.first, self.first_conf,
                                                     self.total, self.total_conf)]}


def sobol_indices(f: Callable[[np.ndarray], np.ndarray], groups: Sequence[str], n: int,
                  seed: int = 2026) -> SobolIndices:
    """Sobol indices of f over the unit cube [0, 1)^d, d = len(groups), one index per group name.

    f maps (M, d) points to (M,) outputs; n is SALib's base sample size (a power of 2).
    """
    from SALib.analyze import sobol as analyze
    from SALib.sample import sobol as sample

    if n < 4 or n & (n - 1):
        raise BadInput("--sensitivity-samples", n, "must be a power of 2, at least 4")
    d = len(groups)
    names = list(dict.fromkeys(groups))
    problem = {"num_vars": d, "names": [f"x{i}" for i in range(d)], "bounds": [[0.0, 1.0]] * d}
    if len(names) < d:
        problem["groups"] = list(groups)
    x = sample.sample(problem, n, calc_second_order=False, seed=seed)
    y = np.asarray(f(x), float)
    bad = ~np.isfinite(y)
    if bad.all():
        raise BadInput("tolerances", "every sample", "no sample gives a finite output: nothing to analyse")
    y = np.where(bad, np.min(y[~bad]), y)
    r = analyze.analyze(problem, y, calc_second_order=False, seed=seed)
    order = names if "groups" in problem else problem["names"]
    label = names if "groups" in problem else list(groups)
    idx = [order.index(k) for k in order]
    return SobolIndices(names=tuple(label), first=np.asarray(r["S1"])[idx],
                        total=np.asarray(r["ST"])[idx], first_conf=np.asarray(r["S1_conf"])[idx],
                        total_conf=np.asarray(r["ST_conf"])[idx], runs=len(x), filled=int(bad.sum()))


def switching_separation(o: SampleOutcome, direction: str) -> np.ndarray:
    """The smaller margin of the nominal order (Pa; nan where a sample has no switching pressures)."""
    sign = 1.0 if direction == "left_to_right" else -1.0
    closing = sign * (o.right_close - o.left_close)
    opening = sign * (o.left_open - o.right_open)
    return np.minimum(closing, opening)


def verdict_separation(section) -> float | None:
    """The switching separation (Pa) of one `verdict.SectionVerdict` in its own pumping order;
    None if it does not pump."""
    from .yield_mc import SampleOutcome

    seq = section.sequence
    if not seq.peristaltic:
        return None
    one = (lambda v: np.array([np.nan if v is None else 1e3 * v]))
    o = SampleOutcome(works=np.ones(1, bool), p_high=np.zeros(1), p_low=np.zeros(1),
                      right_close=one(section.kpa(section.right.p_close)),
                      right_open=one(section.kpa(section.right.p_open)),
                      left_close=one(section.kpa(section.left.p_close)),
                      left_open=one(section.kpa(section.left.p_open)))
    return float(switching_separation(o, seq.direction)[0])


def tolerance_sensitivity(design: Design, n: int = 32, seed: int = 2026,
                          section_model: str | None = None) -> SobolIndices:
    """Sobol indices of the design's switching separation by tolerance factor."""
    from .yield_mc import _direction

    model: list[Tolerance] = tolerance_model(design)
    direction = _direction(design, section_model)
    return sobol_indices(
        lambda u: switching_separation(evaluate_samples(design, model, u, section_model, direction),
                                       direction),
        [t.factor.value for t in model], n, seed)
