"""Shapes to bytes: binary STL (absolute tolerance, mm), STEP, SVG. No file is kept.

Everything is produced in memory (through a private temporary folder, since
the OCC writers want a path); the caller decides whether and where to write.
STEP headers carry a time stamp, which is replaced by a fixed one so that the
same design gives byte-identical STEP files too.
"""

from __future__ import annotations

import re
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    import cadquery as cq

__all__ = ["stl_bytes", "step_bytes", "assembly_step_bytes", "svg_bytes", "FIXED_STAMP",
           "ANGULAR_TOLERANCE"]

#: time stamp written into every STEP header (reproducible files)
FIXED_STAMP = "2000-01-01T00:00:00"
#: angular deflection of the tessellation (rad)
ANGULAR_TOLERANCE = 0.1
_STAMP = re.compile(rb"(FILE_NAME\('[^']*',')[^']*(')")
# OCC names each product with a per-process counter ("... translator 7.9 12")
_PRODUCT = re.compile(rb"'Open CASCADE STEP translator ([0-9.]+) [0-9]+'")


def stl_bytes(shape: "cq.Shape", tolerance_mm: float,
              angular_tolerance: float = ANGULAR_TOLERANCE) -> bytes:
    """Binary STL of a shape in mm, chord tolerance absolute in mm.

    The shape's cached triangulation is cleared first, so the tolerance asked
    for is the one used; meshing is serial for reproducible output.
    """
    from OCP.BRepTools import BRepTools

    BRepTools.Clean_s(shape.wrapped)
    with tempfile.TemporaryDirectory(prefix="mehpp-stl-") as tmp:
        path = Path(tmp) / "part.stl"
        ok = shape.exportStl(str(path), tolerance_mm, angular_tolerance, ascii=False,
                             relative=False, parallel=False)
        if not ok:
            raise RuntimeError("OCC STL writer failed")
        return path.read_bytes()


_NAUO = re.compile(rb"NEXT_ASSEMBLY_USAGE_OCCURRENCE\('[0-9]+'")
# OCC wraps entities at 80 columns with "\n" + indent, always after a delimiter
_WRAP = re.compile(rb"\r?\n[ ]+")


def _fix_stamp(data: bytes, name: str = "part") -> bytes:
    """Make a STEP file reproducible: fixed time stamp, no per-process counters."""
    data = _WRAP.sub(b"", data)
    data = _STAMP.sub(rb"\g<1>" + FIXED_STAMP.encode() + rb"\g<2>", data, count=1)
    data = _PRODUCT.sub(b"'" + name.encode() + b"'", data)
    counter = iter(range(1, 1 << 30))
    return _NAUO.sub(lambda m: b"NEXT_ASSEMBLY_USAGE_OCCURRENCE('%d'" % next(counter), data)


def step_bytes(shape: "cq.Shape", name: str = "part") -> bytes:
    """STEP (AP214) of one shape, mm, with a fixed header time stamp."""
    import cadquery as cq

    with tempfile.TemporaryDirectory(prefix="mehpp-step-") as tmp:
        path = Path(tmp) / "part.step"
        cq.exporters.export(shape, str(path), exportType="STEP")
        return _fix_stamp(path.read_bytes(), name)


def assembly_step_bytes(assy: "cq.Assembly") -> bytes:
    """STEP of an assembly (parts and magnets as separate, named, coloured bodies)."""
    with tempfile.TemporaryDirectory(prefix="mehpp-step-") as tmp:
        path = Path(tmp) / "assembly.step"
        assy.export(str(path), exportType="STEP")
        return _fix_stamp(path.read_bytes(), "assembly")


def svg_bytes(shape: "cq.Shape", projection: tuple[float, float, float] = (1.0, -1.6, 0.9)) -> bytes:
    """An isometric-ish SVG line drawing of a shape (hidden lines dashed)."""
    from cadquery.occ_impl.exporters.svg import getSVG

    svg = getSVG(shape, {"width": 800, "height": 500, "marginLeft": 20, "marginTop": 20,
                         "showAxes": True, "projectionDir": projection,
                         "strokeWidth": -1.0, "showHidden": True})
    return svg.encode("utf-8")
