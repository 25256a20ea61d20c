"""Pump designs: load a TOML design file, validate it, derive the geometry.

Geometry convention (all derived here, nowhere else). The channel runs along
x, its width is along y, and z is normal to the membrane with z = 0 on the
channel's mid-plane; the pump is mirror-symmetric about z = 0. For the upper
half, with t the membrane thickness, h_i and d_i the inner magnet's thickness
and pocket depth (the pocket is cut into the membrane's outer face and the
magnet sits on its floor):

- z (the model's coordinate) is the height of the inner magnet's centre;
- e_i = d_i - h_i/2 is the centre's depth below the membrane's outer face;
- z0 = z in the as-printed, unstressed membrane (design key);
- z_in = t - e_i: the centre's height when the lumen surfaces of the upper
  and lower membranes touch on the mid-plane (lumen closed);
- the lumen's opening as printed is 2 (z0 - z_in);
- z_out = z0 + stop_gap: the membrane's outer face reaches the housing's stop
  surface, which sits at z0 + e_i + stop_gap;
- z1 = stop surface + skin + h_o/2: the outer magnet's centre, its pocket
  opening to the outside of the housing behind a skin of housing material.

So z_in < z0 < z_out < z1 holds by construction once every size is positive
and the lumen is open; the loader still checks it by name.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from pathlib import Path
from typing import Any, Callable

from .design_schema import REQUIRED, SCHEMA, KeySpec
from .errors import BadInput
from .materials import GRADE_REMANENCE_T, MATERIALS, PRINTERS, Material, Printer
from .paths import check_name
from .toml_files import read_toml
from .units import mm_to_m

__all__ = ["check_value", 
    "MagnetSpec",
    "Channel",
    "Housing",
    "SectionSpec",
    "Stiffness",
    "Geometry",
    "Design",
    "load_design",
    "design_from_dict",
    "design_from_normalized",
    "normalized_dict",
    "HashTemplate",
]


@dataclass(frozen=True)
class MagnetSpec:
    """One family of identical magnets; lengths in m, polarization in T.

    dimensions: cuboid (length along x, width along y, thickness along z);
    cylinder (diameter, height), axis along z. All are magnetised along +z
    (see the assembly guide in README.md for the polarity as assembled).
    """

    shape: str
    dimensions: tuple[float, ...]
    polarization: float
    grade: str | None
    count: int
    pitch: float
    pocket_depth: float
    pocket_clearance: float

    @property
    def thickness(self) -> float:
        """Extent along z (m)."""
        return self.dimensions[-1]

    @property
    def length(self) -> float:
        """Extent along the channel, x (m)."""
        return self.dimensions[0]

    @property
    def width(self) -> float:
        """Extent across the channel, y (m)."""
        return self.dimensions[1] if self.shape == "cuboid" else self.dimensions[0]

    @property
    def volume(self) -> float:
        """Magnet volume (m^3)."""
        if self.shape == "cuboid":
            return self.dimensions[0] * self.dimensions[1] * self.dimensions[2]
        return math.pi * self.dimensions[0] ** 2 / 4 * self.dimensions[1]

    @property
    def x_positions(self) -> tuple[float, ...]:
        """Magnet centres along x (m), relative to the right section's centre."""
        return tuple((i - (self.count - 1) / 2) * self.pitch for i in range(self.count))


@dataclass(frozen=True)
class Channel:
    """The membrane tube; lengths in m."""

    cross_section: str
    lumen_width: float | None
    z0: float
    membrane_thickness: float
    left_length: float
    right_length: float
    flange_length: float
    material: Material


@dataclass(frozen=True)
class Housing:
    """The rigid pneumatic chamber; lengths in m."""

    stop_gap: float
    skin_thickness: float
    wall_thickness: float
    side_clearance: float
    port_bore: float
    port_barb_od: float
    fluid_bore: float
    fluid_barb_od: float
    barb_length: float
    material: Material


@dataclass(frozen=True)
class SectionSpec:
    """Choices of the section mechanics: wall support and model name (see mehpp_cad.section)."""

    support: str
    model: str


@dataclass(frozen=True)
class Stiffness:
    """Optional membrane-stiffness inputs, SI (Pa, Pa/m, m).

    calibration_pressure / calibration_deflection: measured points (equal
    length) of the magnet-free left section: chamber pressure and the upper
    wall's inward mid-span deflection. wall_loss_factor, or decay_peaks (a free
    decay's peak amplitudes, m): the wall's damping (`wall_damping`).
    """

    youngs_modulus: float | None
    k_e: float | None
    calibration_pressure: tuple[float, ...] | None
    calibration_deflection: tuple[float, ...] | None
    wall_loss_factor: float | None = None
    decay_peaks: tuple[float, ...] | None = None


@dataclass(frozen=True)
class Geometry:
    """Heights derived from the design (m), upper half; see the module docstring."""

    z0: float
    z_in: float
    z_out: float
    z1: float
    lumen_half_opening: float
    lumen_width: float
    stop_surface: float
    membrane_outer_surface: float

    @property
    def nondimensional(self) -> dict[str, float]:
        """z_in, z_out, z1 in units of z0."""
        return {"z_in": self.z_in / self.z0, "z_out": self.z_out / self.z0, "z1": self.z1 / self.z0}


@dataclass(frozen=True)
class Design:
    """A validated pump design (SI inside)."""

    name: str
    description: str
    printer: Printer
    channel: Channel
    inner: MagnetSpec
    outer: MagnetSpec
    housing: Housing
    section: SectionSpec
    stiffness: Stiffness
    source: dict[str, Any]  # the normalized file content, mm units, defaults filled

    # computed once per design: cached_property stores into the instance __dict__ directly,
    # which a frozen dataclass allows (only attribute assignment is blocked); replace() makes
    # a new instance, so a changed design never sees a stale value
    @cached_property
    def geometry(self) -> Geometry:
        return _derive_geometry(self.channel, self.inner, self.outer, self.housing)

    @cached_property
    def content_hash(self) -> str:
        """sha256 of the normalized design (name, description and tolerances excluded), hex.

        The physics' identity: tolerances change no screen, so they leave the hash (and the
        bench's per-design error bars keyed by it) alone.
        """
        return hashlib.sha256(_canonical_text(self.source).encode()).hexdigest()


#: keys of the normalized design that are not part of its content hash
_NOT_HASHED = ("name", "description", "tolerances")
#: the hash's JSON: sorted keys, no spaces (one encoder: the full text and a template's leaves)
_CANONICAL = json.JSONEncoder(sort_keys=True, separators=(",", ":"))


#: keys added to the schema after designs' hashes were in use (stored FE error bars, sweep
#: stores): while unset (None) they are left out of the hash, so every older design keeps its own
_UNHASHED_WHEN_UNSET = (("stiffness", "wall_loss_factor"), ("stiffness", "decay_peaks_mm"))


def _hashed_body(source: dict[str, Any]) -> dict[str, Any]:
    """The part of a normalized design its content hash encodes (a new dict; tables shared
    except where an unset late key is dropped)."""
    body = {k: v for k, v in source.items() if k not in _NOT_HASHED}
    for table, key in _UNHASHED_WHEN_UNSET:
        node = body.get(table)
        if isinstance(node, dict) and key in node and node[key] is None:
            body[table] = {k: v for k, v in node.items() if k != key}
    return body


def _canonical_text(source: dict[str, Any]) -> str:
    return _CANONICAL.encode(_hashed_body(source))


class HashTemplate:
    """`Design.content_hash` of designs that differ from one normalized design only in some
    leaves, without re-encoding the whole design each time (a sweep's points).

    The canonical text is encoded once with a sentinel at each leaf; a point's text is the
    pieces joined with its leaf values encoded by the same encoder, byte for byte the text
    `content_hash` encodes (sorted keys do not depend on values). leaves: (table path,
    key, list index or None) of each varied leaf, e.g. ("magnets.inner", "size_mm", 2).
    """

    def __init__(self, source: dict[str, Any], leaves: list[tuple[str, str, int | None]]):
        import copy

        body = copy.deepcopy(_hashed_body(source))
        self._pieces: list[str] | None = None
        self._slots: list[int] = []   # the leaf in each gap between two pieces, in text order
        marks = []
        for n, (table, key, idx) in enumerate(leaves):
            node: Any = body
            for part in table.split("."):
                node = node.get(part) if isinstance(node, dict) else None
            if not isinstance(node, dict) or key not in node or (
                    idx is not None and not (isinstance(node[key], list) and 0 <= idx < len(node[key]))):
                return   # a leaf outside the hashed body (e.g. the name): no template
            mark = f"\x00mehpp-leaf-{n}\x00"
            marks.append(_CANONICAL.encode(mark))
            if idx is None:
                node[key] = mark
            else:
                node[key][idx] = mark
        text = _CANONICAL.encode(body)
        positions = []
        for n, m in enumerate(marks):
            start = text.find(m)
            while start >= 0:
                positions.append((start, n, len(m)))
                start = text.find(m, start + len(m))
        positions.sort()
        pieces, at = [], 0
        for start, n, length in positions:
            pieces.append(text[at:start])
            self._slots.append(n)
            at = start + length
        pieces.append(text[at:])
        self._pieces = pieces

    @property
    def usable(self) -> bool:
        return self._pieces is not None

    #: distinct leaf values whose text is kept (a grid's keys take a few values each)
    MEMO_SIZE = 4096

    def _encode(self, v: Any) -> str:
        """_CANONICAL.encode(v), remembered per (type, value) for str, int and nonzero floats
        (0.0 and -0.0 are equal keys but two texts; True == 1: hence the type)."""
        t = type(v)
        if t is not float and t is not int and t is not str or (t is float and v == 0.0):
            return _CANONICAL.encode(v)
        memo = self.__dict__.setdefault("_memo", {})
        text = memo.get((t, v))
        if text is None:
            text = _CANONICAL.encode(v)
            if len(memo) < self.MEMO_SIZE:
                memo[(t, v)] = text
        return text

    def content_hash(self, values: list[Any]) -> str:
        """The content hash of the design whose n-th leaf holds values[n] (normalized values)."""
        assert self._pieces is not None
        enc = [self._encode(v) for v in values]
        text = "".join(p + enc[n] for p, n in zip(self._pieces, self._slots)) + self._pieces[-1]
        return hashlib.sha256(text.encode()).hexdigest()


def _derive_geometry(ch: Channel, inner: MagnetSpec, outer: MagnetSpec, hs: Housing) -> Geometry:
    e_i = inner.pocket_depth - inner.thickness / 2
    z_in = ch.membrane_thickness - e_i
    outer_face = ch.z0 + e_i
    stop = outer_face + hs.stop_gap
    z1 = stop + hs.skin_thickness + outer.thickness / 2
    half_opening = ch.z0 - z_in
    width = ch.lumen_width if ch.lumen_width is not None else 2 * half_opening
    return Geometry(z0=ch.z0, z_in=z_in, z_out=ch.z0 + hs.stop_gap, z1=z1,
                    lumen_half_opening=half_opening, lumen_width=width,
                    stop_surface=stop, membrane_outer_surface=outer_face)


# ---------------------------------------------------------------- loading

def load_design(path: str | Path) -> Design:
    """Load and validate a design file; raises BadInput naming the key."""
    raw = read_toml(path, "design")
    raw.setdefault("name", Path(path).stem)
    return design_from_dict(raw)


def normalized_dict(raw: dict[str, Any]) -> dict[str, Any]:
    """Check keys and types against the schema and fill defaults (mm units).

    Returns a nested dict shaped like the file. Raises BadInput on unknown
    keys (with a suggestion), wrong types, non-positive sizes or bad choices.
    """
    if not isinstance(raw, dict):
        raise BadInput("design", raw, "must be a TOML table")
    _reject_unknown(raw)
    out: dict[str, Any] = {}
    for table, specs in SCHEMA.items():
        section = _lookup_table(raw, table)
        values = {spec.name: check_value(table, spec, section.get(spec.name, spec.default))
                  for spec in specs}
        if table:
            node = out
            for part in table.split("."):
                node = node.setdefault(part, {})
            node.update(values)
        else:
            out.update(values)
    return out


def _lookup_table(raw: dict[str, Any], table: str) -> dict[str, Any]:
    node: Any = raw
    for part in table.split(".") if table else []:
        node = node.get(part, {})
        if not isinstance(node, dict):
            raise BadInput(table, node, "must be a table ([" + table + "])")
    return node


@lru_cache(maxsize=None)
def _table_keys(prefix: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(keys, child tables) the schema allows directly under a table (SCHEMA is a constant:
    derived once, not per design -- a sweep builds thousands of designs)."""
    tables = {t for t in SCHEMA if t}
    known_here = tuple(spec.name for spec in SCHEMA.get(prefix, ())) if prefix in SCHEMA else ()
    children = tuple(sorted({t[len(prefix) + 1:].split(".")[0] if prefix else t.split(".")[0]
                             for t in tables if (t.startswith(prefix + ".") if prefix else True)}))
    return known_here, children


def _reject_unknown(raw: dict[str, Any], prefix: str = "") -> None:
    known_here, children = _table_keys(prefix)
    for key, value in raw.items():
        if key in known_here:
            continue
        dotted = f"{prefix}.{key}" if prefix else key
        if key in children and isinstance(value, dict):
            _reject_unknown(value, dotted)
            continue
        tables = {t for t in SCHEMA if t}
        parents = {t.split(".")[0] for t in tables}
        candidates = [f"{prefix}.{k}" if prefix else k for k in known_here + children]
        if not prefix:
            candidates += [f"{t}.{s.name}" for t in tables for s in SCHEMA[t]]
            candidates += sorted(parents)
        close = difflib.get_close_matches(dotted, candidates, n=1, cutoff=0.6)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise BadInput(dotted, value, "unknown key" + hint)


def check_value(table: str, spec: KeySpec, value: Any) -> Any:
    """One value against its schema rule (type, sign, choices, bounds); BadInput names the key.

    Shared with the sweep spec, whose varied values obey the design's rules.
    """
    key = f"{table}.{spec.name}" if table else spec.name
    if value is REQUIRED:
        raise BadInput(key, None, "is required")
    if value is None:
        return None
    if spec.kind == "str":
        if not isinstance(value, str):
            raise BadInput(key, value, "must be a string")
        if spec.choices and value not in spec.choices:
            close = difflib.get_close_matches(value, spec.choices, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise BadInput(key, value, f"must be one of {', '.join(spec.choices)}{hint}")
        return value
    if spec.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise BadInput(key, value, "must be an integer")
        if value < 1:
            raise BadInput(key, value, "must be at least 1")
        if value > 1000:
            raise BadInput(key, value, "must be at most 1000")
        return value
    if spec.kind == "float":
        return _check_number(key, spec, value)
    if spec.kind == "floats":
        if not isinstance(value, list):
            raise BadInput(key, value, "must be a list of numbers")
        if spec.lengths and len(value) not in spec.lengths:
            raise BadInput(key, value, f"must have {' or '.join(map(str, spec.lengths))} entries")
        return [_check_number(key, spec, v) for v in value]
    if spec.kind == "numbers":
        values = value if isinstance(value, list) else [value]
        if not values:
            raise BadInput(key, value, "must be a number or a non-empty list of numbers")
        if len(values) > 100:
            raise BadInput(key, f"{len(values)} entries", "must have at most 100 entries")
        return [_check_number(key, spec, v) for v in values]
    raise AssertionError(spec.kind)  # pragma: no cover


def _check_number(key: str, spec: KeySpec, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise BadInput(key, value, "must be a number")
    value = float(value)
    if not math.isfinite(value):
        raise BadInput(key, value, "must be finite")
    if spec.positive and value <= 0:
        raise BadInput(key, value, "must be positive")
    if not spec.positive and value < 0:
        raise BadInput(key, value, "must not be negative")
    if spec.maximum is not None and value > spec.maximum:
        raise BadInput(key, value, f"must be at most {spec.maximum}")
    return value


def design_from_dict(raw: dict[str, Any]) -> Design:
    """Build a validated Design from a file-shaped dict (mm units)."""
    return design_from_normalized(normalized_dict(raw))


def design_from_normalized(src: dict[str, Any], like: Design | None = None) -> Design:
    """Build a validated Design from a `normalized_dict` (kept as the design's source: the
    caller hands it over). The rules that involve several keys are checked here; a sweep
    derives its points' normalized dicts from its base design's by replacing checked values.

    like: a design whose source shares src's unchanged tables (the same dict objects, as a
    sweep point's shares its base's): the parts built from those tables alone are taken from
    it as they are (frozen, equal by construction); the rules are checked all the same."""
    if src["name"] is None:
        src["name"] = "design"
    check_name("name", src["name"])
    ch_src, hs_src, st_src = src["channel"], src["housing"], src["stiffness"]
    mi_src, mo_src = src["magnets"]["inner"], src["magnets"]["outer"]
    old = like.source if like is not None else None
    same = (lambda *path: False) if old is None else (lambda *path: _same_table(src, old, path))
    channel = like.channel if same("channel") else \
        _built("channel", ch_src, _build_channel)   # type: ignore[union-attr]
    # the inner magnets depend on the channel only through its length (their default pitch)
    inner = like.inner if (same("magnets", "inner") and (  # type: ignore[union-attr]
        mi_src["pitch_mm"] is not None or channel.right_length == like.channel.right_length)) \
        else _build_magnet("magnets.inner", mi_src, None, channel)
    outer = like.outer if (same("magnets", "outer") and inner is like.inner) \
        else _build_magnet("magnets.outer", mo_src, inner, channel)   # type: ignore[union-attr]
    housing = like.housing if same("housing") else \
        _built("housing", hs_src, _build_housing)   # type: ignore[union-attr]
    stiffness = like.stiffness if same("stiffness") else \
        _built("stiffness", st_src, _build_stiffness)   # type: ignore[union-attr]
    section = like.section if same("section") else \
        SectionSpec(support=src["section"]["support"], model=src["section"]["model"])   # type: ignore[union-attr]
    design = Design(name=src["name"], description=src["description"],
                    printer=PRINTERS[src["printer"]], channel=channel, inner=inner,
                    outer=outer, housing=housing, section=section, stiffness=stiffness, source=src)
    _check_cross_rules(design)
    return design


#: parts built from a table's content (frozen: shared by the designs whose tables are equal)
_PARTS: dict[tuple, Any] = {}
_PARTS_MAX = 4096


def _built(name: str, table: dict[str, Any], build: Callable[[dict[str, Any]], Any]) -> Any:
    """build(table), or the part built before from a table of the same content (a sweep's points
    take a few values per key: their channels, housings and stiffnesses repeat). Keyed by the
    table's items (each key's values of one type: the schema's); a table holding a zero (0.0
    and -0.0 are equal keys but two parts) or a list is built every time."""
    if 0.0 in table.values():
        return build(table)
    key = (name, *table.items())
    try:
        part = _PARTS.get(key)
    except TypeError:   # a list value (a calibration)
        return build(table)
    if part is None:
        part = build(table)
        if len(_PARTS) >= _PARTS_MAX:
            _PARTS.clear()
        _PARTS[key] = part
    return part


def _build_housing(h: dict[str, Any]) -> Housing:
    return Housing(
        stop_gap=mm_to_m(h["stop_gap_mm"]),
        skin_thickness=mm_to_m(h["skin_thickness_mm"]),
        wall_thickness=mm_to_m(h["wall_thickness_mm"]),
        side_clearance=mm_to_m(h["side_clearance_mm"]),
        port_bore=mm_to_m(h["port_bore_mm"]),
        port_barb_od=mm_to_m(h["port_barb_od_mm"]),
        fluid_bore=mm_to_m(h["fluid_bore_mm"]),
        fluid_barb_od=mm_to_m(h["fluid_barb_od_mm"]),
        barb_length=mm_to_m(h["barb_length_mm"]),
        material=MATERIALS[h["material"]],
    )


def _same_table(src: dict[str, Any], old: dict[str, Any], path: tuple[str, ...]) -> bool:
    """Whether src and old hold the same dict object at path (a table nothing has replaced)."""
    for part in path:
        src, old = src[part], old[part]
    return src is old


def _build_channel(c: dict[str, Any]) -> Channel:
    if c["cross_section"] == "rectangular" and c["lumen_width_mm"] is None:
        raise BadInput("channel.lumen_width_mm", None, "is required for a rectangular lumen")
    if c["cross_section"] == "circular" and c["lumen_width_mm"] is not None:
        raise BadInput("channel.lumen_width_mm", c["lumen_width_mm"],
                       "must be omitted for a circular lumen (its diameter is 2 (z0 - z_in))")
    return Channel(
        cross_section=c["cross_section"],
        lumen_width=None if c["lumen_width_mm"] is None else mm_to_m(c["lumen_width_mm"]),
        z0=mm_to_m(c["z0_mm"]),
        membrane_thickness=mm_to_m(c["membrane_thickness_mm"]),
        left_length=mm_to_m(c["left_length_mm"]),
        right_length=mm_to_m(c["right_length_mm"]),
        flange_length=mm_to_m(c["flange_length_mm"]),
        material=MATERIALS[c["material"]],
    )


def _build_magnet(table: str, m: dict[str, Any], inner: MagnetSpec | None,
                  channel: Channel) -> MagnetSpec:
    size = m["size_mm"]
    want = 3 if m["shape"] == "cuboid" else 2
    if len(size) != want:
        layout = "[length, width, thickness]" if want == 3 else "[diameter, height]"
        raise BadInput(f"{table}.size_mm", size, f"a {m['shape']} needs {want} entries {layout}")
    if (m["grade"] is None) == (m["polarization_t"] is None):
        raise BadInput(f"{table}.grade", m["grade"], "give exactly one of grade and polarization_t")
    polarization = (GRADE_REMANENCE_T[m["grade"]] if m["grade"] is not None
                    else m["polarization_t"])
    count = m["count"] if m["count"] is not None else inner.count  # type: ignore[union-attr]
    if inner is not None and count != inner.count:
        raise BadInput(f"{table}.count", count,
                       f"must equal magnets.inner.count = {inner.count} (one wall magnet faces "
                       "each membrane magnet)")
    if m["pitch_mm"] is not None:
        pitch = mm_to_m(m["pitch_mm"])
    elif inner is not None:
        pitch = inner.pitch
    else:
        pitch = channel.right_length / count
    if inner is not None and not math.isclose(pitch, inner.pitch, rel_tol=1e-9):
        raise BadInput(f"{table}.pitch_mm", m["pitch_mm"],
                       f"must equal magnets.inner.pitch_mm = {inner.pitch * 1e3:g}")
    dims = tuple(mm_to_m(v) for v in size)
    depth = mm_to_m(m["pocket_depth_mm"]) if m["pocket_depth_mm"] is not None else dims[-1]
    return MagnetSpec(shape=m["shape"], dimensions=dims, polarization=polarization,
                      grade=m["grade"], count=count, pitch=pitch, pocket_depth=depth,
                      pocket_clearance=mm_to_m(m["pocket_clearance_mm"]))


def _build_stiffness(s: dict[str, Any]) -> Stiffness:
    pair = (s["calibration_pressure_kpa"], s["calibration_deflection_mm"])
    if (pair[0] is None) != (pair[1] is None):
        missing = "calibration_deflection_mm" if pair[1] is None else "calibration_pressure_kpa"
        raise BadInput(f"stiffness.{missing}", None,
                       "calibration needs both calibration_pressure_kpa and calibration_deflection_mm")
    if pair[0] is not None and len(pair[0]) != len(pair[1]):
        raise BadInput("stiffness.calibration_deflection_mm", pair[1],
                       f"needs one deflection per calibration pressure ({len(pair[0])})")
    if s["k_e_kpa_per_mm"] is not None and pair[0] is not None:
        raise BadInput("stiffness.k_e_kpa_per_mm", s["k_e_kpa_per_mm"],
                       "give either k_e_kpa_per_mm or a calibration pair, not both")
    if s["youngs_modulus_mpa"] is not None and (s["k_e_kpa_per_mm"] is not None
                                                or pair[0] is not None):
        other = "k_e_kpa_per_mm" if s["k_e_kpa_per_mm"] is not None else "the calibration pair"
        raise BadInput("stiffness.youngs_modulus_mpa", s["youngs_modulus_mpa"],
                       f"conflicts with {other}, which sets k_e directly and would silently "
                       "ignore the modulus; give one of them")
    if s["wall_loss_factor"] is not None and s["decay_peaks_mm"] is not None:
        raise BadInput("stiffness.wall_loss_factor", s["wall_loss_factor"],
                       "give either wall_loss_factor or decay_peaks_mm (which fits it), not both")
    if s["decay_peaks_mm"] is not None:
        from .wall_damping import check_decay_peaks

        check_decay_peaks(s["decay_peaks_mm"])
    return Stiffness(
        youngs_modulus=None if s["youngs_modulus_mpa"] is None else s["youngs_modulus_mpa"] * 1e6,
        k_e=None if s["k_e_kpa_per_mm"] is None else s["k_e_kpa_per_mm"] * 1e6,
        calibration_pressure=None if pair[0] is None else tuple(v * 1e3 for v in pair[0]),
        calibration_deflection=None if pair[1] is None else tuple(mm_to_m(v) for v in pair[1]),
        wall_loss_factor=s["wall_loss_factor"],
        decay_peaks=None if s["decay_peaks_mm"] is None else tuple(mm_to_m(v) for v in s["decay_peaks_mm"]),
    )


def _fmt(value_m: float) -> str:
    return f"{value_m * 1e3:.4g} mm"


#: a membrane must be an elastomer (rubbers: about 0.5-50 MPa) and the housing
#: rigid (printing resins: GPa); this modulus separates the two.
ELASTOMER_MAX_MODULUS = 100e6


def _check_cross_rules(d: Design) -> None:
    """Rules that involve more than one key; each names the key to change."""
    ch, mi, mo, hs = d.channel, d.inner, d.outer, d.housing
    if ch.material.youngs_modulus > ELASTOMER_MAX_MODULUS:
        raise BadInput("channel.material", ch.material.key,
                       f"{ch.material.name} is rigid (E = {ch.material.youngs_modulus / 1e6:.3g} MPa): "
                       "the membrane must be an elastomer that deflects under the chamber "
                       "pressure; choose " + ", ".join(
                           k for k, m in MATERIALS.items() if m.youngs_modulus <= ELASTOMER_MAX_MODULUS))
    if hs.material.youngs_modulus <= ELASTOMER_MAX_MODULUS:
        raise BadInput("housing.material", hs.material.key,
                       f"{hs.material.name} is an elastomer: the housing must be rigid (its stop "
                       "surfaces and magnet pockets must not move); choose " + ", ".join(
                           k for k, m in MATERIALS.items() if m.youngs_modulus > ELASTOMER_MAX_MODULUS))
    soft, rigid = ch.material.min_wall, hs.material.min_wall
    for table, m in (("magnets.inner", mi), ("magnets.outer", mo)):
        if m.pocket_depth < m.thickness - 1e-12:
            raise BadInput(f"{table}.pocket_depth_mm", m.pocket_depth * 1e3,
                           f"must be at least the magnet thickness {_fmt(m.thickness)} "
                           "(the magnet sits fully in its pocket)")
        if m.pitch < m.length + 2 * m.pocket_clearance + soft - 1e-12:
            raise BadInput(f"{table}.pitch_mm", m.pitch * 1e3,
                           f"must be at least magnet length + 2 x clearance + minimum wall "
                           f"{_fmt(m.length + 2 * m.pocket_clearance + soft)} (pockets must not merge)")
        span = (m.count - 1) * m.pitch + m.length + 2 * m.pocket_clearance
        if span > ch.right_length + 1e-12:
            raise BadInput(f"{table}.count", m.count,
                           f"{m.count} magnets at pitch {_fmt(m.pitch)} span {_fmt(span)}, "
                           f"longer than channel.right_length_mm = {ch.right_length * 1e3:g}")
    floor = ch.membrane_thickness - mi.pocket_depth
    if floor < soft - 1e-12:
        raise BadInput("channel.membrane_thickness_mm", ch.membrane_thickness * 1e3,
                       f"less the inner magnets' pocket depth {_fmt(mi.pocket_depth)} leaves "
                       f"{_fmt(floor)} of membrane under the pockets; {ch.material.name} needs at "
                       f"least {_fmt(soft)} (a thicker membrane or thinner inner magnets)")
    if hs.skin_thickness < rigid - 1e-12:
        raise BadInput("housing.skin_thickness_mm", hs.skin_thickness * 1e3,
                       f"must be at least the {hs.material.name} minimum wall {_fmt(rigid)}")
    if hs.wall_thickness < rigid - 1e-12:
        raise BadInput("housing.wall_thickness_mm", hs.wall_thickness * 1e3,
                       f"must be at least the {hs.material.name} minimum wall {_fmt(rigid)}")
    g = _derive_geometry(ch, mi, mo, hs)
    if not g.z_in < g.z0:
        raise BadInput("channel.z0_mm", ch.z0 * 1e3,
                       f"must exceed z_in = membrane thickness - (pocket depth - magnet "
                       f"thickness/2) = {_fmt(g.z_in)} so that the lumen is open")
    if not (g.z0 < g.z_out < g.z1):  # pragma: no cover - guaranteed by positive sizes
        raise BadInput("housing.stop_gap_mm", hs.stop_gap * 1e3, "needs z0 < z_out < z1")
    width = g.lumen_width
    for table, m in (("magnets.inner", mi), ("magnets.outer", mo)):
        need = m.width + 2 * m.pocket_clearance
        if need > width + 1e-12:
            raise BadInput(f"{table}.size_mm", [v * 1e3 for v in m.dimensions],
                           f"magnet plus clearance is {_fmt(need)} wide, wider than the lumen "
                           f"({_fmt(width)})")
    if hs.fluid_bore > 2 * g.lumen_half_opening + 1e-12:
        raise BadInput("housing.fluid_bore_mm", hs.fluid_bore * 1e3,
                       f"must not exceed the lumen opening {_fmt(2 * g.lumen_half_opening)}")
    for bore, od_key, od in ((hs.port_bore, "port_barb_od_mm", hs.port_barb_od),
                             (hs.fluid_bore, "fluid_barb_od_mm", hs.fluid_barb_od)):
        if od - bore < 2 * rigid - 1e-12:
            raise BadInput(f"housing.{od_key}", od * 1e3,
                           f"leaves a barb wall of {_fmt((od - bore) / 2)} around the "
                           f"{_fmt(bore)} bore; {hs.material.name} needs at least {_fmt(rigid)}")

