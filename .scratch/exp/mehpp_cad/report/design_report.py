"""The report of one design: the screen's numbers and plots, the built parts' SVG previews,
an interactive 3-D view of the assembly, and the build manifest with its checks.

The 3-D view is trimesh's three.js viewer (`trimesh.viewer.notebook.scene_to_html`):
its template bundles three.js and loads the model from a base64 data URL, so
it needs no network. It is embedded as an iframe `srcdoc`; a guard shows a
note instead of a script error where the browser has no WebGL.
"""

from __future__ import annotations

import html
import json
from pathlib import Path
from typing import Any

from .html import Report, figure_png

__all__ = ["write_design_report", "assembly_viewer_html"]

#: part colours in the 3-D view (RGBA)
_COLORS = {"membrane": (230, 120, 60, 255), "housing_body": (120, 160, 220, 150),
           "cap_inlet": (90, 120, 200, 200), "cap_outlet": (90, 120, 200, 200)}
_WEBGL_GUARD = (
    "<script>(function(){try{var c=document.createElement('canvas');"
    "if(!(c.getContext('webgl2')||c.getContext('webgl'))){window.__noWebGL=true;}}"
    "catch(e){window.__noWebGL=true;}})();</script>")
_NO_WEBGL_NOTE = ("if(window.__noWebGL){document.body.innerHTML='<p style=\"font-family:sans-serif\">"
                  "The 3-D view needs WebGL, which this browser does not provide.</p>';}else{init();}")


def assembly_viewer_html(stl_paths: dict[str, Path]) -> str:
    """A standalone HTML page (three.js inlined) showing the given STL parts together."""
    import numpy as np
    import trimesh
    from trimesh.viewer.notebook import scene_to_html

    scene = trimesh.Scene()
    for part, path in stl_paths.items():
        mesh = trimesh.load_mesh(path, file_type="stl")
        mesh.visual.face_colors = np.tile(np.array(_COLORS.get(part, (180, 180, 180, 255)),
                                                   dtype=np.uint8), (len(mesh.faces), 1))
        scene.add_geometry(mesh, node_name=part, geom_name=part)
    page = scene_to_html(scene)
    # start the viewer only where WebGL exists (headless or locked-down browsers)
    if "init();" in page:
        head, tail = page.rsplit("init();", 1)
        page = head + _NO_WEBGL_NOTE + tail
    return page.replace("<head>", "<head>" + _WEBGL_GUARD, 1) if "<head>" in page else _WEBGL_GUARD + page


def _k(v: Any) -> str:
    return "never" if v is None else f"{v:.4g}"


def _numbers(x: dict[str, Any]) -> list[list[Any]]:
    from ..section.models import describe_error_bar

    rows = [
        ["z0", f"{x['z0_mm']:.4g} mm"],
        ["z_in, z_out, z1 (units of z0)", f"{x['z_in']:.4g}, {x['z_out']:.4g}, {x['z1']:.4g}"],
        ["k_e", f"{x['k_e_kpa_per_mm']:.4g} kPa/mm ({x['k_e_source']})"],
        ["k_mi, k_mo", f"{x['k_mi_pa_m3']:.4g}, {x['k_mo_pa_m3']:.4g} Pa m^3"],
        ["a_mi, a_mo", f"{x['a_mi']:.4g}, {x['a_mo']:.4g}"],
        ["a_crit, margin", f"{x['a_crit']:.4g}, {x['margin']:.4g}"],
        ["screen (a_mi < a_crit)", "PASS" if x["passes"] else "FAIL"],
        ["classification", f"{x['classification']}, at p = 0 {x['zero_pressure_state']}"],
        ["right section closes / opens", f"{_k(x['right']['p_close_kpa'])} / {_k(x['right']['p_open_kpa'])} kPa"],
        ["left section closes / opens", f"{_k(x['left']['p_close_kpa'])} / {_k(x['left']['p_open_kpa'])} kPa"],
        ["sequence", ("peristaltic, " + x["sequence"]["direction"]) if x["sequence"]["peristaltic"]
         else "not peristaltic"],
        ["", x["sequence"]["reason"]],
        ["controller levels", f"{_k(x['controller']['p_high_kpa'])} / {_k(x['controller']['p_low_kpa'])} kPa"],
        ["section model (verdict)", f"{x['section']['model']} ({x['section']['support']}); error vs the FE: "
                                    f"{describe_error_bar(x['section']['error_bar'], x['section']['model'])}"],
        ["force method", f"{x['force_method']} (rel. error <= {x['force_rel_error_estimate']:.1e})"],
    ]
    for name, f in x["fit"].items():
        rows.append([f"fit {name} 1/d^3", f"max rel. error {100 * f['max_rel_error']:.1f} %, R^2 "
                     f"{f['r_squared']:.4f}, free exponent {f['free_n']:.3g}"])
    if "hifi" in x:
        h = x["hifi"]
        rows.append(["hi-fi loop", f"{h['classification']}, closes {_k(h['p_close_kpa'])}, opens "
                     f"{_k(h['p_open_kpa'])} kPa"])
        rows += [["", d] for d in h["differences"]]
    rows += [["warning", w] for w in x["warnings"]]
    return rows


def write_design_report(out_dir: str | Path, screen_result: Any,
                        manifest_path: str | Path | None = None, flow: Any = None) -> list[Path]:
    """Write report.html / report.md (and their images) for one screened design into out_dir.

    manifest_path: a build's manifest.json (its SVG previews and STL parts are
    read from the manifest's folder), or None for a screen-only report.
    flow: a `flow_section.FlowReport` for the flow section (None: no flow section).
    """
    from ..screen_plots import draw_screen

    out_dir = Path(out_dir)
    res = screen_result
    x = res.to_dict()
    rep = Report(f"Design {x['design']}")
    rep.para(f"Content hash {x['content_hash']}. {res.design.description}".strip())
    manifest = None
    if manifest_path is not None:
        manifest_path = Path(manifest_path)
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    _builder_page(rep, res, manifest, Path(manifest_path).parent if manifest_path else None,
                  out_dir)
    rep.heading("Screen")
    rep.table(["quantity", "value"], _numbers(x), text_cols=2)
    rep.image("design_screen.png", figure_png(draw_screen(res)),
              "force fits, residuals of the 1/d^3 law and the loop in kPa")
    if flow is not None:
        from .flow_section import add_flow_section

        add_flow_section(rep, flow, x["design"])
    if manifest_path is not None and manifest is not None:
        folder = Path(manifest_path).parent
        files = manifest.get("files", {})
        svgs = [(name, (folder / name).read_text(encoding="utf-8"))
                for name, f in sorted(files.items()) if f.get("kind") == "svg" and (folder / name).is_file()]
        if svgs:
            rep.heading("Part previews")
            same = folder.resolve() == out_dir.resolve()
            rep.svgs([(name if same else f"preview_{name}", text) for name, text in svgs], copy=not same)
        stls = {f["part"]: folder / name for name, f in sorted(files.items())
                if f.get("kind") == "stl" and (folder / name).is_file()}
        if stls:
            rep.heading("3-D view of the assembly (drag to rotate, scroll to zoom)")
            page = assembly_viewer_html(stls)
            # not sandboxed: a sandboxed srcdoc has an opaque origin, so Chromium puts it in a
            # process of its own, whose WebGL canvas `chromium --headless --screenshot` left
            # blank (the page is ours: three.js and the model, no outside content)
            rep.raw_html(f'<iframe title="assembly" '
                         f'srcdoc="{html.escape(page, quote=True)}"></iframe>',
                         "The interactive 3-D view is in report.html.")
        rep.heading("Build manifest")
        rep.para(f"{manifest.get('tool', '')} {manifest.get('tool_version', '')}, printer "
                 f"{manifest.get('printer', '')}, tolerance {manifest.get('tolerance_mm', '')} mm, "
                 f"design hash {str(manifest.get('content_hash', ''))[:12]}.")
        part_rows, check_names = [], []
        for part, info in manifest.get("parts", {}).items():
            for c in info.get("checks", {}):
                if c not in check_names:
                    check_names.append(c)
        for part, info in manifest.get("parts", {}).items():
            checks = info.get("checks", {})
            part_rows.append([part, info.get("material_name", info.get("material", "")),
                              info.get("volume_mm3"), info.get("triangle_count")]
                             + [("pass" if checks[c].get("passed") else "FAIL") if c in checks else "-"
                                for c in check_names])
        rep.table(["part", "material", "volume mm^3", "triangles"] + check_names, part_rows, text_cols=2)
        model = manifest.get("model", {})
        if model.get("design"):
            rep.table(["height", "design mm", "measured mm", "deviation mm"],
                      [[k, model["design"].get(k), model.get("measured", {}).get(k),
                        model.get("deviation", {}).get(k)] for k in model["design"]], text_cols=1)
        rep.table(["file", "part", "kind", "bytes", "sha256"],
                  [[name, f.get("part"), f.get("kind"), f.get("bytes"), str(f.get("sha256", ""))[:16]]
                   for name, f in sorted(files.items())], text_cols=3)
    return rep.write(out_dir)


def _controller_text(res: Any) -> str:
    c = res.controller_levels()
    if c.p_high_kpa is None or c.p_low_kpa is None:
        return (f"No controller levels: by {c.label} the two sections do not pump "
                "(no peristaltic sequence).")
    return (f"Controller: alternate the chamber pressure between {c.p_high_kpa:.4g} kPa and "
            f"{c.p_low_kpa:.4g} kPa (gauge), from {c.label}, the verdict the screen trusts; the "
            f"switching window widened by the safety factor {c.safety_factor:g}. The pump then "
            f"moves fluid {c.direction.replace('_', ' ')}.")


def _builder_page(rep: Report, res: Any, manifest: dict[str, Any] | None, folder: Path | None,
                  out_dir: Path) -> None:
    """The builder's page: controller levels, dimensioned sections, parts, printing, assembly."""
    from .builder import assembly_steps, bill_of_materials, cross_section_figure, print_guidance

    design = res.design
    rep.heading("Builder's page")
    rep.para(_controller_text(res))
    rep.image("cross_section.png", figure_png(cross_section_figure(design), dpi=110),
              "dimensioned cross-sections: z0, z_in, z_out, z1, magnets with pole direction, "
              "inlet, outlet and port")
    rep.heading("Bill of materials")
    rep.table(["item", "what", "quantity", "note"], bill_of_materials(design, manifest),
              text_cols=4)
    rep.heading("Print guidance (PreForm)")
    rep.para("Each STL is exported in the assembled frame, millimetres (x along the channel, z "
             "normal to the membrane), as PreForm imports it; rotate it as below before adding "
             "supports. Keep supports off the faces listed: they seal or locate.")
    rep.table(["part", "exported in", "orient in PreForm", "why", "keep supports off",
               "checks"], print_guidance(manifest), text_cols=6)
    rep.heading("Assembly")
    files = (manifest or {}).get("files", {})
    same = folder is not None and folder.resolve() == out_dir.resolve()
    for text, picture in assembly_steps():
        rep.para(text)
        if picture and picture.endswith(".svg") and picture in files and folder is not None \
                and (folder / picture).is_file():
            rep.svgs([(picture if same else f"preview_{picture}",
                       (folder / picture).read_text(encoding="utf-8"))], copy=not same)
        elif picture in ("section", "section_along"):
            rep.para("(see the cross-sections above: "
                     + ("the section across the channel for the magnet polarity)"
                        if picture == "section" else "the section along the channel for the "
                        "port, inlet and outlet)"))
