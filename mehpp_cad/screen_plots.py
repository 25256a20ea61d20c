"""Figure of a screen: force fits with residuals, and the loop in kPa.

Matplotlib (Agg) is imported inside the function; the PNG is written atomically.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .atomic import atomic_write_bytes
from .model_plots import _pyplot
from .plot_warnings import quiet_glyphs
from .screen import ScreenResult

__all__ = ["draw_screen", "write_screen_plot"]


def draw_screen(result: ScreenResult):
    """A matplotlib figure with three panels (the caller closes it)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    ax_f, ax_r, ax_l = axes
    for f, name, color in ((result.mi, "inner pair: p_mi vs 2z", "C0"),
                           (result.mo, "inner-outer: p_mo vs z1 - z", "C3")):
        d_mm = f.distance * 1e3
        ax_f.plot(d_mm, f.pressure, "o", ms=3, color=color, label=f"{name} (computed)")
        dd = np.linspace(f.distance.min(), f.distance.max(), 200)
        ax_f.plot(dd * 1e3, f.cube.pressure(dd), "-", color=color, lw=1.2,
                  label=f"fit k/d^3 (max err {100 * f.cube.max_rel_error:.0f} %)")
        ax_f.plot(dd * 1e3, f.free.pressure(dd), "--", color=color, lw=1,
                  label=f"free fit k/d^{f.free.n:.2f}")
        ax_r.plot(f.z * 1e3, 100 * (f.cube.pressure(f.distance) / f.pressure - 1), "-o", ms=2,
                  color=color, label=f"{name.split(':')[0]}, 1/d^3 fit")
    ax_f.set_xscale("log")
    ax_f.set_yscale("log")
    ax_f.set_xlabel("centre distance d (mm)")
    ax_f.set_ylabel("magnetic pressure (Pa)")
    ax_f.set_title(f"forces: {result.mi.method}", fontsize=9)
    ax_f.legend(fontsize=7)
    ax_r.axhline(0, color="k", lw=0.6)
    ax_r.set_xlabel("membrane magnet height z (mm)")
    ax_r.set_ylabel("fit / computed - 1 (%)")
    ax_r.set_title("residuals of the paper's 1/d^3 law", fontsize=9)
    ax_r.legend(fontsize=7)

    _draw_loops(ax_l, result)
    with quiet_glyphs():  # the design's name may be in any script
        fig.tight_layout()
    return fig


def _draw_loops(ax, result: ScreenResult) -> None:
    """The loops panel: the verdict's section curves and controller levels (the headline), and
    the paper's fitted 1/d^3 model beside them, thin and grey, for comparison."""
    g, sec = result.design.geometry, result.section
    model = sec.model.value
    fit_s, sec_s = result.pressure_scale / 1e3, sec.pressure_scale / 1e3
    z0_fit, z0_sec = g.z0 * 1e3, sec.pressure_scale / sec.k_secant * 1e3
    fit = result.right_loop
    ax.plot(fit.dense_z * z0_fit, fit.dense_p * fit_s, color="0.6", lw=0.9, ls="--",
            label="paper's 1/d^3 model, right section (fit)")
    ranges = [float(np.min(fit.dense_p)) * 1e3 * fit_s, float(np.max(fit.dense_p)) * 1e3 * fit_s]
    for side, loop, color in (("right", sec.right_loop, "C0"), ("left", sec.left_loop, "C2")):
        z, p = sec.path(side)
        ax.plot(z * 1e3, p / 1e3, color="0.8", lw=1)
        ax.plot(loop.dense_z * z0_sec, loop.dense_p * sec_s, color=color, lw=2 if side == "right" else 1.5,
                label=f"{side} section cycle ({model})")
        ranges += [float(np.min(p)), float(np.max(p))]
        for pt in loop.path:
            if pt.point and side == "right":
                ax.annotate(pt.point, (pt.z * z0_sec, pt.p * sec_s), color="C3", fontsize=10,
                            weight="bold", textcoords="offset points", xytext=(5, 5))
    for z_mm in (g.z_in * 1e3, g.z_out * 1e3):
        ax.axvline(z_mm, color="k", ls=":", lw=0.8)
    ax.axhline(0, color="k", lw=0.5)
    seq = sec.sequence
    if seq.p_high is not None and seq.p_low is not None:
        for k, level in enumerate((seq.p_high, seq.p_low)):
            ax.axhline(level / 1e3, color="C4", lw=0.9, ls="-.",
                       label=f"controller levels ({model})" if k == 0 else None)
            ranges.append(level)
    lo, hi = min(ranges) / 1e3, max(ranges) / 1e3
    pad = 0.05 * (hi - lo)
    ax.set_ylim(lo - pad, hi + pad)
    ax.set_xlabel("z (mm)")
    ax.set_ylabel("chamber pressure (kPa)")
    verdict = "PASS" if result.passes else "FAIL"
    ax.set_title(f"{result.design.name}: the verdict, from the {model} section model\n(grey dashed: the "
                 f"paper's fit; a_mi = {result.a_mi:.3g}, a_crit = {result.a_crit:.3g}: {verdict})", fontsize=9)
    ax.legend(fontsize=7)


def write_screen_plot(result: ScreenResult, path: str | Path, dpi: int = 110) -> Path:
    """Write the screen figure as PNG atomically; returns the path."""
    plt = _pyplot()
    fig = draw_screen(result)
    try:
        buf = io.BytesIO()
        with quiet_glyphs():
            fig.savefig(buf, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    return atomic_write_bytes(path, buf.getvalue())
