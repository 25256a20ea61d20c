"""The Pareto front of an optimisation with several objectives (`mehpp optimize`).

NSGA-II (Deb et al. 2002, pymoo's implementation) proposes each generation
as one batch; the batch function is `optimize`'s, so candidates go through
the one screen pipeline and the SQLite store (a killed run resumes: the
seeded search re-proposes the same candidates, read back). Every objective
is maximised; a candidate that breaks a constraint carries its penalty score
(`optimize.PENALTY` plus its violation) as one inequality constraint, so
NSGA-II ranks every feasible candidate above it. The front reported is the
nondominated set of every feasible evaluation, not only the last population.
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

__all__ = ["nondominated", "spread", "nsga2_search"]


def nondominated(values: np.ndarray) -> np.ndarray:
    """Indices (increasing) of the rows of values (N, M) that no other row dominates, every column
    maximised: no other row is >= in every column and > in one. Exact duplicates all stay."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    values = np.asarray(values, float)
    if values.ndim != 2 or len(values) == 0:
        return np.zeros(0, int)
    return np.sort(np.asarray(NonDominatedSorting().do(-values, only_non_dominated_front=True), int))


def spread(values: np.ndarray, k: int) -> np.ndarray:
    """k indices of front points (N, M) spread along it: evenly by rank in the first objective,
    its two ends included (all N if N <= k)."""
    order = np.argsort(-np.asarray(values, float)[:, 0], kind="stable")
    if len(order) <= k:
        return order
    return order[np.unique(np.round(np.linspace(0, len(order) - 1, k)).astype(int))]


def nsga2_search(n_objectives: int, bounds: Sequence[tuple[float, float]], population: int,
                 generations: int, seed: int, batch: Callable[[np.ndarray], list[Any]],
                 penalty: float, on_generation: Callable[[dict[str, Any]], None] | None = None) -> str:
    """Run NSGA-II; batch(xs (S, n)) -> evaluations with .feasible, .values, .score. Returns a message.

    on_generation gets {"generation", "front_size", "best": [each objective's best on the
    current front, or None]} after each generation.
    """
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.callback import Callback
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    lo = np.array([b[0] for b in bounds], float)
    hi = np.array([b[1] for b in bounds], float)

    class _Problem(Problem):
        def __init__(self) -> None:
            super().__init__(n_var=len(bounds), n_obj=n_objectives, n_ieq_constr=1, xl=lo, xu=hi)

        def _evaluate(self, x, out, *args, **kwargs):
            evs = batch(np.asarray(x, float))
            out["F"] = np.array([[-v for v in e.values] if e.feasible else [penalty] * n_objectives
                                 for e in evs])
            # <= 0 feasible; an infeasible candidate's violation grows with its penalty score
            out["G"] = np.array([[-1.0] if e.feasible else [e.score / penalty] for e in evs])

    class _Progress(Callback):
        def notify(self, algorithm) -> None:
            f, g = algorithm.opt.get("F"), algorithm.opt.get("G")
            ok = np.asarray(g, float)[:, 0] <= 0
            best = [float(-f[ok, j].min()) if ok.any() else None for j in range(n_objectives)]
            if on_generation is not None:
                on_generation({"generation": int(algorithm.n_gen), "front_size": int(ok.sum()),
                               "best": best})

    minimize(_Problem(), NSGA2(pop_size=population, eliminate_duplicates=True), ("n_gen", generations),
             seed=seed, callback=_Progress(), verbose=False)
    return f"NSGA-II: {generations} generations of {population} candidates"
