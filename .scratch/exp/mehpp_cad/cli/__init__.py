"""The `mehpp` command line: a thin layer over the library.

Each sub-command lives in its own module with `add_parser(subparsers)` and
`run(args) -> int`; modules import their heavy dependencies inside `run`, so
`mehpp check` or `mehpp hysteresis` never load cadquery.

Exit codes: 0 ok, 2 bad input (one line on stderr, nothing written) or a
file-system situation of the user's (a full disk, a folder not writable: the
path and the reason), 1 internal error, 130 interrupted (Ctrl-C or SIGTERM
wherever it lands: in a library's import, in the work, after the last file).
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import errno
import importlib
import os
import signal
import sys
import threading
from typing import Iterator

from .. import __version__
from ..errors import BadInput

__all__ = ["main", "entry", "COMMANDS", "interrupts_held"]

#: errors of the user's file system (not of the tool): exit 2 with the path and reason
_USER_ERRNOS = {errno.EACCES, errno.EPERM, errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.ENOTDIR,
                errno.EISDIR, errno.EEXIST, errno.ENAMETOOLONG, errno.ENOENT, errno.ENOTEMPTY,
                errno.EFBIG, errno.EMFILE, errno.ELOOP, errno.EXDEV}

#: sub-command name -> module under mehpp_cad.cli
COMMANDS = {
    "run": "run_cmd",
    "check": "check",
    "hysteresis": "hysteresis",
    "force": "force",
    "screen": "screen",
    "section": "section",
    "simulate": "simulate",
    "yield": "yield_cmd",
    "optimize": "optimize",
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


class _Interrupts:
    """SIGINT/SIGTERM during a command: remembered, then raised as KeyboardInterrupt.

    Remembering matters because a library may turn the KeyboardInterrupt into
    something else (OCP's extension module reports "ImportError:
    initialization failed" when Ctrl-C lands in its import): any failure
    after an interrupt is reported as the interrupt.
    """

    def __init__(self) -> None:
        self.seen = False
        self.held = 0          # depth of interrupts_held() blocks
        self.pending = False   # an interrupt arrived inside one: raised at its end
        self.previous: dict[int, object] = {}

    def _handler(self, signum, frame) -> None:
        self.seen = True
        if self.held:
            self.pending = True
            return
        raise KeyboardInterrupt

    def _unraisable(self, info) -> None:
        # the KeyboardInterrupt may land in a weakref callback or a __del__ (seen: a Ctrl-C
        # just after the export, in WeakValueDictionary's remove), where Python can only
        # print it as "Exception ignored ... Traceback"; the command reports it as the
        # interrupt instead, so it is kept off stderr
        if issubclass(info.exc_type, KeyboardInterrupt):
            self.seen = True
            return
        self._previous_hook(info)

    def __enter__(self) -> "_Interrupts":
        global _ACTIVE
        self._outer, _ACTIVE = _ACTIVE, self
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self.previous[sig] = signal.signal(sig, self._handler)
        self._previous_hook = sys.unraisablehook
        sys.unraisablehook = self._unraisable
        return self

    def __exit__(self, *exc) -> None:
        global _ACTIVE
        _ACTIVE = self._outer
        for sig, old in self.previous.items():
            signal.signal(sig, old)  # type: ignore[arg-type]
        sys.unraisablehook = self._previous_hook


#: the running command's interrupt handler (None outside main())
_ACTIVE: _Interrupts | None = None


@contextlib.contextmanager
def interrupts_held() -> Iterator[None]:
    """Hold Ctrl-C and SIGTERM back during a block an exception would corrupt; the
    interrupt is raised (KeyboardInterrupt) when the block ends.

    For native imports that crash when interrupted: VTK's (cadquery imports it)
    segfaults (exit 139, no message) when Ctrl-C lands in it, found by hand at
    8 s into `mehpp run`. Python calls the handler in the main thread whichever
    thread received the signal, so the handler itself holds it back (blocking
    the signal with a mask would not: another thread may take it).
    """
    active = _ACTIVE
    if active is None:
        yield
        return
    active.held += 1
    try:
        yield
    finally:
        active.held -= 1
        if not active.held and active.pending:
            active.pending = False
            raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns the exit code (0, 1, 2 or 130)."""
    with _Interrupts() as seen:
        command = "mehpp"
        try:
            parser = build_parser()
            args = parser.parse_args(argv)
            command = f"mehpp {args.command}" if getattr(args, "command", None) else "mehpp"
            if not getattr(args, "_run", None):
                parser.print_help()
                return 2
            code = int(args._run(args) or 0)
        except SystemExit:  # argparse: --help (0) or a usage error (2)
            if seen.seen:
                return _interrupted(command)
            raise
        except KeyboardInterrupt:
            return _interrupted(command)
        except BadInput as exc:
            if seen.seen:
                return _interrupted(command)
            sys.stderr.write(f"{command}: error: {exc}\n")
            return 2
        except BrokenPipeError:  # pragma: no cover
            return 0
        except OSError as exc:
            if seen.seen:
                return _interrupted(command)
            if exc.errno in _USER_ERRNOS:
                from ..paths import os_error_text

                sys.stderr.write(f"{command}: error: {os_error_text(exc)}\n")
                return 2
            return _internal(command, exc)
        except Exception as exc:  # noqa: BLE001 - the CLI's last line of defence
            if seen.seen:
                return _interrupted(command)
            return _internal(command, exc)
        if seen.seen:  # an interrupt some library swallowed
            return _interrupted(command)
        return code


def _interrupted(command: str) -> int:
    sys.stderr.write(f"{command}: interrupted\n")
    return 130


def _internal(command: str, exc: BaseException) -> int:
    sys.stderr.write(f"{command}: internal error: {type(exc).__name__}: {exc}\n")
    return 1


def _late_interrupt(signum, frame) -> None:
    """Ctrl-C after the command finished (while Python shuts down): still 130, with a word."""
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        pass
    os.write(2, b"mehpp: interrupted\n")
    os._exit(130)


def entry() -> None:
    """The `mehpp` executable: main(), with interrupts before and after it exiting 130 too."""
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, _late_interrupt)
    code = main()
    if code == 130:
        # an interrupt may have left a library's objects half-built (OCC); their
        # destructors at interpreter shutdown are not worth a crash (once seen:
        # a segfault, exit 139, after Ctrl-C in the CAD build)
        _flush()
        os._exit(130)
    _exit_answering_interrupts(code)


def _flush() -> None:
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (BrokenPipeError, ValueError):  # pragma: no cover
        pass


def _exit_answering_interrupts(code: int) -> None:
    """Python's shutdown, up to the point where Ctrl-C would go unanswered, then exit.

    Python resets the signal handlers to the default before it tears the
    modules down, so a Ctrl-C landing there killed the process by the signal,
    with no message (issue 13: "exits -2 with no message" just after "wrote 18
    files"). The shutdown's real work is done here with the handler still in
    place -- non-daemon threads joined, atexit callbacks (Dask's client,
    multiprocessing) run, stdout flushed -- and the teardown, which only frees
    memory (every file is written, fsynced and closed by then), is skipped.
    """
    shutdown = getattr(threading, "_shutdown", None)
    if shutdown is not None:
        shutdown()
    atexit._run_exitfuncs()
    _flush()
    os._exit(code)
