"""One design's export folder (exports/<name>/): where it goes and how it is written.

The folder is checked before any work (a safe name, under the exports root,
writable, room on the disk, not somebody else's folder) and written as one
unit: everything goes into a staging folder beside it, which is swapped in
at the end (`mehpp_cad.atomic.atomic_dir`). Relative paths (the default
`exports/`) are relative to the current directory.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path
from typing import Any

__all__ = ["EXPORTS_ROOT", "export_folder", "write_export", "say", "BUILD_BYTES", "REPORT_BYTES",
           "default_design"]

#: the default root of design exports, relative to the current directory
EXPORTS_ROOT = Path("exports")
#: disk room an export needs, with margin (the baseline's full export is 3.2 MB)
BUILD_BYTES = 30_000_000
REPORT_BYTES = 10_000_000
#: the design `mehpp run` uses when none is given
DEFAULT_DESIGN = Path("designs") / "baseline.toml"


def default_design() -> Path:
    """designs/baseline.toml of the current directory, else the one shipped beside the package."""
    if DEFAULT_DESIGN.is_file():
        return DEFAULT_DESIGN
    shipped = Path(__file__).resolve().parents[2] / DEFAULT_DESIGN
    return shipped if shipped.is_file() else DEFAULT_DESIGN


def say(message: str) -> None:
    """A progress line on stdout, shown at once."""
    print(message, flush=True)


def export_folder(name: str, out: str | None, need_bytes: int) -> Path:
    """--out, or EXPORTS_ROOT/<name>, checked before the work; BadInput names the cause."""
    from ..paths import check_replaceable, folder_under, preflight_folder

    if out:
        path, key = Path(out), "--out"
    else:
        path, key = folder_under(EXPORTS_ROOT, name, "name"), "name"
    preflight_folder(path, key, need_bytes)
    check_replaceable(path, key)
    return path.resolve()


def write_export(stage: Path, screen_result: Any | None = None, build_result: Any | None = None,
                 keep_from: Path | None = None, flow: Any = None) -> list[Path]:
    """Write an export into the staging folder; returns the files (paths in `stage`).

    build_result: a checked build (its files and manifest.json); keep_from: an
    earlier export whose build (the files its manifest lists) is carried over
    when only the report is renewed. The manifest then lists every other file. flow: the
    report's flow section (`report.flow_section.FlowReport`), None for none.
    """
    from ..atomic import atomic_write_text

    written: list[Path] = []
    if build_result is not None:
        from ..cad.build import write_build

        written += write_build(build_result, stage)
    elif keep_from is not None and (keep_from / "manifest.json").is_file():
        manifest = json.loads((keep_from / "manifest.json").read_text(encoding="utf-8"))
        for name in [*manifest.get("files", {}), "manifest.json"]:
            src = keep_from / name
            if src.is_file():
                shutil.copy2(src, stage / name)
                written.append(stage / name)
    if screen_result is not None:
        from ..report.design_report import write_design_report

        written.append(atomic_write_text(stage / "screen.json",
                                         json.dumps(screen_result.to_dict(), indent=2)))
        manifest_path = stage / "manifest.json"
        written += write_design_report(stage, screen_result,
                                       manifest_path if manifest_path.is_file() else None, flow=flow)
    if (stage / "manifest.json").is_file():
        from ..cad.build import record_extra_files

        record_extra_files(stage, [p.name for p in written])
    return sorted(set(written), key=lambda p: p.name)


def list_written(out: Path, written: list[Path]) -> None:
    """Every file of the export, one a line, with its size."""
    say(f"wrote {len(written)} files to {out}/:")
    for p in written:
        target = out / p.name
        size = target.stat().st_size if target.is_file() else 0
        say(f"  {p.name:<24} {size / 1e3:>10.1f} kB")
    sys.stdout.flush()
