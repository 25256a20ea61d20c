"""Figures of the p*(z) model: pressure profiles (paper Fig. 2) and the cycle's loop (Fig. 3).

Matplotlib is imported inside the functions (Agg backend); the figure is
rendered to memory and written with `atomic_write_bytes`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from . import model
from .atomic import atomic_write_bytes
from .hysteresis import Loop

__all__ = ["plot_profiles", "plot_loop", "write_model_figure"]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_profiles(ax: Any, a_mi: float, a_mo: float, z1: float, z_in: float, z_out: float,
                  references: tuple[float, ...] | None = None) -> Any:
    """p*(z) over (0, z1) for the design and reference a_mi = 0.05, a_crit, 0.2 (a_mo = ratio a_mi).

    The references use the design's ratio a_mo/a_mi (1 if a_mi = 0).

    The contact range [z_in, z_out] is the unshaded band; extrema are marked.
    """
    ratio = a_mo / a_mi if a_mi > 0 else 1.0
    ac = float(model.a_crit(ratio, z1))
    # the paper's 0.05, a_crit, 0.2, spread out if a_crit (other ratio or z1) comes close to them
    refs = (min(0.05, 0.4 * ac), ac, max(0.2, 1.45 * ac)) if references is None else references
    z = np.linspace(z1 * 1e-3, z1 * (1 - 1e-3), 1500)
    colors = ("C1", "C2", "C4", "C5", "C6")
    curves = [(a, ratio * a, f"a_mi = {a:.4g}" + (" (a_crit)" if a == ac else ""), colors[k % 5], "--")
              for k, a in enumerate(refs)]
    curves.append((a_mi, a_mo, f"design a_mi = {a_mi:.4g}, a_mo = {a_mo:.4g}", "C0", "-"))
    all_p = []
    for ami, amo, label, color, ls in curves:
        p = np.asarray(model.p_star(z, ami, amo, z1))
        all_p.append(p[(z >= z_in) & (z <= z_out)])
        ax.plot(z, p, ls, color=color, lw=2.0 if ls == "-" else 1.0, label=label)
    ext = model.extrema(a_mi, a_mo, z1).as_list()
    for e in ext:
        ax.plot(e["z"], e["p"], "o", color="C3", ms=5)
    # frame the extrema (the interesting part), not the steep magnet-dominated ends
    lo = min(float(np.min(p)) for p in all_p)
    ext_p = [e["p"] for e in ext] + [float(np.asarray(model.p_star(0.5 * (z_in + z_out), a_mi, a_mo, z1)))]
    hi = max(ext_p) + max(1.0, 2.0 * (max(ext_p) - min(ext_p)))
    lo = max(lo, min(ext_p) - 2.0 * (hi - max(ext_p)))
    ax.set_ylim(lo, hi)
    ax.set_xlim(0, z1)
    ax.axvspan(0, z_in, color="0.85", zorder=0)
    ax.axvspan(z_out, z1, color="0.85", zorder=0)
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("z / z0")
    ax.set_ylabel("p* = p / (k_e z0)")
    ax.set_title(f"p*(z), z1 = {z1:g}; shaded: beyond the contacts\nreferences at a_mo/a_mi = {ratio:.3g},"
                 f" a_crit = {ac:.6f}", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    return ax


def plot_loop(ax: Any, loop: Loop) -> Any:
    """The cycle's path in the p*-z plane with the paper's points 1-5 numbered."""
    z = np.linspace(loop.z_in, loop.z_out, 800)
    ax.plot(z, loop.curve.p(z), color="0.7", lw=1, label="p*(z) equilibrium")
    ax.plot(loop.dense_z, loop.dense_p, color="C0", lw=2, label="cycle path")
    # points closer than 2 % of the plot size share one label ("1,5")
    groups: list[list[Any]] = []
    dz, dp = 0.02 * (loop.z_out - loop.z_in), 0.02 * (loop.p_max - loop.p_min)
    for pt in loop.path:
        if not pt.point:
            continue
        for g in groups:
            if abs(g[0].z - pt.z) <= dz and abs(g[0].p - pt.p) <= dp:
                g.append(pt)
                break
        else:
            groups.append([pt])
    mid = 0.5 * (loop.z_in + loop.z_out)
    for g in groups:
        pt = g[0]
        ax.plot(pt.z, pt.p, "o", color="C3", ms=5, zorder=5)
        ax.annotate(",".join(sorted(q.point for q in g)), (pt.z, pt.p), textcoords="offset points",
                    xytext=(8 if pt.z < mid else -8, 6), ha="left" if pt.z < mid else "right",
                    fontsize=11, color="C3", weight="bold")
    ax.axvline(loop.z_in, color="k", lw=0.8, ls=":")
    ax.axvline(loop.z_out, color="k", lw=0.8, ls=":")
    ax.axhline(0, color="k", lw=0.5)
    pad = 0.05 * (loop.p_max - loop.p_min)
    ax.set_ylim(loop.p_min - pad, loop.p_max + pad)
    ax.set_xlim(loop.z_in - 0.05 * (loop.z_out - loop.z_in), loop.z_out + 0.05 * (loop.z_out - loop.z_in))
    ax.set_xlabel("z / z0")
    ax.set_ylabel("p*")
    pc = "-" if loop.p_close is None else f"{loop.p_close:.4g}"
    po = "-" if loop.p_open is None else f"{loop.p_open:.4g}"
    ax.set_title(f"{loop.classification}: p_close = {pc}, p_open = {po},\nloop area = {loop.loop_area:.4g}",
                 fontsize=9)
    ax.legend(fontsize=7, loc="center")
    return ax


def write_model_figure(path: str | Path, loop: Loop, a_mi: float, a_mo: float, z1: float,
                       dpi: int = 120) -> Path:
    """Both panels side by side, written as a PNG atomically. Returns the path."""
    from .report.html import figure_png

    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.6))
    try:
        plot_profiles(ax1, a_mi, a_mo, z1, loop.z_in, loop.z_out)
        plot_loop(ax2, loop)
        fig.tight_layout()
    except BaseException:
        plt.close(fig)
        raise
    return atomic_write_bytes(path, figure_png(fig, dpi=dpi))
