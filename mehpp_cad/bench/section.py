"""Benchmark suite "section": each section model's time and error against the finite elements.

Set: the shipped designs plus random valid rectangular designs (seeded;
the first 40 that the FE and the frame can both screen in the full run, 3
with --quick; those they cannot are listed). For each design the magnet curves come
from the force engine (closed forms, exact to ~1e-10), so the only model
difference is the wall. Reference: the FE at its default mesh; its own
mesh error is measured on the baseline by a refinement study (the FE row's
error). Errors are in units of the pressure that closes the magnet-free
left section in the FE, P_L = p_L,FE(z_in), the natural pressure scale of the
pump (a relative error of a switching pressure near 0 kPa would be
meaningless):

- curve error: max over the travel both paths reached (a path that folds
  has no pressure past its fold; the fold itself shows in the switching
  pressures) of |p_model(z) - p_FE(z)| / P_L, right and left sections;
- switching error: max of |Delta p| / P_L over the right section's closing and
  opening pressures and the left section's closing pressure, and the same
  relative to each pressure, |Delta p| / max(|p_FE|, P_L) (an opening pressure
  near 0 kPa is judged against P_L): the 5 % rule is on the relative one;
- verdict: whether the model's peristaltic verdict equals the FE's.

Time: median per design of the section curves (both sections and the bare
wall, one batched call for the batchable models), medians of repeats.
`RUN_MODEL` (section/models.py, the model of `mehpp run`) should be the cheapest model
whose relative switching error stays within 5 % over the set, and `DEFAULT_MODEL`
(screens, sweeps) too once a fast model is; the notes say whether they are.
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable
from pathlib import Path
from statistics import median
from typing import Any

import numpy as np

from ..section.fe_check import relative_switch_error, switching_pressures
from . import SuiteResult

NAME = "section"
README_BLOCK = True
COLUMNS = ["model", "designs", "time_per_design_s", "cpu_per_design_s", "max_curve_error", "max_switch_error",
           "median_switch_error", "max_switch_rel_error", "median_switch_rel_error", "verdicts_equal",
           "notes"]

ROOT = Path(__file__).resolve().parents[2]
DESIGNS = ROOT / "designs"
SWITCH_TOLERANCE = 0.05


def random_designs(n: int, seed: int = 2026) -> list:
    """n valid rectangular designs around the baseline, seeded (invalid draws are redrawn)."""
    from ..design import design_from_dict
    from ..errors import BadInput
    from ..toml_files import read_toml

    base = read_toml(DESIGNS / "baseline.toml", "design")
    rng = random.Random(seed)
    out = []
    while len(out) < n:
        raw = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
        raw["channel"] = dict(base["channel"])
        raw["magnets"] = {"inner": dict(base["magnets"]["inner"]), "outer": dict(base["magnets"]["outer"])}
        raw["housing"] = dict(base["housing"])
        b = rng.uniform(8.0, 20.0)
        t = rng.uniform(0.9, 2.0)
        w = rng.uniform(2.0, 0.6 * b)
        h_m = rng.uniform(0.3, min(1.0, t - 0.6))
        raw["name"] = f"random{len(out)}"
        raw["channel"].update(lumen_width_mm=round(b, 3), membrane_thickness_mm=round(t, 3),
                              z0_mm=round(rng.uniform(t + 1.0, t + 0.3 * b + 1.0), 3))
        for role in ("inner", "outer"):
            raw["magnets"][role].update(size_mm=[round(w, 3), round(w, 3), round(h_m, 3)],
                                        grade=rng.choice(["N35", "N42", "N52"]))
        raw["magnets"]["inner"].update(pitch_mm=round(w + 2.0, 3),
                                       count=max(1, min(4, int(30.0 // (w + 2.0)))))
        raw["housing"].update(stop_gap_mm=round(rng.uniform(0.5, 2.0), 3))
        try:
            out.append(design_from_dict(raw))
        except BadInput:
            continue
    return out


class LeftOut(Exception):
    """A drawn design a bench does not use, with why (`first_designs`)."""


def first_designs(names: tuple[str, ...], n_random: int, take: Callable[[Any], Any]) -> tuple[list, list[str]]:
    """The shipped designs `names` and, in seeded order, the first n_random random designs that
    `take` accepts (at most 3 n_random drawn): take(design) returns the design's entry or raises
    BadInput or LeftOut to leave it out. Returns (entries, "name: why" of those left out)."""
    from ..design import load_design
    from ..errors import BadInput

    shipped = [load_design(DESIGNS / f"{n}.toml") for n in names]
    kept, skipped, n_kept_random = [], [], 0
    for i, d in enumerate(shipped + random_designs(3 * n_random)):
        is_random = i >= len(shipped)
        if is_random and n_kept_random >= n_random:
            break
        try:
            kept.append(take(d))
        except (BadInput, LeftOut) as exc:
            skipped.append(f"{d.name}: {exc}")
            continue
        n_kept_random += is_random
    return kept, skipped


def domain_errors(per_design: list[dict[str, Any]], model: str) -> dict[str, dict[str, Any]]:
    """A model's relative switching error over the bench designs of each `frame.FrameDomain`:
    max, median, count, and how many get the FE's verdict."""
    out = {}
    for dom in dict.fromkeys(p["domain"] for p in per_design if p["model"] == model):
        errs = [p["switch_rel_error"] for p in per_design if p["model"] == model and p["domain"] == dom]
        same = sum(p["same_verdict"] for p in per_design if p["model"] == model and p["domain"] == dom)
        out[dom] = {"max": float(max(errs)), "median": float(median(errs)), "designs": len(errs),
                    "verdicts_equal": f"{same}/{len(errs)}"}
    return out


def _common(v, r, side: str) -> np.ndarray:
    """Heights both verdicts' paths reached on one side (a folded path has no p past its fold)."""
    a, b = getattr(v, f"{side}_range"), getattr(r, f"{side}_range")
    lo, hi = max(a[0], b[0]), min(a[1], b[1])
    return (v.z >= lo - 1e-12) & (v.z <= hi + 1e-12)


def _curve_error(v, r) -> float:
    """max |p_model - p_FE| (Pa) over the heights both reached, right and left sections."""
    err = 0.0
    for side in ("right", "left"):
        sel = _common(v, r, side)
        if np.any(sel):
            err = max(err, float(np.max(np.abs(getattr(v, f"p_{side}")[sel] - getattr(r, f"p_{side}")[sel]))))
    return err


def _evaluate(designs, curves, model: str, repeats: int) -> tuple[list, float, float | None]:
    """Verdicts of all designs by one model (one batched call) and the median time per design,
    wall clock and CPU (s; CPU None for FE curves stored before their CPU time was recorded)."""
    from ..verdict import section_verdicts

    z = np.stack([c.z for c in curves])
    cl = np.stack([c.closing for c in curves])
    op = np.stack([c.opening for c in curves])
    if model == "fe":
        # the FE's compute time behind the curves (recorded when each was computed, so a curve
        # from the store of an earlier run still counts its real cost)
        from ..section.models import fe_cache_info

        before = fe_cache_info()
        verdicts = section_verdicts(designs, z, cl, op, model=model)
        after = fe_cache_info()
        cpu = (None if after["fe_cpu_untimed"] > before["fe_cpu_untimed"]
               else (after["fe_cpu_seconds"] - before["fe_cpu_seconds"]) / len(designs))
        return verdicts, (after["fe_seconds"] - before["fe_seconds"]) / len(designs), cpu
    times, cpus = [], []
    verdicts = None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        verdicts = section_verdicts(designs, z, cl, op, model=model)
        times.append((time.perf_counter() - t0) / len(designs))
        cpus.append((time.process_time() - c0) / len(designs))
    return verdicts, median(times), median(cpus)  # type: ignore[return-value]


def run(quick: bool) -> SuiteResult:
    from ..screen import magnet_curves
    from ..section.frame import design_domain

    names = ("baseline",) if quick else ("baseline", "paper", "too_strong")
    # 40: with 20, the frame's error in each of its domains rested on 9 and 14 designs, and 19 more
    # beam-domain designs held out (other seeds) found a worst case of 50 % where the 9 gave 6.8 %
    n_random = 3 if quick else 40

    def take(d):
        # a design the FE or the frame cannot screen (its path folds at the rest height, or the
        # FE's ends by a Newton failure) raises BadInput: it is reported and left out
        c = magnet_curves(d)
        v, t, cpu = _evaluate([d], [c], "fe", 1)
        _evaluate([d], [c], "frame", 1)
        return d, c, v[0], t, cpu

    kept, skipped = first_designs(names, n_random, take)
    fe, fe_times, fe_cpus = [k[2] for k in kept], [k[3] for k in kept], [k[4] for k in kept]
    designs, curves = [k[0] for k in kept], [k[1] for k in kept]
    fe_time = median(fe_times)
    fe_cpu = None if any(c is None for c in fe_cpus) else median(fe_cpus)
    ref_scale = np.array([v.p_left[0] for v in fe])           # p_L,FE(z_in), z[0] = z_in
    ref_switch = np.stack([switching_pressures(v) for v in fe])
    rows: list[dict[str, Any]] = []
    per_design: list[dict[str, Any]] = []
    for model in ("linear", "frame"):
        vs, t, cpu = _evaluate(designs, curves, model, 3 if quick else 5)
        curve_err = np.array([_curve_error(v, r) for v, r in zip(vs, fe)]) / ref_scale
        sw_all = np.stack([switching_pressures(v) for v in vs])
        sw = np.abs(sw_all - ref_switch) / ref_scale[:, None]
        sw = np.where(np.isnan(sw), np.where(np.isnan(ref_switch), 0.0, np.inf), sw)
        sw_max = sw.max(axis=1)
        # each switching pressure relative to the FE's own, near-zero ones (an opening pressure
        # about 0 kPa) relative to P_L instead: what "within 5 %" is judged on
        rel_max = relative_switch_error(sw_all, ref_switch, ref_scale).max(axis=1)
        same = sum(v.sequence.peristaltic == r.sequence.peristaltic for v, r in zip(vs, fe))
        rows.append({"model": model, "designs": len(designs), "time_per_design_s": t, "cpu_per_design_s": cpu,
                     "max_curve_error": float(curve_err.max()), "max_switch_error": float(sw_max.max()),
                     "median_switch_error": float(np.median(sw_max)),
                     "max_switch_rel_error": float(rel_max.max()),
                     "median_switch_rel_error": float(np.median(rel_max)),
                     "verdicts_equal": f"{same}/{len(designs)}", "notes": ""})
        for d, v, e, s, r, ref in zip(designs, vs, curve_err, sw_max, rel_max, fe):
            per_design.append({"model": model, "design": d.name, "hash": d.content_hash,
                               "curve_error": float(e), "switch_error": float(s),
                               "switch_rel_error": float(r), "peristaltic": v.sequence.peristaltic,
                               "same_verdict": v.sequence.peristaltic == ref.sequence.peristaltic,
                               "domain": design_domain(d).value})
    from ..section.models import DEFAULT_MODEL, RUN_MODEL

    # the FE's own mesh error on the shipped designs (the baseline alone with --quick): a refined
    # verdict costs minutes per design
    n_study = 1 if quick else len(names)
    study = _fe_mesh_study(designs[:n_study], curves[:n_study], fe[:n_study])
    rows.append({**study["row"], "time_per_design_s": fe_time, "cpu_per_design_s": fe_cpu})
    per_design += study["per_design"]
    ok = [r for r in rows if r["model"] != "fe" and r["max_switch_rel_error"] <= SWITCH_TOLERANCE]
    cheapest = min(ok, key=lambda r: r["time_per_design_s"])["model"] if ok else "fe"
    notes = [
        f"errors in units of the FE's left-section closing pressure P_L; set: {', '.join(names)} "
        f"and random valid designs (seed 2026), {len(designs)} in all",
        *[f"left out (the FE or the frame cannot screen it): {s}" for s in skipped],
        "relative error of a switching pressure: |p - p_FE| / max(|p_FE|, P_L) (an opening pressure "
        "near 0 kPa is judged against P_L)",
        f"cheapest model within {100 * SWITCH_TOLERANCE:.0f} % on the switching pressures (relative, "
        "max over the set): "
        f"{cheapest}; `mehpp run` uses {RUN_MODEL.value}"
        + ("" if cheapest == RUN_MODEL.value else " -- they differ: update RUN_MODEL")
        + f"; screens, sweeps and simulations use {DEFAULT_MODEL.value}"
        + ("" if cheapest == DEFAULT_MODEL.value else " (not within 5 %: its error bar is printed)"),
        study["text"],
        f"the FE's mesh error on the switching pressures, max over the studied designs: "
        f"{100 * study['row']['max_switch_rel_error']:.2g} % ("
        + ("within" if study["row"]["max_switch_rel_error"] <= SWITCH_TOLERANCE else "NOT within")
        + f" {100 * SWITCH_TOLERANCE:.0f} % of the refined FE)",
    ]
    if not quick:   # the quick run checks the plumbing on 4 designs: no error bar to ship
        write_error_bars(rows, per_design, len(designs))
    return SuiteResult(name=NAME, columns=COLUMNS, rows=rows, notes=notes,
                       extra={"per_design": per_design},
                       readme=_readme(rows, per_design, names, len(designs), quick, notes))


def _readme(rows, per_design, names, n, quick: bool, notes) -> str:
    """The README's section-mechanics table, written by `mehpp bench --suite section --readme`."""
    lines = [f"`mehpp bench --suite section{' --quick' if quick else ''}`: {n} designs "
             f"({', '.join(names)} and {n - len(names)} random valid ones); errors in units of the "
             "FE's left-section closing pressure P_L.", "",
             "| model | time per design (wall clock; CPU) | max error of p(z) | switching pressures: max error "
             "| median | relative error: max | median | same verdict as FE |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        label = (f"fe (reference; its mesh error on {r['designs']} shipped design"
                 f"{'s' if r['designs'] > 1 else ''})" if r["model"] == "fe" else r["model"])
        cpu = "" if r.get("cpu_per_design_s") is None else f" ({r['cpu_per_design_s']:.3g} s CPU)"
        lines.append(f"| {label} | {r['time_per_design_s']:.3g} s{cpu} | {r['max_curve_error']:.3g} "
                     f"| {r['max_switch_error']:.3g} | {r['median_switch_error']:.3g} "
                     f"| {100 * r['max_switch_rel_error']:.3g} % "
                     f"| {100 * r['median_switch_rel_error']:.3g} % | {r['verdicts_equal']} |")
    from ..section.frame import SHORT_WALL
    from ..section.models import domain_label

    lines += ["", f"By where a beam model of the walls holds (the wall beside the magnet at least "
              f"{SHORT_WALL:g} wall thicknesses wide, `frame.FrameDomain`); a design's error bar is its "
              "domain's:", "", "| model | designs | relative error of the switching pressures: max "
              "| median | same verdict as FE |", "|---|---|---|---|---|"]
    for r in rows:
        if r["model"] == "fe":
            continue
        for dom, e in domain_errors(per_design, r["model"]).items():
            lines.append(f"| {r['model']}, {domain_label(dom).replace('whose ', '')} | {e['designs']} "
                         f"| {100 * e['max']:.3g} % | {100 * e['median']:.3g} % | {e['verdicts_equal']} |")
    models = [r["model"] for r in rows]
    lines += ["", "Shipped designs, error of the switching pressures (units of P_L; relative; fe: "
              "default mesh against the refined one):", "",
              "| design | " + " | ".join(models) + " |", "|---|" + "---|" * len(models)]
    for name in names:
        cells = []
        for m in models:
            hit = [p for p in per_design if p["design"] == name and p["model"] == m]
            cells.append(f"{hit[0]['switch_error']:.3g}; {100 * hit[0]['switch_rel_error']:.3g} %"
                         if hit else "—")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += [""] + [f"- {x}" for x in notes]
    return "\n".join(lines) + "\n"


#: the refinement of the FE's mesh study: elements through the wall, over the default's
MESH_STUDY_REFINEMENT = 1.5


def _fe_mesh_study(designs, curves, fe_verdicts) -> dict[str, Any]:
    """The FE's own error: each given design's whole verdict at the default mesh against a refined one.

    The refined mesh has MESH_STUDY_REFINEMENT times the elements through the wall (and along
    it); the verdict is the same code path (`models.fe_mesh`), folds probed as at the default,
    so the switching pressures' change includes a fold that moves with the mesh.
    """
    from ..section.fe import DEFAULT_MESH, FEMesh
    from ..section.models import fe_cache_info, fe_mesh

    from ..errors import BadInput

    fine = FEMesh(round(DEFAULT_MESH.through_thickness * MESH_STUDY_REFINEMENT), DEFAULT_MESH.aspect)
    before = fe_cache_info()
    fine_v, refused = [], []
    with fe_mesh(fine):
        for d, c in zip(designs, curves):
            try:
                fine_v += _evaluate([d], [c], "fe", 1)[0]
            except BadInput as exc:
                # the refined FE cannot screen it: said, and left out of the study's figures
                refused.append(f"{d.name}: the refined FE cannot screen it ({exc.rule})")
                fine_v.append(None)
    after = fe_cache_info()
    seconds = (after["fe_seconds"] - before["fe_seconds"]) / len(designs)
    cpu = ("" if after["fe_cpu_untimed"] > before["fe_cpu_untimed"] else
           f", {(after['fe_cpu_seconds'] - before['fe_cpu_seconds']) / len(designs):.0f} s of CPU")
    keep = [i for i, v in enumerate(fine_v) if v is not None]
    designs, fe_verdicts = [designs[i] for i in keep], [fe_verdicts[i] for i in keep]
    fine_v = [fine_v[i] for i in keep]
    scale = np.array([v.p_left[0] for v in fine_v])
    ref = np.stack([switching_pressures(v) for v in fine_v])
    rel = relative_switch_error(np.stack([switching_pressures(v) for v in fe_verdicts]), ref, scale).max(axis=1)
    curve = np.array([_curve_error(v, r) for v, r in zip(fe_verdicts, fine_v)]) / scale
    same = sum(v.sequence.peristaltic == r.sequence.peristaltic for v, r in zip(fe_verdicts, fine_v))
    per = [{"model": "fe", "design": d.name, "hash": d.content_hash, "curve_error": float(c),
            "switch_error": float(np.nanmax(np.abs(switching_pressures(v) - switching_pressures(r))) / r.p_left[0]),
            "switch_rel_error": float(e), "peristaltic": v.sequence.peristaltic,
            "right_range_mm": [1e3 * x for x in v.right_range],
            "refined_right_range_mm": [1e3 * x for x in r.right_range]}
           for d, v, r, c, e in zip(designs, fe_verdicts, fine_v, curve, rel)]
    text = (f"FE mesh study ({DEFAULT_MESH.through_thickness} vs {fine.through_thickness} elements "
            f"through the wall, the whole verdict, folds included; {seconds:.0f} s per design refined{cpu}): "
            + "; ".join(f"{p['design']} {100 * p['switch_rel_error']:.2g} % (right section's path "
                        f"{p['right_range_mm'][0]:.3f}-{p['right_range_mm'][1]:.3f} vs "
                        f"{p['refined_right_range_mm'][0]:.3f}-{p['refined_right_range_mm'][1]:.3f} mm)"
                        for p in per)
            + "".join(f"; {r}" for r in refused))
    return {"row": {"model": "fe", "designs": len(designs), "max_curve_error": float(curve.max()),
                    "max_switch_error": max(p["switch_error"] for p in per),
                    "median_switch_error": float(np.median([p["switch_error"] for p in per])),
                    "max_switch_rel_error": float(rel.max()),
                    "median_switch_rel_error": float(np.median(rel)),
                    "verdicts_equal": f"{same}/{len(designs)} vs refined", "notes": text},
            "per_design": per, "text": text}


def write_error_bars(rows: list[dict[str, Any]], per_design: list[dict[str, Any]], n_designs: int) -> Path:
    """Write each model's measured error bar where the screen reads it (section/bench_errors.json;
    a full run only: a --quick run once overwrote the 43 designs' bars with its 4).

    linear / frame: the max and median error of the switching pressures over the bench set and
    each design's own (by content hash, so an edited design does not claim it); fe: the same
    for its own mesh error (default against the refined mesh) over the designs the mesh study ran.
    """
    import json
    from datetime import date

    from ..atomic import atomic_write_text
    from ..section import models

    errors: dict[str, Any] = {}
    for r in rows:
        errors[r["model"]] = {
            "max": r["max_switch_rel_error"], "median": r["median_switch_rel_error"],
            "designs": r["designs"],
            "by_design": {p["hash"]: {"name": p["design"], "switch_rel_error": p["switch_rel_error"],
                                      "switch_error": p["switch_error"]}
                          for p in per_design if p["model"] == r["model"]}}
        if r["model"] != "fe":
            errors[r["model"]]["domains"] = {k: {"max": v["max"], "median": v["median"], "designs": v["designs"]}
                                             for k, v in domain_errors(per_design, r["model"]).items()}
    path = Path(models.__file__).with_name(models._ERRORS_FILE)
    atomic_write_text(path, json.dumps({
        "written_by": "mehpp bench --suite section",
        "date": date.today().isoformat(), "designs": n_designs,
        "unit": "relative error of the switching pressures against the FE, |p - p_FE| / max(|p_FE|, "
                "P_L) with P_L the FE's left-section closing pressure, max over the right section's "
                "closing and opening and the left section's closing pressure (switch_error: "
                "|p - p_FE| / P_L; fe: the default mesh against the refined one, on the mesh study's designs)",
        "errors": errors}, indent=2) + "\n")
    models._error_table.cache_clear()
    return path
