"""Atomic output: a file appears whole or not at all.

Every writer in the project goes through these helpers: data is written to a
temporary file in the target folder, flushed, fsynced and renamed over the
target (rename is atomic on POSIX within one file system).

A folder of files that belong together (an export) is one unit too:
`atomic_dir` yields a staging folder beside the target and swaps it in by
rename, so a reader sees the old folder or the new one, never a mixture, and
an interrupted or failed run leaves the old one intact and no staging folder.
"""

from __future__ import annotations

import ctypes
import errno
import os
import shutil
import signal
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Iterator

__all__ = ["atomic_open", "atomic_write_bytes", "atomic_write_text", "atomic_dir",
           "STAGING_MARK"]

#: staging and retired folders are named .<target>.<mark>-<pid>-<random>
STAGING_MARK = ("staging", "old")


@contextmanager
def atomic_open(path: str | Path, mode: str = "wb", **kwargs) -> Iterator[IO]:
    """Open a temporary file next to `path` for writing; on success it replaces `path`.

    For writers that stream (a CSV of 20,000 rows) instead of holding the
    bytes. `mode` is "wb" or "w" (text; kwargs go to open, e.g. encoding).
    If the block raises, the temporary file is removed and `path` is untouched.
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"mode must be 'wb' or 'w'; instead received {mode!r}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        # the hidden temporary name means nothing to the user: name the file asked for
        raise OSError(exc.errno, exc.strerror, str(path)) from exc
    try:
        # mkstemp creates 0600; give the file the mode a plain open() would
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        if exc.filename is None or exc.filename == tmp:
            # a write or fsync that fails (a full disk) names no file, or the hidden temporary
            # one: the user needs the path
            raise OSError(exc.errno, exc.strerror, str(path)) from exc
        raise
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write bytes to path atomically; creates parent folders. Returns the path."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 text to path atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


@contextmanager
def atomic_dir(target: str | Path) -> Iterator[Path]:
    """Yield an empty staging folder beside `target`; on success it replaces `target` whole.

    The swap is one atomic exchange where Linux offers renameat2(RENAME_EXCHANGE),
    otherwise two renames a few microseconds apart; Ctrl-C is held back during
    the swap and delivered just after it. On any exception (KeyboardInterrupt
    included) the staging folder is removed, `target` is untouched and the
    parents this call created are removed again. Staging debris of dead
    processes (kill -9) beside `target` is cleared first.
    """
    target = Path(target)
    parent = target.parent
    created = _make_parents(parent)
    staging: Path | None = None
    try:
        _clear_stale(parent, target.name)
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.staging-{os.getpid()}-", dir=parent))
        os.chmod(staging, 0o777 & ~_umask())
        yield staging
        _fsync_dir(staging)
        with _sigint_held():
            _swap(staging, target)
    except BaseException as exc:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
        for d in reversed(created):
            try:
                d.rmdir()
            except OSError:
                break
        if staging is not None and isinstance(exc, OSError):
            _name_the_target(exc, staging, target)
        raise


def _name_the_target(exc: OSError, staging: Path, target: Path) -> None:
    """A failure inside the staging folder names the file of the target the user asked for
    (`exports/x/report.md: No space left on device`), not the hidden staging folder."""
    for attr in ("filename", "filename2"):
        name = getattr(exc, attr)
        if isinstance(name, str) and (name == str(staging) or name.startswith(f"{staging}{os.sep}")):
            setattr(exc, attr, str(target) + name[len(str(staging)):])


def _make_parents(parent: Path) -> list[Path]:
    missing = []
    p = parent
    while not p.exists():
        missing.append(p)
        p = p.parent
    created = []
    for d in reversed(missing):
        d.mkdir()
        created.append(d)
    return created


def _clear_stale(parent: Path, name: str) -> None:
    for entry in parent.glob(f".{name}.*-*-*"):
        mark, _, rest = entry.name[len(name) + 2:].partition("-")
        pid = rest.split("-", 1)[0]
        if mark in STAGING_MARK and pid.isdigit() and entry.is_dir() and not _alive(int(pid)):
            shutil.rmtree(entry, ignore_errors=True)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def _sigint_held() -> Iterator[None]:
    """Block SIGINT (and SIGTERM) in this thread; a pending one arrives after the block."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap two paths (Linux renameat2); False where unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):  # pragma: no cover - not glibc
        return False
    rc = fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):  # pragma: no cover - old kernel / FS
        return False
    raise OSError(err, os.strerror(err), str(b))


def _swap(staging: Path, target: Path) -> None:
    if not target.exists() and not target.is_symlink():
        os.rename(staging, target)
        return
    if _exchange(staging, target):
        shutil.rmtree(staging)  # now the old folder
        return
    old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-{os.getpid()}-", dir=target.parent))
    os.rmdir(old)
    os.rename(target, old)
    os.rename(staging, target)
    shutil.rmtree(old)

