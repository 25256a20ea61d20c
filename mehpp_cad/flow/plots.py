"""Figures of flow runs: one cycle (the paper's Fig. 6 quantities) and the two curves.

`cycle_figure`: three panels over the last (periodic) cycle: the wall height
along x against time as a space-time picture (each cell's tracked height z,
mm, the lumen closed where it is dark), the inlet and outlet flows (mL/s, +
towards the outlet) with the drive pressure, and the accumulated volume
through each line since the cycle's start (uL). `curves_figure`: mean flow
against frequency (the optimum, where the magnet section stops reopening) and
against back-pressure (the stall pressure). Matplotlib is imported inside the
functions (Agg backend), as in `model_plots`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..atomic import atomic_write_bytes
from ..plot_warnings import quiet_glyphs
from .integrate import Run

__all__ = ["write_flow_figure", "cycle_figure", "curves_figure", "write_curves_figure"]


def write_flow_figure(path: str | Path, run: Run, title: str = "", dpi: int = 120) -> Path:
    """Write the three panels of run's last cycle to path (PNG, atomically). Returns the path."""
    from ..report.html import figure_png

    return atomic_write_bytes(path, figure_png(cycle_figure(run, title), dpi=dpi))


def cycle_figure(run: Run, title: str = ""):
    """The three panels of run's last cycle (a matplotlib Figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = run.model
    n = m.n_cells
    t = run.t
    z = m.heights(run.y[:n]) * 1e3
    edges = np.concatenate([[0.0], np.cumsum(m.dx)]) * 1e3
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    try:
        ax = axes[0]
        # one row per cell over its length; time on the x axis like the other panels
        # cell c spans x edges[c]..edges[c+1]; sample j spans t[j]..t[j+1] (the last one dropped)
        img = ax.pcolormesh(t, edges, z[:, :-1], shading="flat", cmap="viridis")
        fig.colorbar(img, ax=ax, label="wall height z (mm)")
        ax.set_ylabel("x along the tube (mm)")
        ax.set_title(title or "wall height over a cycle")
        ax = axes[1]
        ax.plot(t, run.y[n] * 1e6, label="inlet q")
        ax.plot(t, run.y[n + 1] * 1e6, label="outlet q")
        ax.set_ylabel("flow (mL/s)")
        ax.axhline(0.0, color="0.6", lw=0.5)
        ax2 = ax.twinx()
        ax2.plot(t, m.drive.pressure(t) / 1e3, color="0.4", lw=0.8, ls="--")
        ax2.set_ylabel("drive (kPa)")
        ax.legend(loc="upper right")
        ax = axes[2]
        ax.plot(t, (run.y[n + 2] - run.y[n + 2, 0]) * 1e9, label="through the inlet")
        ax.plot(t, (run.y[n + 3] - run.y[n + 3, 0]) * 1e9, label="through the outlet")
        ax.set_ylabel("accumulated volume (uL)")
        ax.set_xlabel("time in the cycle (s)")
        ax.legend(loc="upper left")
    except BaseException:
        plt.close(fig)
        raise
    return _laid_out(fig)


def _laid_out(fig):
    """fig after tight_layout (closed if that fails); the title's design name may be in any script."""
    try:
        with quiet_glyphs():
            fig.tight_layout()
    except BaseException:
        import matplotlib.pyplot as plt

        plt.close(fig)
        raise
    return fig


def curves_figure(sweep=None, curve=None, title: str = ""):
    """Mean flow against frequency (`curves.SweepSummary` of a frequency sweep) and against
    back-pressure (of a pump curve), side by side where both are given (a matplotlib Figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [x for x in (("sweep", sweep), ("curve", curve)) if x[1] is not None]
    if not panels:
        raise ValueError("curves_figure needs a sweep or a curve")
    fig, axes = plt.subplots(1, len(panels), figsize=(5.0 * len(panels), 3.8), squeeze=False)
    try:
        for ax, (kind, summary) in zip(axes[0], panels):
            pts = summary.points
            flow = [p.mean_flow * 6e7 for p in pts]          # m^3/s -> mL/min
            if kind == "sweep":
                ax.plot([p.frequency for p in pts], flow, "o-")
                ax.set_xlabel("drive frequency (Hz)")
                if summary.optimum_frequency is not None:
                    ax.axvline(summary.optimum_frequency, color="0.5", ls="--", lw=0.8,
                               label=f"optimum {summary.optimum_frequency:.3g} Hz")
                if summary.no_reopening_frequency is not None:
                    ax.axvline(summary.no_reopening_frequency, color="C3", ls=":", lw=1.0,
                               label=f"no reopening from {summary.no_reopening_frequency:.3g} Hz")
                ax.set_title("mean flow against frequency", fontsize=10)
            else:
                ax.plot([p.back_pressure / 1e3 for p in pts], flow, "o-")
                ax.set_xlabel("outlet back-pressure (kPa)")
                if summary.stall_pressure is not None:
                    ax.axvline(summary.stall_pressure / 1e3, color="C3", ls=":", lw=1.0,
                               label=f"stall {summary.stall_pressure / 1e3:.3g} kPa")
                ax.set_title(f"pump curve at {pts[0].frequency:g} Hz", fontsize=10)
            ax.axhline(0.0, color="0.6", lw=0.5)
            ax.set_ylabel("mean flow (mL/min)")
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8)
        if title:
            fig.suptitle(title, fontsize=10)
    except BaseException:
        plt.close(fig)
        raise
    return _laid_out(fig)


def write_curves_figure(path: str | Path, sweep=None, curve=None, title: str = "", dpi: int = 120) -> Path:
    """`curves_figure` written to path (PNG, atomically). Returns the path."""
    from ..report.html import figure_png

    return atomic_write_bytes(path, figure_png(curves_figure(sweep, curve, title), dpi=dpi))
