"""Atomic writes: whole file or none, ordinary permissions."""

from __future__ import annotations

import errno
import os
import stat

import pytest

from mehpp_cad.atomic import atomic_write_bytes, atomic_write_text


def test_write_replaces_whole_file_with_plain_permissions(tmp_path):
    path = tmp_path / "sub" / "out.txt"
    atomic_write_text(path, "first")
    atomic_write_text(path, "second")
    assert path.read_text() == "second"
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask
    assert [p.name for p in path.parent.iterdir()] == ["out.txt"]


def test_failed_write_leaves_nothing(tmp_path):
    path = tmp_path / "out.bin"
    with pytest.raises(TypeError):
        atomic_write_bytes(path, object())  # type: ignore[arg-type]
    assert list(tmp_path.iterdir()) == []


def _disk_full(*a, **k):
    # what a full disk looks like at the write or the fsync: an errno and no file name
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_a_full_disk_names_the_file_it_could_not_write(tmp_path, monkeypatch):
    import mehpp_cad.atomic as atomic

    monkeypatch.setattr(atomic.os, "fsync", _disk_full)
    path = tmp_path / "out.json"
    with pytest.raises(OSError) as exc:
        atomic_write_text(path, "{}")
    assert exc.value.errno == errno.ENOSPC and exc.value.filename == str(path)
    assert list(tmp_path.iterdir()) == []


def test_a_failure_in_the_staging_folder_names_the_target_and_leaves_no_debris(tmp_path,
                                                                              monkeypatch):
    import mehpp_cad.atomic as atomic
    from mehpp_cad.atomic import atomic_dir

    target = tmp_path / "exports" / "x"
    with pytest.raises(OSError) as exc:
        with atomic_dir(target) as stage:
            atomic_write_text(stage / "a.txt", "fine")
            monkeypatch.setattr(atomic.os, "fsync", _disk_full)
            atomic_write_text(stage / "report.md", "no room")
    assert exc.value.filename == str(target / "report.md")
    assert list(tmp_path.iterdir()) == []   # exports/ was created by the call: removed again


def test_run_on_a_full_disk_is_exit_2_with_the_path(tmp_path, monkeypatch, capsys):
    """Issue 13: found by hand on a 12 MB tmpfs filled during the screen -- the message was
    'mehpp run: error: No space left on device', with no path."""
    import mehpp_cad.atomic as atomic
    import mehpp_cad.screen as screen_mod
    from mehpp_cad.cli import main

    from conftest import DESIGNS

    real = screen_mod.screen

    def screen_then_fill(*a, **k):
        result = real(*a, **k)
        monkeypatch.setattr(atomic.os, "fsync", _disk_full)   # the disk fills meanwhile
        return result

    monkeypatch.setattr(screen_mod, "screen", screen_then_fill)
    out = tmp_path / "o"
    assert main(["run", str(DESIGNS / "paper.toml"), "--out", str(out), "--no-build",
                 "--section", "frame"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"mehpp run: error: {out}/") and err.endswith(
        ": No space left on device\n"), err
    assert list(tmp_path.iterdir()) == []
