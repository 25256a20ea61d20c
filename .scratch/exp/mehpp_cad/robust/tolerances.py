"""The tolerance model: which design inputs vary from print to print, by how much (SI inside).

Every toleranced input is drawn from a uniform distribution on nominal +- half
width (a vendor's "+-" tolerance is a bound, not a standard deviation; uniform
is the least-informed distribution inside it). The half widths are the
design's `[tolerances]` table (mm and T at the file boundary, design_schema),
with these defaults and sources:

- magnet polarization: half the grade's Br range in the IEC 60404-8-1 grade
  tables as vendors print them (`materials.GRADE_REMANENCE_HALF_RANGE_T`;
  N52 sold as 1.43-1.48 T), or 1.7 % of an explicit polarization_t (N52's
  relative half range); the inner family and the outer family each draw one
  value (magnets of one order come from one batch: within a family they are
  taken equal);
- magnet dimensions: +-0.05 mm, each dimension of each family (sintered NdFeB
  vendors' standard tolerance for small magnets);
- membrane thickness, the inner magnets' printed height z0, the stop gap and
  the housing skin: +-0.05 mm each (a few tens of micrometres, the order of
  Formlabs' stated SLA dimensional accuracy; the user's measured value belongs
  in the table);
- membrane modulus: the material's Shore hardness +-3 points through Gent's
  relation (Silicone 40A: E from -10.8 % to +11.9 %, taken as +-11.4 %); 3 % when
  calibration points fit E (their measurement error, an assumption to
  replace with the calibration's own residual).

A sample is a point u in [0, 1)^d; `perturbed_source` turns it into a design
file dict, so every sample is validated and screened exactly like a user's
design (a sample the schema refuses counts as a failed build).
"""

from __future__ import annotations

import copy
import enum
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..design import Design
from ..materials import GRADE_REMANENCE_HALF_RANGE_T, shore_a_to_youngs_modulus

__all__ = ["Factor", "Tolerance", "tolerance_model", "perturbed_source", "SampleDesigns", "SHORE_SPREAD",
           "CALIBRATED_MODULUS_FRACTION", "EXPLICIT_POLARIZATION_FRACTION"]

SHORE_SPREAD = 3.0                  #: Shore A points either side of the material's nominal
CALIBRATED_MODULUS_FRACTION = 0.03  #: modulus spread once calibration points fit it
EXPLICIT_POLARIZATION_FRACTION = 0.025 / 1.455  #: N52's relative half range


class Factor(enum.Enum):
    """Groups of toleranced inputs (a sensitivity is reported per group)."""

    POLARIZATION = "magnet polarization"
    MAGNET_SIZE = "magnet dimensions"
    MEMBRANE_THICKNESS = "membrane thickness"
    PRINT_POSITION = "printed positions (z0, stop gap, skin)"
    MODULUS = "membrane modulus"


@dataclass(frozen=True)
class Tolerance:
    """One toleranced input: where it sits in the design file and its half width.

    path: keys into the file dict, the last an int for a list entry; nominal
    and half_width in the file's units (mm, T, MPa); relative: the half width
    is a fraction of nominal.
    """

    name: str
    factor: Factor
    path: tuple[Any, ...]
    nominal: float
    half_width: float

    def value(self, u: float) -> float:
        """The input at a uniform sample u in [0, 1)."""
        return self.nominal + self.half_width * (2.0 * u - 1.0)


def _modulus_fraction(design: Design) -> float:
    st = design.stiffness
    if st.calibration_pressure is not None:
        return CALIBRATED_MODULUS_FRACTION
    shore = design.channel.material.shore_a
    if shore is None:
        return 0.0
    lo = shore_a_to_youngs_modulus(shore - SHORE_SPREAD)
    hi = shore_a_to_youngs_modulus(shore + SHORE_SPREAD)
    return 0.5 * (hi - lo) / shore_a_to_youngs_modulus(shore)


def tolerance_model(design: Design) -> list[Tolerance]:
    """The design's toleranced inputs, in a fixed order (the sample's axes)."""
    tol = design.source["tolerances"]
    out: list[Tolerance] = []
    for role, spec in (("inner", design.inner), ("outer", design.outer)):
        half = tol["magnet_polarization_t"]
        if half is None:
            half = (GRADE_REMANENCE_HALF_RANGE_T[spec.grade] if spec.grade is not None
                    else EXPLICIT_POLARIZATION_FRACTION * spec.polarization)
        out.append(Tolerance(f"{role} polarization (T)", Factor.POLARIZATION,
                             ("magnets", role, "polarization_t"), spec.polarization, half))
    for role in ("inner", "outer"):
        size = design.source["magnets"][role]["size_mm"]
        for k, v in enumerate(size):
            out.append(Tolerance(f"{role} magnet size[{k}] (mm)", Factor.MAGNET_SIZE,
                                 ("magnets", role, "size_mm", k), float(v), tol["magnet_size_mm"]))
    out.append(Tolerance("membrane thickness (mm)", Factor.MEMBRANE_THICKNESS,
                         ("channel", "membrane_thickness_mm"),
                         float(design.source["channel"]["membrane_thickness_mm"]),
                         tol["membrane_thickness_mm"]))
    for path, label in ((("channel", "z0_mm"), "z0 (mm)"), (("housing", "stop_gap_mm"), "stop gap (mm)"),
                        (("housing", "skin_thickness_mm"), "housing skin (mm)")):
        out.append(Tolerance(label, Factor.PRINT_POSITION, path,
                             float(design.source[path[0]][path[1]]), tol["print_position_mm"]))
    frac = tol["modulus_fraction"]
    frac = _modulus_fraction(design) if frac is None else frac
    e_mpa = _nominal_modulus_mpa(design)
    out.append(Tolerance("membrane modulus (MPa)", Factor.MODULUS, ("stiffness", "youngs_modulus_mpa"),
                         e_mpa, frac * e_mpa))
    return out


def _nominal_modulus_mpa(design: Design) -> float:
    """The modulus the screen uses (MPa): the override, the calibration's fit, else the material's."""
    st = design.stiffness
    if st.youngs_modulus is not None:
        return st.youngs_modulus / 1e6
    if st.calibration_pressure is not None:
        from ..verdict import calibrated_modulus

        return calibrated_modulus(design) / 1e6
    return design.channel.material.youngs_modulus / 1e6


def perturbed_source(design: Design, model: list[Tolerance], u: np.ndarray) -> dict[str, Any]:
    """The design file dict of one sample u (d,) in [0, 1)^d.

    The modulus is written as an explicit youngs_modulus_mpa (calibration points,
    which would refit it, are dropped: their fit is the nominal); a grade is
    replaced by the drawn polarization_t; an input with zero tolerance is left
    as the file has it.
    """
    src = copy.deepcopy(design.source)
    src["tolerances"] = {}
    st = src["stiffness"]
    for t, x, moves in zip(model, u, _moved(design, model)):
        if not moves:
            continue
        if t.factor is Factor.MODULUS:
            st["calibration_pressure_kpa"] = st["calibration_deflection_mm"] = None
        node = src
        for key in t.path[:-1]:
            node = node[key]
        node[t.path[-1]] = t.value(float(x))
        if t.factor is Factor.POLARIZATION:
            node["grade"] = None
    return src


def _moved(design: Design, model: list[Tolerance]) -> list[bool]:
    """Per tolerance: does a sample write it? Not a zero half width (a zero tolerance reproduces
    the nominal exactly), nor the modulus where the linear model's k_e override replaces it."""
    override = design.source["stiffness"]["k_e_kpa_per_mm"] is not None
    return [t.half_width != 0 and not (t.factor is Factor.MODULUS and override) for t in model]


class SampleDesigns:
    """The designs of samples u, each equal to `design_from_dict(perturbed_source(design, model, u))`
    (tested: source and content hash), derived as a sweep derives its points: the normalized dict
    of the sample at the nominal (u = 1/2) is built and validated once, and each sample's dict is
    a copy with its toleranced values put in place, each value checked against its key's rule and
    the rules between keys checked as for any design (BadInput names the key).

    The copy is structural: the tables on a toleranced key's path (and a toleranced list) are
    copied, every other table is the nominal's own, shared read-only (no code writes into a
    Design's source: a caller that derives a design copies it, as `perturbed_source` does); a
    sample costs about 0.065 ms instead of 0.083 ms with a whole copy.

    `axes`: the tolerances a sample moves (the others keep the file's value whatever u says).
    """

    def __init__(self, design: Design, model: list[Tolerance]):
        from ..design import normalized_dict
        from ..design_schema import SCHEMA

        self.model = list(model)
        moved = _moved(design, self.model)
        self.axes = np.flatnonzero(moved)
        self._base = normalized_dict(perturbed_source(design, self.model, np.full(len(self.model), 0.5)))
        self._leaves = []          # (tables, key, index or None, tolerance) per moved tolerance
        self._checks = {}          # (tables, key) -> (table, KeySpec), each checked once per sample
        self._copied: dict = {}    # the tables a sample writes into (their paths, outer first)
        self._lists: dict = {}     # (tables, key) of the lists a sample writes into
        for i in self.axes.tolist():
            path = self.model[i].path
            idx = path[-1] if isinstance(path[-1], int) else None
            keys = path[:-1] if idx is not None else path
            self._leaves.append((tuple(keys[:-1]), keys[-1], idx, i))
            for k in range(1, len(keys)):
                self._copied.setdefault(tuple(keys[:k]), None)
            if idx is not None:
                self._lists.setdefault((tuple(keys[:-1]), keys[-1]), None)
            table = ".".join(keys[:-1])
            self._checks[(tuple(keys[:-1]), keys[-1])] = (table, next(sp for sp in SCHEMA[table]
                                                                      if sp.name == keys[-1]))

    def design(self, u: np.ndarray) -> Design:
        """The design of one sample u (D,) in [0, 1)^D; BadInput where a rule refuses it."""
        from ..design import check_value, design_from_normalized

        src = dict(self._base)
        for path in self._copied:
            node = src
            for part in path[:-1]:
                node = node[part]
            node[path[-1]] = dict(node[path[-1]])
        for tables, key in self._lists:
            node = src
            for part in tables:
                node = node[part]
            node[key] = list(node[key])
        x = np.asarray(u, float).tolist()
        for tables, key, idx, i in self._leaves:
            node = src
            for part in tables:
                node = node[part]
            t = self.model[i]
            v = t.nominal + t.half_width * (2.0 * x[i] - 1.0)      # Tolerance.value
            if idx is None:
                node[key] = v
            else:
                node[key][idx] = v
        for (tables, key), (table, spec) in self._checks.items():
            node = src
            for part in tables:
                node = node[part]
            node[key] = check_value(table, spec, node[key])
        return design_from_normalized(src)

