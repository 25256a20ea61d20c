"""The report of a sweep folder: best designs, a_mi against each parameter, the feasible map,
the best designs' p*(z) and loops, their force fits, and where the hi-fi screen disagrees.

Reads only the folder's database (the spec and base design are stored in its
meta table), re-screens the few designs it plots (with `--hifi` for the top
`[report] hifi` of them).
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from .html import Report, figure_png

__all__ = ["write_sweep_report", "load_sweep", "rank_by_margin", "rank_by_pressure", "rank_best"]

#: the feasibility map's and the count table's categories: whether the design pumps is the section
#: verdict's (the screen's headline, sequence.peristaltic); the paper's criterion only splits the pumps
_CATEGORIES = (("invalid design", "0.6", "x"), ("does not pump", "C3", "o"),
               ("pumps, fails the paper's a_mi < a_crit", "C1", "o"),
               ("pumps, passes the paper's a_mi < a_crit", "C2", "o"))


def load_sweep(out_dir: str | Path):
    """(store, spec, rows, keys) of a sweep folder; BadInput if it holds none."""
    from ..errors import BadInput
    from ..sweep.spec import spec_from_dict
    from ..sweep.store import open_readonly

    store = open_readonly(out_dir)
    meta = dict(store.con.execute("SELECT key, value FROM meta").fetchall())
    if "spec_raw" not in meta:
        raise BadInput("DIR", str(out_dir), "the sweep database has no stored spec")
    spec = spec_from_dict(json.loads(meta["spec_raw"]), meta.get("spec_path", "spec.toml"),
                          base_raw=json.loads(meta["base_raw"]))
    rows = list(store.rows())
    return store, spec, rows, json.loads(meta["keys"])


def _ok(r: dict) -> bool:
    return r.get("error") is None and r.get("margin") is not None


def rank_by_margin(rows: list[dict], k: int) -> list[dict]:
    """Passing designs, largest margin first; ties by the lower controller p_high."""
    good = [r for r in rows if _ok(r) and r.get("passes") == 1]
    good.sort(key=lambda r: (-r["margin"], r.get("controller.p_high_kpa") or 0.0, r["idx"]))
    return good[:k]


def rank_best(rows: list[dict], k: int, rank_by: str | None = None) -> list[dict]:
    """The best designs (those `mehpp sweep --best` builds): valid designs, those that pump by
    the section verdict first, then the largest margin, then the lower controller p_high.

    Whether a design pumps is the section model's verdict (sequence.peristaltic), not the
    paper's a_mi < a_crit, which many pumps fail; a design that passes it by a wide margin
    usually has magnets too weak to latch either section, so margin alone would pick those.
    rank_by: a flow column (the spec's [flow] rank_by, e.g. "flow.mean_flow_ml_min"): the
    designs that have it (they pump and their flow was computed), largest first, ties as above.
    """
    good = [r for r in rows if _ok(r)]
    if rank_by is not None:
        good = [r for r in good if r.get(rank_by) is not None]
        good.sort(key=lambda r: (-r[rank_by], r.get("sequence.peristaltic") != 1, -r["margin"],
                                 r.get("controller.p_high_kpa") or 0.0, r["idx"]))
        return good[:k]
    good.sort(key=lambda r: (r.get("sequence.peristaltic") != 1, -r["margin"],
                             r.get("controller.p_high_kpa") or 0.0, r["idx"]))
    return good[:k]


def _need(r: dict) -> float:
    hi, lo = r.get("controller.p_high_kpa"), r.get("controller.p_low_kpa")
    return math.inf if hi is None or lo is None else max(abs(hi), abs(lo))


def rank_by_pressure(rows: list[dict], k: int) -> list[dict]:
    """Designs that pump (section verdict) needing the smallest controller pressure max(|p_high|, |p_low|)."""
    good = [r for r in rows if _ok(r) and r.get("sequence.peristaltic") == 1]
    good.sort(key=lambda r: (_need(r), -r["margin"], r["idx"]))
    return good[:k]


def _category(r: dict) -> int:
    if not _ok(r):
        return 0
    if r.get("sequence.peristaltic") != 1:
        return 1
    return 3 if r.get("passes") == 1 else 2


def _section_domain_line(rows: list[dict]) -> str | None:
    """How many of the designs that pump lie outside the frame's beam domain, with both domains'
    error bars (None when no pumping design was screened by the frame or none is measured)."""
    from ..section.models import SectionModel, domain_label, model_error

    pumps = [r for r in rows if _category(r) >= 2 and r.get("section.model") == SectionModel.FRAME.value]
    if not pumps:
        return None
    counts = Counter(r.get("section.error_bar.domain") for r in pumps)
    parts = []
    for dom in ("beam", "short_wall"):
        bar = model_error(SectionModel.FRAME, None, dom)
        if bar is None or bar.domain != dom:
            return None
        parts.append(f"{counts.get(dom, 0)} {domain_label(dom)} (the bench's designs like them: "
                     f"within {100 * bar.max:.2g} %, median {100 * bar.median:.2g} %)")
    return (f"Section model: the frame; of the {len(pumps)} designs that pump, " + "; ".join(parts)
            + ". Its switching pressures' error against the FE depends on that width: check a "
            "shortlist with `mehpp sweep --best K --check-fe` or a pick with `mehpp run` (the FE).")


def _axis_values(rows: list[dict], key: str) -> tuple[np.ndarray, list[str] | None]:
    """Numbers for a parameter column; strings/lists map to category positions."""
    vals = [r.get(key) for r in rows]
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return np.array(vals, dtype=float), None
    labels = sorted({str(v) for v in vals})
    pos = {lab: i for i, lab in enumerate(labels)}
    return np.array([pos[str(v)] for v in vals], dtype=float), labels


#: the flow columns a report's tables show when the sweep has them: (column, header)
_FLOW_TABLE = (("flow.net_volume_ul", "net uL/cycle"), ("flow.mean_flow_ml_min", "mean flow mL/min"),
               ("flow.backflow_fraction", "backflow fraction"), ("flow.valve_ratio_left", "valve ratio left"),
               ("flow.valve_ratio_right", "valve ratio right"))


def _table(rows: list[dict], keys: list[str], flow: bool = False) -> tuple[list[str], list[list[Any]]]:
    extra = _FLOW_TABLE if flow else ()
    headers = ["rank", "point", "design hash"] + keys + [
        "margin", "a_mi", "a_crit", "classification", "peristaltic", "p_high kPa", "p_low kPa"] + [
        h for _, h in extra]
    body = []
    for i, r in enumerate(rows, 1):
        body.append([str(i), str(r["idx"]), r["hash"][:12]] + [r.get(k) for k in keys] + [
            r["margin"], r["a_mi"], r["a_crit"], r["classification"],
            bool(r.get("sequence.peristaltic")), r.get("controller.p_high_kpa"),
            r.get("controller.p_low_kpa")] + [r.get(c) for c, _ in extra])
    return headers, body


def _plot_ami(rows: list[dict], keys: list[str]) -> bytes:
    from ..model_plots import _pyplot

    plt = _pyplot()
    good = [r for r in rows if _ok(r)]
    n = max(1, len(keys))
    cols = min(3, n)
    nrow = math.ceil(n / cols)
    fig, axes = plt.subplots(nrow, cols, figsize=(4.6 * cols, 3.6 * nrow), squeeze=False)
    a_mi = np.array([r["a_mi"] for r in good], dtype=float)
    a_cr = np.array([r["a_crit"] for r in good], dtype=float)
    passes = np.array([r["passes"] == 1 for r in good], dtype=bool)
    for ax, key in zip(axes.flat, keys):
        x, labels = _axis_values(good, key)
        jit = 0.0 if labels is None else 0.08
        rng = np.random.default_rng(0)
        xj = x + (rng.uniform(-jit, jit, x.size) if jit else 0.0)
        ax.scatter(xj[passes], a_mi[passes], s=9, color="C0", label="a_mi (passes)")
        ax.scatter(xj[~passes], a_mi[~passes], s=9, color="C3", label="a_mi (fails)")
        ax.scatter(xj, a_cr, s=14, marker="_", color="k", label="a_crit (boundary)")
        if labels is not None:
            ax.set_xticks(range(len(labels)))
            ax.set_xticklabels(labels, fontsize=7)
        if a_mi.size and np.all(a_mi > 0):
            ax.set_yscale("log")
        ax.set_xlabel(key, fontsize=8)
        ax.set_ylabel("a_mi, a_crit")
    for ax in list(axes.flat)[len(keys):]:
        ax.axis("off")
    if good:
        axes.flat[0].legend(fontsize=7)
    fig.suptitle("a_mi over each swept parameter; a design passes where a_mi < a_crit", fontsize=10)
    fig.tight_layout()
    return figure_png(fig)


def _plot_map(rows: list[dict], kx: str, ky: str) -> bytes:
    from ..model_plots import _pyplot

    plt = _pyplot()
    x, lx = _axis_values(rows, kx)
    y, ly = _axis_values(rows, ky)
    cats = np.array([_category(r) for r in rows])
    # designs sharing a location (the other parameters differ) are spread around it
    rng = np.random.default_rng(0)
    xy = np.c_[x, y]
    for col in range(2):
        u = np.unique(xy[:, col])
        if u.size < xy.shape[0]:
            step = float(np.min(np.diff(u))) if u.size > 1 else 1.0
            xy[:, col] = xy[:, col] + rng.uniform(-0.3, 0.3, xy.shape[0]) * step
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    for c, (label, color, marker) in enumerate(_CATEGORIES):
        sel = cats == c
        if np.any(sel):
            ax.scatter(xy[sel, 0], xy[sel, 1], s=10, color=color, marker=marker,
                       label=f"{label} ({int(sel.sum())})")
    for labels, setter in ((lx, ax.set_xticks), (ly, ax.set_yticks)):
        if labels is not None:
            setter(range(len(labels)), labels)
    ax.set_xlabel(kx)
    ax.set_ylabel(ky)
    ax.set_title("feasible region: every design; designs at one grid location (other "
                 "parameters differ) spread around it", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return figure_png(fig)


def _plot_best(results: list[tuple[dict, Any]]) -> bytes:
    from ..model_plots import _pyplot, plot_loop, plot_profiles

    plt = _pyplot()
    n = len(results)
    fig, axes = plt.subplots(2, n, figsize=(5.2 * n, 8.4), squeeze=False)
    for j, (row, res) in enumerate(results):
        nd = res.design.geometry.nondimensional
        plot_profiles(axes[0, j], res.a_mi, res.a_mo, nd["z1"], nd["z_in"], nd["z_out"])
        axes[0, j].set_title(f"point {row['idx']} ({row['hash'][:12]}): p*(z)", fontsize=9)
        plot_loop(axes[1, j], res.right_loop)
    fig.tight_layout()
    return figure_png(fig)


def _fe_check_part(rep: Report, out_dir: Path, spec_hash: str) -> None:
    """The table of `mehpp sweep --best K --check-fe` (its fe_check.json), if the folder has one
    made by this spec and this code."""
    from ..sweep.store import FE_CHECK_NAME
    from ..provenance import code_hash
    from ..section.fe_check import SWITCH_NAMES

    try:
        body = json.loads((out_dir / FE_CHECK_NAME).read_text())
    except (OSError, ValueError):
        return
    if not isinstance(body, dict) or body.get("spec_hash") != spec_hash or body.get("code_hash") != code_hash():
        return
    checks = body.get("checks", [])
    rep.heading(f"The best {len(checks)} designs checked on the FE (--check-fe)")
    rep.para(f"{body.get('summary', '')}. Each design screened again on the plane-strain large-deformation "
             "FE (the reference of bench section); the switching error is the fast model's largest, each "
             "pressure relative to the FE's (near 0 kPa relative to the left section's closing pressure), "
             "beside the bar the bench measured over the designs of its domain.")

    def sw(side: dict) -> str:
        return " / ".join("never" if side["switching_kpa"][k] is None else f"{side['switching_kpa'][k]:.3g}"
                          for k in SWITCH_NAMES)

    def verdict(side: dict) -> str:
        return side["direction"].replace("_", " ") if side["pumps"] else "does not pump"

    flow = any(c["fast"].get("net_volume_ul") is not None or c["fe"].get("net_volume_ul") is not None
               for c in checks)
    rows = []
    for c in checks:
        bar = c.get("error_bar")
        err = c.get("switch_rel_error")
        row = [c["label"], c["content_hash"][:12], c.get("domain") or "", verdict(c["fast"]), verdict(c["fe"]),
               sw(c["fast"]), sw(c["fe"]),
               "one model only" if err is None else f"{100 * err:.3g} %",
               "" if bar is None else f"{100 * bar['median']:.3g} % / {100 * bar['max']:.3g} %"]
        if flow:
            row += [c["fast"].get("net_volume_ul"), c["fe"].get("net_volume_ul")]
        rows.append(row)
    head = ["design", "hash", "domain", "fast verdict", "FE verdict", "fast switching kPa (right close / open, "
            "left close)", "FE switching kPa", "switching error", "bench bar (median / max)"]
    if flow:
        head += ["fast net uL/cycle", "FE net uL/cycle"]
    rep.table(head, rows, text_cols=9)


def write_sweep_report(out_dir: str | Path) -> list[Path]:
    """Write report.html, report.md and their PNGs into the sweep folder; returns the paths."""
    from ..design import design_from_dict
    from ..screen import screen
    from ..screen_plots import draw_screen

    out_dir = Path(out_dir)
    store, spec, rows, keys = load_sweep(out_dir)
    store.close()
    top_n, n_hifi = spec.report["top"], spec.report["hifi"]
    rep = Report(f"Sweep {spec.name}")
    cats = Counter(_category(r) for r in rows)
    desc = spec.description.strip()
    if desc and not desc.endswith("."):
        desc += "."
    rep.para(f"{desc} Base design: {spec.base_path}. Spec hash {spec.spec_hash[:12]}.".strip())
    rep.table(["points", "in the database", "valid designs", "do not pump",
               "pump, fail the paper's a_mi < a_crit", "pump, pass it"],
              [[str(spec.n_points), str(len(rows)), str(len(rows) - cats[0]), str(cats[1]),
                str(cats[2]), str(cats[3])]], text_cols=0)
    rep.para("Varied: " + "; ".join(f"{vk.key} ({len(v)} values)" for vk, v in spec.grid)
             + ("; " if spec.grid and spec.sample_keys else "")
             + "; ".join(f"{vk.key} ({spec.sample_info['method']}, {spec.n_sample} samples)"
                         for vk in spec.sample_keys) + ".")

    domain_line = _section_domain_line(rows)
    if domain_line:
        rep.para(domain_line)

    from ..flow.tier_errors import describe_tier_error, seal_sentence

    flow = spec.flow
    rank_col = None if flow is None else flow.rank_column
    if flow is not None:
        n_flow = sum(1 for r in rows if r.get("flow.net_volume_ul") is not None)
        n_refused = sum(1 for r in rows if r.get("flow.error"))
        rep.para(f"Flow ({flow.tier} tier, {flow.frequency_hz:g} Hz, {flow.fluid}, back-pressure "
                 f"{flow.back_pressure_kpa:g} kPa, tubing {flow.tube_id_mm:g} mm x {flow.tube_length_mm:g} mm "
                 f"per line; driven between each design's controller levels; wall loss factor "
                 + ("each design's own, undamped unless it gives one" if flow.wall_loss_factor is None
                    else f"{flow.wall_loss_factor:g} for every design") +
                 f"): computed for {n_flow} "
                 f"designs that pump, refused for {n_refused}."
                 + ("" if flow.tier != "cells" else f" Cells of at most {flow.cell_length_mm:g} mm.")
                 + ("" if flow.tier == "cells" else " " + describe_tier_error(flow.tier) + ".")
                 + " " + seal_sentence("deformed"))
    if rank_col is not None:
        by_flow = rank_best(rows, top_n, rank_col)
        rep.heading(f"Top {len(by_flow)} designs by {rank_col}")
        rep.para(f"Designs that pump (the section verdict), largest {rank_col} first, ties by "
                 "working pumps, then margin, then the lower p_high (the ranking of --best).")
        h, b = _table(by_flow, keys, True)
        rep.table(h, b, text_cols=3)
    _fe_check_part(rep, out_dir, spec.spec_hash)
    by_margin = rank_by_margin(rows, top_n)
    rep.heading(f"Top {len(by_margin)} designs by the paper's margin a_crit / a_mi")
    rep.para("The paper's criterion: designs that pass a_mi < a_crit, largest margin first, ties by "
             "the lower p_high. It is not the verdict: a large margin means weak magnetic coupling, and "
             "many designs that pump fail it; see the peristaltic column.")
    h, b = _table(by_margin, keys, flow is not None)
    rep.table(h, b, text_cols=3)
    by_pressure = rank_by_pressure(rows, top_n)
    rep.heading(f"Top {len(by_pressure)} designs that pump, by the controller pressure they need")
    rep.para("Designs that pump (the section verdict, whether or not they pass the paper's criterion), "
             "ranked by max(|p_high|, |p_low|), the larger of the two controller levels.")
    h, b = _table(by_pressure, keys, flow is not None)
    rep.table(h, b, text_cols=3)

    good = [r for r in rows if _ok(r)]
    if good:
        rep.heading("a_mi over each swept parameter")
        rep.image("sweep_a_mi.png", _plot_ami(rows, keys), "a_mi over each swept parameter")
    if len(keys) >= 2:
        kx, ky = spec.report["map"] or keys[:2]
        rep.heading(f"Feasible region over {kx} and {ky}")
        rep.image("sweep_map.png", _plot_map(rows, kx, ky), f"feasible region over {kx} and {ky}")

    best = rank_best(rows, 3, rank_col)
    if best:
        results = []
        for i, r in enumerate(best):
            d = design_from_dict(spec.point_raw(int(r["idx"])))
            results.append((r, screen(d, hifi=i < n_hifi)))
        order = (f"by {rank_col}" if rank_col is not None else "working pumps first, then margin")
        rep.heading(f"p*(z) and the hysteresis loop of the best designs ({order})")
        rep.image("sweep_best_loops.png", _plot_best(results), "p*(z) and loops of the best designs")
        rep.heading(f"Force fits and residuals of the best design (point {best[0]['idx']})")
        rep.image("sweep_best_screen.png", figure_png(draw_screen(results[0][1])),
                  "force fits, residuals and loop in kPa of the best design")
        hifi_rows = []
        for r, res in results[:n_hifi]:
            hf = res.hifi
            hifi_rows.append([str(r["idx"]), r["hash"][:12], res.right.classification,
                              hf.classification, res.kpa(res.right.p_close), hf.p_close_kpa,
                              res.kpa(res.right.p_open), hf.p_open_kpa,
                              "; ".join(hf.differences) or "agree within 5 %"])
        if hifi_rows:
            rep.heading("Fitted 1/d^3 model against the hi-fi (computed-curve) loop")
            rep.table(["point", "design hash", "class (fit)", "class (hi-fi)", "p_close fit kPa",
                       "p_close hi-fi kPa", "p_open fit kPa", "p_open hi-fi kPa", "differences"],
                      hifi_rows, text_cols=4)
    errors = Counter(r["error"] for r in rows if r.get("error"))
    if errors:
        rep.heading(f"Points that are not valid designs or failed to screen ({sum(errors.values())})")
        rep.table(["count", "error"], [[str(n), e] for e, n in errors.most_common(15)], text_cols=0)
    return rep.write(out_dir)
