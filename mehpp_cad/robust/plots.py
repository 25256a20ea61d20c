"""Pictures of a yield run: the switching pressures' spread and the Sobol indices."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..atomic import atomic_write_bytes
from ..model_plots import _pyplot
from ..report.html import figure_png

__all__ = ["write_yield_plot"]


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
