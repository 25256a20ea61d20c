"""Where output may go: safe names, folders proven under their root, a writable disk.

A design or sweep name becomes one folder name under `exports/`, so it must
be one harmless path component on every common file system: not empty, no
separator, not `.` or `..`, no control character, none of the characters
Windows forbids (`< > : " / \\ | ? *`), no trailing dot or space, not a
Windows device name (CON, NUL, COM1 ...). Unicode letters are fine.
Everything here only checks; nothing is left behind.
"""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
import unicodedata
from pathlib import Path

from .errors import BadInput

__all__ = ["check_name", "folder_under", "preflight_folder", "preflight_file", "check_replaceable", "check_sweep_folder", "MAX_NAME_CHARS",
           "os_error_text", "EXPORT_MARKERS"]

#: longest accepted name (characters); file systems allow 255 bytes per component
MAX_NAME_CHARS = 80
_FORBIDDEN = set('<>:"/\\|?*')
_DEVICES = {"CON", "PRN", "AUX", "NUL", *(f"COM{i}" for i in range(1, 10)),
            *(f"LPT{i}" for i in range(1, 10))}


def check_name(key: str, value: object) -> str:
    """A name usable as one folder name anywhere; BadInput(key, value, rule) otherwise."""
    if not isinstance(value, str):
        raise BadInput(key, value, "must be a string")
    rule = None
    if not value.strip():
        rule = "must not be empty"
    elif value in (".", ".."):
        rule = "must not be '.' or '..'"
    elif len(value) > MAX_NAME_CHARS:
        rule = f"must be at most {MAX_NAME_CHARS} characters"
    elif not _FORBIDDEN.isdisjoint(value):
        bad = sorted({c for c in value if c in _FORBIDDEN})
        rule = f"must not contain {' '.join(repr(c) for c in bad)} (path separators and " \
               "characters Windows forbids)"
    elif not (value.isascii() and value.isprintable()) and any(unicodedata.category(c)[0] == "C" for c in value):
        # (printable ASCII holds no category-C character: the per-character test only for the rest)
        rule = "must not contain control or invisible format characters"
    elif value != value.strip() or value.endswith("."):
        rule = "must not begin or end with a space, or end with '.'"
    elif value.split(".")[0].upper() in _DEVICES:
        rule = "must not be a Windows device name (CON, PRN, AUX, NUL, COM1-9, LPT1-9)"
    if rule:
        raise BadInput(key, value, rule + "; it names the output folder")
    return value


def folder_under(root: str | Path, name: str, key: str = "name") -> Path:
    """root / name, proven to be a real folder (or nothing yet) directly under root."""
    check_name(key, name)
    root_r = Path(root).resolve()
    target = root_r / name
    if target.is_symlink():
        raise BadInput(key, name, f"{target} is a symbolic link; the output must be a real "
                       f"folder in {root_r}")
    if target.parent != root_r or target.name != name:  # pragma: no cover - check_name holds
        raise BadInput(key, name, f"the output folder would leave {root_r}")
    return target


def os_error_text(exc: OSError) -> str:
    """'path: reason' of a file-system error."""
    reason = exc.strerror or str(exc)
    return f"{exc.filename}: {reason}" if exc.filename else reason


def preflight_folder(path: str | Path, key: str, need_bytes: int = 0) -> Path:
    """Check, before any work, that `path` can become an output folder; returns it.

    BadInput(key, path, reason) when it (or a parent) is a file, when the
    nearest existing parent does not take new entries, or when its disk has
    less than need_bytes free. Leaves nothing behind (see `_writable_parent`).
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise BadInput(key, str(path), "exists and is not a folder")
    # the export is swapped in beside the target: its parent must take new entries
    _writable_parent(path, key, need_bytes)
    return path


def preflight_file(path: str | Path, key: str, need_bytes: int = 0) -> Path:
    """Check, before any work, that `path` can be written as an output file (a --plot PNG).

    The same checks as `preflight_folder` on the folder the file goes into (the
    atomic write makes its temporary file there), and `path` must not be a folder.
    """
    path = Path(path)
    if path.is_dir():
        raise BadInput(key, str(path), "is a folder; name the file to write")
    _writable_parent(path, key, need_bytes)
    return path


def _writable_parent(path: Path, key: str, need_bytes: int) -> Path:
    """The nearest existing folder above `path`, proven to take a new file; BadInput(key, path) if not.

    os.access is not enough: root passes it on /proc and on read-only mounts that
    refuse the write itself, so a probe file is made there and removed at once.
    """
    probe = path.parent
    while not probe.exists():
        if probe.is_symlink():
            raise BadInput(key, str(path), f"{probe} is a broken symbolic link")
        probe = probe.parent
    if not probe.is_dir():
        raise BadInput(key, str(path), f"{probe} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise BadInput(key, str(path), f"{probe} is not writable ({os.strerror(errno.EACCES)})")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".mehpp-probe-", dir=probe)
    except OSError as exc:
        raise BadInput(key, str(path), f"{probe} does not take new files "
                       f"({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(tmp)
    if need_bytes:
        free = shutil.disk_usage(probe).free
        if free < need_bytes:
            raise BadInput(key, str(path), f"the disk of {probe} has {free / 1e6:.1f} MB free; "
                           f"this output needs about {need_bytes / 1e6:.1f} MB")
    return probe


#: files that mark a folder as an mehpp export (a build or a design report)
EXPORT_MARKERS = ("manifest.json", "screen.json")


def check_replaceable(path: str | Path, key: str) -> None:
    """An output folder that is replaced whole must be new, empty or an earlier export.

    Guards against `--out ~/Documents`: a folder holding anything else (sub-folders,
    a sweep database, files but no export marker) is refused, never deleted.
    """
    path = Path(path)
    here = Path.cwd().resolve()
    if path.resolve() == here or path.resolve() in here.parents:
        raise BadInput(key, str(path), "is the current folder or contains it; an export "
                       "replaces its folder whole, so name a folder inside it")
    if not path.is_dir():
        return
    entries = list(path.iterdir())
    if not entries:
        return
    if any(e.is_dir() or e.is_symlink() for e in entries) \
            or not any((path / m).is_file() for m in EXPORT_MARKERS):
        raise BadInput(key, str(path), "is a folder that does not hold an mehpp export; an "
                       "export replaces its folder whole, so choose a new or empty folder")


def check_sweep_folder(path: str | Path, key: str) -> None:
    """A sweep's output folder must be new, empty or an earlier sweep's (it holds the sweep's
    database, sweep.store.DB_NAME).

    A sweep writes its database, CSV and report into the folder beside what is there, so a
    folder of the user's own files is refused (BadInput), never written into.
    """
    from .sweep.store import DB_NAME

    path = Path(path)
    if not path.is_dir() or not any(path.iterdir()):
        return
    if not (path / DB_NAME).is_file():
        raise BadInput(key, str(path), f"is a folder that does not hold an mehpp sweep output "
                       f"({DB_NAME}); a sweep writes its database, CSV and report there, so choose "
                       "a new or empty folder")
