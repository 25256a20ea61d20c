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

    g, s = result.design.geometry, result.pressure_scale / 1e3
    right, left = result.right_loop, result.left_loop
    zz = np.linspace(right.z_in, right.z_out, 600)
    ax_l.plot(zz * g.z0 * 1e3, right.curve.p(zz) * s, color="0.75", lw=1, label="equilibrium (fit)")
    ax_l.plot(right.dense_z * g.z0 * 1e3, right.dense_p * s, color="C0", lw=2,
              label="right section cycle (fit)")
    ax_l.plot(left.dense_z * g.z0 * 1e3, left.dense_p * s, color="C2", lw=1.5,
              label="left section (no magnets)")
    if result.hifi is not None:
        h = result.hifi.loop
        ax_l.plot(h.dense_z * g.z0 * 1e3, h.dense_p * s, color="C1", lw=1.2, ls="--",
                  label="right section, hi-fi curve")
    for pt in right.path:
        if pt.point:
            ax_l.annotate(pt.point, (pt.z * g.z0 * 1e3, pt.p * s), color="C3", fontsize=10,
                          weight="bold", textcoords="offset points", xytext=(5, 5))
    for z_mm in (g.z_in * 1e3, g.z_out * 1e3):
        ax_l.axvline(z_mm, color="k", ls=":", lw=0.8)
    ax_l.axhline(0, color="k", lw=0.5)
    seq = result.sequence
    if seq.p_high is not None:
        for level in (seq.p_high, seq.p_low):
            ax_l.axhline(level / 1e3, color="C4", lw=0.8, ls="-.")
    lo, hi = right.p_min * s, right.p_max * s
    pad = 0.05 * (hi - lo)
    ax_l.set_ylim(lo - pad, hi + pad)
    ax_l.set_xlabel("z (mm)")
    ax_l.set_ylabel("chamber pressure (kPa)")
    verdict = "PASS" if result.passes else "FAIL"
    ax_l.set_title(f"{result.design.name}: a_mi = {result.a_mi:.3g}, a_crit = {result.a_crit:.3g} ({verdict})\n"
                   "loop in kPa; controller levels dash-dot", fontsize=9)
    ax_l.legend(fontsize=7)
    with quiet_glyphs():  # the design's name may be in any script
        fig.tight_layout()
    return fig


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
