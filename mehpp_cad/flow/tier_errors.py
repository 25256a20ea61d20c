"""The flow tiers' measured error bars against the cells tier (written by `mehpp bench --suite flow_tiers`).

The quasi-static and lumped tiers have one state per section; the cells
tier resolves the wall along the channel. The bench runs each tier and the
cells tier at its default resolution (the reference) on the same designs and
operating point and stores, per tier: the error of the net volume per cycle
in units of the design's stroke (the reference's displaced volume of both
sections), its median and max over the set, how often the tier gets the
direction of the net flow right, and the Spearman rank correlation of the
net volumes over the set (what ranking a sweep by that tier is worth).
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["TierErrorBar", "tier_error", "describe_tier_error", "section_law_error", "describe_section_law_error",
           "write_tier_errors", "ERRORS_FILE", "SEAL_ASSUMPTIONS", "seal_sentence"]

ERRORS_FILE = Path(__file__).with_name("tier_errors.json")

#: what the flow's valves are, by lumen law (`setup.LumenLaw` value; README: The lumen's shape),
#: printed by `mehpp simulate` and the design report's flow section
SEAL_ASSUMPTIONS = {
    "deformed": ("valves: each section's lumen conducts as its deformed cross-section does (the frame's, "
                 "within 3 % of the FE's), open at its corner lobes at touchdown (the baseline's sections "
                 "still pass 7 % and 4.6 % of the open lumen's conductance there) and held at that past "
                 "touchdown, so this bounds the leak from above: the FE squeezes the lobes further (to 3 % at "
                 "11 kPa on the baseline), and past the side walls' fold (20.4 kPa) keeps 0.3-0.5 % open "
                 "(coarse mesh, with self-contact), which moves the baseline's net by under 1 uL per cycle "
                 "(scripts/fold_study.py); --lumen sealed bounds it from below (README: The lumen's "
                 "conductance)"),
    "sealed": ("valves: a section is taken as sealed once its wall touches down (z_in), but the FE's lumen "
               "there still passes 5-7 % of the open lumen's conductance through its corner lobes, so this "
               "bounds the leak from below; the default --lumen deformed bounds it from above (README: The "
               "lumen's conductance)"),
}


def seal_sentence(lumen: str) -> str:
    """`SEAL_ASSUMPTIONS[lumen]` as a sentence, for the reports' paragraphs."""
    text = SEAL_ASSUMPTIONS[lumen]
    return text[0].upper() + text[1:] + "."


@dataclass(frozen=True)
class TierErrorBar:
    """One tier against the cells tier: stroke-relative error of the net volume per cycle."""

    median: float
    max: float
    designs: int
    direction_right: int      #: designs whose net flow the tier gives the reference's direction
    direction_judged: int     #: designs whose reference net volume is at least 5 % of the stroke
    rank_correlation: float   #: Spearman's rho of the net volumes over the set


@functools.lru_cache(maxsize=1)
def _table() -> dict | None:
    try:
        data = json.loads(ERRORS_FILE.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def tier_error(tier: str) -> TierErrorBar | None:
    """The bench's error bar for a tier ('quasi-static', 'lumped', 'cells-coarse'), None if not measured."""
    return _bar("tiers", tier)


def section_law_error(model: str, domain: str | None = None) -> TierErrorBar | None:
    """The net volume's error from a section model's laws ('frame'): the cells tier on them against the
    cells tier on the FE's laws and controller levels, over the bench's designs of `domain` (a
    `frame.FrameDomain` value) where it measured some, else over all; None if not measured (or 'fe')."""
    if domain is not None:
        own = _bar("section_laws", model, domain)
        if own is not None:
            return own
    return _bar("section_laws", model)


def describe_section_law_error(model: str, domain: str | None = None) -> str:
    """One line: how far the net volume on a section model's laws is from the one on the FE's."""
    if model == "fe":
        return "section laws: the FE's (the reference of the section bench)"
    bar = section_law_error(model, domain)
    if bar is None:
        return (f"section laws: the {model} model's effect on the flow is not measured (mehpp bench --suite "
                "flow_tiers measures the frame's)")
    within = ""
    if domain is not None and _bar("section_laws", model, domain) is not None:
        from ..section.models import domain_label

        within = " " + domain_label(domain)
    return (f"section laws: the {model} model's against the FE's (bench flow_tiers, {bar.designs} "
            f"design{'' if bar.designs == 1 else 's'}{within}, "
            f"cells tier): net volume off by {100 * bar.median:.2g} % of the stroke (median; max "
            f"{100 * bar.max:.2g} %), direction right on {bar.direction_right}/{bar.direction_judged}; "
            "`--section fe` uses the FE's")


def _bar(group: str, key: str, domain: str | None = None) -> TierErrorBar | None:
    data = _table()
    try:
        e = data[group][key]  # type: ignore[index]
        if domain is not None:
            e = e["domains"][domain]
        return TierErrorBar(median=float(e["median"]), max=float(e["max"]), designs=int(e["designs"]),
                            direction_right=int(e["direction_right"]),
                            direction_judged=int(e["direction_judged"]),
                            rank_correlation=float(e["rank_correlation"]))
    except (KeyError, TypeError, ValueError):
        return None


def describe_tier_error(tier: str) -> str:
    """One line: how far a tier's net volume is from the cells tier's (or that it is unmeasured)."""
    if tier == "cells":
        return "cells tier: the reference (its own cell-count error: README, bench simulate)"
    bar = tier_error(tier)
    if bar is None:
        return f"{tier} tier: its error against the cells tier is not measured (mehpp bench --suite flow_tiers)"
    return (f"{tier} tier against the cells tier (bench flow_tiers, {bar.designs} designs): net volume "
            f"off by {100 * bar.median:.0f} % of the stroke (median; max {100 * bar.max:.0f} %), direction "
            f"right on {bar.direction_right}/{bar.direction_judged}, rank correlation {bar.rank_correlation:.2f}")


def write_tier_errors(tiers: dict[str, dict[str, Any]], by_design: list[dict[str, Any]], setting: str,
                      quick: bool, section_laws: dict[str, dict[str, Any]] | None = None) -> Path:
    """Store the bench's per-tier error bars (and its per-design numbers) where `tier_error` reads them;
    section_laws: per section model, the cells tier on its laws against the cells tier on the FE's."""
    from datetime import date

    from ..atomic import atomic_write_text

    atomic_write_text(ERRORS_FILE, json.dumps({
        "written_by": "mehpp bench --suite flow_tiers" + (" --quick" if quick else ""),
        "date": date.today().isoformat(), "operating_point": setting,
        "unit": "|V - V_cells| / S: net volume per cycle against the cells tier at its default "
                "resolution, S that reference's displaced volume of both sections",
        "tiers": tiers, "section_laws": section_laws or {}, "by_design": by_design}, indent=2) + "\n")
    _table.cache_clear()
    return ERRORS_FILE
