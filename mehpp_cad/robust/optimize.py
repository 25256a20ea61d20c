"""`mehpp optimize SPEC`: differential evolution over free design keys, resumable, constraints kept.

The spec (TOML, beside a base design like a sweep spec):

    name = "wider-window"
    base = "../baseline.toml"
    objective = "separation"       # separation | swing | net_volume, or a list of 2-3 of them
                                   # (a Pareto front: see below)
    [free]                         # design keys free to move, with [low, high] bounds
    "channel.membrane_thickness_mm" = [1.0, 1.6]
    "magnets.*.size_mm[2]" = [0.4, 1.0]
    [constraints]                  # all optional; "pumps" and "buildable" always hold
    max_chamber_kpa = 40           # |controller levels| at most this
    min_yield = 0.9                # tolerance yield (mehpp yield) at least this ...
    yield_samples = 32             # ... from this many samples
    beam_walls = true              # the wall beside the magnet at least frame.SHORT_WALL
                                   # thicknesses wide: where the fast frame model is a beam
                                   # (its error bars inside and outside: bench section)
    [run]
    population = 6                 # candidates per free key (scipy's popsize)
    generations = 30
    seed = 1
    tol = 0.01                     # scipy's relative convergence tolerance

Objectives, each a number the optimiser makes as large as it can (one
implementation each, from the screen's verdict):

- separation (kPa): the smaller of the two margins between the sections'
  switching pressures in the design's own pumping order
  (`sensitivity.switching_separation`): how far the pump is from losing
  its sequence;
- swing (kPa, negated): the controller's swing p_high - p_low at the
  screen's safety factor, the lowest pressures a controller must make;
- net_volume (uL): the net volume per cycle at the outlet at 1 Hz, water,
  default tubing, on the cells flow tier at `flow.setup.COARSE_CELL_LENGTH`
  (about a second of CPU per candidate; the one-state tiers rank designs by
  flow poorly, rank correlation 0.57-0.69 with the cells tier, and get the
  direction of the flow wrong on 6-8 of 33 designs: bench flow_tiers).

A candidate that breaks a constraint (does not pump, cannot be built or
screened, exceeds max_chamber_kpa, yields less than min_yield, has a wall
beside its magnets narrower than beam_walls allows) scores
PENALTY plus its violation, so every feasible one beats it and no reported
design breaks one. Search: scipy's differential_evolution (vectorised: a
generation is one batch through the one screen pipeline), seeded, no
polishing. Every evaluation is kept in an SQLite file in the output folder
(key: the spec's hash and the candidate's exact values) and committed per
generation, so a run killed at any point resumes with the same seed and
re-proposes the same candidates, read back instead of recomputed.

Several objectives (`objective = ["separation", "swing"]`): no single best
design but a Pareto front -- the feasible designs that no other evaluated
design beats in every objective at once. Search: pymoo's NSGA-II
(`robust.pareto`), seeded, a generation one batch through the same
`_evaluate` and store, constraints as one inequality (a candidate's penalty
score above); the front is taken over every feasible evaluation in the
store, and the best designs written are spread along it.
"""

from __future__ import annotations

import copy
import enum
import hashlib
import json
import math
import sqlite3
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..design import Design, design_from_dict
from ..errors import BadInput
from ..toml_files import read_toml

__all__ = ["Objective", "OptimizeSpec", "OptimizeResult", "load_optimize_spec", "optimize_spec_from_dict",
           "optimize", "write_results", "Evaluation", "PENALTY"]

PENALTY = 1.0e6


class Objective(enum.Enum):
    """What the optimiser makes as large as it can (see the module docstring)."""

    SEPARATION = "separation"
    SWING = "swing"
    NET_VOLUME = "net_volume"

    @property
    def unit(self) -> str:
        return "uL" if self is Objective.NET_VOLUME else "kPa"


@dataclass(frozen=True)
class FreeKey:
    key: str
    targets: tuple[tuple[str, str, int | None], ...]
    low: float
    high: float


@dataclass(frozen=True)
class OptimizeSpec:
    """A validated optimisation spec (see the module docstring)."""

    raw: dict[str, Any]
    name: str
    path: str
    base_raw: dict[str, Any]
    objectives: tuple[Objective, ...]     #: one (the best design) or 2-3 (a Pareto front)
    free: tuple[FreeKey, ...]
    max_chamber: float | None       #: Pa
    min_yield: float | None
    yield_samples: int
    beam_walls: bool                #: candidates outside the frame's beam domain are infeasible
    population: int
    generations: int
    seed: int
    tol: float

    @property
    def objective(self) -> Objective:
        """The first (or only) objective."""
        return self.objectives[0]

    @property
    def pareto(self) -> bool:
        return len(self.objectives) > 1

    @property
    def spec_hash(self) -> str:
        names = [o.value for o in self.objectives]
        body = {"base": self.base_raw, "objective": names[0] if len(names) == 1 else names,
                "free": [[f.key, f.low, f.high] for f in self.free],
                "constraints": [self.max_chamber, self.min_yield, self.yield_samples]}
        if self.beam_walls:   # named only when set, so the specs without it keep their hashes
            body["beam_walls"] = True
        if Objective.NET_VOLUME in self.objectives:   # its flow tier (it was once the quasi-static one)
            from ..flow.setup import COARSE_CELL_LENGTH

            body["net_volume"] = f"cells tier, cells of at most {COARSE_CELL_LENGTH * 1e3:g} mm"
        return hashlib.sha256(json.dumps(body, sort_keys=True, default=str).encode()).hexdigest()

    def design_raw(self, x: np.ndarray, name: str) -> dict[str, Any]:
        """The file-shaped design dict at free values x (file units)."""
        raw = copy.deepcopy(self.base_raw)
        for f, v in zip(self.free, x):
            for table, key, idx in f.targets:
                node = raw
                for part in table.split("."):
                    node = node.setdefault(part, {})
                if idx is None:
                    node[key] = float(v)
                else:
                    node[key][idx] = float(v)
        raw["name"] = name
        return raw


def _table(raw: Any, where: str) -> dict[str, Any]:
    if not isinstance(raw, dict):
        raise BadInput(where, raw, "must be a table")
    return raw


def _number(v: Any, where: str, lo: float | None = None, hi: float | None = None) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise BadInput(where, v, "must be a finite number")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise BadInput(where, v, f"must lie in [{lo}, {hi}]")
    return float(v)


def _integer(v: Any, where: str, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise BadInput(where, v, f"must be an integer in [{lo}, {hi}]")
    return v


_KNOWN = {"": {"name", "description", "base", "objective", "free", "constraints", "run"},
          "constraints": {"max_chamber_kpa", "min_yield", "yield_samples", "beam_walls"},
          "run": {"population", "generations", "seed", "tol"}}


def _reject_unknown(raw: dict[str, Any], table: str) -> None:
    import difflib

    for k in raw:
        if k not in _KNOWN[table]:
            close = difflib.get_close_matches(k, sorted(_KNOWN[table]), n=1, cutoff=0.6)
            where = f"{table}.{k}" if table else k
            raise BadInput(where, raw[k], "unknown key" + (f"; did you mean '{close[0]}'?" if close else ""))


def _objectives(v: Any) -> tuple[Objective, ...]:
    rule = ("must be one of " + ", ".join(o.value for o in Objective)
            + ", or a list of 2 or 3 different ones (a Pareto front)")
    names = v if isinstance(v, list) else [v]
    if not names or len(names) > 3 or len(set(map(str, names))) != len(names):
        raise BadInput("objective", v, rule)
    try:
        return tuple(Objective(n) for n in names)
    except ValueError:
        raise BadInput("objective", v, rule) from None


def optimize_spec_from_dict(raw: dict[str, Any], path: str | Path = "spec.toml") -> OptimizeSpec:
    """Validate a parsed optimisation spec; BadInput names the key, the value and the rule."""
    from ..paths import check_name
    from ..sweep.spec import _check_base_index, _check_one, _resolve_key

    path = Path(path)
    _table(raw, "spec")
    _reject_unknown(raw, "")
    name = check_name("name", raw.get("name", path.stem))
    base = raw.get("base")
    if not isinstance(base, str) or not base:
        raise BadInput("base", base, "is required: the base design file, relative to the spec")
    base_raw = read_toml((path.parent / base).resolve(), "base")
    try:
        design_from_dict({**base_raw, "name": "base"})
    except BadInput as exc:
        raise BadInput(f"base: {exc.key}", exc.value, exc.rule) from None
    objectives = _objectives(raw.get("objective", "separation"))
    free_raw = _table(raw.get("free"), "free") if "free" in raw else {}
    if not free_raw:
        raise BadInput("free", free_raw, "name at least one design key with [low, high] bounds")
    free = []
    for key, bounds in free_raw.items():
        where = f"free.{key}"
        vk = _resolve_key(key, "free", bounds)
        if not vk.numeric:
            raise BadInput(where, bounds, "only numeric keys can move freely")
        _check_base_index(vk, base_raw, where)
        if not (isinstance(bounds, list) and len(bounds) == 2):
            raise BadInput(where, bounds, "must be [low, high]")
        lo, hi = (_check_one(vk, b, where) for b in bounds)
        if not lo < hi:
            raise BadInput(where, bounds, "needs low < high")
        free.append(FreeKey(key, vk.targets, float(lo), float(hi)))
    cons = _table(raw.get("constraints", {}), "constraints")
    _reject_unknown(cons, "constraints")
    max_ch = cons.get("max_chamber_kpa")
    max_ch = None if max_ch is None else 1e3 * _number(max_ch, "constraints.max_chamber_kpa", 1e-3, 1e4)
    min_yield = cons.get("min_yield")
    min_yield = None if min_yield is None else _number(min_yield, "constraints.min_yield", 0.0, 1.0)
    ys = _integer(cons.get("yield_samples", 32), "constraints.yield_samples", 8, 100_000)
    beam_walls = cons.get("beam_walls", False)
    if not isinstance(beam_walls, bool):
        raise BadInput("constraints.beam_walls", beam_walls, "must be true or false")
    run = _table(raw.get("run", {}), "run")
    _reject_unknown(run, "run")
    return OptimizeSpec(
        raw=raw, name=name, path=str(path), base_raw=base_raw, objectives=objectives, free=tuple(free),
        max_chamber=max_ch, min_yield=min_yield, yield_samples=ys, beam_walls=beam_walls,
        population=_integer(run.get("population", 6), "run.population", 2, 1000),
        generations=_integer(run.get("generations", 30), "run.generations", 1, 100_000),
        seed=_integer(run.get("seed", 1), "run.seed", 0, 2**32 - 1),
        tol=_number(run.get("tol", 0.01), "run.tol", 0.0, 1.0))


def load_optimize_spec(path: str | Path) -> OptimizeSpec:
    return optimize_spec_from_dict(read_toml(path, "spec"), path)


@dataclass(frozen=True)
class Evaluation:
    """One candidate: free values x, its score (minimised), objective value (None if infeasible)."""

    x: tuple[float, ...]
    score: float
    value: float | None
    feasible: bool
    reason: str
    p_high: float | None = None     #: controller levels at the screen's safety factor (Pa)
    p_low: float | None = None
    values: tuple[float, ...] | None = None   #: every objective's value (feasible only)


class _Store:
    """Evaluations on disk (SQLite), keyed by the spec's hash and the candidate's exact values."""

    def __init__(self, path: Path, spec_hash: str):
        self.path, self.spec_hash = path, spec_hash
        path.parent.mkdir(parents=True, exist_ok=True)
        self.db = sqlite3.connect(str(path), timeout=60)   # a reader (a report) may hold it briefly
        self.db.execute("CREATE TABLE IF NOT EXISTS evaluations (key TEXT PRIMARY KEY, spec TEXT, "
                        "body TEXT)")
        self.db.commit()

    def key(self, x: np.ndarray) -> str:
        return hashlib.sha256((self.spec_hash + repr([float(v) for v in x])).encode()).hexdigest()

    def get(self, x: np.ndarray) -> Evaluation | None:
        row = self.db.execute("SELECT body FROM evaluations WHERE key = ?", (self.key(x),)).fetchone()
        if row is None:
            return None
        d = json.loads(row[0])
        return _from_json(d)

    def put_many(self, items: list[Evaluation]) -> None:
        rows = [(self.key(np.array(e.x)), self.spec_hash, json.dumps(e.__dict__)) for e in items]
        self.db.executemany("INSERT OR REPLACE INTO evaluations VALUES (?, ?, ?)", rows)
        self.db.commit()

    def all(self) -> list[Evaluation]:
        out = []
        for (body,) in self.db.execute("SELECT body FROM evaluations WHERE spec = ?", (self.spec_hash,)):
            out.append(_from_json(json.loads(body)))
        return out

    def close(self) -> None:
        self.db.close()


def _from_json(d: dict[str, Any]) -> Evaluation:
    values = d.get("values")
    return Evaluation(x=tuple(d["x"]), score=d["score"], value=d["value"], feasible=d["feasible"],
                      reason=d["reason"], p_high=d["p_high"], p_low=d["p_low"],
                      values=None if values is None else tuple(values))


def _objective_value(objective: Objective, design: Design, sec) -> float:
    """One objective of a design that pumps, from its section verdict (`verdict.SectionVerdict`)."""
    from .sensitivity import verdict_separation

    seq = sec.sequence
    if objective is Objective.SWING:
        return -(seq.p_high - seq.p_low) / 1e3
    if objective is Objective.SEPARATION:
        return verdict_separation(sec) / 1e3          # the candidate pumps (checked before)
    from ..flow.api import Tier, simulate
    from ..flow.setup import COARSE_CELL_LENGTH, cells_settings

    return simulate(design, cells_settings(design, cell_length=COARSE_CELL_LENGTH), Tier.CELLS,
                    verdict=sec).net_out * 1e9


def _short_wall(design: Design) -> float | None:
    """(SHORT_WALL - free wall) / SHORT_WALL where the design's wall beside its magnets is narrower
    than `frame.SHORT_WALL` thicknesses (outside the frame's beam domain), else None."""
    from ..section.frame import SHORT_WALL, short_wall_thicknesses
    from ..section.geometry import section_geometry

    short = short_wall_thicknesses(section_geometry(design, with_magnet=True))
    return None if short is None else (SHORT_WALL - short) / SHORT_WALL


def _pumping_fault(seq, direction: str) -> str:
    """Why a verdict's sequence breaks the "pumps in the base design's direction" constraint ("" if
    it does not)."""
    if not seq.peristaltic:
        return "does not pump"
    return "" if seq.direction == direction else f"pumps {seq.direction}"


def _chamber_excess(spec: OptimizeSpec, seq) -> float:
    """How far (Pa) the controller levels exceed max_chamber_kpa (<= 0: within it, or no limit)."""
    return -math.inf if spec.max_chamber is None else max(abs(seq.p_high), abs(seq.p_low)) - spec.max_chamber


def _evaluate(spec: OptimizeSpec, xs: np.ndarray, base_direction: str,
              raws: list[dict[str, Any]] | None = None) -> list[Evaluation]:
    """Score a batch of candidates (S, n_free) through the one screen pipeline.

    raws: the candidates' design dicts, if not the spec's base at xs (the base design itself).
    """
    from ..cad import check_buildable
    from ..screen import screen_batch_or_errors

    out: list[Evaluation | None] = [None] * len(xs)
    designs, where = [], []
    for i, x in enumerate(xs):
        try:
            raw = spec.design_raw(x, f"{spec.name}-candidate") if raws is None else raws[i]
            d = design_from_dict(raw)
            check_buildable(d)
        except BadInput as exc:
            out[i] = Evaluation(tuple(map(float, x)), PENALTY * 3, None, False, f"not buildable: {exc.key}")
            continue
        short = _short_wall(d) if spec.beam_walls else None
        if short is not None:
            # the shortfall in units of SHORT_WALL, so the search is led back into the domain
            out[i] = Evaluation(tuple(map(float, x)), PENALTY * 1.5 + short, None, False,
                                "wall beside the magnet under frame.SHORT_WALL thicknesses (beam_walls)")
            continue
        designs.append(d)
        where.append(i)
    rows = screen_batch_or_errors(designs) if designs else []
    for i, d, r in zip(where, designs, rows):
        x = tuple(map(float, xs[i]))
        if isinstance(r, Exception):
            out[i] = Evaluation(x, PENALTY * 2, None, False, f"cannot be screened: {getattr(r, 'key', '')}")
            continue
        seq = r.section.sequence
        wrong = _pumping_fault(seq, base_direction)
        if wrong:
            out[i] = Evaluation(x, PENALTY * 1.5, None, False, wrong)
            continue
        excess = _chamber_excess(spec, seq)
        if excess > 0:
            out[i] = Evaluation(x, PENALTY + excess, None, False, "exceeds max_chamber_kpa",
                                seq.p_high, seq.p_low)
            continue
        if spec.min_yield is not None:
            from .yield_mc import tolerance_yield

            y = tolerance_yield(d, samples=spec.yield_samples, replicates=4, seed=spec.seed).yield_fraction
            if y < spec.min_yield:
                out[i] = Evaluation(x, PENALTY + (spec.min_yield - y), None, False,
                                    f"yield {y:.2f} below min_yield", seq.p_high, seq.p_low)
                continue
        vals = tuple(_objective_value(o, d, r.section) for o in spec.objectives)
        out[i] = Evaluation(x, -vals[0], vals[0], True, "", seq.p_high, seq.p_low, vals)
    return out  # type: ignore[return-value]


@dataclass
class OptimizeResult:
    """What a run found: the best feasible evaluations, the per-generation history, the counts."""

    spec: OptimizeSpec
    best: list[Evaluation]
    base: Evaluation
    history: list[dict[str, float]]
    computed: int
    cached: int
    message: str
    files: list[str] = field(default_factory=list)
    flow: list[dict[str, Any]] = field(default_factory=list)   #: cells-tier flow of each best design
    pareto: list[Evaluation] = field(default_factory=list)     #: several objectives: the front
    feasible: list[Evaluation] = field(default_factory=list)   #: every feasible evaluation
    fe_checks: list[dict[str, Any]] = field(default_factory=list)   #: `check_best_on_fe`, per best design

    def to_dict(self) -> dict[str, Any]:
        keys = [f.key for f in self.spec.free]
        names = [o.value for o in self.spec.objectives]
        ev = (lambda e: {"values": {k: None if math.isnan(v) else v for k, v in zip(keys, e.x)},
                         "objective": e.value, "feasible": e.feasible,
                         "objectives": None if e.values is None else dict(zip(names, e.values)),
                         "reason": e.reason,
                         "p_high_kpa": None if e.p_high is None else e.p_high / 1e3,
                         "p_low_kpa": None if e.p_low is None else e.p_low / 1e3})
        out = {"name": self.spec.name, "objective": names[0] if len(names) == 1 else names,
               "unit": self.spec.objective.unit, "units": {o.value: o.unit for o in self.spec.objectives},
               "base": ev(self.base),
               "best": [{**ev(e), **({"flow": self.flow[k]} if k < len(self.flow) else {}),
                         **({"fe_check": self.fe_checks[k]} if k < len(self.fe_checks) else {})}
                        for k, e in enumerate(self.best)],
               "history": self.history,
               "evaluations_computed": self.computed, "evaluations_read_back": self.cached,
               "message": self.message, "files": self.files}
        if self.spec.pareto:
            out["pareto_front"] = [ev(e) for e in self.pareto]
        return out


def _base_values(spec: OptimizeSpec) -> np.ndarray:
    """The base design's free values (nan where the file leaves a key to its default)."""
    d = design_from_dict({**spec.base_raw, "name": "base"}).source
    vals = []
    for f in spec.free:
        table, key, idx = f.targets[0]
        node = d
        for part in table.split("."):
            node = node[part]
        v = node[key] if idx is None else node[key][idx]
        vals.append(np.nan if v is None else float(v))
    return np.array(vals)


def optimize(spec: OptimizeSpec, out_dir: str | Path, top: int = 3, progress: bool = False,
             workers: int = 1) -> OptimizeResult:
    """Run (or resume) the search; see the module docstring. Writes nothing but the store.

    One objective: the top best feasible designs. Several: the Pareto front of every feasible
    evaluation, and top designs spread along it as the best. workers: local processes (the
    sweeps' `ChunkPool`) a generation's new candidates are split over; each candidate's score
    does not depend on its chunk, so neither does the search.
    """
    import functools

    from scipy.optimize import differential_evolution

    from ..sweep.runner import ChunkPool

    direction = screen_direction(spec)
    store = _Store(Path(out_dir) / "evaluations.sqlite", spec.spec_hash)
    counts = {"computed": 0, "cached": 0}
    history: list[dict[str, float]] = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=spec.generations, desc=f"optimize {spec.name}", unit="gen", leave=False)

    evaluate = functools.partial(_evaluate, spec, base_direction=direction)

    def batch(xs: np.ndarray) -> list[Evaluation]:
        got: list[Evaluation | None] = [store.get(x) for x in xs]
        todo = [i for i, g in enumerate(got) if g is None]
        counts["cached"] += len(xs) - len(todo)
        if todo:
            new = xs[todo]
            # pool: the running ChunkPool of the search below
            fresh = [e for part in pool.map(evaluate, [new[i] for i in pool.split(len(new))]) for e in part]
            store.put_many(fresh)
            counts["computed"] += len(todo)
            for i, e in zip(todo, fresh):
                got[i] = e
        return got  # type: ignore[return-value]

    def func(x: np.ndarray) -> np.ndarray:         # vectorised: x is (n_free, S)
        return np.array([e.score for e in batch(x.T)])

    def callback(intermediate_result) -> None:
        fun = float(intermediate_result.fun)
        history.append({"generation": len(history) + 1, "best_objective": -fun if fun < PENALTY else None})
        if bar is not None:
            bar.update(1)

    def generation(entry: dict[str, Any]) -> None:
        history.append(entry)
        if bar is not None:
            bar.update(1)

    bounds = [(f.low, f.high) for f in spec.free]
    try:
        # forked after the base design's screen above loaded the pipeline: the workers share it
        with ChunkPool(workers) as pool:
            base_eval = _evaluate(spec, _base_values(spec)[None, :], direction,
                                  raws=[{**spec.base_raw, "name": f"{spec.name}-base"}])[0]
            if spec.pareto:
                from .pareto import nsga2_search

                message = nsga2_search(len(spec.objectives), bounds, spec.population * len(spec.free),
                                       spec.generations, spec.seed, batch, PENALTY, generation)
            else:
                message = str(differential_evolution(
                    func, bounds, popsize=spec.population, maxiter=spec.generations,
                    seed=spec.seed, tol=spec.tol, polish=False, vectorized=True, updating="deferred",
                    callback=callback,
                    init="sobol" if _is_pow2(spec.population * len(spec.free)) else "latinhypercube").message)
        feasible = sorted((e for e in store.all() if e.feasible), key=lambda e: e.score)
    finally:
        store.close()
        if bar is not None:
            bar.close()
    front: list[Evaluation] = []
    best = feasible[:top]
    if spec.pareto and feasible:
        from .pareto import nondominated, spread

        values = np.array([e.values for e in feasible])
        idx = nondominated(values)
        front = sorted((feasible[i] for i in idx), key=lambda e: -e.values[0])
        best = [front[i] for i in spread(np.array([e.values for e in front]), top)]
    return OptimizeResult(spec=spec, best=best, base=base_eval, history=history,
                          computed=counts["computed"], cached=counts["cached"], message=message,
                          pareto=front, feasible=feasible)


def check_best_on_fe(result: OptimizeResult, progress=None) -> list[dict[str, Any]]:
    """Screen each best design again on the FE (`section.fe_check`; about a minute per design the
    first time) and score it there: its objectives and whether it still meets the constraints the
    FE decides (pumps in the base design's direction, max_chamber_kpa; the tolerance yield is not
    re-run). Fills and returns result.fe_checks (one dict per best design, report.json's
    best[k].fe_check). progress(k, n, label) before each design."""
    from ..section.fe_check import check_designs

    spec = result.spec
    designs = [design_from_dict(spec.design_raw(np.array(e.x), f"{spec.name}-best{k}"))
               for k, e in enumerate(result.best, start=1)]
    base = screen_direction(spec)
    checks = check_designs(designs, [f"best {k}" for k in range(1, len(designs) + 1)], progress=progress)
    out = []
    for d, c in zip(designs, checks):
        fe = c.verdicts[1]
        reason = _pumping_fault(fe.sequence, base)
        if not reason and _chamber_excess(spec, fe.sequence) > 0:
            reason = "exceeds max_chamber_kpa"
        values = None if reason else {o.value: _objective_value(o, d, fe) for o in spec.objectives}
        out.append({**c.to_dict(), "feasible_on_fe": not reason, "reason_on_fe": reason,
                    "objectives_on_fe": values})
    result.fe_checks = out
    return out


def screen_direction(spec: OptimizeSpec) -> str:
    """The pumping direction the search holds candidates to: the base design's (left to right if
    the base does not pump)."""
    from ..screen import screen

    seq = screen(design_from_dict({**spec.base_raw, "name": "base"})).section.sequence
    return seq.direction if seq.peristaltic else "left_to_right"


def _is_pow2(n: int) -> bool:
    return n > 0 and n & (n - 1) == 0


def write_results(result: OptimizeResult, out_dir: str | Path) -> list[str]:
    """The best designs as design files, report.json, the convergence plot and, with several
    objectives, the Pareto front's plot (pareto.png), each atomically."""
    from ..atomic import atomic_write_bytes, atomic_write_text
    from ..flow.api import Tier, simulate
    from ..flow.setup import cells_settings
    from ..report.html import figure_png
    from ..toml_files import dump_toml
    from .plots import convergence_figure, pareto_figure

    out = Path(out_dir)
    spec = result.spec
    files = []
    result.flow = []
    for k, e in enumerate(result.best, start=1):
        raw = spec.design_raw(np.array(e.x), f"{spec.name}-best{k}")
        what = ", ".join(f"{o.value} {v:.4g} {o.unit}" for o, v in zip(spec.objectives, e.values or (e.value,)))
        raw["description"] = (f"{what} (mehpp optimize {Path(spec.path).name}, "
                              + (f"Pareto front point {k} of {len(result.best)} spread along it)"
                                 if spec.pareto else f"rank {k})"))
        design = design_from_dict(raw)
        # the answer `mehpp simulate` gives the design (cells tier, default cells, 1 Hz, water)
        flow = simulate(design, cells_settings(design), Tier.CELLS).to_dict()
        result.flow.append({"tier": "cells", "net_volume_ul": flow["net_volume_per_cycle_ul"],
                            "mean_flow_ml_min": flow["mean_flow_ml_min"],
                            "backflow_fraction": flow["backflow_fraction"], "periodicity": flow["periodicity"]})
        files.append(str(atomic_write_text(out / f"best{k}.toml", dump_toml(design.source))))
    pictures = ["convergence.png"] + (["pareto.png"] if spec.pareto else [])
    result.files = files + [str(out / "report.json")] + [str(out / name) for name in pictures]
    atomic_write_text(out / "report.json", json.dumps(result.to_dict(), indent=2, allow_nan=False,
                                                      default=lambda v: None) + "\n")
    atomic_write_bytes(out / "convergence.png", figure_png(convergence_figure(result), dpi=110))
    if spec.pareto:
        atomic_write_bytes(out / "pareto.png", figure_png(pareto_figure(result), dpi=110))
    return result.files
