"""Benchmark suite "flow_tiers": the cheap flow tiers against the cells tier, design by design.

Sweeps once ranked designs by flow on a one-state-per-section tier
(quasi-static or lumped); `mehpp simulate` answers on the cells tier. Over the
shipped designs and seeded random valid designs that pump (drawn as the
section bench draws them; those the frame cannot screen or that do not pump
are skipped), each at 1 Hz, water, default tubing and its verdict's
controller levels (the frame's, as sweeps use it), this suite runs the quasi-static tier, the
lumped tier, the cells tier at `flow.setup.COARSE_CELL_LENGTH`, twice the
default cell length ("cells-coarse": the sweeps' and the report curves') and the cells tier at its default (the reference), and
measures per tier: the error of the net volume per cycle in units of the
design's stroke S (the reference's displaced volume of both sections), the
direction of the net flow, the Spearman rank correlation over the set, and
the CPU time per design. It writes the error bars to `flow/tier_errors.json`,
which `mehpp simulate` and the sweep report quote. Last, the section laws' share: the
cells tier on the frame's laws against the cells tier on the FE's laws and levels
(what `mehpp run` simulates), stored as the frame's `section_laws` error bar.
"""

from __future__ import annotations

import statistics
import time

from . import SuiteResult, readme_summary

NAME = "flow_tiers"
README_BLOCK = True
COLUMNS = ["tier", "setting", "cpu_s_per_design", "median_error", "max_error", "direction_right",
           "rank_correlation", "failed"]
#: a reference net volume below this fraction of the stroke has no direction worth judging
DIRECTION_FLOOR = 0.05
TIERS = ("quasi-static", "lumped", "cells-coarse")
#: the row of the cells tier on the FE's section laws (the frame's laws' error is measured against it)
SECTION_LAWS = "cells-fe"


def _designs(n_random: int):
    """The shipped designs and the first n_random seeded random designs the frame screens as pumping,
    each with its verdict; and the names of those skipped, with why."""
    from ..flow.api import design_verdict
    from .section import LeftOut, first_designs

    def take(d):
        v = design_verdict(d, "frame")   # the tiers are compared on the frame's laws
        if v.sequence.p_high is None or v.sequence.p_low is None:
            raise LeftOut("does not pump (no controller levels)")
        return d, v

    return first_designs(("baseline", "paper", "too_strong"), n_random, take)


def _run_tier(design, verdict, tier: str):
    """(FlowResult, CPU s) of one design on one tier ('cells' the reference, 'cells-coarse' at
    twice the default cell length)."""
    from ..flow.api import Tier, simulate
    from ..flow.setup import COARSE_CELL_LENGTH, DEFAULT_CELL_LENGTH, FlowSettings, cells_settings

    s, t = FlowSettings(), Tier.CELLS
    if tier.startswith("cells"):
        s = cells_settings(design, s, COARSE_CELL_LENGTH if tier == "cells-coarse" else DEFAULT_CELL_LENGTH)
    else:
        t = Tier(tier)
    c0 = time.process_time()
    r = simulate(design, s, t, verdict=verdict)
    return r, time.process_time() - c0


def _fe_laws(design, row: dict, cpu: dict, failed: dict) -> None:
    """The cells tier at its default on the FE's section laws and controller levels (what `mehpp run`
    simulates) into row["cells-fe"] (uL; None, with the reason in failed, where the FE cannot screen
    the design or finds that it does not pump)."""
    from ..errors import BadInput, InternalError
    from ..flow.api import design_verdict
    from ..section.frame import design_domain

    row[SECTION_LAWS] = None
    row["domain"] = design_domain(design).value
    try:
        v = design_verdict(design, "fe")
        if v.sequence.p_high is None or v.sequence.p_low is None:
            failed[SECTION_LAWS].append(f"{design.name}: does not pump on the FE's laws")
            return
        r, c = _run_tier(design, v, "cells")
    except (BadInput, InternalError) as exc:
        failed[SECTION_LAWS].append(f"{design.name}: {exc}")
        return
    cpu[SECTION_LAWS].append(c)
    row[SECTION_LAWS] = float(r.net_out) * 1e9
    row[f"{SECTION_LAWS}_stroke_ul"] = float(sum(r.displaced.values())) * 1e9
    row[f"{SECTION_LAWS}_periodicity"] = r.periodicity


def tier_statistics(reference: list[float], strokes: list[float], values: list[float]) -> dict:
    """A tier's error bar from per-design net volumes (any unit) against the reference's."""
    from scipy.stats import spearmanr

    errors = [float(abs(v - r) / s) for v, r, s in zip(values, reference, strokes)]
    judged = [(v, r) for v, r, s in zip(values, reference, strokes) if abs(r) >= DIRECTION_FLOOR * s]
    rho = float(spearmanr(values, reference).statistic) if len(values) > 2 else float("nan")
    return {"median": statistics.median(errors), "max": max(errors), "designs": len(errors),
            "direction_right": int(sum(bool(v > 0) == bool(r > 0) for v, r in judged)), "direction_judged": len(judged),
            "rank_correlation": rho if rho == rho else 0.0}


def run(quick: bool) -> SuiteResult:
    from ..flow.setup import COARSE_CELL_LENGTH, DEFAULT_CELL_LENGTH
    from ..flow.tier_errors import write_tier_errors

    from ..errors import BadInput, InternalError

    # 40, as the section bench: the section laws' row splits its designs by the frame's domain
    designs, skipped = _designs(3 if quick else 40)
    per_design = []
    cpu = {t: [] for t in ("cells", SECTION_LAWS) + TIERS}
    failed = {t: [] for t in (SECTION_LAWS,) + TIERS}
    for d, v in designs:
        row = {"design": d.name, "hash": d.content_hash}
        for tier in ("cells",) + TIERS:
            try:
                r, c = _run_tier(d, v, tier)
            except (BadInput, InternalError) as exc:   # a tier that cannot run a design is a finding
                if tier == "cells":
                    skipped.append(f"{d.name}: the cells tier (the reference) failed: {exc}")
                    break
                failed[tier].append(f"{d.name}: {exc}")
                row[tier], row[f"{tier}_periodicity"] = None, "failed"
                continue
            cpu[tier].append(c)
            row[tier] = float(r.net_out) * 1e9
            row[f"{tier}_periodicity"] = r.periodicity
            if tier == "cells":
                row["stroke_ul"] = float(sum(r.displaced.values())) * 1e9
        else:
            _fe_laws(d, row, cpu, failed)
            per_design.append(row)
    settings = {"quasi-static": "one state per section, closed form", "lumped": "one cell per section",
                "cells-coarse": f"cells of <= {1e3 * COARSE_CELL_LENGTH:g} mm (sweeps, report curves)"}
    stats, rows = {}, []
    for tier in TIERS:
        ran = [p for p in per_design if p[tier] is not None]
        st = tier_statistics([p["cells"] for p in ran], [p["stroke_ul"] for p in ran], [p[tier] for p in ran])
        st["cpu_s_per_design"] = statistics.median(cpu[tier])
        st["failed"] = len(failed[tier])
        stats[tier] = st
        rows.append({"tier": tier, "setting": settings[tier], "cpu_s_per_design": st["cpu_s_per_design"],
                     "median_error": st["median"], "max_error": st["max"],
                     "direction_right": f"{st['direction_right']}/{st['direction_judged']}",
                     "rank_correlation": st["rank_correlation"], "failed": st["failed"]})
    rows.append({"tier": "cells (reference)", "setting": f"cells of <= {1e3 * DEFAULT_CELL_LENGTH:g} mm",
                 "cpu_s_per_design": statistics.median(cpu["cells"]), "median_error": 0.0, "max_error": 0.0,
                 "direction_right": "", "rank_correlation": 1.0, "failed": 0})
    # the section laws' own error: the reference (frame's laws) against the same tier on the FE's
    ran = [p for p in per_design if p[SECTION_LAWS] is not None]
    laws = tier_statistics([p[SECTION_LAWS] for p in ran], [p[f"{SECTION_LAWS}_stroke_ul"] for p in ran],
                           [p["cells"] for p in ran]) if ran else None
    if laws is not None:
        laws["cpu_s_per_design"] = statistics.median(cpu[SECTION_LAWS])
        laws["failed"] = len(failed[SECTION_LAWS])
        # and over the designs of each frame domain (a beam model of the walls holds or not)
        laws["domains"] = {}
        for dom in dict.fromkeys(p["domain"] for p in ran):
            sub = [p for p in ran if p["domain"] == dom]
            laws["domains"][dom] = tier_statistics([p[SECTION_LAWS] for p in sub],
                                                   [p[f"{SECTION_LAWS}_stroke_ul"] for p in sub],
                                                   [p["cells"] for p in sub])
        rows.append({"tier": "cells on the frame's section laws", "setting": "against the cells tier on the "
                     "FE's laws and controller levels (mehpp run's)", "cpu_s_per_design": rows[-1]["cpu_s_per_design"],
                     "median_error": laws["median"], "max_error": laws["max"],
                     "direction_right": f"{laws['direction_right']}/{laws['direction_judged']}",
                     "rank_correlation": laws["rank_correlation"], "failed": laws["failed"]})
    point = "1 Hz, water, default tubing, the verdict's controller levels, the frame's section laws"
    if not quick:   # 3 designs check the plumbing: the shipped bars stay the full run's (as bench section's)
        write_tier_errors(stats, per_design, point, quick, section_laws={"frame": laws} if laws else None)
    table = ["| design | stroke (uL) | cells | cells-coarse | lumped | quasi-static | cells on the FE's laws |",
             "|---|---|---|---|---|---|---|"]
    for p in per_design:
        mark = {t: "" if p.get(f"{t}_periodicity", "periodic") == "periodic" else f" ({p[f'{t}_periodicity']})"
                for t in ("cells", SECTION_LAWS) + TIERS}
        table.append(f"| {p['design']} | {p['stroke_ul']:.0f} | " + " | ".join(
            "failed" if p[t] is None else f"{p[t]:.0f}{mark[t]}"
            for t in ("cells", "cells-coarse", "lumped", "quasi-static", SECTION_LAWS)) + " |")
    notes = [f"{len(per_design)} designs ({point}); error = |V - V_cells| / S, V the net volume per cycle, "
             f"S the cells tier's displaced volume of both sections; direction judged where |V_cells| >= "
             f"{100 * DIRECTION_FLOOR:g} % of S; rank correlation: Spearman over the set",
             "net volume per cycle (uL) by design and tier:\n\n" + "\n".join(table) + "\n"]
    notes += [f"skipped: {s}" for s in skipped]
    notes += [f"{tier} tier failed (left out of its statistics): {f}" for tier in TIERS for f in failed[tier]]
    from ..section.frame import SHORT_WALL

    notes.append("the last row is the section model's share of the flow error: the cells tier at its default "
                 "on the frame's section laws and its verdict's controller levels (what sweeps and the optimiser use, and "
                 f"`mehpp simulate` where the wall beside the magnet is at least {SHORT_WALL:g} wall thicknesses wide) "
                 "against the same on the FE's laws and levels (what `mehpp run` simulates), error in units "
                 "of the latter's stroke")
    notes += [f"no FE-laws reference (left out of the last row): {f}" for f in failed[SECTION_LAWS]]
    if laws is not None:
        from ..section.models import domain_label

        notes += [f"the last row over the {e['designs']} designs {domain_label(dom)}: median "
                  f"{100 * e['median']:.2g} %, max {100 * e['max']:.2g} % of the stroke, direction right "
                  f"{e['direction_right']}/{e['direction_judged']}" for dom, e in laws["domains"].items()]
    return SuiteResult(name=NAME, columns=COLUMNS, rows=rows, notes=notes, extra={"per_design": per_design},
                       readme=readme_summary(NAME, quick, COLUMNS, rows, notes))
