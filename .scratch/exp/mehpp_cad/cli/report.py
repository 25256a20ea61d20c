"""`mehpp report DIR`: report.html (self-contained) and report.md for a sweep folder or a design."""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "report",
        help="write report.html and report.md for a sweep folder (or, with --design, one design)",
        description="Write DIR/report.html (images embedded, no network requests: opens "
        "offline) and DIR/report.md (images as sibling PNG files). DIR is a sweep output "
        "folder (results.sqlite); with --design FILE it is the folder for one design's "
        "report, which includes the part previews and 3-D view of DIR/manifest.json if a "
        "build is there.",
    )
    p.add_argument("dir", metavar="DIR", help="a sweep output folder, or the output folder with --design")
    p.add_argument("--design", metavar="FILE.toml", help="report on this design instead of a sweep")
    p.add_argument("--hifi", action="store_true", help="with --design: include the hi-fi loop")
    return p


def run(args: argparse.Namespace) -> int:
    from ..errors import BadInput

    out = Path(args.dir)
    if args.design:
        from ..atomic import atomic_dir
        from ..design import load_design
        from ..paths import check_replaceable, preflight_folder
        from ..screen import screen
        from ._export import REPORT_BYTES, write_export

        design = load_design(args.design)
        preflight_folder(out, "DIR", REPORT_BYTES)
        check_replaceable(out, "DIR")
        result = screen(design, hifi=args.hifi)
        # the folder is renewed whole: its build (what its manifest lists) is carried over
        with atomic_dir(out) as stage:
            paths = [out / p.name for p in write_export(stage, result, keep_from=out)]
    else:
        from ..report.sweep_report import write_sweep_report

        if not out.is_dir():
            raise BadInput("DIR", str(out), "is not a folder")
        paths = write_sweep_report(out)
    for p in paths:
        print(f"wrote {p}")
    return 0
