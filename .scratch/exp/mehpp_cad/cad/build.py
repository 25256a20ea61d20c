"""Build a design's printable parts: solids -> STL/STEP/SVG bytes -> checks -> manifest.

`build` works in memory and raises before anything is written: BadInput for
a design the parts cannot be made from, CheckFailed when a mesh check fails.
`write_build` then writes every file atomically, the manifest last.

Manifest (`manifest.json`): design name and content_hash, tool version,
tolerance; per part: material, volume_mm3 (CAD), bbox_mm, triangle_count,
check results, build_time_s (CAD + export); per file: part, kind, sha256,
bytes; `model`: the heights z0, z_in, z_out, z1 and the stop surface measured
on the meshes against the design's derived geometry.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import __version__
from ..design import Design
from ..errors import BadInput
from ..units import m_to_mm
from . import PART_MATERIAL_ROLE, PRINTABLE_PARTS, Layout, layout
from .checks import Passage, PartSpec, PocketSpec, Probe, load_mesh, run_checks

__all__ = ["BuildResult", "CheckFailed", "build", "write_build", "part_solids", "FORMATS",
           "ALL_PARTS", "DEFAULT_TOLERANCE_MM", "record_extra_files", "listed_files"]

FORMATS = ("stl", "step", "svg")
#: printable parts plus the assembly STEP
ALL_PARTS = PRINTABLE_PARTS + ("assembly",)
DEFAULT_TOLERANCE_MM = 0.01


class CheckFailed(Exception):
    """A mesh check failed on a part; nothing was written."""

    def __init__(self, part: str, check: str, detail: str):
        self.part, self.check, self.detail = part, check, detail
        super().__init__(f"part {part}: check {check} failed: {detail}")


@dataclass
class BuildResult:
    """Everything a build produced, in memory."""

    design: Design
    files: dict[str, bytes]           # file name -> bytes (manifest.json included)
    manifest: dict[str, Any]
    solids: dict[str, Any] = field(default_factory=dict)  # part -> cq.Solid


def part_solids(design: Design, parts: tuple[str, ...] = PRINTABLE_PARTS) -> dict[str, Any]:
    """The CadQuery solids of the requested printable parts (mm, assembled frame)."""
    from .housing import body_from_layout, cap_from_layout
    from .membrane import membrane_from_layout

    lay = layout(design)
    makers = {"membrane": lambda: membrane_from_layout(lay),
              "housing_body": lambda: body_from_layout(lay),
              "cap_inlet": lambda: cap_from_layout(lay, "inlet"),
              "cap_outlet": lambda: cap_from_layout(lay, "outlet")}
    return {p: makers[p]() for p in parts if p in makers}


def part_spec(design: Design, lay: Layout, part: str, cad_volume: float,
              tolerance: float) -> PartSpec:
    """The expectations a part's mesh is checked against (mm)."""
    role = PART_MATERIAL_ROLE[part]
    material = design.channel.material if role == "channel" else design.housing.material
    room = tuple(m_to_mm(v) for v in design.printer.build_volume)
    pockets = None
    probes: list[Probe] = []
    passages: list[Passage] = []
    xl = -lay.left / 2
    if part == "membrane":
        m = lay.inner
        pockets = PocketSpec("inner", m.xs, m.z, m.thickness, m.pocket, m.depth)
        high = lay.collar_half_height + 5
        probes = [Probe("outer_face_upper", (xl, 0, high), (0, 0, -1), lay.outer),
                  Probe("outer_face_lower", (xl, 0, -high), (0, 0, 1), -lay.outer)]
        for i, x in enumerate(m.xs, start=1):
            probes += [Probe(f"lumen_ceiling_{i}", (x, 0, 0), (0, 0, 1), lay.h),
                       Probe(f"lumen_floor_{i}", (x, 0, 0), (0, 0, -1), -lay.h)]
        passages = [Passage("lumen_end_to_end", (lay.x_min - 1, 0, 0), (1, 0, 0))]
    elif part == "housing_body":
        m = lay.outer_magnets
        pockets = PocketSpec("outer", m.xs, m.z, m.thickness, m.pocket, m.depth)
        probes = [Probe("stop_surface_upper", (xl, 0, 0), (0, 0, 1), lay.stop),
                  Probe("stop_surface_lower", (xl, 0, 0), (0, 0, -1), -lay.stop)]
        for i, x in enumerate(m.xs, start=1):
            probes.append(Probe(f"stop_surface_at_magnet_{i}", (x, 0, 0), (0, 0, 1), lay.stop))
        gap_y = (lay.tube_half_width + lay.chamber_half_width) / 2
        passages = [Passage("chamber_end_to_end", (lay.x_min - 1, 0, 0), (1, 0, 0)),
                    Passage("port_bore", (lay.port_x, gap_y, lay.port_z), (0, 1, 0))]
    else:
        s = -1.0 if part == "cap_inlet" else 1.0
        end = lay.x_min if part == "cap_inlet" else lay.x_max
        xp = end + s * lay.cap_plate / 2
        probes = [Probe("fluid_bore_top", (xp, 0, 0), (0, 0, 1), lay.fluid_bore / 2),
                  Probe("socket_ceiling", (end - s * lay.cap_socket / 2, 0, 0), (0, 0, 1),
                        lay.top + lay.bond_gap)]
        passages = [Passage("fluid_bore", (end - s * lay.cap_socket / 2, 0, 0), (s, 0, 0))]
    return PartSpec(part=part, cad_volume=cad_volume, min_wall=m_to_mm(material.min_wall),
                    build_volume=room, tolerance=tolerance, pockets=pockets, probes=tuple(probes),
                    passages=tuple(passages))


def _model_heights(lay: Layout, checks: dict[str, dict]) -> dict[str, Any]:
    """z0, z_in, z_out, z1 measured on the meshes vs the design (mm)."""
    out: dict[str, Any] = {"design": {"z0": lay.inner.z, "z_in": lay.z_in, "z_out": lay.z_out,
                                      "z1": lay.outer_magnets.z, "stop_surface": lay.stop}}
    meas: dict[str, float] = {}
    mem = checks.get("membrane", {}).get("geometry")
    body = checks.get("housing_body", {}).get("geometry")
    if mem is not None:
        up = [p for p in mem.value["inner_pockets"] if p["side"] == "upper"]
        if up:
            meas["z0"] = sum(p["magnet_centre_z"] for p in up) / len(up)
            # lumen closed: the magnet moves down by the lumen's half opening
            z_in = [p["magnet_centre_z"] - mem.value[f"lumen_ceiling_{i}"]
                    for i, p in enumerate(up, start=1) if mem.value.get(f"lumen_ceiling_{i}") is not None]
            if z_in:
                meas["z_in"] = sum(z_in) / len(z_in)
    if body is not None:
        up = [p for p in body.value["outer_pockets"] if p["side"] == "upper"]
        if up:
            meas["z1"] = sum(p["magnet_centre_z"] for p in up) / len(up)
        if body.value.get("stop_surface_upper") is not None:
            meas["stop_surface"] = body.value["stop_surface_upper"]
    if mem is not None and body is not None and "z0" in meas and "stop_surface" in meas \
            and mem.value.get("outer_face_upper") is not None:
        # membrane on the stop: its outer face travels stop - outer face
        meas["z_out"] = meas["z0"] + meas["stop_surface"] - mem.value["outer_face_upper"]
    out["measured"] = {k: round(v, 6) for k, v in meas.items()}
    out["deviation"] = {k: round(v - out["design"][k], 6) for k, v in meas.items()}
    return out


def build(design: Design, parts: tuple[str, ...] | None = None,
          formats: tuple[str, ...] = FORMATS,
          tolerance_mm: float = DEFAULT_TOLERANCE_MM) -> BuildResult:
    """Build, export and check in memory; raises BadInput or CheckFailed, writes nothing."""
    from .assembly import ASSEMBLY_STEPS, POLARITY, assembly
    from .export import assembly_step_bytes, step_bytes, stl_bytes, svg_bytes

    t_start = time.perf_counter()
    parts = ALL_PARTS if parts is None else tuple(parts)
    for p in parts:
        if p not in ALL_PARTS:
            raise BadInput("--parts", p, f"unknown part; choose from {', '.join(ALL_PARTS)}")
    for f in formats:
        if f not in FORMATS:
            raise BadInput("--formats", f, f"unknown format; choose from {', '.join(FORMATS)}")
    if not tolerance_mm > 0:
        raise BadInput("--tolerance-mm", tolerance_mm, "must be positive")
    lay = layout(design)
    printable = tuple(p for p in PRINTABLE_PARTS if p in parts)
    files: dict[str, bytes] = {}
    info: dict[str, dict[str, Any]] = {}
    results: dict[str, dict] = {}
    solids: dict[str, Any] = {}
    file_part: dict[str, tuple[str, str]] = {}
    for part in printable:
        t0 = time.perf_counter()
        solid = part_solids(design, (part,))[part]
        if not solid.isValid():
            raise CheckFailed(part, "valid_solid", "CadQuery solid is not valid")
        solids[part] = solid
        stl = stl_bytes(solid, tolerance_mm)
        blobs = {}
        if "stl" in formats:
            blobs[f"{part}.stl"] = ("stl", stl)
        if "step" in formats:
            blobs[f"{part}.step"] = ("step", step_bytes(solid, part))
        if "svg" in formats:
            blobs[f"{part}.svg"] = ("svg", svg_bytes(solid))
        t_cad = time.perf_counter() - t0
        volume = float(solid.Volume())
        mesh = load_mesh(stl)
        spec = part_spec(design, lay, part, volume, tolerance_mm)
        res = run_checks(mesh, spec)
        results[part] = res
        for name, r in res.items():
            if not r.passed:
                raise CheckFailed(part, name, r.detail)
        bb = solid.BoundingBox()
        role = PART_MATERIAL_ROLE[part]
        material = design.channel.material if role == "channel" else design.housing.material
        info[part] = {
            "material": material.key,
            "material_name": material.name,
            "volume_mm3": round(volume, 4),
            "bbox_mm": [[round(bb.xmin, 4), round(bb.ymin, 4), round(bb.zmin, 4)],
                        [round(bb.xmax, 4), round(bb.ymax, 4), round(bb.zmax, 4)]],
            "triangle_count": int(len(mesh.faces)),
            "checks": {k: v.as_dict() for k, v in res.items()},
            "build_time_s": round(t_cad, 4),
            "check_time_s": round(time.perf_counter() - t0 - t_cad, 4),
        }
        for fname, (kind, data) in blobs.items():
            files[fname] = data
            file_part[fname] = (part, kind)
    if "assembly" in parts and "step" in formats:
        t0 = time.perf_counter()
        everything = {**solids, **part_solids(design, tuple(p for p in PRINTABLE_PARTS
                                                            if p not in solids))}
        ordered = {p: everything[p] for p in PRINTABLE_PARTS}
        files["assembly.step"] = assembly_step_bytes(assembly(design, ordered))
        file_part["assembly.step"] = ("assembly", "step")
        info["assembly"] = {"material": "mixed", "build_time_s": round(time.perf_counter() - t0, 4),
                            "magnets": 4 * design.inner.count, "order": list(ASSEMBLY_STEPS),
                            "polarity": POLARITY}
    model = _model_heights(lay, results)
    tol = tolerance_mm + 1e-5
    bad = {k: v for k, v in model["deviation"].items() if abs(v) > tol}
    model["passed"] = not bad
    if bad:
        raise CheckFailed("assembly", "model_consistency",
                          ", ".join(f"{k} off by {v:+.4f} mm" for k, v in bad.items()))
    manifest = {
        "design": design.name,
        "content_hash": design.content_hash,
        "tool": "mehpp-cad",
        "tool_version": __version__,
        "printer": design.printer.key,
        "tolerance_mm": tolerance_mm,
        "angular_tolerance_rad": 0.1,
        "frame": "mm, assembled position: x along the channel (0 = left/right section "
                 "boundary, inlet at x < 0), z normal to the membrane (0 = mid-plane)",
        "parts": info,
        "files": {name: {"part": file_part[name][0], "kind": file_part[name][1],
                         "sha256": hashlib.sha256(data).hexdigest(), "bytes": len(data),
                         **({k: info[file_part[name][0]][k] for k in
                             ("material", "volume_mm3", "bbox_mm", "triangle_count",
                              "build_time_s")}
                            if file_part[name][0] in PRINTABLE_PARTS else {}),
                         **({"checks": {k: v["passed"] for k, v in
                                        info[file_part[name][0]]["checks"].items()}}
                            if file_part[name][0] in PRINTABLE_PARTS else {})}
                  for name, data in sorted(files.items())},
        "model": model,
        "build_time_s": round(time.perf_counter() - t_start, 4),
    }
    files["manifest.json"] = (json.dumps(manifest, indent=2, sort_keys=False) + "\n").encode()
    return BuildResult(design=design, files=files, manifest=manifest, solids=solids)


def record_extra_files(folder: str | Path, names: list[str]) -> None:
    """List the export's other files (screen.json, the report) in folder/manifest.json.

    So that the folder holds exactly what its manifest lists: `files` (the
    build), `extra_files` (name -> kind, bytes, sha256) and manifest.json.
    """
    from ..atomic import atomic_write_text

    folder = Path(folder)
    path = folder / "manifest.json"
    manifest = json.loads(path.read_text(encoding="utf-8"))
    extra = dict(manifest.get("extra_files", {}))
    for name in names:
        if name == "manifest.json" or name in manifest["files"]:
            continue
        data = (folder / name).read_bytes()
        extra[name] = {"kind": Path(name).suffix.lstrip("."), "bytes": len(data),
                       "sha256": hashlib.sha256(data).hexdigest()}
    manifest["extra_files"] = dict(sorted(extra.items()))
    atomic_write_text(path, json.dumps(manifest, indent=2, sort_keys=False) + "\n")


def listed_files(manifest: dict[str, Any]) -> set[str]:
    """Every file name a manifest accounts for (itself included)."""
    return set(manifest.get("files", {})) | set(manifest.get("extra_files", {})) | {"manifest.json"}


def write_build(result: BuildResult, out_dir: str | Path) -> list[Path]:
    """Write a checked build into out_dir, each file atomically, the manifest last.

    out_dir is normally a fresh staging folder (`mehpp_cad.atomic.atomic_dir`),
    so that the export appears whole and holds nothing its manifest omits.
    """
    from ..atomic import atomic_write_bytes

    out_dir = Path(out_dir)
    written = []
    for name, data in result.files.items():
        if name != "manifest.json":
            written.append(atomic_write_bytes(out_dir / name, data))
    written.append(atomic_write_bytes(out_dir / "manifest.json", result.files["manifest.json"]))
    return written
