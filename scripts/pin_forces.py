"""Write tests/data/force_pins.json: the magnet forces of the numpy Akoun-Yonnet sum as it
stood before the compiled kernel (commit f72b460), as a REGRESSION PIN (values copied from
the code's own output, not a physical reference): `tests/test_force_pins.py` holds the
kernel to them within the old sum's own rounding error, which it measures.

Contents: the closed-form pair force with its error estimate at several geometries
(coaxial, lateral, general, touching, different sizes), and the screen's unit-polarization
array curves (`screen.magnet_curves`: closing, opening) of the shipped designs, of 20 seeded
random designs and of 12 tolerance samples of the baseline.

Run from the repository root: `python scripts/pin_forces.py`.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mehpp_cad.bench.section import random_designs  # noqa: E402
from mehpp_cad.design import design_from_dict, load_design  # noqa: E402
from mehpp_cad.magnets import cuboid_force_with_error  # noqa: E402
from mehpp_cad.robust.tolerances import perturbed_source, tolerance_model  # noqa: E402
from mehpp_cad.robust.yield_mc import sobol_points  # noqa: E402
from mehpp_cad.screen import _unit, magnet_curves  # noqa: E402

MM = 1e-3


def pair_cases() -> list[dict]:
    """(dim_s, dim_t, offsets) in m: the geometries the kernel's branches take."""
    rng = np.random.default_rng(12)
    z = np.linspace(0.95, 5.5, 9)
    cases = [
        ((6, 6, 0.5), (6, 6, 0.5), [[0, 0, 2 * v] for v in z]),                  # coaxial, equal
        ((6.04, 5.97, 0.53), (5.96, 6.02, 0.48), [[0, 0, v - 6.5] for v in z]),   # coaxial, different
        ((6.04, 5.97, 0.53), (5.96, 6.02, 0.48), [[8, 0, v + 6.5] for v in z]),   # lateral in x
        ((6, 6, 0.5), (6, 6, 0.5), [[16, 0, 2 * v] for v in z]),                  # lateral, equal
        ((5, 5, 2), (3, 4, 6), [[1.0, 0.5, 5.0], [-3.0, 4.5, 2.2], [0, 2.0, 4.0]]),  # general
        ((5, 5, 2), (5, 5, 2), [[0, 0, 2.0], [6.0, 1.0, 0.5], [0, 0, -2.0], [3.0, 0, 2.0]]),  # touching
        ((50, 50, 50), (0.1, 0.1, 0.1), [[10.0, 0, 30.0], [0, 0, 25.05], [20.0, 5.0, 40.0]]),
    ]
    for _ in range(4):
        ds, dt = rng.uniform(0.5, 8.0, 3), rng.uniform(0.5, 8.0, 3)
        off = rng.normal(size=(5, 3)) * 10.0
        off[:, 2] = np.sign(off[:, 2]) * (np.abs(off[:, 2]) + 0.5 * (ds[2] + dt[2]))
        off[0, :2] = 0.0
        off[1, 1] = 0.0
        cases.append((tuple(ds), tuple(dt), off.tolist()))
    out = []
    for ds, dt, off in cases:
        ds, dt, off = (np.asarray(v, float) * MM for v in (ds, dt, off))
        f, err = cuboid_force_with_error(ds, dt, 1.2, 1.4, off)
        out.append({"dim_source": ds.tolist(), "dim_target": dt.tolist(), "offsets": off.tolist(),
                    "j_source": 1.2, "j_target": 1.4, "force": f.tolist(), "rel_error": err.tolist()})
    return out


def curve_designs() -> list:
    designs = [load_design(ROOT / "designs" / f"{n}.toml") for n in ("baseline", "paper", "too_strong")]
    designs += random_designs(20, seed=7)
    base = designs[0]
    model = tolerance_model(base)
    for i, u in enumerate(sobol_points(len(model), 4, 3, 2026).reshape(-1, len(model))):
        raw = perturbed_source(base, model, u)
        raw["name"] = f"sample{i}"
        designs.append(design_from_dict(raw))
    return designs


def curve_pins() -> list[dict]:
    out = []
    for d in curve_designs():
        c = magnet_curves(_unit(d))      # one by one: no batch effect in the pins
        out.append({"name": d.name, "hash": d.content_hash, "z": np.asarray(c.z).tolist(),
                    "closing": np.asarray(c.closing).tolist(), "opening": np.asarray(c.opening).tolist(),
                    "method": c.method, "rel_error_estimate": c.rel_error_estimate})
    return out


def main() -> None:
    data = {"note": "regression pin: the numpy Akoun-Yonnet sum's own output at f72b460",
            "pairs": pair_cases(), "curves": curve_pins()}
    path = ROOT / "tests" / "data" / "force_pins.json"
    path.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {path}: {len(data['pairs'])} pair cases, {len(data['curves'])} designs' curves")


if __name__ == "__main__":
    main()
