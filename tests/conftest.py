"""Shared fixtures: design files as dicts, mutated and written to tmp files."""

from __future__ import annotations

import atexit
import copy
import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import settings

# CI explores the same examples every run (a red CI then means a real change);
# locally hypothesis keeps searching with fresh random examples.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

# the FE's disk store (section/fe_store.py) of this test session, never the user's: a test
# must compute what it checks (subprocesses inherit it)
_STORE = tempfile.mkdtemp(prefix="mehpp-test-store-")
os.environ["MEHPP_CACHE_DIR"] = _STORE
atexit.register(shutil.rmtree, _STORE, True)

ROOT = Path(__file__).resolve().parents[1]
DESIGNS = ROOT / "designs"


#: a small, valid rectangular design (3 x 3 x 1 mm N42 magnets) as a dict
SMALL_DESIGN = {
    "name": "x", "printer": "form4",
    "channel": {"cross_section": "rectangular", "lumen_width_mm": 10.0, "z0_mm": 4.0,
                "membrane_thickness_mm": 1.6, "left_length_mm": 20.0, "right_length_mm": 30.0},
    "magnets": {"inner": {"shape": "cuboid", "size_mm": [3.0, 3.0, 1.0], "grade": "N42",
                          "count": 4, "pitch_mm": 7.0},
                "outer": {"shape": "cuboid", "size_mm": [3.0, 3.0, 1.0], "grade": "N42"}},
    "housing": {"stop_gap_mm": 1.0, "skin_thickness_mm": 0.6},
}


def load_raw(name: str = "baseline") -> dict:
    """A design file's content as a plain dict."""
    return tomllib.loads((DESIGNS / f"{name}.toml").read_text())


def set_dotted(raw: dict, dotted: str, value) -> dict:
    """A deep copy of raw with one dotted key set (value None deletes it)."""
    out = copy.deepcopy(raw)
    node = out
    *parents, leaf = dotted.split(".")
    for part in parents:
        node = node.setdefault(part, {})
    if value is None:
        node.pop(leaf, None)
    else:
        node[leaf] = value
    return out


def dump_toml(raw: dict) -> str:
    """The package's TOML writer (tests write design files with it)."""
    from mehpp_cad.toml_files import dump_toml as dump

    return dump(raw)


@pytest.fixture
def write_design(tmp_path):
    """Write a design dict to a .toml file in tmp_path and return its path."""

    def _write(raw: dict, name: str = "candidate") -> Path:
        path = tmp_path / f"{name}.toml"
        path.write_text(dump_toml(raw))
        return path

    return _write


def circular_raw() -> dict:
    """The baseline with a circular lumen and magnets narrow enough for it."""
    raw = set_dotted(load_raw(), "channel.cross_section", "circular")
    raw = set_dotted(raw, "channel.lumen_width_mm", None)
    for role in ("inner", "outer"):
        raw = set_dotted(raw, f"magnets.{role}.size_mm", [4.0, 4.0, 0.5])
    return raw
