"""Figures of a dynamic flow run (the paper's Fig. 6 quantities), written as one PNG.

Three panels over the last (periodic) cycle: the wall height along x against
time as a space-time picture (each cell's tracked height z, mm, the lumen
closed where it is dark), the inlet and outlet flows (mL/s, + towards the
outlet) with the drive pressure, and the accumulated volume through each line
since the cycle's start (uL). Matplotlib is imported inside the function
(Agg backend), as in `model_plots`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..atomic import atomic_write_bytes
from .integrate import Run

__all__ = ["write_flow_figure"]


def write_flow_figure(path: str | Path, run: Run, title: str = "", dpi: int = 120) -> Path:
    """Write the three panels of run's last cycle to path (PNG, atomically). Returns the path."""
    from ..report.html import figure_png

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
        fig.tight_layout()
    except BaseException:
        plt.close(fig)
        raise
    return atomic_write_bytes(path, figure_png(fig, dpi=dpi))
