"""Sweep specs: load a TOML spec, validate it against the design schema, expand it into points.

Spec syntax (see designs/sweeps/README.md):

    name = "example"                  # optional; default: the file name
    description = "..."               # optional
    base = "../baseline.toml"         # the base design, relative to this file

    [vary]                            # Cartesian grid over these keys
    "channel.membrane_thickness_mm" = [0.8, 1.0, 1.2]          # explicit list
    "stiffness.youngs_modulus_mpa" = {linspace = [0.5, 2.0, 4]} # a, b, n (ends included)
    "channel.z0_mm" = {logspace = [2.0, 6.0, 5]}               # a, b, n log-spaced values
    "magnets.inner.size_mm[2]" = [0.5, 1.0]                    # one list element (0-based)
    "magnets.*.grade" = ["N42", "N52"]                         # inner and outer together

    [sample]                          # quasi-random points over several keys
    method = "sobol"                  # or "lhs"
    n = 64
    seed = 1
    bounds = { "housing.stop_gap_mm" = [0.5, 3.0], "housing.skin_thickness_mm" = [0.4, 1.5] }
    log = ["housing.stop_gap_mm"]     # optional: sample these log-uniformly

    [run]
    chunk = 256                       # points per task (a transaction in the database)

    [report]
    map = ["channel.z0_mm", "housing.stop_gap_mm"]   # axes of the feasible-region map
    top = 10                          # designs listed in the report
    hifi = 3                          # best designs re-screened with --hifi for the report

    [flow]                            # optional: flow columns of the points that pump (flow_columns.py)
    tier = "cells"                    # default; or "quasi-static", "lumped" (poor for ranking)
    cell_length_mm = 1.25             # cells tier: the longest cell
    frequency_hz = 1.0
    fluid = "water"                   # back_pressure_kpa and wall_loss_factor (not quasi-static),
                                      # tube_id_mm, tube_length_mm too
    rank_by = "mean_flow_ml_min"      # optional: --best and the report rank by this, largest first

Points are numbered grid-major: index = grid_index * n_sample + sample_index,
the grid in the order the [vary] keys are written, the last one fastest.
`[vary]` keys may also be written as TOML dotted keys (channel.z0_mm = [...])
when they contain no '[' or '*'.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import json
import math
import re
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from ..design import Design, check_value
from ..design_schema import SCHEMA, KeySpec, all_keys
from ..errors import BadInput
from ..paths import check_name
from ..toml_files import read_toml
from .flow_columns import FLOW_KEYS, FlowSpec

__all__ = ["SweepSpec", "VaryKey", "load_spec", "spec_from_dict", "MAX_POINTS", "SPEC_KEYS",
           "LARGE_SWEEP", "MAX_SAMPLES", "SECONDS_PER_POINT_WORKER", "FLOW_SECONDS_PER_POINT", "BYTES_PER_POINT", "SweepCost",
           "sweep_cost"]

MAX_POINTS = 10_000_000
#: [sample] points are held in memory (n x keys floats): at most this many
MAX_SAMPLES = 1_000_000
#: above this many points a sweep starts only with --yes or [run] yes = true
LARGE_SWEEP = 200_000
#: cost model of the estimate printed for a large sweep. Time: the measured rates
#: per point and worker -- the frame section model (the default, compiled kernel):
#: 0.062 s (median of 3 runs of 1,200 baseline-like points on 2 workers, 37 s end to
#: end, a shared machine; README, Sweeps); the linear model: 1/600 s (the 20,000-design
#: linear bench grid on 2 workers in 14.3 and 20.4 s end to end at load 5.8-6.4 on 2
#: cores, 1,000-1,400 designs/s, with the columnar result path; 26.5 and 27.7 s before
#: it). Disk: SQLite 2.1 kB per row (406 MB at 190,000 rows,
#: measured) plus the CSV export, about as large again.
SECONDS_PER_POINT_WORKER = 0.062
SECONDS_PER_POINT_WORKER_LINEAR = 1 / 600
#: a [flow] table's extra CPU per design that pumps, by tier (throughput.toml, 192 of 240 points pump,
#: 2 workers, two interleaved pairs at load 1-2 after the compiled branch walk: quasi-static 5-13 ms,
#: lumped 42-52 ms; README, Sweeps): counted for every point, the larger of each
FLOW_SECONDS_PER_POINT = {"quasi-static": 0.013, "lumped": 0.052,
                          # cells of 1.25 mm: median over bench flow_tiers' designs, about 1 s
                          "cells": 1.0}
BYTES_PER_POINT = 4_300
DEFAULT_CHUNK = 256
SPEC_KEYS = {
    "": ("name", "description", "base", "vary", "sample", "run", "report", "flow"),
    "sample": ("method", "n", "seed", "bounds", "log"),
    "run": ("chunk", "yes"),
    "report": ("map", "top", "hifi"),
    "flow": FLOW_KEYS,
}
_RANGE_KINDS = ("linspace", "logspace")
_KEY_RE = re.compile(r"^(?P<path>[A-Za-z0-9_.*]+?)(?:\[(?P<index>-?\d+)\])?$")


@dataclass(frozen=True)
class VaryKey:
    """One varied spec key and the design keys it sets.

    key: as written ('magnets.*.size_mm[2]'); targets: (table, name, index or
    None) per design key it sets; spec: the schema entry (the same for all).
    """

    key: str
    targets: tuple[tuple[str, str, int | None], ...]
    spec: KeySpec

    @property
    def numeric(self) -> bool:
        return self.spec.kind == "float" or (self.spec.kind == "floats" and self.targets[0][2] is not None)


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep spec; see the module docstring."""

    raw: dict[str, Any]  # the spec file's content as parsed
    name: str
    description: str
    path: str
    base_path: str
    base_raw: dict[str, Any]
    grid: tuple[tuple[VaryKey, tuple[Any, ...]], ...]
    sample_keys: tuple[VaryKey, ...]
    samples: np.ndarray  # (n_sample, len(sample_keys)); (1, 0) without a [sample] table
    sample_info: dict[str, Any]
    chunk: int
    report: dict[str, Any] = field(default_factory=dict)
    flow: FlowSpec | None = None   # the [flow] table: flow columns (None: none, the screen only)

    @property
    def keys(self) -> list[str]:
        """The varied spec keys: grid keys in order, then sample keys."""
        return [vk.key for vk, _ in self.grid] + [vk.key for vk in self.sample_keys]

    @property
    def n_grid(self) -> int:
        return math.prod(len(v) for _, v in self.grid)

    @property
    def n_sample(self) -> int:
        return int(self.samples.shape[0])

    @property
    def n_points(self) -> int:
        return self.n_grid * self.n_sample

    @property
    def spec_hash(self) -> str:
        """sha256 of everything that decides the points, their chunks and their columns (not
        [report], not [flow] rank_by; a spec without [flow] hashes as before it existed)."""
        body = {
            "base": self.base_raw,
            "grid": [[vk.key, list(v)] for vk, v in self.grid],
            "sample": self.sample_info,
            # a digest, not the list: 1e6 samples as JSON would cost the parent 100s of MB
            "samples": hashlib.sha256(np.ascontiguousarray(self.samples, dtype="<f8").tobytes()
                                      ).hexdigest() + f":{self.samples.shape}",
            "chunk": self.chunk,
        }
        if self.flow is not None:
            body["flow"] = self.flow.hash_body()
        text = json.dumps(body, sort_keys=True, separators=(",", ":"), default=str)
        return hashlib.sha256(text.encode()).hexdigest()

    def values(self, index: int) -> dict[str, Any]:
        """The varied values of point `index` (spec key -> value)."""
        if not 0 <= index < self.n_points:
            raise IndexError(index)
        g, s = divmod(index, self.n_sample)
        out: dict[str, Any] = {}
        sizes = [len(v) for _, v in self.grid]
        picks = []
        for size in reversed(sizes):
            g, r = divmod(g, size)
            picks.append(r)
        for (vk, vals), r in zip(self.grid, reversed(picks)):
            out[vk.key] = vals[r]
        for j, vk in enumerate(self.sample_keys):
            out[vk.key] = float(self.samples[s, j])
        return out

    def point_raw(self, index: int, values: dict[str, Any] | None = None) -> dict[str, Any]:
        """The file-shaped design dict of point `index` (mm units), named '<spec>-<index>';
        values: `values(index)` if the caller has it already."""
        raw = _tree_copy(self.base_raw)
        by_key = {vk.key: vk for vk, _ in self.grid}
        by_key.update({vk.key: vk for vk in self.sample_keys})
        for key, value in (self.values(index) if values is None else values).items():
            for table, name, idx in by_key[key].targets:
                node = raw
                for part in table.split("."):
                    node = node.setdefault(part, {})
                if idx is None:
                    node[name] = copy.deepcopy(value)
                else:
                    node[name][idx] = value
        raw["name"] = f"{self.name}-{index}"
        return raw


    @cached_property
    def _derivation(self) -> tuple[dict[str, Any], Any, tuple, tuple, Design]:
        """What `point_design` derives every point from (computed once per process): the base
        design's normalized dict, the content-hash template of its varied leaves, the copy plan
        (the tables and lists on the paths to the varied leaves, parents first: (parent's
        position in the plan, key)), each varied key's leaves ((plan position, key or index) in
        the template's leaf order) and the base design built from that dict (whose parts a point
        takes where it shares their tables)."""
        from ..design import HashTemplate, design_from_normalized, normalized_dict

        base = normalized_dict({**self.base_raw, "name": "base"})
        by_key = {vk.key: vk.targets for vk, _ in self.grid}
        by_key.update({vk.key: vk.targets for vk in self.sample_keys})
        leaves = [t for targets in by_key.values() for t in targets]
        at: dict[tuple, int] = {(): 0}
        copies: list[tuple[int, str]] = []

        def node(path: tuple) -> int:
            if path not in at:
                parent = node(path[:-1])
                copies.append((parent, path[-1]))
                at[path] = len(copies)
            return at[path]

        slots = []
        for key, targets in by_key.items():
            mine = []
            for table, name, idx in targets:
                parts = tuple(table.split("."))
                mine.append((node(parts), name) if idx is None else (node(parts + (name,)), idx))
            slots.append((key, tuple(mine)))
        return base, HashTemplate(base, leaves), tuple(copies), tuple(slots), design_from_normalized(dict(base))

    def point_design(self, index: int, values: dict[str, Any] | None = None) -> Design:
        """The design of point `index`, equal to `design_from_dict(point_raw(index))` (tested),
        derived without re-validating the base: its normalized dict with the point's values
        put in place (each was checked against its key's rule when the spec was loaded, or
        lies between checked sample bounds) and the rules between keys checked as for any
        design (BadInput names the key). The content hash comes from a template of the
        base's canonical text. values: `values(index)` if the caller has it already."""
        from ..design import design_from_normalized

        base, template, copies, slots, like = self._derivation
        # a copy of the base's dict along the paths to the varied leaves only (the same tables
        # for every point: the plan): the subtrees a point does not change are shared with the
        # base (nothing changes a design's source in place; a deep copy of the whole tree was a
        # quarter of a linear point's design time)
        src = dict(base)
        nodes: list[Any] = [src]
        for parent, key in copies:
            up = nodes[parent]
            child = up[key]
            child = up[key] = list(child) if type(child) is list else dict(child)
            nodes.append(child)
        leaf_values = []
        values = self.values(index) if values is None else values
        for key, places in slots:   # the template's leaf order
            value = values[key]
            for at, slot in places:
                nodes[at][slot] = value if type(value) in _SCALARS else _tree_copy(value)
                leaf_values.append(value)
        src["name"] = f"{self.name}-{index}"
        design = design_from_normalized(src, like)
        if template.usable:
            # a cached_property's value lives in the instance __dict__ (frozen dataclasses allow it)
            design.__dict__["content_hash"] = template.content_hash(leaf_values)
        return design


#: parsed TOML values that need no copy
_SCALARS = frozenset({str, float, int, bool})


def _tree_copy(value: Any) -> Any:
    """A deep copy of parsed TOML (dicts, lists, immutable scalars), ~5x cheaper than
    copy.deepcopy, which a sweep paid once per point; anything else goes to deepcopy."""
    t = type(value)
    if t is dict:
        return {k: _tree_copy(v) for k, v in value.items()}
    if t is list:
        return [_tree_copy(v) for v in value]
    if t in (str, float, int, bool) or value is None:
        return value
    return copy.deepcopy(value)


# --------------------------------------------------------------------------- loading

def load_spec(path: str | Path) -> SweepSpec:
    """Load and validate a sweep spec file; BadInput names the offending key."""
    return spec_from_dict(read_toml(path, "spec"), Path(path))


def _unknown(table: str, key: str, value: Any) -> BadInput:
    known = SPEC_KEYS[table]
    close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
    hint = f"; did you mean '{close[0]}'?" if close else f" (known: {', '.join(known)})"
    dotted = f"{table}.{key}" if table else key
    return BadInput(dotted, value, "unknown spec key" + hint)


def _check_table(raw: Any, table: str) -> dict[str, Any]:
    if not isinstance(raw, dict):
        raise BadInput(table or "spec", raw, "must be a TOML table")
    for k, v in raw.items():
        if k not in SPEC_KEYS[table]:
            raise _unknown(table, k, v)
    return raw


def _resolve_key(key: str, where: str, value: Any) -> VaryKey:
    """'magnets.*.size_mm[2]' -> the design keys it sets; BadInput (with the value given) if none
    or ill-formed."""
    if not isinstance(key, str):
        raise BadInput(where, key, "keys must be strings")
    m = _KEY_RE.match(key)
    if not m:
        raise BadInput(f"{where}.{key}", value, "ill-formed key; write table.key, table.key[i] "
                       "or magnets.*.key")
    path, index = m.group("path"), m.group("index")
    table, _, name = path.rpartition(".")
    if "*" in name:
        raise BadInput(f"{where}.{key}", value, "'*' may stand for a table name only (magnets.*.grade)")
    pattern = re.compile("^" + re.escape(table).replace(r"\*", "[^.]+") + "$")
    tables = [t for t in SCHEMA if pattern.match(t)] if "*" in table else [table]
    found = [(t, s) for t in tables if t in SCHEMA for s in SCHEMA[t] if s.name == name]
    if not found:
        close = difflib.get_close_matches(path, all_keys(), n=1, cutoff=0.6)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise BadInput(f"{where}.{key}", value, "unknown design key" + hint)
    spec = found[0][1]
    if spec.name == "name":
        raise BadInput(f"{where}.{key}", value, "the design name is set by the sweep (<spec>-<index>)")
    idx = None
    if index is not None:
        if spec.kind != "floats":
            raise BadInput(f"{where}.{key}", value, f"[{index}] indexes a list, but {path} is not a list")
        idx = int(index)
        top = max(spec.lengths or (3,))
        if not 0 <= idx < top:
            raise BadInput(f"{where}.{key}", value, f"index must lie in 0..{top - 1}")
    return VaryKey(key=key, targets=tuple((t, s.name, idx) for t, s in found), spec=spec)


def _check_one(vk: VaryKey, value: Any, where: str) -> Any:
    """Check one value against the schema rule of the key (type, sign, choices, maximum)."""
    spec = vk.spec
    if vk.targets[0][2] is not None:
        spec = KeySpec(spec.name, "float", None, spec.doc, spec.positive, maximum=spec.maximum)
    if value is None:
        raise BadInput(where, None, "values must not be empty")
    try:
        return check_value(vk.targets[0][0], spec, value)
    except BadInput as exc:
        raise BadInput(where, exc.value, exc.rule) from None


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
        raise BadInput(where, v, "must be a finite number")
    return float(v)


def _count(v: Any, where: str, lo: int = 1) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise BadInput(where, v, "must be an integer")
    if v < lo:
        raise BadInput(where, v, f"must be at least {lo}")
    if v > MAX_POINTS:
        raise BadInput(where, v, f"must be at most {MAX_POINTS}")
    return v


def _expand(vk: VaryKey, value: Any, where: str) -> tuple[Any, ...]:
    if isinstance(value, dict):
        kinds = [k for k in value if k in _RANGE_KINDS]
        if len(value) != 1 or not kinds:
            extra = next((k for k in value if k not in _RANGE_KINDS), None)
            close = difflib.get_close_matches(str(extra), _RANGE_KINDS, n=1, cutoff=0.5)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise BadInput(f"{where}.{extra}" if extra else where, value,
                           "a range is {linspace = [a, b, n]} or {logspace = [a, b, n]}" + hint)
        kind = kinds[0]
        rng = value[kind]
        w = f"{where}.{kind}"
        if not vk.numeric:
            raise BadInput(w, rng, f"ranges need a number key; {vk.key} is a {vk.spec.kind}")
        if not isinstance(rng, list) or len(rng) != 3:
            raise BadInput(w, rng, "must be [a, b, n]")
        a, b = _number(rng[0], w), _number(rng[1], w)
        n = _count(rng[2], w)
        if kind == "logspace":
            if a <= 0 or b <= 0:
                raise BadInput(w, rng, "logspace ends must be positive (values, not exponents)")
            vals = np.geomspace(a, b, n) if n > 1 else np.array([a])
        else:
            vals = np.linspace(a, b, n)
        values = [float(v) for v in vals]
    elif isinstance(value, list):
        if not value:
            raise BadInput(where, value, "must list at least one value")
        values = value
    else:
        raise BadInput(where, value, "must be a list of values or {linspace|logspace = [a, b, n]}")
    out = [_check_one(vk, v, where) for v in values]
    return tuple(out)


def _flatten_vary(raw: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out = []
    for k, v in raw.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict) and not (set(v) & set(_RANGE_KINDS)):
            out.extend(_flatten_vary(v, key))
        else:
            out.append((key, v))
    return out


def _samples(raw: dict[str, Any], taken: set[str]) -> tuple[tuple[VaryKey, ...], np.ndarray, dict]:
    _check_table(raw, "sample")
    method = raw.get("method", "sobol")
    if method not in ("sobol", "lhs"):
        close = difflib.get_close_matches(str(method), ("sobol", "lhs"), n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise BadInput("sample.method", method, "must be one of sobol, lhs" + hint)
    if "n" not in raw:
        raise BadInput("sample.n", None, "is required")
    n = _count(raw["n"], "sample.n")
    if n > MAX_SAMPLES:
        raise BadInput("sample.n", n, f"must be at most {MAX_SAMPLES} (the samples are held in "
                       "memory; grid the other keys with [vary] instead)")
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise BadInput("sample.seed", seed, "must be a non-negative integer")
    bounds = raw.get("bounds")
    if not isinstance(bounds, dict) or not bounds:
        raise BadInput("sample.bounds", bounds, "must be a table of key = [low, high]")
    log = raw.get("log", [])
    if not isinstance(log, list) or not all(isinstance(k, str) for k in log):
        raise BadInput("sample.log", log, "must be a list of keys from sample.bounds")
    flat = _flatten_vary(bounds)
    keys, lows, highs = [], [], []
    for key, b in flat:
        where = f"sample.bounds.{key}"
        vk = _resolve_key(key, "sample.bounds", b)
        if not vk.numeric:
            raise BadInput(where, b, f"sampling needs a number key; {key} is a {vk.spec.kind}")
        if key in taken:
            raise BadInput(where, b, "is also in [vary]; vary a key in one place only")
        if not isinstance(b, list) or len(b) != 2:
            raise BadInput(where, b, "must be [low, high]")
        lo, hi = _number(b[0], where), _number(b[1], where)
        if not lo < hi:
            raise BadInput(where, b, "needs low < high")
        _check_one(vk, lo, where)
        _check_one(vk, hi, where)
        if key in log and lo <= 0:
            raise BadInput(where, b, "a log-uniform range needs low > 0")
        keys.append(vk)
        lows.append(lo)
        highs.append(hi)
    for k in log:
        if k not in [vk.key for vk in keys]:
            raise BadInput("sample.log", k, "is not a key of sample.bounds")
    _no_overlap(keys, "sample.bounds")
    from scipy.stats import qmc

    d = len(keys)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # sobol: n not a power of 2 loses balance, not correctness
        engine = qmc.Sobol(d, scramble=True, seed=seed) if method == "sobol" else \
            qmc.LatinHypercube(d, seed=seed)
        unit = engine.random(n)
    lo_a, hi_a = np.array(lows), np.array(highs)
    is_log = np.array([vk.key in log for vk in keys])
    with np.errstate(divide="ignore", invalid="ignore"):
        lin = lo_a + unit * (hi_a - lo_a)
        lg = np.exp(np.log(np.where(is_log, lo_a, 1.0))
                    + unit * (np.log(np.where(is_log, hi_a, 1.0)) - np.log(np.where(is_log, lo_a, 1.0))))
    pts = np.where(is_log, lg, lin)
    info = {"method": method, "n": n, "seed": seed,
            "bounds": {vk.key: [lo, hi] for vk, lo, hi in zip(keys, lows, highs)}, "log": sorted(log)}
    return tuple(keys), pts, info


def _no_overlap(keys: list[VaryKey], where: str) -> None:
    seen: dict[tuple, str] = {}
    for vk in keys:
        for t in vk.targets:
            for other in ([t] if t[2] is None else [t, (t[0], t[1], None)]):
                if other in seen and seen[other] != vk.key:
                    raise BadInput(f"{where}.{vk.key}", None,
                                   f"sets the same design key as '{seen[other]}'")
            seen[t] = vk.key
            if t[2] is None and vk.spec.kind == "floats":
                for s in list(seen):
                    if s[:2] == t[:2] and s[2] is not None and seen[s] != vk.key:
                        raise BadInput(f"{where}.{vk.key}", None,
                                       f"sets the same design key as '{seen[s]}'")


def spec_from_dict(raw: dict[str, Any], path: str | Path = "spec.toml",
                   base_raw: dict[str, Any] | None = None) -> SweepSpec:
    """Validate a parsed spec (path: where it came from, for `base` and the default name).

    base_raw: the base design's parsed content, instead of reading `base`
    (a report re-creating the spec stored in a sweep database).
    """
    from ..design import design_from_dict

    path = Path(path)
    _check_table(raw, "")
    name = check_name("name", raw.get("name", path.stem))
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise BadInput("description", description, "must be a string")
    base = raw.get("base")
    if not isinstance(base, str) or not base:
        raise BadInput("base", base, "is required: the base design file, relative to the spec")
    base_path = (path.parent / base).resolve()
    if base_raw is None:
        base_raw = read_toml(base_path, "base")
    try:
        design_from_dict({**base_raw, "name": "base"})
    except BadInput as exc:
        raise BadInput(f"base: {exc.key}", exc.value, exc.rule) from None

    vary = raw.get("vary", {})
    if not isinstance(vary, dict):
        raise BadInput("vary", vary, "must be a table of key = values")
    grid = []
    for key, value in _flatten_vary(vary):
        vk = _resolve_key(key, "vary", value)
        _check_base_index(vk, base_raw, f"vary.{key}")
        grid.append((vk, _expand(vk, value, f"vary.{key}")))
    _no_overlap([vk for vk, _ in grid], "vary")
    taken = {vk.key for vk, _ in grid}
    if "sample" in raw:
        sample_keys, samples, info = _samples(raw["sample"], taken)
        for vk in sample_keys:
            _check_base_index(vk, base_raw, f"sample.bounds.{vk.key}")
        _no_overlap([vk for vk, _ in grid] + list(sample_keys), "sample.bounds")
    else:
        sample_keys, samples, info = (), np.zeros((1, 0)), {}
    if not grid and not sample_keys:
        raise BadInput("vary", {}, "nothing to sweep: give [vary] keys or a [sample] table")

    run = _check_table(raw.get("run", {}), "run")
    chunk = _count(run.get("chunk", DEFAULT_CHUNK), "run.chunk")
    if not isinstance(run.get("yes", False), bool):
        raise BadInput("run.yes", run["yes"], "must be true or false")
    report = _check_table(raw.get("report", {}), "report")
    keys = [vk.key for vk, _ in grid] + [vk.key for vk in sample_keys]
    rmap = report.get("map")
    if rmap is not None:
        if (not isinstance(rmap, list) or len(rmap) != 2
                or not all(isinstance(k, str) for k in rmap) or rmap[0] == rmap[1]):
            raise BadInput("report.map", rmap, "must name two different varied keys")
        for k in rmap:
            if k not in keys:
                close = difflib.get_close_matches(k, keys, n=1, cutoff=0.5)
                hint = f"; did you mean '{close[0]}'?" if close else ""
                raise BadInput("report.map", k, "is not a varied key" + hint)
    top = _count(report.get("top", 10), "report.top")
    hifi = _count(report.get("hifi", 3), "report.hifi", lo=0)
    flow = None
    if "flow" in raw:
        from .flow_columns import flow_spec_from_dict

        flow = flow_spec_from_dict(raw["flow"])
    spec = SweepSpec(raw=raw, name=name, description=description, path=str(path), base_path=str(base_path),
                     base_raw=base_raw, grid=tuple(grid), sample_keys=sample_keys, samples=samples,
                     sample_info=info, chunk=chunk,
                     report={"map": rmap, "top": top, "hifi": hifi}, flow=flow)
    if spec.n_points > MAX_POINTS:
        raise BadInput("vary", spec.n_points, f"the sweep has more than {MAX_POINTS} points")
    return spec


def _check_base_index(vk: VaryKey, base_raw: dict[str, Any], where: str) -> None:
    """An indexed key needs that element in the base design's list."""
    for table, name, idx in vk.targets:
        if idx is None:
            continue
        node: Any = base_raw
        for part in table.split("."):
            node = node.get(part, {}) if isinstance(node, dict) else {}
        value = node.get(name) if isinstance(node, dict) else None
        if not isinstance(value, list) or idx >= len(value):
            raise BadInput(where, None, f"the base design's {table}.{name} has no element [{idx}]")


@dataclass(frozen=True)
class SweepCost:
    """What a sweep will take, estimated before it starts (see the cost constants)."""

    points: int
    seconds: float
    bytes: int

    def describe(self, workers: int) -> str:
        hours = self.seconds / 3600
        when = f"{hours:.1f} h" if hours >= 1 else f"{self.seconds / 60:.0f} min"
        return (f"{self.points:,} points, about {when} on {workers} worker(s) and "
                f"{self.bytes / 1e9:.2f} GB of disk")


def sweep_cost(n_points: int, workers: int, section_model: str = "auto", flow_tier: str | None = None) -> SweepCost:
    """Estimated time and disk of n_points on `workers` local workers (flow_tier: the [flow]
    table's tier, its cost counted as if every point pumped)."""
    per = SECONDS_PER_POINT_WORKER_LINEAR if section_model == "linear" else SECONDS_PER_POINT_WORKER
    if flow_tier is not None:
        per += FLOW_SECONDS_PER_POINT[flow_tier]
    return SweepCost(points=n_points, seconds=n_points * per / max(1, workers),
                     bytes=n_points * BYTES_PER_POINT)
