"""`mehpp check DESIGN`: load and validate a design, print derived heights."""

from __future__ import annotations

import argparse

from ._common import print_json


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "check",
        help="validate a design file and print its derived geometry",
        description="Load and validate a design file (TOML, millimetres) with every rule "
        "`mehpp build` applies that needs no CAD (part layout, the printer's build volume), "
        "so a design check accepts builds. Prints the heights "
        "the model uses -- z0, z_in (lumen closed), z_out (membrane on the stop) and z1 "
        "(outer magnet centre) -- in mm and in units of z0. Exit code 2 names the bad key.",
    )
    p.add_argument("design", help="path to a design .toml file, e.g. designs/baseline.toml")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    return p


def run(args: argparse.Namespace) -> int:
    from ..cad import check_buildable
    from ..design import load_design

    design = load_design(args.design)
    check_buildable(design)
    g = design.geometry
    rows = {"z0": g.z0, "z_in": g.z_in, "z_out": g.z_out, "z1": g.z1}
    if args.json:
        print_json({
            "name": design.name,
            "content_hash": design.content_hash,
            "valid": True,
            "mm": {k: v * 1e3 for k, v in rows.items()},
            "z0_units": {k: v / g.z0 for k, v in rows.items()},
            "lumen_opening_mm": 2 * g.lumen_half_opening * 1e3,
            "lumen_width_mm": g.lumen_width * 1e3,
            "inner_polarization_t": design.inner.polarization,
            "outer_polarization_t": design.outer.polarization,
            "magnet_count": design.inner.count,
        })
        return 0
    print(f"design {design.name}: valid ({design.content_hash[:12]})")
    print(f"{'height':<8}{'mm':>10}{'/ z0':>10}")
    for k, v in rows.items():
        print(f"{k:<8}{v * 1e3:>10.3f}{v / g.z0:>10.4f}")
    print(f"lumen opening {2 * g.lumen_half_opening * 1e3:.3f} mm, width {g.lumen_width * 1e3:.3f} mm; "
          f"{design.inner.count} magnet pair(s) at pitch {design.inner.pitch * 1e3:.3g} mm")
    return 0
