"""Screen a chunk of a sweep: `screen.screen_batch` on the chunk, rows flattened for the store.

There is no second screen here: a chunk's rows are the columns of
`screen.screen_columns_or_errors` (`screen_table`), which `mehpp screen`'s
`ScreenResult.to_dict` is one row of, so sweeps and `mehpp screen` give the
same numbers because they run the same code; `screen_rows` gives them as
flat dicts (`flatten(r.to_dict())` of each result). What
makes a chunk fast lives in the stages themselves: force curves once per
magnet geometry at unit polarization (`screen.magnet_curves_batch`, a
per-process cache with exact keys), closed-form array forces for all new
geometries of a family in shared engine calls
(`magnets.scenes.array_forces_batch`), fits, a_crit, loops and the two-section
sequence as arrays over the chunk.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any, Sequence

from ..design import Design

if TYPE_CHECKING:
    from .flow_columns import FlowSpec

__all__ = ["screen_rows", "screen_table", "flatten", "curve_cache_info", "clear_curve_cache"]


def flatten(d: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested to_dict -> {"right.p_close_kpa": ..}; lists become JSON text."""
    out: dict[str, Any] = {}
    _flatten_into(out, d, prefix)
    return out


#: leaf types tested by identity first (a sweep flattens ~90 leaves per design)
_LEAVES = frozenset({float, int, str, bool, type(None)})


def _flatten_into(out: dict[str, Any], d: dict[str, Any], prefix: str) -> None:
    for k, v in d.items():
        t = type(v)
        if t in _LEAVES:
            out[f"{prefix}{k}"] = v
        elif isinstance(v, dict):
            _flatten_into(out, v, f"{prefix}{k}.")
        elif isinstance(v, (list, tuple)):
            out[f"{prefix}{k}"] = _dumps(list(v)) if v else "[]"   # most notes and warnings lists are empty
        else:
            out[f"{prefix}{k}"] = v


_dumps = json.JSONEncoder().encode   # json.dumps' default encoder, without the call's argument checks


def curve_cache_info() -> dict[str, int]:
    """Hits, misses and size of the per-process force-curve cache."""
    from ..screen import curve_cache_info as info

    return info()


def clear_curve_cache() -> None:
    """Empty the force-curve cache (and the force engine's)."""
    from ..screen import clear_caches

    clear_caches()


def screen_table(designs: Sequence[Design], rtol: float = 1e-3, hifi: bool = False,
                 safety_factor: float = 1.2, flow: "FlowSpec | None" = None
                 ) -> list[tuple[tuple[str, ...], tuple[Any, ...]] | Exception]:
    """Each design's (column names, cells) as the sweep's table takes them
    (`ScreenColumns.store_rows`; force method "auto"), or the error of a design the section
    model cannot screen.

    flow: a spec's [flow] table: each screened row gets the `flow_columns.FLOW_COLUMNS` after
    the screen's, from the section verdict the screen computed for the chunk.
    Other rejections (e.g. a force curve the fit cannot take) raise for the
    whole chunk: the sweep then isolates the failing designs (runner.py).
    """
    from ..screen import screen_columns_or_errors, screen_columns_verdicts_or_errors

    if flow is None:
        cols, outcome = screen_columns_or_errors(designs, "auto", rtol, hifi, safety_factor)
        rows = cols.store_rows() if cols is not None else []
        return [rows[o] if isinstance(o, int) else o for o in outcome]
    from .flow_columns import FLOW_COLUMNS, flow_cells

    cols, verdicts, outcome = screen_columns_verdicts_or_errors(designs, "auto", rtol, hifi, safety_factor)
    rows = cols.store_rows() if cols is not None else []
    settings = flow.settings()
    names_of: dict[tuple[str, ...], tuple[str, ...]] = {}
    out: list[tuple[tuple[str, ...], tuple[Any, ...]] | Exception] = []
    for d, o in zip(designs, outcome):
        if not isinstance(o, int):
            out.append(o)
            continue
        names, cells = rows[o]
        wide = names_of.get(names)
        if wide is None:
            wide = names_of[names] = names + FLOW_COLUMNS
        out.append((wide, cells + flow_cells(flow, d, verdicts.verdict(o), settings)))
    return out


def screen_rows(designs: Sequence[Design], rtol: float = 1e-3, hifi: bool = False,
                safety_factor: float = 1.2) -> list[dict[str, Any] | Exception]:
    """Flattened `ScreenResult.to_dict()` of each design, in order (`screen_table`'s rows as dicts),
    or the error of a design the section model cannot screen."""
    return [r if isinstance(r, Exception) else dict(zip(*r))
            for r in screen_table(designs, rtol, hifi, safety_factor)]
