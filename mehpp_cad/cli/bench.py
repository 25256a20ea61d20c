"""`mehpp bench`: measure run time against error (medians of repeated runs)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import print_json


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    from ..bench import SUITES

    p = sub.add_parser(
        "bench",
        help="benchmark run time against error for every method",
        description="Benchmark the force methods, the design screen, the CAD build and the "
        "sweep: medians of repeated runs, errors against exact references. Writes a table "
        "(bench.md, bench.json) and log-log plots into --out.",
    )
    p.add_argument("--quick", action="store_true", help="fewer repeats and settings (about a minute)")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")
    p.add_argument("--out", default="exports/bench", help="output folder (default exports/bench)")
    p.add_argument("--suite", action="append", choices=sorted(SUITES),
                   help="run only this suite (repeatable; default: all)")
    p.add_argument("--readme", metavar="README.md",
                   help="also write each suite's summary into this file between its "
                   "<!-- bench:SUITE:start/end --> markers (the README's measured tables)")
    return p


def _markdown(result) -> str:
    from ..bench import rows_markdown

    lines = [f"### {result.name}", "", rows_markdown(result.columns, result.rows).rstrip("\n")]
    lines += [""] + [f"- {n}" for n in result.notes]
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    import json

    from ..atomic import atomic_write_text
    from ..bench import SUITES, load_suite

    from ..bench import replace_readme_block
    from ..errors import BadInput

    from ..paths import preflight_file, preflight_folder

    out = preflight_folder(args.out, "--out")   # before the minutes of measuring
    names = args.suite or list(SUITES)
    readme_text = None
    if args.readme:
        try:
            readme_text = Path(args.readme).read_text()
        except OSError as exc:
            raise BadInput("--readme", args.readme, f"cannot be read: {exc.strerror}") from None
        preflight_file(args.readme, "--readme")
        for name in names:  # fail before the minutes of measuring, not after
            suite = load_suite(name)
            if suite is not None and getattr(suite, "README_BLOCK", False):
                try:
                    replace_readme_block(readme_text, name, "")
                except KeyError as exc:
                    raise BadInput("--readme", args.readme, str(exc.args[0])) from None
    results = []
    for name in names:
        suite = load_suite(name)
        if suite is None:
            continue
        result = suite.run(quick=args.quick)
        results.append(result)
        if not args.json:
            print(_markdown(result))
    plots: list[str] = []
    for r in results:
        if r.plot is not None:
            plots += r.plot(str(out))
    payload = {r.name: {"columns": r.columns, "rows": r.rows, "notes": r.notes, **r.extra}
               for r in results}
    atomic_write_text(out / "bench.json", json.dumps(payload, indent=2))
    if readme_text is not None:
        # read again: the suites take minutes, and the file may have been edited meanwhile
        try:
            readme_text = Path(args.readme).read_text()
            for r in results:
                if r.readme is not None:
                    readme_text = replace_readme_block(readme_text, r.name, r.readme)
        except (OSError, KeyError) as exc:
            raise BadInput("--readme", args.readme, f"changed while the bench ran: {exc}") from None
        atomic_write_text(Path(args.readme), readme_text)
    atomic_write_text(out / "bench.md", "".join(_markdown(r) for r in results))
    if args.json:
        print_json(payload)
    else:
        print(f"wrote {out / 'bench.md'}, {out / 'bench.json'}" + (f", {', '.join(plots)}" if plots else ""))
    return 0
