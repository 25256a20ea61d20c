"""Benchmark suite "symmetry": is the symmetric solution the one that happens?

For each shipped design, both sections' FE paths at the default mesh
(`section.fe_symmetry`): at every other traced height, the lowest eigenvalue
of the pressure-controlled tangent in each of the four parity blocks of the
whole cross-section. A row per section and mode: on how many traced states
the symmetric block is stable, and over those, the smallest eigenvalue of the
mode (scaled by its own at the state nearest z0; negative: the tube leaves
the symmetric path there) with its height and pressure. The last row shows
what a failing check looks like: the baseline with its magnets at a fifth of
their force, whose right section is stable near the lumen closure.

Beside it, the 3-D sway estimate (`section.sway`): the whole tube shifting
toward one wall magnet, held only by its bonded collars, at z0, at the FE's
right section's path end (its outward fold) and at z_out.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from . import SuiteResult, rows_markdown

NAME = "symmetry"
README_BLOCK = True

COLUMNS = ["design", "section", "mode", "states", "symmetric_stable", "min_eigenvalue", "at_z_mm",
           "at_p_kpa", "leaves_symmetry", "seconds"]
_DESIGNS = Path(__file__).resolve().parents[2] / "designs"
#: the weakened variant's force scale (stable near z_in in the symmetric block)
WEAK_FORCE = 0.2


def _rows(name: str, side: str, chk, seconds: float) -> list[dict]:
    from ..section.fe_symmetry import MODES, SYMMETRIC

    stable = ~chk.unstable(SYMMETRIC)
    rows = []
    for mode in MODES:
        if mode.name not in chk.lowest:
            continue
        vals = chk.lowest[mode.name]
        pick = stable if mode is not SYMMETRIC else np.ones_like(stable)
        row = {"design": name, "section": side, "mode": f"{mode.name}: {mode.description}",
               "states": int(len(vals)), "symmetric_stable": int(stable.sum()), "min_eigenvalue": "",
               "at_z_mm": "", "at_p_kpa": "", "leaves_symmetry": "", "seconds": round(seconds, 1)}
        if pick.any():
            k = int(np.flatnonzero(pick)[np.argmin(vals[pick])])
            row.update(min_eigenvalue=float(vals[k]), at_z_mm=float(chk.z[k] * 1e3),
                       at_p_kpa=float(chk.p[k] / 1e3))
            if mode is not SYMMETRIC:
                row["leaves_symmetry"] = "yes" if vals[k] < 0 else "no"
        rows.append(row)
    return rows


def run(quick: bool) -> SuiteResult:
    from ..design import load_design
    from ..screen import magnet_curves
    from ..section.fe import DEFAULT_MESH, FEMesh
    from ..section.fe_symmetry import fe_symmetry_check
    from ..section.geometry import section_geometry

    mesh = FEMesh(2) if quick else DEFAULT_MESH
    cases = [("baseline", 1.0)] if quick else [("baseline", 1.0), ("paper", 1.0), ("too_strong", 1.0),
                                               ("baseline", WEAK_FORCE)]
    rows: list[dict] = []
    for name, scale in cases:
        d = load_design(_DESIGNS / f"{name}.toml")
        c = magnet_curves(d)
        label = name if scale == 1.0 else f"{name}, magnets x{scale:g}"
        for side in ("left", "right"):
            if scale != 1.0 and side == "left":
                continue
            g = section_geometry(d, with_magnet=side == "right")
            sel = slice(None, None, 4 if quick else 2)
            t0 = time.perf_counter()
            if side == "right":
                chk = fe_symmetry_check(g, c.z[sel], scale * c.opening[sel] / d.inner.pitch,
                                        scale * c.closing[sel] / d.inner.pitch, mesh=mesh)
            else:
                chk = fe_symmetry_check(g, c.z[sel], mesh=mesh)
            rows.extend(_rows(label, side, chk, time.perf_counter() - t0))
    notes = [f"FE at {mesh.through_thickness} elements through the wall; every "
             f"{'fourth' if quick else 'second'} height of the screen's grid that the path reached",
             "min_eigenvalue: the mode's lowest eigenvalue of the pressure-controlled tangent, scaled by its "
             "own at the state nearest z0, minimum over the states where the symmetric block is stable "
             "(for the symmetric block itself: over all states); negative = unstable there",
             "a section whose symmetric block is unstable at every traced state (the magnet sections: "
             "dp/dz > 0 all along, a snap switch) rests in contact or past its fold, which the trace "
             "does not hold: its excluded modes are not checked there"]
    leaves = [r for r in rows if r["leaves_symmetry"] == "yes"]
    notes.append("excluded modes unstable where the symmetric one is stable: " +
                 ("; ".join(f"{r['design']} {r['section']} {r['mode'].split(':')[0]} at z = "
                            f"{r['at_z_mm']:.3g} mm, p = {r['at_p_kpa']:.3g} kPa" for r in leaves)
                  if leaves else "none"))
    sway = _sway_rows(["baseline", "paper", "too_strong"] if not quick else ["baseline"])
    readme = (f"`mehpp bench --suite symmetry`:\n\n{rows_markdown(COLUMNS, rows)}\n"
              + "".join(f"- {n}\n" for n in notes)
              + "\nThe 3-D sway estimate (`section/sway.py`; margin = k_crit / k_magnets, below 1 the whole "
                "tube may shift toward one wall magnet until a wall meets its stop):\n\n"
              + rows_markdown(SWAY_COLUMNS, sway))
    return SuiteResult(name=NAME, columns=COLUMNS, rows=rows, notes=notes, readme=readme,
                       extra={"sway": sway})


SWAY_COLUMNS = ["design", "k_bend", "k_shear", "k_crit", "at", "z_mm", "k_magnets", "margin"]


def _sway_rows(names: list[str]) -> list[dict]:
    """The sway estimate of each design's right section at z0, its FE closing height and z_out."""
    from ..design import load_design
    from ..screen import magnet_curves, screen
    from ..section.geometry import section_geometry
    from ..section.sway import tube_sway_margin

    rows = []
    for name in names:
        d = load_design(_DESIGNS / f"{name}.toml")
        c = magnet_curves(d)
        g = section_geometry(d, with_magnet=True)
        v = screen(d, section_model="fe").section     # the FE's stored curves
        # the outer end of the right section's FE path (its fold: where the open wall snaps in)
        heights = [("z0", g.z0), ("FE path's outer end", v.right_range[1]), ("z_out", g.z_out)]
        zs = np.array([h for _, h in heights])
        r = tube_sway_margin(g.lumen_width, g.half_opening, g.thickness, g.youngs_modulus, g.poisson_ratio,
                             d.channel.right_length, d.inner.count,
                             np.interp(zs, c.z, np.gradient(c.opening, c.z)))
        for (label, zz), km, mg in zip(heights, r.k_magnets, r.margin):
            rows.append({"design": name, "k_bend": r.k_bend, "k_shear": r.k_shear, "k_crit": r.k_crit,
                         "at": label, "z_mm": float(zz * 1e3), "k_magnets": float(km), "margin": float(mg)})
    return rows
