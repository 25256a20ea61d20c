"""The baseline's sections past touchdown and through the side walls' fold, and what the fold does
to the flow (README: The lumen's conductance). A study, not part of the tool.

1. Each section's FE path past touchdown (`section.fe_touchdown.touchdown_path`, with the lumen
   face's self-contact) at the coarse test mesh: chamber pressure, lumen conductance in % of the
   open lumen's, the face's self-penetration.
2. The flow with each law's conductance continued past touchdown by those values, as a function of
   the contact pressure (the cell's height below z_in times the contact stiffness). The fold is a
   step placed just after the last state before the snap, below its limit point (20.4 kPa on the
   magnet-free section), which favours sealing. The volume the lobes still give up is left out.

    python scripts/fold_study.py [--p-high-kpa 40] [--tubing-mm 4]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
import warnings

import numpy as np

from mehpp_cad.design import load_design
from mehpp_cad.flow import setup
from mehpp_cad.flow.api import Tier, design_verdict, simulate_model
from mehpp_cad.flow.duct import rect_duct_conductance
from mehpp_cad.section.fe import FEMesh
from mehpp_cad.section.fe_touchdown import touchdown_path
from mehpp_cad.section.geometry import section_geometry

MESH = FEMesh(2, 2.0)
#: node heights (mm) per section: down to where the coarse mesh's path is complete
NODE_HEIGHTS_MM = {"left": (1.6, 1.5, 1.45, 1.40, 1.35), "right": (1.6, 1.5, 1.45)}


def fe_past_touchdown(design, side: str):
    """(p Pa, G mu m^4) of the touching states of `side`'s FE path, in path order."""
    g = section_geometry(design, with_magnet=side == "right")
    f = float(setup._magnet_force(design, np.array([g.z_in]))[0]) if side == "right" else 0.0
    open_g = float(rect_duct_conductance(g.lumen_width, 2 * g.half_opening, 1.0))
    c = time.process_time()
    r = touchdown_path(g, np.array(NODE_HEIGHTS_MM[side]) * 1e-3, MESH, f)
    print(f"{side}: {time.process_time() - c:.0f} s CPU; {'; '.join(r.notes)}")
    for h, p, gg, pen in zip(r.node_height, r.p, r.conductance, r.self_penetration):
        print(f"  node {h * 1e3:.2f} mm  p {p / 1e3:6.2f} kPa  G {gg / open_g * 100:6.3f} % of open  "
              f"self-penetration {pen / g.thickness:.1e} t")
    return r.p[r.touching], r.conductance[r.touching]


def folded_law(law, p: np.ndarray, g_mu: np.ndarray):
    """`law` with its conductance table continued below z_in by (p, G mu): knots at
    z_in - (p - P(z_in)) / k_c, the snap (the largest rise of p between states) as a step."""
    jump = int(np.argmax(np.diff(p)))
    p_k = np.r_[p[:jump + 1], p[jump] * 1.03, p[jump + 1:]]
    # the first state past the snap's conductance, extrapolated back to the step in log G
    slope = np.diff(np.log(g_mu[jump + 1:jump + 3])) / np.diff(p[jump + 1:jump + 3]) if len(p) > jump + 2 else [0.0]
    g_step = g_mu[jump + 1] * np.exp(float(slope[0]) * (p_k[jump + 1] - p[jump + 1]))
    g_k = np.r_[g_mu[:jump + 1], g_step, g_mu[jump + 1:]]
    p_in = float(law.pressure(np.array(law.z_in)))
    keep = p_k > p_in
    z_k = (law.z_in - (p_k[keep] - p_in) / law.k_contact)[::-1]
    gz, gg = law.conductance_table
    above = gz > z_k.max()
    return dataclasses.replace(law, conductance_table=(np.r_[z_k, gz[above]], np.r_[g_k[keep][::-1], gg[above]]))


def main() -> None:
    warnings.filterwarnings("ignore")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--p-high-kpa", type=float, action="append", default=[])
    ap.add_argument("--tubing-mm", type=float, default=4.0)
    a = ap.parse_args()
    d = load_design("designs/baseline.toml")
    v = design_verdict(d)
    held = setup.section_laws(d, v)
    folded = tuple(folded_law(law, *fe_past_touchdown(d, side)) for law, side in zip(held, ("left", "right")))
    for p_high in [None] + [x * 1e3 for x in a.p_high_kpa]:
        s = setup.FlowSettings(p_high=p_high, tubing=setup.Tubing(inner_diameter=a.tubing_mm * 1e-3))
        for name, laws in (("held at touchdown", held), ("folded", folded)):
            c = time.process_time()
            m = setup.pump_model(d, v, s, laws=laws)
            r = simulate_model(m, Tier.CELLS, "baseline", max_cycles=40)
            rng = "" if r.net_range is None else f" (cycles {r.net_range[0] * 1e9:.0f} to {r.net_range[1] * 1e9:.0f})"
            print(f"p_high {m.drive.p_high / 1e3:.1f} kPa, {a.tubing_mm:g} mm tubing, G past touchdown {name}: "
                  f"cells tier net {r.net_out * 1e9:.1f} uL per cycle{rng}, {r.periodicity}, "
                  f"{time.process_time() - c:.0f} s CPU")


if __name__ == "__main__":
    main()
