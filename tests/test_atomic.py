"""Atomic writes: whole file or none, ordinary permissions."""

from __future__ import annotations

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
