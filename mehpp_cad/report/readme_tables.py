"""The README's tables of the shipped designs' screen results, generated from the code.

`scripts/readme_tables.py --write` refreshes the blocks between
<!-- NAME:start --> and <!-- NAME:end --> in README.md; a test holds them
equal to what the code computes now, so the README cannot drift.
"""

from __future__ import annotations

import re
from pathlib import Path

__all__ = ["BLOCKS", "screen_table", "shipped_table", "forces_table", "render", "replace_blocks"]

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ("baseline", "paper", "too_strong")


def _kpa(v) -> str:
    return "never" if v is None else f"{v:.3g} kPa"


def _screen(name: str, section_model: str | None = None):
    from ..design import load_design
    from ..screen import screen

    return screen(load_design(ROOT / "designs" / f"{name}.toml"), hifi=True, section_model=section_model)


def screen_table() -> str:
    """`mehpp screen designs/baseline.toml --hifi`, number by number."""
    r = _screen("baseline")
    x = r.to_dict()
    sec, pp = x["section"], x["paper"]
    fits = x["fit"]
    rows = [
        ("z0, z_in, z_out, z1", f"{x['z0_mm']:.4g} mm; {x['z_in']:.4g}, {x['z_out']:.4g}, {x['z1']:.4g} z0",
         "derived from thicknesses (designs/README.md)"),
        ("section model", f"{sec['model']} ({sec['support']})",
         "`section.model` = auto: the fast large-deflection model (its error against the FE: the bench table)"),
        ("right section", f"closes {_kpa(x['right']['p_close_kpa'])}, opens {_kpa(x['right']['p_open_kpa'])}",
         "loop of the section model's p(z) with the computed magnet forces on the magnet"),
        ("left section", f"closes {_kpa(x['left']['p_close_kpa'])}, opens {_kpa(x['left']['p_open_kpa'])}",
         "the magnet-free wall's p(z): monotone, so it closes and opens at p(z_in)"),
        ("sequence", ("peristaltic, " + x["sequence"]["direction"].replace("_", " "))
         if x["sequence"]["peristaltic"] else "not peristaltic", "which section closes and opens first"),
        ("controller", f"{x['controller']['p_high_kpa']:.3g} kPa and {x['controller']['p_low_kpa']:.3g} kPa",
         "the switching window widened by the safety factor 1.2 about its centre"),
        ("fold", "; ".join(sec["notes"]) or "none", "where the model's equilibrium path ends before a contact"),
        ("k_e (paper's a)", f"{x['k_e_kpa_per_mm']:.4g} kPa/mm ({x['k_e_source']})",
         "secant of the right section's bare wall (magnet in its pocket, no magnet force) over the closing travel"),
        ("area", f"{x['area_mm2']:.4g} mm²", "membrane per magnet: pitch × lumen width"),
        ("k_mi, k_mo", f"{x['k_mi_pa_m3']:.3g}, {x['k_mo_pa_m3']:.3g} Pa m³",
         "relative least-squares fits of p = F/area to k/(2z)³ and k/(z1 − z)³ over z_in…z_out"),
        ("fit quality", f"max rel. error {100 * fits['mi']['max_rel_error']:.0f} % / "
                        f"{100 * fits['mo']['max_rel_error']:.0f} %; free exponents "
                        f"{fits['mi']['free_n']:.2f} / {fits['mo']['free_n']:.2f}", "the real curves are not 1/d³"),
        ("a_mi, a_mo", f"{x['a_mi']:.4g}, {x['a_mo']:.4g}", "k/(k_e z0⁴)"),
        ("a_crit, margin", f"{x['a_crit']:.4g}, {x['margin']:.3g}", "closed form at the fitted ratio; a_crit/a_mi"),
        ("passes (paper)", "yes" if x["passes"] else "no", "a_mi < a_crit"),
        ("paper's loop", f"closes {_kpa(pp['right']['p_close_kpa'])}, opens {_kpa(pp['right']['p_open_kpa'])}; "
                         f"controller {pp['controller']['p_high_kpa']:.3g} / {pp['controller']['p_low_kpa']:.3g} kPa",
         "loop of the fitted p*(z) (1/d³ magnets, linear spring k_e), times k_e z0"),
        ("hi-fi", f"closes {_kpa(x['hifi']['p_close_kpa'])}, opens {_kpa(x['hifi']['p_open_kpa'])}",
         "computed magnet curves (smeared as F/area) on the linear spring k_e"),
    ]
    lines = ["| output | baseline | how it is computed |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    return "\n".join(lines) + "\n"


def shipped_table() -> str:
    """Each shipped design under the linear plate (today's law) and the default section model."""
    lines = ["| design | model | right closes | right opens | left closes | pumps | controller | paper: a_mi/a_crit |",
             "|---|---|---|---|---|---|---|---|"]
    for name in SHIPPED:
        for model in ("linear", None):
            x = _screen(name, model).to_dict()
            c = x["controller"]
            bound = "≥ " if any("at least" in n for n in x["section"]["notes"]) else ""
            lines.append(
                f"| {name} | {x['section']['model']} | {bound}{_kpa(x['right']['p_close_kpa'])} | "
                f"{_kpa(x['right']['p_open_kpa'])} | {_kpa(x['left']['p_close_kpa'])} | "
                f"{'yes, ' + x['sequence']['direction'].replace('_', ' ') if x['sequence']['peristaltic'] else 'no'} | "
                f"{c['p_high_kpa']:.3g} / {c['p_low_kpa']:.3g} kPa | "
                f"{x['a_mi']:.3g} / {x['a_crit']:.3g} ({'passes' if x['passes'] else 'fails'}) |")
    return "\n".join(lines) + "\n"


def simulate_table() -> str:
    """The baseline's pumping (water, 1 Hz) under the linear and the default section model, on the
    cells tier (`mehpp simulate`'s default) and the quasi-static tier; the default model under both
    lumen laws (the deformed lumen, the default, and the sealed one: the leak's two bounds)."""
    from dataclasses import replace

    from ..design import load_design
    from ..flow.api import Tier, design_verdict, simulate
    from ..flow.setup import LumenLaw, cells_settings

    design = load_design(ROOT / "designs" / "baseline.toml")
    lines = ["| section model | lumen | tier | drive | strokes left / right | net per cycle | mean flow at 1 Hz | "
             "backflow fraction | valve ratio left / right |", "|---|---|---|---|---|---|---|---|---|"]
    for model, lumens in (("linear", (LumenLaw.SEALED,)), (None, (LumenLaw.DEFORMED, LumenLaw.SEALED))):
        v = design_verdict(design, model)
        for lumen in lumens:
            for tier in (Tier.CELLS, Tier.QUASI_STATIC):
                x = simulate(design, replace(cells_settings(design), lumen=lumen), tier, verdict=v).to_dict()
                dv, vr = x["displaced_volume_ul"], x["valve_ratio"]
                name = "equivalent duct" if model == "linear" else lumen.value
                unsettled = "" if x["net_volume_range_ul"] is None else \
                    " (mean of {}; {:.0f} to {:.0f})".format(x["averaged_cycles"], *x["net_volume_range_ul"])
                lines.append(f"| {v.model.value} | {name} | {tier.value} | {x['p_low_kpa']:.3g} → "
                             f"{x['p_high_kpa']:.3g} kPa | {dv['left']:.0f} / {dv['right']:.0f} µL | "
                             f"{x['net_volume_per_cycle_ul']:.0f} µL{unsettled} | {x['mean_flow_ml_min']:.3g} mL/min | "
                             f"{x['backflow_fraction']:.2f} | {vr['left']:.3g} / {vr['right']:.3g} |")   # leak floors: never None
    return "\n".join(lines) + "\n"


#: force methods in the README's accuracy table (mesh:4096 and finer cost seconds per shape;
#: their errors are in `mehpp bench --suite forces`)
FORCE_METHODS = ("surface:4", "surface:8", "surface:16", "surface:32", "mesh:64", "mesh:512")


def _err(v: float) -> str:
    # below 1e-13 the difference is rounding of two exact-to-rounding values: platform-dependent digits
    return "< 1e-13" if v < 1e-13 else f"{v:.2g}"


def forces_table() -> str:
    """Each force method's max relative error against the closed form on the forces bench's pairs.

    The same pairs and gaps as `mehpp bench --suite forces` (coaxial N52 5 x 5 x 2 mm cuboids
    and 5 mm x 2 mm discs, contact and 0.1-20 mm); deterministic, so a test holds it.
    """
    import numpy as np

    from ..bench.forces import PAIRS, _curve, _gaps

    lines = ["| shape | method | setting | max rel. error | error at contact |", "|---|---|---|---|---|"]
    for shape, dims in PAIRS.items():
        dist = dims[-1] + _gaps(quick=False)
        ref, _, _ = _curve(shape, "analytic", dist)
        for method in FORCE_METHODS:
            force, _, _ = _curve(shape, method, dist)
            rel = np.abs(force / ref - 1)
            kind, n = method.split(":")
            setting = f"N = {n}" if kind == "surface" else f"{n} cells"
            lines.append(f"| {shape} | {'mesh (getFT)' if kind == 'mesh' else kind} | {setting} | "
                         f"{_err(float(rel.max()))} | {_err(float(rel[0]))} |")
    return "\n".join(lines) + "\n"


BLOCKS = {"screen-table": screen_table, "forces-table": forces_table, "shipped-table": shipped_table, "simulate-table": simulate_table}


def render() -> dict[str, str]:
    """Every generated block, by marker name."""
    return {name: fn() for name, fn in BLOCKS.items()}


def replace_blocks(text: str, blocks: dict[str, str]) -> str:
    """README text with each <!-- NAME:start --> ... <!-- NAME:end --> block replaced."""
    for name, body in blocks.items():
        pattern = rf"(<!-- {re.escape(name)}:start -->\n).*?(<!-- {re.escape(name)}:end -->)"
        if not re.search(pattern, text, flags=re.S):
            raise KeyError(f"README has no <!-- {name}:start --> block")
        text = re.sub(pattern, lambda m: m.group(1) + body + m.group(2), text, flags=re.S)
    return text
