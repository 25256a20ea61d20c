"""A sweep's optional flow columns: `mehpp simulate` of every point that pumps, from the screen's verdict.

The spec's `[flow]` table (designs/sweeps/README.md) names a tier and an
operating point as `mehpp simulate`'s options do (mm, kPa and Hz at the
boundary, SI inside). For each screened point whose section verdict has
controller levels (the screen says it pumps) the chunk runs
`flow.api.simulate_model` on the pump model of that design and the verdict
the screen itself computed for the chunk (`screen.screen_columns_verdicts_or_errors`:
no section curve is traced twice) and appends the columns `FLOW_COLUMNS`;
they are NULL for a point that does not pump, and for one whose flow is
refused (a BadInput, e.g. a circular lumen: `flow.error` says why).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..design_schema import MAX_LOSS_FACTOR
from ..errors import BadInput

if TYPE_CHECKING:   # the spec module imports this one: keep it light
    from ..design import Design
    from ..verdict import SectionVerdict

__all__ = ["FlowSpec", "flow_spec_from_dict", "flow_cells", "FLOW_KEYS", "FLOW_COLUMNS", "RANK_BY",
           "SWEEP_TIERS"]

#: keys of the spec's [flow] table
FLOW_KEYS = ("tier", "frequency_hz", "fluid", "back_pressure_kpa", "tube_id_mm", "tube_length_mm", "rank_by",
             "cell_length_mm", "wall_loss_factor")
#: the tiers a sweep may run; the default is the cells tier, because the one-state tiers rank
#: designs by flow poorly (bench flow_tiers over 43 designs: rank correlation with the cells tier
#: 0.69 quasi-static, 0.57 lumped; the direction of the flow wrong on 8 and 6 of 33; 1.25 mm
#: cells: 0.994, none wrong)
SWEEP_TIERS = ("cells", "quasi-static", "lumped")
#: the cells tier's cell length in sweeps (mm): twice `mehpp simulate`'s default, at about half
#: its cost and within 1 % of its stroke, median (bench flow_tiers, "cells-coarse")
SWEEP_CELL_LENGTH_MM = 1.25
#: the flow columns a screened row gets, in this order (`mehpp simulate --json`'s keys and units)
FLOW_COLUMNS = ("flow.net_volume_ul", "flow.mean_flow_ml_min", "flow.backflow_fraction",
                "flow.displaced_left_ul", "flow.displaced_right_ul", "flow.valve_ratio_left",
                "flow.valve_ratio_right", "flow.wall_loss_factor", "flow.periodicity", "flow.error")
#: the columns rank_by may name (ranked largest first): value -> column
RANK_BY = {"net_volume_ul": "flow.net_volume_ul", "mean_flow_ml_min": "flow.mean_flow_ml_min"}
_NONE = (None,) * len(FLOW_COLUMNS)


@dataclass(frozen=True)
class FlowSpec:
    """A validated [flow] table (user units as written: Hz, kPa, mm)."""

    tier: str = "cells"
    frequency_hz: float = 1.0
    fluid: str = "water"
    back_pressure_kpa: float = 0.0
    tube_id_mm: float = 4.0
    tube_length_mm: float = 200.0
    rank_by: str | None = None
    cell_length_mm: float = SWEEP_CELL_LENGTH_MM   #: the cells tier's longest cell
    #: the wall's loss factor (`setup.FlowSettings.wall_loss_factor`; None, the default: each
    #: design's own, `wall_damping.design_loss_factor`, undamped unless the design gives one)
    wall_loss_factor: float | None = None

    @property
    def rank_column(self) -> str | None:
        """The table column rank_by names (None: the screen's ranking)."""
        return None if self.rank_by is None else RANK_BY[self.rank_by]

    def hash_body(self) -> dict[str, Any]:
        """What decides the flow columns (the spec hash covers it; rank_by only orders rows)."""
        body = {"tier": self.tier, "frequency_hz": self.frequency_hz, "fluid": self.fluid,
                "back_pressure_kpa": self.back_pressure_kpa, "tube_id_mm": self.tube_id_mm,
                "tube_length_mm": self.tube_length_mm}
        if self.tier == "cells":   # the one-state tiers' hashes stay as they were
            body["cell_length_mm"] = self.cell_length_mm
        if self.wall_loss_factor is not None:  # a spec without one hashes as it did
            body["wall_loss_factor"] = self.wall_loss_factor
        return body

    def settings(self):
        """The `flow.setup.FlowSettings` of this operating point (SI), one cell per section (the
        cells tier's counts depend on the design: `design_settings`)."""
        from ..flow.fluids import fluid
        from ..flow.setup import FlowSettings, Tubing

        length = self.tube_length_mm * 1e-3
        return FlowSettings(frequency=self.frequency_hz, fluid=fluid(self.fluid),
                            back_pressure=self.back_pressure_kpa * 1e3,
                            tubing=Tubing(self.tube_id_mm * 1e-3, length, length),
                            cells_left=1, cells_right=1, wall_loss_factor=self.wall_loss_factor)

    def design_settings(self, design: Design, settings=None):
        """`settings` (default `settings()`) with the cells tier's counts for this design: cells
        of at most cell_length_mm in each section (one per section on the other tiers)."""
        from ..flow.setup import cells_settings

        s = self.settings() if settings is None else settings
        return s if self.tier != "cells" else cells_settings(design, s, self.cell_length_mm * 1e-3)


def _positive(raw: dict, key: str, default: float) -> float:
    v = raw.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)) or v <= 0:
        raise BadInput(f"flow.{key}", v, "must be a finite number > 0")
    return float(v)


def _choice(raw: dict, key: str, default: str | None, choices, why: str = "") -> str | None:
    v = raw.get(key, default)
    if v is None and default is None:
        return None
    if not isinstance(v, str) or v not in choices:
        close = difflib.get_close_matches(str(v), list(choices), n=1, cutoff=0.5)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise BadInput(f"flow.{key}", v, f"must be one of {', '.join(choices)}{why}{hint}")
    return v


def flow_spec_from_dict(raw: Any) -> FlowSpec:
    """Validate a spec's [flow] table; BadInput names the key, its value and the rule."""
    from ..flow.fluids import FLUIDS
    from ..flow.setup import check_tubing_mm

    if not isinstance(raw, dict):
        raise BadInput("flow", raw, "must be a TOML table")
    for k, v in raw.items():
        if k not in FLOW_KEYS:
            close = difflib.get_close_matches(k, FLOW_KEYS, n=1, cutoff=0.6)
            hint = f"; did you mean '{close[0]}'?" if close else f" (known: {', '.join(FLOW_KEYS)})"
            raise BadInput(f"flow.{k}", v, "unknown spec key" + hint)
    tier = _choice(raw, "tier", "cells", SWEEP_TIERS)
    back = raw.get("back_pressure_kpa", 0.0)
    if isinstance(back, bool) or not isinstance(back, (int, float)) or not math.isfinite(float(back)):
        raise BadInput("flow.back_pressure_kpa", back, "must be a finite number")
    if tier == "quasi-static" and back != 0:
        raise BadInput("flow.back_pressure_kpa", back, "needs tier = \"cells\" or \"lumped\"; the "
                       "quasi-static limit has no back-pressure")
    if "cell_length_mm" in raw and tier != "cells":
        raise BadInput("flow.cell_length_mm", raw["cell_length_mm"], "needs tier = \"cells\"")
    eta = raw.get("wall_loss_factor")
    if eta is not None and (isinstance(eta, bool) or not isinstance(eta, (int, float))
                            or not (0.0 <= float(eta) <= MAX_LOSS_FACTOR)):
        raise BadInput("flow.wall_loss_factor", eta, f"must be a number from 0 to {MAX_LOSS_FACTOR:g} (the "
                       "wall's loss factor; 0: undamped; unset: each design's own)")
    if eta is not None and tier == "quasi-static":
        raise BadInput("flow.wall_loss_factor", eta, "needs tier = \"cells\" or \"lumped\"; the "
                       "quasi-static limit has no wall speed")
    cell = _positive(raw, "cell_length_mm", SWEEP_CELL_LENGTH_MM)
    if cell < 0.1:
        raise BadInput("flow.cell_length_mm", cell, "must be at least 0.1 mm (finer than the converged "
                       "0.625 mm default of mehpp simulate buys nothing)")
    return FlowSpec(tier=tier, frequency_hz=_positive(raw, "frequency_hz", 1.0),
                    fluid=_choice(raw, "fluid", "water", tuple(FLUIDS)),
                    back_pressure_kpa=float(back),
                    tube_id_mm=check_tubing_mm("flow.tube_id_mm", _positive(raw, "tube_id_mm", 4.0),
                                               "inner_diameter"),
                    tube_length_mm=check_tubing_mm("flow.tube_length_mm",
                                                   _positive(raw, "tube_length_mm", 200.0), "length"),
                    rank_by=_choice(raw, "rank_by", None, tuple(RANK_BY),
                                    " (flow columns ranked largest first)"),
                    cell_length_mm=cell, wall_loss_factor=None if eta is None else float(eta))


def _error_text(exc: BaseException) -> str:
    if isinstance(exc, BadInput):
        return str(exc)
    return f"internal error: {type(exc).__name__}: {exc}"


def _finite(v: Any) -> bool:
    return v is not None and math.isfinite(v)


def flow_cells(flow: FlowSpec, design: Design, verdict: SectionVerdict, settings=None) -> tuple[Any, ...]:
    """The `FLOW_COLUMNS` cells of one screened design: all None where its verdict has no
    controller levels; None but `flow.error` where the flow model refuses it (its BadInput's
    line) or fails (an internal error, recorded as the screen's are)."""
    from ..flow.api import Tier, simulate
    from ..flow.setup import wall_loss_factor

    seq = verdict.sequence
    if not (_finite(seq.p_high) and _finite(seq.p_low)):
        return _NONE
    try:
        # driven between the verdict's controller levels, the ones the screen reports
        s = flow.design_settings(design, settings)
        d = simulate(design, s, Tier(flow.tier), verdict=verdict).to_dict()
        eta = wall_loss_factor(design, s).value
    except Exception as exc:  # noqa: BLE001 - recorded in the row, not fatal for the chunk
        return _NONE[:-1] + (_error_text(exc),)
    dv = d["displaced_volume_ul"]
    # a section's closed resistance over a line's (`PumpModel.valve_ratios`; NULL: no leak)
    vr = d["valve_ratio"] or {}
    values = (d["net_volume_per_cycle_ul"], d["mean_flow_ml_min"], d["backflow_fraction"],
              dv.get("left"), dv.get("right"), vr.get("left"), vr.get("right"), eta)
    return tuple(v if v is None or math.isfinite(v) else None for v in values) + (d["periodicity"], None)
