"""Pictures of a yield run (the switching pressures' spread, the Sobol indices) and of an
optimisation (its convergence, its Pareto front)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..atomic import atomic_write_bytes
from ..model_plots import _pyplot
from ..report.html import figure_png

__all__ = ["write_yield_plot", "convergence_figure", "pareto_figure"]


def write_yield_plot(result, indices, path: str | Path) -> Path:
    """Histograms of each section's switching pressures over the samples that pump, the
    controller window, and (if given) the Sobol indices as bars; the PNG written atomically."""
    plt = _pyplot()
    panels = 2 if indices is not None else 1
    fig, axs = plt.subplots(1, panels, figsize=(6.5 * panels, 4.2), squeeze=False)
    ax = axs[0, 0]
    o = result.outcome
    for key, label, colour in (("right_close", "right closes", "C3"), ("right_open", "right opens", "C0"),
                               ("left_close", "left closes", "C2")):
        v = getattr(o, key)[o.works] / 1e3
        if len(v):
            ax.hist(v, bins=30, alpha=0.6, color=colour, label=label)
    if result.window is not None:
        for x, name in zip(result.window, ("p_high", "p_low")):
            ax.axvline(x / 1e3, color="k", ls="--", lw=1)
            ax.annotate(f"{name} {x / 1e3:.3g}", (x / 1e3, ax.get_ylim()[1] * 0.9), rotation=90,
                        ha="right", fontsize=8)
    ax.set_xlabel("chamber pressure (kPa)")
    ax.set_ylabel("samples")
    lo, hi = result.interval
    ax.set_title(f"{result.design}: yield {100 * result.yield_fraction:.1f} % "
                 f"({100 * lo:.1f}-{100 * hi:.1f} %), {result.samples} samples", fontsize=10)
    ax.legend(fontsize=8)
    if indices is not None:
        ax = axs[0, 1]
        y = np.arange(len(indices.names))
        ax.barh(y - 0.2, indices.first, 0.4, xerr=indices.first_conf, label="first order S1")
        ax.barh(y + 0.2, indices.total, 0.4, xerr=indices.total_conf, label="total ST")
        ax.set_yticks(y, indices.names, fontsize=8)
        ax.set_xlabel("Sobol index of the switching separation")
        ax.legend(fontsize=8)
        ax.set_title(f"sensitivities ({indices.runs} runs)", fontsize=10)
    fig.tight_layout()
    return atomic_write_bytes(Path(path), figure_png(fig, dpi=110))


def convergence_figure(result):
    """Best objective value per generation (one objective), or each objective's best on the
    current front per generation (several), with the base design's value as a dashed line."""
    plt = _pyplot()
    spec = result.spec
    n = len(spec.objectives)
    fig, axs = plt.subplots(1, n, figsize=(5.2 * n, 3.8), squeeze=False)
    g = [h["generation"] for h in result.history]
    for j, (o, ax) in enumerate(zip(spec.objectives, axs[0])):
        if spec.pareto:
            y = [np.nan if h["best"][j] is None else h["best"][j] for h in result.history]
            label = "best on the front"
        else:
            y = [np.nan if h["best_objective"] is None else h["best_objective"] for h in result.history]
            label = "best so far"
        ax.plot(g, y, "o-", ms=3, label=label)
        base = None if result.base.values is None else result.base.values[j]
        if base is not None:
            ax.axhline(base, color="k", ls="--", lw=1, label="base design")
        ax.set_xlabel("generation")
        ax.set_ylabel(f"{o.value} ({o.unit})")
        ax.legend()
    fig.tight_layout()
    return fig


def pareto_figure(result):
    """The first two objectives of every feasible evaluation (grey), the Pareto front (red), the
    best designs written (numbered) and the base design (black star)."""
    plt = _pyplot()
    spec = result.spec
    (ox, oy) = spec.objectives[:2]
    fig, ax = plt.subplots(figsize=(6.2, 4.6))
    allv = np.array([e.values[:2] for e in result.feasible])
    front = np.array([e.values[:2] for e in result.pareto])
    if len(allv):
        ax.plot(allv[:, 0], allv[:, 1], ".", color="0.7", ms=4, label=f"feasible evaluations ({len(allv)})")
    if len(front):
        order = np.argsort(front[:, 0])
        ax.plot(front[order, 0], front[order, 1], "o-", color="C3", ms=4, lw=1,
                label=f"Pareto front ({len(front)})")
    for k, e in enumerate(result.best, start=1):
        ax.annotate(str(k), e.values[:2], textcoords="offset points", xytext=(4, 4), fontsize=8)
    if result.base.values is not None:
        ax.plot(*result.base.values[:2], "k*", ms=10, label="base design")
    ax.set_xlabel(f"{ox.value} ({ox.unit})")
    ax.set_ylabel(f"{oy.value} ({oy.unit})")
    if len(spec.objectives) > 2:
        ax.set_title(f"first two of {len(spec.objectives)} objectives", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
