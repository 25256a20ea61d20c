"""Property-based fuzz of design files through the command line (issue 13).

Generated designs: plausible ones (sizes drawn over their useful ranges) and
the baseline with one key pushed to 0, negative, NaN, inf, 1e308, a wrong
type or a huge string. `check`, `screen` and `run --no-build` must exit 0 or
2, never 1; write nothing on 2; print no traceback and no NaN. Commands run
in-process through `mehpp_cad.cli.main` (fast); under CI the examples are
derandomized like the suite's other hypothesis tests (conftest's profile).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import re
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mehpp_cad.cli import main
from mehpp_cad.design_schema import SCHEMA

from conftest import dump_toml, load_raw, set_dotted

KEYS = [(f"{t}.{s.name}" if t else s.name, s) for t, specs in SCHEMA.items() for s in specs]
BAD_VALUES = [0, 0.0, -1, -1.5, float("nan"), float("inf"), -float("inf"), 1e308, -1e308,
              "x", "", True, [1.0], [], {"a": 1}, "y" * 5000, 10**18, 1e-300]
_NAN = re.compile(r"\b(nan|inf|infinity)\b", re.I)


def _pushed():
    """The baseline with one key set to an extreme or wrong value (or its list's element)."""
    def build(key_spec, value, element):
        key, spec = key_spec
        raw = load_raw()
        if spec.kind == "floats" and element is not None and not isinstance(value, (list, dict)):
            current = list(_get(raw, key) or [3.0, 3.0, 1.0])
            current[element % len(current)] = value
            value = current
        return set_dotted(raw, key, value)

    return st.builds(build, st.sampled_from(KEYS), st.sampled_from(BAD_VALUES),
                     st.one_of(st.none(), st.integers(0, 2)))


def _get(raw, dotted):
    node = raw
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


@st.composite
def _plausible(draw):
    """Designs drawn over the useful range of the main sizes (most valid, some refused)."""
    f = lambda lo, hi: draw(st.floats(lo, hi))  # noqa: E731
    t = f(1.2, 3.0)
    h = f(0.3, t - 0.65)
    width = f(6.0, 40.0)
    shape = draw(st.sampled_from(["cuboid", "cylinder"]))
    side = f(1.0, min(12.0, width - 0.5))
    count = draw(st.integers(1, 4))
    grade = draw(st.sampled_from(["N35", "N42", "N52"]))
    size = [side, side, h] if shape == "cuboid" else [side, h]
    raw = load_raw()
    if shape == "cylinder" and draw(st.booleans()):
        raw = set_dotted(set_dotted(raw, "channel.cross_section", "circular"),
                         "channel.lumen_width_mm", None)
        width = None
    return _with(raw, {"channel.z0_mm": t + f(0.3, 6.0), "channel.membrane_thickness_mm": t,
                       "housing.stop_gap_mm": f(0.3, 4.0), "housing.skin_thickness_mm": f(0.4, 3.0),
                       "channel.lumen_width_mm": width, "channel.right_length_mm": f(20.0, 60.0),
                       "magnets.inner.size_mm": size, "magnets.outer.size_mm": size,
                       "magnets.inner.grade": grade, "magnets.outer.grade": grade,
                       "magnets.inner.count": count, "magnets.inner.shape": shape,
                       "magnets.outer.shape": shape,
                       "stiffness.youngs_modulus_mpa": draw(st.one_of(st.none(),
                                                                      st.floats(0.3, 20.0)))})


def _with(raw, values):
    for k, v in values.items():
        raw = set_dotted(raw, k, v)  # None removes the key
    raw["magnets"]["inner"].pop("pitch_mm", None)
    raw["magnets"]["outer"].pop("pitch_mm", None)
    return raw


def _cli(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _holds(raw, commands):
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        design = tmp / "d.toml"
        try:
            design.write_text(dump_toml(raw), encoding="utf-8")
        except UnicodeEncodeError:  # pragma: no cover - not a TOML the user could write
            return
        for argv in commands(design, tmp / "out"):
            code, out, err = _cli(argv)
            assert code in (0, 2), (argv[0], code, err)
            assert "Traceback" not in err and "internal error" not in err, err
            assert sorted(p.name for p in tmp.iterdir()) == (["d.toml", "out"] if code == 0
                                                             and argv[0] == "run" else ["d.toml"])
            if code == 2:
                assert err.count("\n") == 1 and ": error: " in err, err
                continue
            assert not _NAN.search(out.replace(raw.get("name", "") or "\0", "")), out
            if "--json" in argv:
                json.loads(out, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
            if argv[0] == "run":
                text = (tmp / "out" / "screen.json").read_text()
                json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
                # the report a person reads (report.html embeds three.js, whose code says NaN)
                report = (tmp / "out" / "report.md").read_text(encoding="utf-8")
                assert not _NAN.search(report.replace(raw.get("name", "") or "\0", "")), report
                for p in (tmp / "out").iterdir():
                    p.unlink()
                (tmp / "out").rmdir()


def _check_and_screen(design, out):
    return [["check", str(design)], ["screen", str(design), "--json"]]


def _run(design, out):
    # the frame: input robustness, not the FE's minute per generated design
    return [["run", str(design), "--no-build", "--out", str(out), "--section", "frame"]]


_FAST = settings(max_examples=40, deadline=None,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
_SLOW = settings(max_examples=6, deadline=None,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@_FAST
@given(_pushed())
def test_check_and_screen_on_pushed_keys(raw):
    _holds(raw, _check_and_screen)


@_FAST
@given(_plausible())
def test_check_and_screen_on_plausible_designs(raw):
    _holds(raw, _check_and_screen)


@_SLOW
@given(st.one_of(_pushed(), _plausible()))
def test_run_without_build_on_generated_designs(raw):
    _holds(raw, _run)


def test_every_bad_value_of_every_key_is_exit_0_or_2():
    """The exhaustive grid behind the fuzz: each key x each bad value, through check."""
    for key, spec in KEYS:
        for value in BAD_VALUES:
            raw = set_dotted(load_raw(), key, value)
            with tempfile.TemporaryDirectory() as tmp:
                design = Path(tmp) / "d.toml"
                design.write_text(dump_toml(raw), encoding="utf-8")
                code, out, err = _cli(["check", str(design)])
                assert code in (0, 2), (key, value, err)
                assert "Traceback" not in err
                if isinstance(value, float) and not math.isfinite(value) and code == 0:
                    raise AssertionError((key, value, out))


_BUILDS = settings(max_examples=2, deadline=None,
                   suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                          HealthCheck.data_too_large])


@_BUILDS
@given(_plausible())
def test_a_design_that_check_accepts_builds(raw):
    """Issue 13: `check` applies every rule `build` applies, so what it accepts builds
    (by hand at HEAD, 12 of 12 generated designs that check accepted built; ~10 s each)."""
    from hypothesis import assume

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        design = tmp / "d.toml"
        design.write_text(dump_toml(raw), encoding="utf-8")
        code, _, err = _cli(["check", str(design)])
        assume(code == 0)
        code, out, err = _cli(["build", str(design), "--out", str(tmp / "o"), "--formats", "stl"])
        assert code == 0, err
        assert err == "" and "checks passed" in out
