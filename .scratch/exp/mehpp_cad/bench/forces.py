"""Benchmark suite "forces": run time against error of every force method.

Two coaxial identical N52 pairs, a 5 x 5 x 2 mm cuboid and a 5 mm x 2 mm
cylinder, at gaps 0 (contact) and 0.1 ... 20 mm (log-spaced). Error = max
relative error of the attraction against the closed form (exact reference);
time = median over repeats of one vectorised call for the whole curve, per
point. The closed forms are also timed on a batch of many points, their
throughput (points/s) being the figure of merit there.
"""

from __future__ import annotations

import numpy as np

from . import SuiteResult, median_time

NAME = "forces"
README_BLOCK = True  # `--readme` writes the timed table between <!-- bench:forces:start/end -->

COLUMNS = ["shape", "method", "setting", "points", "time_per_point_s", "points_per_s",
           "max_rel_error", "error_at_contact", "rel_error_estimate"]

J_N52 = 1.455  # T, GRADE_REMANENCE_T["N52"]
PAIRS = {"cuboid": (5e-3, 5e-3, 2e-3), "cylinder": (5e-3, 2e-3)}


def _gaps(quick: bool) -> np.ndarray:
    return np.r_[0.0, np.logspace(np.log10(0.1e-3), np.log10(20e-3), 8 if quick else 16)]


def _settings(quick: bool) -> list[tuple[str, str, str]]:
    """(method label, engine method string, setting label)."""
    out = [("analytic", "analytic", "closed form"), ("auto", "auto", "rtol 1e-3"),
           ("auto fallback", "refine:1e-3", "rtol 1e-3")]
    for n in ((2, 4, 8, 16, 32) if quick else (2, 4, 8, 16, 32, 64)):
        out.append(("surface", f"surface:{n}", f"N={n}"))
    for n in ((8, 16, 32) if quick else (8, 16, 32, 64)):
        out.append(("surface graded", f"graded:{n}", f"N={n}"))
    for n in ((8, 64, 512, 4096) if quick else (8, 64, 512, 4096, 32768)):
        out.append(("mesh", f"mesh:{n}", f"{n} cells"))
    return out


def _curve(shape: str, method: str, dist: np.ndarray):
    """(attraction (P,), method used, estimate) by the engine, bypassing its cache."""
    from ..magnets import engine

    dims = PAIRS[shape]
    if method.startswith("refine:"):
        # what auto does where no closed form exists (surface N -> 2N until the
        # estimate meets rtol), timed here on the coaxial pair to compare
        from ..magnets.mesh_ft import make_target

        offs = np.c_[np.zeros_like(dist), np.zeros_like(dist), dist]
        f, used, est = engine.refine_surface(make_target(shape, dims, J_N52), shape, dims, J_N52,
                                             offs, float(method.split(":")[1]))
        return -f[:, 2], used, est
    if method.startswith("graded:"):
        from ..magnets.mesh_ft import make_target
        from ..magnets.surface_charge import surface_force_estimate

        offs = np.c_[np.zeros_like(dist), np.zeros_like(dist), dist]
        f, est = surface_force_estimate(make_target(shape, dims, J_N52), shape, dims, J_N52, offs,
                                        int(method.split(":")[1]), grading="graded")
        return -f[:, 2], method, est
    engine.clear_cache()
    c = engine.pair_force(shape, dims, dims, J_N52, J_N52, dist, method=method, rtol=1e-3)
    return np.asarray(c.force), c.method, c.rel_error_estimate


def run(quick: bool) -> SuiteResult:
    repeats = 3 if quick else 7
    gaps = _gaps(quick)
    rows = []
    notes = []
    auto_ok = {}
    for shape, dims in PAIRS.items():
        dist = dims[-1] + gaps
        ref, _, _ = _curve(shape, "analytic", dist)
        # the closed form itself is checked against an independent converged
        # quadrature (surface:64 agrees with it to ~1e-11 over these gaps)
        check, _, _ = _curve(shape, "surface:64", dist)
        for label, method, setting in _settings(quick):
            force, used, est = _curve(shape, method, dist)
            rel = np.abs(force / (check if used == "analytic" else ref) - 1)
            reps = 1 if method.startswith("mesh:") and int(method[5:]) >= 4096 else repeats
            t = median_time(lambda: _curve(shape, method, dist), repeats=reps)
            rows.append({"shape": shape, "method": label,
                         "setting": f"{setting} -> {used}" if label.startswith("auto") else setting,
                         "points": len(dist), "time_per_point_s": t / len(dist),
                         "points_per_s": len(dist) / t, "max_rel_error": float(rel.max()),
                         "error_at_contact": float(rel[0]), "rel_error_estimate": float(est)})
            if label.startswith("auto"):
                auto_ok[(shape, label)] = (used, float(rel[1:].max()), float(rel[0]))
        # closed-form throughput on a large batch (the per-call overhead amortised)
        batch = dims[-1] + np.linspace(0.0, 20e-3, 20_000 if quick else 100_000)
        t = median_time(lambda: _curve(shape, "analytic", batch), repeats=repeats)
        big, _, _ = _curve(shape, "analytic", batch)
        rows.append({"shape": shape, "method": "analytic", "setting": "batch",
                     "points": len(batch), "time_per_point_s": t / len(batch),
                     "points_per_s": len(batch) / t, "max_rel_error": "-",
                     "error_at_contact": "-", "rel_error_estimate": "-"})
        notes.append(f"{shape}: closed form {len(batch) / t:,.0f} points/s on a batch of "
                     f"{len(batch):,} distances (target > 100,000): "
                     f"{'met' if len(batch) / t > 1e5 else 'NOT met'}; "
                     f"finite everywhere: {bool(np.all(np.isfinite(big)))}")
    for (shape, label), (used, err_gap, err_contact) in auto_ok.items():
        ok = err_gap <= 1e-3 and err_contact <= 1e-3
        notes.append(f"{shape}: {label} used {used}; max error {err_gap:.1e} over gaps 0.1-20 mm, "
                     f"{err_contact:.1e} at contact: {'meets' if ok else 'does NOT meet'} 1e-3")
    notes += [
        "auto picks the closed form whenever the geometry has one (cuboid pairs at any parallel "
        "offset, coaxial cylinders): it is exact and orders of magnitude faster than any "
        "quadrature; only without one (off-axis cylinder pairs, cuboid-cylinder pairs in an array "
        "scene) does it fall back "
        "to surface:N, N = 4, 8, ..., 128, until the N vs N/2 estimate is below rtol; the "
        "'auto fallback' rows time that path on the same pairs as if no closed form existed "
        "(the N vs N/2 estimate is conservative, so it stops one doubling later than needed).",
        "surface = surface-charge integral, N x N Gauss-Legendre nodes per charged face (polar "
        "N x 2N on discs; faces split into panels where a source edge crosses them, which no "
        "edge does for these coaxial pairs); 'surface graded' = the same node count crowded "
        "towards the face edges (measured: no better than plain Gauss, hence not the default).",
        "mesh = magpylib getFT (finite-difference gradient on ~N cells); its error is largest at "
        "contact and falls slowly with the cells (" + _mesh_trend(rows) + "); its N vs N/8 "
        "estimate can under-estimate the error.",
        "error = max relative error over gaps 0 and 0.1-20 mm against the closed form (for the "
        "closed form itself and auto when it picks it: against surface:64, an independent "
        "converged quadrature); rel_error_estimate = the method's own estimate; time = "
        f"median of {repeats} runs of one vectorised call per curve, divided by the points.",
    ]
    return SuiteResult(name=NAME, columns=COLUMNS, rows=rows, notes=notes, plot=lambda out: _plot(rows, out),
                       readme=_readme(rows, quick, repeats, len(gaps)))


def _readme(rows: list[dict], quick: bool, repeats: int, n_gaps: int) -> str:
    """The README's forces timing table, written by `--readme`.

    Wall clock only: it changes with the machine and its load, so no test holds it;
    the methods' errors are the README's forces-table (report/readme_tables.py), which one does.
    """
    def levels(shape, method):
        return [r for r in rows if r["shape"] == shape and r["method"] == method
                and r["setting"] != "batch"]

    lines = [f"`mehpp bench --suite forces{' --quick' if quick else ''}`: the pairs of the table above, "
             f"{n_gaps} gaps; time = median of {repeats} runs of one vectorised call, per point.",
             "", "| shape | method | setting | time per point |", "|---|---|---|---|"]
    for shape in PAIRS:
        closed = levels(shape, "analytic")
        batch = [r for r in rows if r["shape"] == shape and r["setting"] == "batch"]
        through = f" ({batch[0]['points_per_s']:.2g} points/s in batches of {batch[0]['points']:,})" if batch else ""
        lines.append(f"| {shape} | analytic / auto | closed form | {closed[0]['time_per_point_s']:.2g} s{through} |")
        for method, name in (("surface", "surface"), ("auto fallback", "auto without closed form"),
                             ("mesh", "mesh (getFT)")):
            rs = levels(shape, method)
            if not rs:
                continue
            setting = ("N = " + " / ".join(r["setting"][2:] for r in rs)) if method == "surface" else \
                " / ".join(r["setting"].split(" -> ")[-1] for r in rs)
            times = " / ".join(f"{r['time_per_point_s']:.2g}" for r in rs)
            lines.append(f"| {shape} | {name} | {setting} | {times} s |")
    return "\n".join(lines) + "\n"


def _mesh_trend(rows: list[dict]) -> str:
    mesh = [r for r in rows if r["method"] == "mesh" and r["shape"] == "cuboid"]
    if len(mesh) < 2:
        return "one level only"
    return (f"cuboid: {mesh[0]['max_rel_error']:.2g} at {mesh[0]['setting']}, "
            f"{mesh[-1]['max_rel_error']:.2g} at {mesh[-1]['setting']}")


def _plot(rows: list[dict], out: str) -> list[str]:
    import io
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..atomic import atomic_write_bytes

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), sharey=True)
    markers = {"analytic": "*", "auto": "P", "auto fallback": "X", "surface": "o",
               "surface graded": "s", "mesh": "^"}
    for ax, shape in zip(axes, PAIRS):
        for method, marker in markers.items():
            pts = [(r["max_rel_error"], r["time_per_point_s"], r["setting"]) for r in rows
                   if r["shape"] == shape and r["method"] == method
                   and isinstance(r["max_rel_error"], float)]
            if not pts:
                continue
            err = [max(p[0], 1e-16) for p in pts]
            ax.loglog(err, [p[1] for p in pts], marker=marker, linestyle="-" if len(pts) > 1 else "",
                      label=method, markersize=9)
            for e, (_, t, s) in zip(err, pts):
                ax.annotate(s.split(" -> ")[0], (e, t), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")
        ax.axvline(1e-3, color="grey", lw=0.8, ls=":")
        ax.set_title(f"{shape} pair, N52, gaps 0-20 mm")
        ax.set_xlabel("max relative error (vs closed form)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("time per point (s)")
    axes[0].legend()
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    path = atomic_write_bytes(Path(out) / "forces.png", buf.getvalue())
    return [str(path)]
