"""The `mehpp` command line: a thin layer over the library.

Each sub-command lives in its own module with `add_parser(subparsers)` and
`run(args) -> int`; modules import their heavy dependencies inside `run`, so
`mehpp check` or `mehpp hysteresis` never load cadquery.

Exit codes: 0 ok, 2 bad input (one line on stderr, nothing written),
1 internal error.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .. import __version__
from ..errors import BadInput

__all__ = ["main", "COMMANDS"]

#: sub-command name -> module under mehpp_cad.cli
COMMANDS = {
    "run": "run_cmd",
    "check": "check",
    "hysteresis": "hysteresis",
    "force": "force",
    "screen": "screen",
    "section": "section",
    "simulate": "simulate",
    "build": "build",
    "sweep": "sweep",
    "report": "report",
    "bench": "bench",
}


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message} (see {self.prog} --help)\n")
        raise SystemExit(2)


def _available_commands() -> dict[str, object]:
    found = {}
    for name, module in COMMANDS.items():
        try:
            found[name] = importlib.import_module(f"{__name__}.{module}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{module}":
                raise
    return found


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="mehpp",
        description="Design magneto-elastic hysteresis peristaltic pumps: the p*(z) model, "
        "magnet forces, the design screen, printable parts and sweeps.",
    )
    parser.add_argument("--version", action="version", version=f"mehpp-cad {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, module in _available_commands().items():
        p = module.add_parser(sub)  # type: ignore[attr-defined]
        p.set_defaults(_run=module.run)  # type: ignore[attr-defined]
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 2
    try:
        return int(args._run(args) or 0)
    except BadInput as exc:
        sys.stderr.write(f"mehpp {args.command}: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"mehpp {args.command}: interrupted\n")
        return 130
    except BrokenPipeError:  # pragma: no cover
        return 0
    except Exception as exc:  # noqa: BLE001 - the CLI's last line of defence
        sys.stderr.write(f"mehpp {args.command}: internal error: {type(exc).__name__}: {exc}\n")
        return 1
