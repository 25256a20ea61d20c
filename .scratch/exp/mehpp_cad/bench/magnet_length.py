"""Benchmark suite "magnet_length": the plane models' smearing of a magnet along its pitch.

For each shipped design and section model, the right section's switching pressures as
modelled (the inclusion a continuous strip, the force per magnet spread over the pitch) and
in the two other cases of `section.magnet_length` (the slices' centre heights tied with their
profiles free, an illustrative middle case; the slices independent, the outer bound), each as a shift from the modelled pressure, relative to
max(|p|, P_L) as in the section bench (P_L: the left section's closing pressure at z_in).
"""

from __future__ import annotations

import time
from pathlib import Path

from . import SuiteResult, rows_markdown

NAME = "magnet_length"
README_BLOCK = True

COLUMNS = ["design", "model", "fill", "p_close_kpa", "p_open_kpa", "alpha_stiffness", "alpha_force",
           "estimate_close_kpa", "estimate_open_kpa", "estimate_max_rel", "centre_tied_close_kpa", "centre_tied_open_kpa",
           "centre_tied_max_rel", "independent_close_kpa", "independent_open_kpa", "independent_max_rel",
           "seconds"]
_DESIGNS = Path(__file__).resolve().parents[2] / "designs"


def _row(name: str, model: str) -> dict:
    from ..design import load_design
    from ..screen import magnet_curves
    from ..section.magnet_length import design_magnet_length_limits
    from ..verdict import section_verdict

    d = load_design(_DESIGNS / f"{name}.toml")
    c = magnet_curves(d)
    t0 = time.perf_counter()
    v = section_verdict(d, c.z, c.closing, c.opening, model=model)
    lim = design_magnet_length_limits(d, v)
    p_l = abs(float(v.p_left[0]))

    def rel(pair) -> float:
        return max(abs(s) / max(abs(m), p_l) for s, m in zip(pair, lim.modelled))

    sh = lim.shifts()
    est = lim.estimate if lim.estimate is not None else (float("nan"), float("nan"))
    alpha = lim.coupling if lim.coupling is not None else ("", "")
    return {"design": name, "model": model, "fill": lim.fill,
            "p_close_kpa": lim.modelled[0] / 1e3, "p_open_kpa": lim.modelled[1] / 1e3,
            "alpha_stiffness": alpha[0], "alpha_force": alpha[1],
            "estimate_close_kpa": est[0] / 1e3, "estimate_open_kpa": est[1] / 1e3,
            "estimate_max_rel": rel((est[0] - lim.modelled[0], est[1] - lim.modelled[1])),
            "centre_tied_close_kpa": lim.centre_tied[0] / 1e3, "centre_tied_open_kpa": lim.centre_tied[1] / 1e3,
            "centre_tied_max_rel": rel(sh["centre_tied"]),
            "independent_close_kpa": lim.independent[0] / 1e3, "independent_open_kpa": lim.independent[1] / 1e3,
            "independent_max_rel": rel(sh["independent"]), "seconds": round(time.perf_counter() - t0, 2)}


def run(quick: bool) -> SuiteResult:
    cases = [("baseline", "frame")] if quick else [(n, m) for n in ("baseline", "paper", "too_strong")
                                                   for m in ("fe", "frame")]
    rows = [_row(n, m) for n, m in cases]
    notes = ["fill: the magnet's length over its pitch; p_close/p_open: as modelled (strong coupling: the "
             "gap wall between rigid magnets takes the inclusion's profile); centre_tied: the slices' centre "
             "heights tied, their profiles free (a pitch's pressure the length-weighted mean of its slices'; "
             "an illustrative middle case); independent: each slice on its own, the magnet's slice carrying "
             "the whole force (the outer bound); alpha_*: a linear plate cell of one pitch "
             "(section/pitch_cell.py, 48 and 96 elements, extrapolated): the fractions of the centre-tied "
             "softening and of the independent force concentration the wall shows; estimate: the loop with "
             "them applied; *_max_rel: the larger of the closing and opening shifts, relative to max(|p|, P_L)",
             "seconds: the verdict (FE curves from the store where computed before) and the section "
             "without magnet forces traced at the verdict's heights"]
    readme = (f"`mehpp bench --suite magnet_length{' --quick' if quick else ''}`:\n\n"
              f"{rows_markdown(COLUMNS, rows)}\n" + "".join(f"- {n}\n" for n in notes))
    return SuiteResult(name=NAME, columns=COLUMNS, rows=rows, notes=notes, readme=readme)
