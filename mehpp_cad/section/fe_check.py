"""A shortlist's fast-model verdicts checked against the FE, design by design.

Sweeps and the optimiser screen thousands of designs on the fast frame model,
whose error against the FE `mehpp bench --suite section` measures over its
designs (median a few %, worst tens of %: README, section mechanics). The few
designs they put forward sit where the search pushed them, often at an edge
of the design space where that error is largest, so `mehpp sweep --best K
--check-fe` and `mehpp optimize --check-fe` screen each of them again on the
FE (about a minute per design the first time; its curves are stored) and
report both verdicts side by side: does it pump on each, the switching
pressures, the controller levels, the separation between the sections'
switching pressures, and the fast model's error on this very design beside
the bar the bench quotes for its domain.

The switching error is the bench's measure (`relative_switch_error`): each of
the right section's closing and opening pressures and the left section's
closing pressure relative to the FE's, or to the FE's magnet-free closing
pressure P_L = p_left,FE(z_in) where that is larger (an opening pressure near
0 kPa).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np

if TYPE_CHECKING:
    from ..design import Design
    from ..verdict import SectionVerdict

__all__ = ["SWITCH_NAMES", "switching_pressures", "relative_switch_error", "ModelSide", "FeCheck",
           "check_design", "check_designs", "describe_checks"]

#: the switching pressures compared, in `switching_pressures`' order
SWITCH_NAMES = ("right close", "right open", "left close")


def switching_pressures(v: "SectionVerdict") -> np.ndarray:
    """[right close, right open, left close] in Pa (nan where a section never switches)."""
    vals = [v.right.p_close, v.right.p_open, v.left.p_close]
    return np.array([np.nan if x is None else x * v.pressure_scale for x in vals])


def relative_switch_error(sw: np.ndarray, ref: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """(D, 3) |sw - ref| / max(|ref|, scale) with scale (D,) the reference's P_L (Pa): 0 where
    neither switches, inf where only one does."""
    err = np.abs(sw - ref) / np.maximum(np.abs(np.nan_to_num(ref)), scale[:, None])
    return np.where(np.isnan(err), np.where(np.isnan(ref) & np.isnan(sw), 0.0, np.inf), err)


def _kpa(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else x / 1e3


@dataclass(frozen=True)
class ModelSide:
    """One model's verdict on one design, in the units users read (kPa, uL)."""

    model: str
    pumps: bool
    direction: str
    switching_kpa: tuple[float | None, ...]     #: SWITCH_NAMES' order; None: never switches
    p_high_kpa: float | None
    p_low_kpa: float | None
    separation_kpa: float | None                #: `robust.sensitivity.verdict_separation`
    net_volume_ul: float | None = None          #: the flow on this model's laws and levels
    flow_error: str | None = None               #: why that flow is missing, if it is

    def to_dict(self) -> dict[str, Any]:
        return {"model": self.model, "pumps": self.pumps, "direction": self.direction,
                "switching_kpa": dict(zip(SWITCH_NAMES, self.switching_kpa)),
                "p_high_kpa": self.p_high_kpa, "p_low_kpa": self.p_low_kpa,
                "separation_kpa": self.separation_kpa, "net_volume_ul": self.net_volume_ul,
                "flow_error": self.flow_error}


@dataclass(frozen=True)
class FeCheck:
    """One design's fast verdict beside the FE's.

    switch_error: the largest `relative_switch_error` of the fast model's three switching
    pressures (None where a section switches on one model and never on the other);
    error_bar: what the screen quotes for the fast model on this design (`models.ErrorBar`
    as a dict: the bench's spread over the design's frame domain), None if not measured;
    domain: the design's `frame.FrameDomain` value (None: a circular lumen).
    """

    name: str
    content_hash: str
    domain: str | None
    fast: ModelSide
    fe: ModelSide
    switch_error: float | None
    error_bar: dict[str, Any] | None
    label: str = ""                                 #: the caller's name for it, e.g. "point 17"
    verdicts: tuple = field(default=(), repr=False, compare=False)   #: (fast, FE) SectionVerdicts

    @property
    def same_verdict(self) -> bool:
        """Both models say it pumps in the same direction, or both say it does not."""
        return self.fast.pumps == self.fe.pumps and (not self.fe.pumps or self.fast.direction == self.fe.direction)

    @property
    def within_bar(self) -> bool | None:
        """The design's own error is within the worst the bench measured in its domain (None
        without a bar or a finite error)."""
        if self.error_bar is None or self.switch_error is None:
            return None
        return self.switch_error <= self.error_bar["max"]

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, "name": self.name, "content_hash": self.content_hash,
                "domain": self.domain, "same_verdict": self.same_verdict,
                "switch_rel_error": self.switch_error, "error_bar": self.error_bar,
                "within_bar": self.within_bar,
                "fast": self.fast.to_dict(), "fe": self.fe.to_dict()}

    def line(self) -> str:
        """One line for a terminal: both verdicts, the pressures, the error."""
        def side(s: ModelSide) -> str:
            sw = "/".join("never" if v is None else f"{v:.3g}" for v in s.switching_kpa)
            lv = ("" if s.p_high_kpa is None or s.p_low_kpa is None
                  else f", controller {s.p_high_kpa:.3g}/{s.p_low_kpa:.3g} kPa")
            flow = "" if s.net_volume_ul is None else f", {s.net_volume_ul:.4g} uL/cycle"
            return (f"{s.model} {'pumps ' + s.direction.replace('_', ' ') if s.pumps else 'does not pump'}"
                    f" (right close/open, left close {sw} kPa{lv}{flow})")

        err = ("a section switches on one model only" if self.switch_error is None
               else f"switching pressures off by {100 * self.switch_error:.3g} %")
        bar = ""
        if self.error_bar is not None:
            bar = f" (the bench's bar here: median {100 * self.error_bar['median']:.3g} %, " \
                  f"max {100 * self.error_bar['max']:.3g} %)"
        if self.within_bar is False:
            bar += ": OUTSIDE it"
        agree = "same verdict" if self.same_verdict else "VERDICTS DIFFER"
        return f"{self.label or self.name}: {agree}; {side(self.fast)}; {side(self.fe)}; {err}{bar}"


def _side(design: "Design", v: "SectionVerdict", flow) -> ModelSide:
    from ..robust.sensitivity import verdict_separation

    seq = v.sequence
    sep = verdict_separation(v)
    net = err = None
    if flow is not None:
        from ..sweep.flow_columns import FLOW_COLUMNS, flow_cells

        cells = dict(zip(FLOW_COLUMNS, flow_cells(flow, design, v)))
        net, err = cells["flow.net_volume_ul"], cells["flow.error"]
    return ModelSide(model=v.model.value, pumps=bool(seq.peristaltic), direction=seq.direction,
                     switching_kpa=tuple(_kpa(x) for x in switching_pressures(v)),
                     p_high_kpa=_kpa(seq.p_high), p_low_kpa=_kpa(seq.p_low),
                     separation_kpa=_kpa(sep), net_volume_ul=net, flow_error=err)


def check_design(design: "Design", fast_model: str | None = None, flow=None, label: str = "") -> FeCheck:
    """Screen one design on `fast_model` (None: the design's own section.model, as its sweep or
    optimisation screened it) and on the FE, and compare (flow: a sweep's
    `flow_columns.FlowSpec` to also run each model's flow on its own laws and levels). BadInput
    if the fast model is the FE itself."""
    from ..errors import BadInput
    from ..screen import screen
    from ..section.models import SectionModel

    fast = screen(design, section_model=fast_model)
    fv = fast.section
    if fv.model is SectionModel.FE:
        raise BadInput("section.model", fv.model.value, "is the FE already: there is nothing to check it against")
    rv = screen(design, section_model=SectionModel.FE.value).section
    scale = np.array([rv.p_left[0]])                 # P_L,FE: z[0] = z_in
    rel = relative_switch_error(switching_pressures(fv)[None, :], switching_pressures(rv)[None, :], scale)
    worst = float(rel.max())
    domain = None
    if design.channel.cross_section == "rectangular":
        from .frame import design_domain

        domain = design_domain(design).value
    return FeCheck(name=design.name, content_hash=design.content_hash, domain=domain,
                   fast=_side(design, fv, flow), fe=_side(design, rv, flow),
                   switch_error=worst if math.isfinite(worst) else None,
                   error_bar=fast.to_dict()["section"].get("error_bar"), label=label, verdicts=(fv, rv))


def check_designs(designs: Sequence["Design"], labels: Sequence[str] | None = None, fast_model: str | None = None,
                  flow=None, progress: Callable[[int, int, str], None] | None = None) -> list[FeCheck]:
    """`check_design` of each design in turn; progress(k, n, label) before each one."""
    out = []
    labels = list(labels) if labels is not None else [d.name for d in designs]
    for k, (d, lab) in enumerate(zip(designs, labels)):
        if progress is not None:
            progress(k, len(designs), lab)
        out.append(check_design(d, fast_model, flow, lab))
    return out


def describe_checks(checks: Sequence[FeCheck]) -> str:
    """One summary line: how many verdicts agree, the largest switching error."""
    same = sum(c.same_verdict for c in checks)
    errs = [c.switch_error for c in checks]
    finite = [e for e in errs if e is not None]
    worst = ("a section switches on one model only" if None in errs
             else f"worst switching error {100 * max(finite):.3g} %" if finite else "")
    pumps_fe = sum(c.fe.pumps for c in checks)
    return (f"Checked on the FE: {same}/{len(checks)} same verdict, {pumps_fe}/{len(checks)} pump on the FE"
            + (f"; {worst}" if worst else ""))
