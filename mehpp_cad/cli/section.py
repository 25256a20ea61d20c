"""`mehpp section DESIGN`: both sections' wall law p(z) for a section model, beside the linear one."""

from __future__ import annotations

import argparse

from ._common import SECTION_CHOICES


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "section",
        help="the section mechanics: chamber pressure against the magnet's height, both sections",
        description="Compute the equilibrium chamber pressure p(z) of the right (magnet) and left "
        "(magnet-free) sections over the travel z_in..z_out with a section model -- linear "
        "plate, frame (large-deflection 1-D wall) or fe (plane-strain finite elements) -- "
        "with the computed magnet forces on the magnet, beside the linear model, and the "
        "switching pressures and the verdict that follow. Never builds geometry.",
    )
    p.add_argument("design", help="path to a design .toml file")
    p.add_argument("--section", default=None, choices=SECTION_CHOICES,
                   help="section model (default: the design's section.model, normally auto)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: per section z_mm and p_kpa, the model's name")
    p.add_argument("--plot", metavar="FILE.png",
                   help="write p(z) of both sections and the deformed cross-section at z_in, z0, z_out")
    return p


def section_dict(design, verdict, linear) -> dict:
    """The command's JSON: per section z_mm and p_kpa for the model and the linear law."""
    def side(v, p, loop, rng):
        sel = (v.z >= rng[0]) & (v.z <= rng[1])   # only the heights the model's path reached
        return {"z_mm": (v.z[sel] * 1e3).tolist(), "p_kpa": (p[sel] / 1e3).tolist(),
                "p_close_kpa": v.kpa(loop.p_close), "p_open_kpa": v.kpa(loop.p_open)}

    def block(v):
        return {"right": side(v, v.p_right, v.right, v.right_range),
                "left": side(v, v.p_left, v.left, v.left_range),
                "notes": list(v.notes),
                "k_secant_kpa_per_mm": v.k_secant / 1e6,
                "peristaltic": v.sequence.peristaltic, "direction": v.sequence.direction,
                "controller": {"p_high_kpa": None if v.sequence.p_high is None else v.sequence.p_high / 1e3,
                               "p_low_kpa": None if v.sequence.p_low is None else v.sequence.p_low / 1e3}}

    out = {"design": design.name, "model": verdict.model.value, "support": verdict.support.value}
    out.update(block(verdict))
    out["linear"] = block(linear)
    return out


def _kpa(v) -> str:
    return "never" if v is None else f"{v:.4g} kPa"


def run(args: argparse.Namespace) -> int:
    from ..design import load_design
    from ..screen import magnet_curves
    from ..verdict import section_verdicts
    from ._common import check_plot, print_json

    check_plot(args.plot)
    design = load_design(args.design)
    curves = magnet_curves(design)
    model = args.section if args.section is not None else design.section.model
    verdict = section_verdicts([design], curves.z, curves.closing, curves.opening, model=model)[0]
    linear = section_verdicts([design], curves.z, curves.closing, curves.opening, model="linear")[0]
    if args.plot:
        from ..section_plots import write_section_plot

        write_section_plot(design, verdict, linear, curves, args.plot)
    data = section_dict(design, verdict, linear)
    if args.json:
        print_json(data)
        return 0
    print(f"design {design.name}: section model {verdict.model.value} ({verdict.support.value}), "
          f"linear plate beside it")
    print(f"  {'z (mm)':>8} {'right (kPa)':>12} {'linear':>9} {'left (kPa)':>11} {'linear':>9}")
    step = max(1, len(verdict.z) // 10)
    idx = list(range(0, len(verdict.z), step))
    if idx[-1] != len(verdict.z) - 1:
        idx.append(len(verdict.z) - 1)
    def cell(v, p, rng, i, width):
        inside = rng[0] <= v.z[i] <= rng[1]
        return f"{p[i] / 1e3:{width}.4g}" if inside else f"{'no eq.':>{width}}"

    for i in idx:
        print(f"  {verdict.z[i] * 1e3:8.3f} {cell(verdict, verdict.p_right, verdict.right_range, i, 12)} "
              f"{linear.p_right[i] / 1e3:9.4g} {cell(verdict, verdict.p_left, verdict.left_range, i, 11)} "
              f"{linear.p_left[i] / 1e3:9.4g}")
    for name, v in ((verdict.model.value, verdict), ("linear", linear)):
        s = v.sequence
        print(f"  {name:>7}: right closes {_kpa(v.kpa(v.right.p_close))}, opens {_kpa(v.kpa(v.right.p_open))}; "
              f"left closes {_kpa(v.kpa(v.left.p_close))}; "
              + (f"peristaltic {s.direction.replace('_', ' ')}" if s.peristaltic else "not peristaltic"))
    for note in verdict.notes:
        print(f"  note: {note}")
    if args.plot:
        print(f"wrote {args.plot}")
    return 0
