"""The builder's page of a design report: drawings, parts list, print guidance, assembly.

Everything comes from the design's part layout (`mehpp_cad.cad.layout`, mm,
no CAD library) and, when a build exists, its manifest (volumes, checks).
The controller levels come from `ScreenResult.controller_levels()`, the one
accessor that decides which verdict the screen trusts.
"""

from __future__ import annotations

from typing import Any

from ..cad import Layout, layout
from ..cad.assembly import ASSEMBLY_STEPS, POLARITY
from ..design import Design

__all__ = ["cross_section_figure", "bill_of_materials", "print_guidance", "assembly_steps",
           "HOSE_ID_FRACTION"]

#: a push-on hose's inner diameter is about this fraction of the barb's outer diameter
HOSE_ID_FRACTION = 0.8
_SOFT, _RIGID, _CAP = "#e8a070", "#b8d0ec", "#9fb6de"
_N, _S = "#c0392b", "#2e6cb5"


def _rect(ax, x0, x1, z0, z1, **kw) -> None:
    from matplotlib.patches import Rectangle

    ax.add_patch(Rectangle((x0, z0), x1 - x0, z1 - z0, **kw))


def _magnet(ax, x, z, w, h, label: str | None = None) -> None:
    """A magnet polarised along +z: north half red on top, an arrow for the pole direction."""
    _rect(ax, x - w / 2, x + w / 2, z, z + h / 2, facecolor=_N, edgecolor="k", lw=0.5, zorder=4)
    _rect(ax, x - w / 2, x + w / 2, z - h / 2, z, facecolor=_S, edgecolor="k", lw=0.5, zorder=4)
    ax.annotate("", (x, z + max(h, 1.2)), (x, z - max(h, 1.2) / 2),
                arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 0.8}, zorder=5)
    if label:
        ax.text(x, z + max(h, 1.2) + 0.2, label, ha="center", va="bottom", fontsize=6)


def _dimension(ax, x, z, text: str, x_label: float, z_label: float) -> None:
    """A height from the mid-plane: arrow from z = 0 to z, a leader to its label."""
    ax.annotate("", (x, z), (x, 0), arrowprops={"arrowstyle": "<->", "lw": 0.7, "color": "#333"})
    ax.plot([x - 0.2, x + 0.2], [z, z], color="#333", lw=0.7)
    ax.plot([x + 0.2, x_label - 0.2], [z, z_label], color="#999", lw=0.5)
    ax.text(x_label, z_label, text, fontsize=7, va="center", ha="left")


def _across(ax, lay: Layout) -> None:
    """Section across the channel (y-z) through a magnet column."""
    from matplotlib.patches import Circle

    bw, cw, top, stop = lay.body_half_width, lay.chamber_half_width, lay.top, lay.stop
    _rect(ax, -bw, bw, -top, top, facecolor=_RIGID, edgecolor="k", lw=0.6)
    _rect(ax, -cw, cw, -stop, stop, facecolor="white", edgecolor="k", lw=0.6)
    if lay.cross_section == "rectangular":
        _rect(ax, -lay.tube_half_width, lay.tube_half_width, -lay.outer, lay.outer,
              facecolor=_SOFT, edgecolor="k", lw=0.6)
        _rect(ax, -lay.lumen_width / 2, lay.lumen_width / 2, -lay.h, lay.h, facecolor="white",
              edgecolor="k", lw=0.6)
    else:
        ax.add_patch(Circle((0, 0), lay.h + lay.t, facecolor=_SOFT, edgecolor="k", lw=0.6))
        ax.add_patch(Circle((0, 0), lay.h, facecolor="white", edgecolor="k", lw=0.6))
    mi, mo = lay.inner, lay.outer_magnets
    wi = mi.size[1] if mi.shape == "cuboid" else mi.size[0]
    wo = mo.size[1] if mo.shape == "cuboid" else mo.size[0]
    for s in (1, -1):
        _magnet(ax, 0, s * mi.z, wi, mi.thickness)
        _rect(ax, -mo.pocket[1] / 2, mo.pocket[1] / 2, s * (top - mo.depth), s * top,
              facecolor="white", edgecolor="k", lw=0.4)
        _magnet(ax, 0, s * mo.z, wo, mo.thickness)
    ax.axhline(0, color="#888", lw=0.5, ls="-.")
    ax.text(-bw, 0.2, "mid-plane", fontsize=6, color="#555")
    x = bw + 1.5
    x_label = x + 4 * 1.6 + 0.5
    z_label = -1e9
    gap = 0.09 * (2 * top)   # labels at least this far apart (mm)
    for name, z, what in (("z_in", lay.z_in, "lumen closed"), ("z0", mi.z, "as printed"),
                          ("z_out", lay.z_out, "on the stop"), ("z1", mo.z, "outer magnet")):
        z_label = max(z, z_label + gap)
        _dimension(ax, x, z, f"{name} = {z:.2f} mm ({what})", x_label, z_label)
        x += 1.6
    x = x_label
    ax.text(0, -top - 1.2, "membrane (Silicone 40A) orange, housing (Clear V4) blue; magnets: "
            "red = north, arrow = pole direction (+z)", ha="center", va="top", fontsize=6)
    ax.set_xlim(-bw - 2, x + 15)
    ax.set_ylim(-top - 3, top + 2.5)
    ax.set_aspect("equal")
    ax.set_xlabel("y (mm), across the channel")
    ax.set_ylabel("z (mm)")
    ax.set_title("section across the channel through a magnet pair", fontsize=9)


def _along(ax, lay: Layout) -> None:
    """Section along the channel (x-z) on its axis: sections, magnets, inlet, outlet, port."""
    top, stop = lay.top, lay.stop
    for s in (1, -1):
        _rect(ax, lay.x_min, lay.x_max, s * stop, s * top, facecolor=_RIGID, edgecolor="k", lw=0.5)
        _rect(ax, -lay.left, lay.right, s * lay.h, s * lay.outer, facecolor=_SOFT, edgecolor="k",
              lw=0.5)
        for x0, x1 in ((lay.x_min, -lay.left), (lay.right, lay.x_max)):
            _rect(ax, x0, x1, s * lay.h, s * lay.collar_half_height, facecolor=_SOFT,
                  edgecolor="k", lw=0.5)
        for x in lay.inner.xs:
            _magnet(ax, x, s * lay.inner.z, lay.inner.size[0], lay.inner.thickness)
        for x in lay.outer_magnets.xs:
            _magnet(ax, x, s * lay.outer_magnets.z, lay.outer_magnets.size[0],
                    lay.outer_magnets.thickness)
    for side, end in ((-1, lay.x_min), (1, lay.x_max)):
        plate = end + side * lay.cap_plate
        _rect(ax, *sorted((plate, end - side * lay.cap_socket)), -lay.cap_half_height,
              lay.cap_half_height, facecolor="none", edgecolor="#345", lw=0.8, ls="--")
        _rect(ax, *sorted((plate, plate + side * lay.barb_length)), -lay.fluid_barb_od / 2,
              lay.fluid_barb_od / 2, facecolor=_CAP, edgecolor="k", lw=0.5)
        _rect(ax, *sorted((end, plate + side * lay.barb_length)), -lay.fluid_bore / 2,
              lay.fluid_bore / 2, facecolor="white", edgecolor="none")
        tip = plate + side * (lay.barb_length + 1)
        ax.annotate("INLET" if side < 0 else "OUTLET", (tip, 0), (tip + side * 6, 0),
                    fontsize=8, ha="center", va="center", fontweight="bold",
                    arrowprops={"arrowstyle": "->" if side < 0 else "<-", "lw": 1.2})
    ax.plot([lay.port_x], [0], marker="o", ms=6, mfc="white", mec="k")
    ax.text(lay.port_x, 0.45, "pneumatic port (+y wall)", fontsize=6, ha="center", va="bottom")
    ax.annotate("", (lay.right * 0.9, 0), (-lay.left * 0.9, 0),
                arrowprops={"arrowstyle": "->", "lw": 0.8, "color": "#555"})
    ax.text(-lay.left / 2, top + 0.6, f"left section {lay.left:g} mm (no magnets)", ha="center",
            fontsize=7)
    ax.text(lay.right / 2, top + 0.6, f"right section {lay.right:g} mm "
            f"({len(lay.inner.xs)} magnet pairs)", ha="center", fontsize=7)
    ax.axvline(0, color="#888", lw=0.5, ls=":")
    span = lay.barb_length + lay.cap_plate + 9
    ax.set_xlim(lay.x_min - span, lay.x_max + span)
    ax.set_ylim(-lay.cap_half_height - 1, lay.cap_half_height + 2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm), along the channel (flow inlet -> outlet)")
    ax.set_ylabel("z (mm)")
    ax.set_title("section along the channel (caps dashed: bonded over the body's ends)",
                 fontsize=9)


def cross_section_figure(design: Design) -> Any:
    """The dimensioned cross-sections (matplotlib Figure): across and along the channel."""
    from ..model_plots import _pyplot

    plt = _pyplot()
    lay = layout(design)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(10, 7.2),
                                 gridspec_kw={"height_ratios": [1.1, 1.0]})
    _across(a1, lay)
    _along(a2, lay)
    fig.tight_layout()
    return fig


def _magnet_text(m) -> str:
    size = " x ".join(f"{v:g}" for v in m.size)
    return ("cuboid " + size + " mm (length x width x thickness)" if m.shape == "cuboid"
            else "disc " + size + " mm (diameter x height)")


def bill_of_materials(design: Design, manifest: dict[str, Any] | None) -> list[list[Any]]:
    """[item, what, quantity, note] rows: magnets, printed parts, adhesives, hoses."""
    lay = layout(design)
    n = design.inner.count
    rows: list[list[Any]] = []
    for role, m, spec in (("inner magnets (membrane)", lay.inner, design.inner),
                          ("outer magnets (housing)", lay.outer_magnets, design.outer)):
        grade = spec.grade or f"J = {spec.polarization:g} T"
        rows.append([role, f"NdFeB {grade}, {_magnet_text(m)}, magnetised through the thickness",
                     2 * n, f"{n} upper + {n} lower; north pole towards +z"])
    parts = (manifest or {}).get("parts", {})
    for part in ("membrane", "housing_body", "cap_inlet", "cap_outlet"):
        info = parts.get(part, {})
        vol = info.get("volume_mm3")
        mat = (design.channel.material if part == "membrane" else design.housing.material).name
        rows.append([f"{part}.stl", f"printed in {mat}", 1,
                     f"resin {vol / 1000:.2f} mL (part volume, before supports)" if vol
                     else "build the parts for the resin volume"])
    rows.append(["Silpoxy (Smooth-On)", "silicone adhesive", "1 tube",
                 "inner magnets, collar to chamber (J1, seals the chamber), collar to cap (J2)"])
    rows.append(["Loctite 401", "cyanoacrylate", "1 tube",
                 "body end in the cap sockets (J3), outer magnets"])
    rows.append(["pneumatic hose", f"urethane, ID about {HOSE_ID_FRACTION * lay.port_barb_od:.1f} mm",
                 1, f"on the port barb (OD {lay.port_barb_od:g} mm)"])
    rows.append(["fluid hose", f"silicone or urethane, ID about "
                 f"{HOSE_ID_FRACTION * lay.fluid_barb_od:.1f} mm", 2,
                 f"on the inlet and outlet barbs (OD {lay.fluid_barb_od:g} mm, bore "
                 f"{lay.fluid_bore:g} mm)"])
    return rows


#: per part: how to orient it in PreForm and why, and where supports must not touch
_PRINT = {
    "membrane": ("channel axis (x) vertical, a collar end face down",
                 "the lumen and the pockets then print as vertical walls with no overhang; no "
                 "support inside the lumen",
                 "collar outer faces (J1) and collar end faces (J2) seal; the magnet pockets "
                 "must stay clean; put supports on the lower collar's rim only and trim it flush"),
    "housing_body": ("channel axis (x) vertical",
                     "the chamber is a vertical through-opening: no support inside; the port "
                     "barb points sideways and is self-supporting as a cylinder",
                     "the stop surfaces (inside), the outer magnet pocket floors, the end faces "
                     "and the outer faces over the flange length (bonded in the cap socket, J3)"),
    "cap_inlet": ("plate down on the build platform side, barb up",
                  "the socket opens upwards and the barb is a vertical cylinder",
                  "the socket's inner faces (J3), the plate face around the bore (J2), the barb "
                  "ridges (hose seal)"),
    "cap_outlet": ("plate down on the build platform side, barb up",
                   "as the inlet cap (its mirror image)",
                   "the socket's inner faces (J3), the plate face around the bore (J2), the barb "
                   "ridges (hose seal)"),
}


def print_guidance(manifest: dict[str, Any] | None) -> list[list[Any]]:
    """[part, exported in, orient in PreForm, why, keep supports off, checks passed] rows."""
    rows = []
    parts = (manifest or {}).get("parts", {})
    for part, (orient, why, keep_off) in _PRINT.items():
        info = parts.get(part)
        checks = "build first"
        if info:
            res = info.get("checks", {})
            wall = res.get("min_wall", {}).get("value") or {}
            limit = res.get("min_wall", {}).get("limit")
            passed = [c for c, r in res.items() if r.get("passed")]
            checks = (f"{len(passed)}/{len(res)} checks passed; min wall {wall.get('min', '-')} mm "
                      f"(limit {limit} mm)")
        rows.append([part, "assembled frame (mm): x along the channel, z normal to the membrane",
                     orient, why, keep_off, checks])
    return rows


def assembly_steps() -> list[tuple[str, str | None]]:
    """(step text, the picture that goes with it: a part SVG name, 'section' or None)."""
    pictures = ("membrane.svg", "housing_body.svg", "cap_inlet.svg", "section", "section_along")
    return [(text, pic) for text, pic in zip(ASSEMBLY_STEPS, pictures)] + [(POLARITY, None)]
