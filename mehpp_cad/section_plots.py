"""Figure of the section mechanics: p(z) of both sections (model vs linear) and the deformed wall.

Matplotlib (Agg) is imported inside the functions; the PNG is written atomically.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .atomic import atomic_write_bytes
from .model_plots import _pyplot

__all__ = ["draw_section", "write_section_plot"]


def draw_section(design, verdict, linear, curves):
    """Two panels: p(z) in kPa of both sections, and the quarter cross-section at z_in, z0, z_out."""
    from .section.geometry import section_geometry
    from .section.models import deformed_outlines
    from .verdict import net_force_at

    plt = _pyplot()
    fig, (ax_p, ax_s) = plt.subplots(1, 2, figsize=(13, 4.8))
    z_mm = verdict.z * 1e3
    name = verdict.model.value

    def reached(rng):
        return (verdict.z >= rng[0]) & (verdict.z <= rng[1])

    r, lf = reached(verdict.right_range), reached(verdict.left_range)
    ax_p.plot(z_mm[r], verdict.p_right[r] / 1e3, "-", color="C3", label=f"right (magnets), {name}")
    ax_p.plot(z_mm, linear.p_right / 1e3, "--", color="C3", lw=1, label="right, linear plate")
    ax_p.plot(z_mm[lf], verdict.p_left[lf] / 1e3, "-", color="C0", label=f"left (no magnets), {name}")
    ax_p.plot(z_mm, linear.p_left / 1e3, "--", color="C0", lw=1, label="left, linear plate")
    for v, style in ((verdict, "o"), (linear, "x")):
        for loop, color in ((v.right, "C3"), (v.left, "C0")):
            for p in (loop.p_close, loop.p_open):
                if p is not None:
                    ax_p.axhline(v.kpa(p), color=color, lw=0.5, ls=":" if style == "x" else "-.")
    ax_p.axhline(0, color="k", lw=0.5)
    ax_p.set_xlabel("inner magnet height z (mm)  [left: wall at mid-span]")
    ax_p.set_ylabel("equilibrium chamber pressure p (kPa)")
    ax_p.set_title(f"{design.name}: wall law, {name} ({verdict.support.value}) vs linear", fontsize=9)
    ax_p.legend(fontsize=7)

    geom = section_geometry(design, with_magnet=True)
    # the reached grid heights' ends: a path that folds ends at its located fold point, which a
    # trace from rest does not land on (`frame_deformed_midline` refuses it)
    lo, hi = verdict.right_range
    grid = verdict.z[(verdict.z >= lo) & (verdict.z <= hi)]
    heights = [float(grid[0]), geom.z0, float(grid[-1])]
    f_at = [float(x) for x in net_force_at(design, curves, np.array(heights))]
    outlines = deformed_outlines(verdict.model, geom, heights, f_at)
    for h, lines, color in zip(heights, outlines, ("C3", "k", "C2")):
        for k, line in enumerate(lines):
            y, zz = line[:, 0] * 1e3, line[:, 1] * 1e3
            for sy in (1, -1):
                ax_s.plot(sy * y, zz, "-", color=color, lw=1,
                          label=f"z = {h * 1e3:.2f} mm" if (k == 0 and sy == 1) else None)
    ax_s.axhline(0, color="0.6", lw=0.5, ls="--")
    ax_s.axhline(geom.stop_height * 1e3, color="0.3", lw=1.5)
    ax_s.set_aspect("equal")
    ax_s.set_xlabel("y across the channel (mm)")
    ax_s.set_ylabel("z (mm)")
    ax_s.set_title(f"right section, upper half ({name}); black line: the stop", fontsize=9)
    ax_s.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return fig


def write_section_plot(design, verdict, linear, curves, path: str | Path) -> Path:
    """Draw and write the PNG atomically; returns the path."""
    from .report.html import figure_png

    return atomic_write_bytes(Path(path), figure_png(draw_section(design, verdict, linear, curves), dpi=110))
