"""The wall's loss factor from a design (`wall_damping`): given, or fitted to a free decay.

Reference: a Kelvin-Voigt oscillator m x'' + c x' + k x = 0 integrated by scipy's
DOP853 (shares nothing with the fit), whose loss factor at its natural
frequency is eta = c omega_n / k by definition; its successive maxima are
read off the dense output where x' changes sign.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mehpp_cad.design import design_from_dict, load_design
from mehpp_cad.errors import BadInput
from mehpp_cad.wall_damping import (LossFactorSource, design_loss_factor, fit_free_decay,
                                    loss_factor_from_decrement)

from conftest import DESIGNS, load_raw, set_dotted


def _decay_peaks(zeta: float, n_peaks: int, f_n: float = 40.0) -> tuple[list[float], float]:
    """Successive maxima of a ringing Kelvin-Voigt oscillator (m = 1 kg) and its c omega_n / k."""
    w = 2 * math.pi * f_n
    k, c = w * w, 2 * zeta * w
    sol = solve_ivp(lambda t, y: [y[1], -c * y[1] - k * y[0]], (0, (n_peaks + 1) / f_n), [1.0, 0.0],
                    method="DOP853", rtol=1e-12, atol=1e-14, dense_output=True,
                    events=lambda t, y: y[1])
    times = [t for t in sol.t_events[0] if t > 0]
    peaks = [float(sol.sol(t)[0]) for t in times]
    maxima = [p for p in peaks if p > 0][:n_peaks]
    return maxima, c * w / k


@pytest.mark.parametrize("zeta", [0.005, 0.05, 0.3])
def test_a_free_decay_gives_the_oscillators_loss_factor(zeta):
    """The fit's eta against c omega_n / k of the oscillator that rang: agreement to 5e-12 relative
    (measured 4.1e-13 to 4.8e-13: the integrator's tolerance), the fit's residual 1.3e-12."""
    peaks, eta = _decay_peaks(zeta, 6)
    assert len(peaks) == 6
    fit = fit_free_decay(peaks)
    assert fit.source is LossFactorSource.FREE_DECAY and fit.peaks == 6
    assert fit.value == pytest.approx(eta, rel=5e-12)
    assert fit.max_rel_residual < 1e-11
    # light damping: eta is the decrement over pi (the textbook small-damping form), to O(delta^2)
    # (measured 1.25e-5 at zeta = 0.005)
    if zeta < 0.01:
        assert fit.value == pytest.approx(fit.log_decrement / math.pi, rel=1e-4)


def test_the_decrement_law_in_its_limits():
    """eta(delta) = 2 delta / sqrt(4 pi^2 + delta^2): delta / pi for small delta, 2 (critical
    damping, zeta = 1) as delta grows without bound."""
    assert loss_factor_from_decrement(1e-6) == pytest.approx(1e-6 / math.pi, rel=1e-12)
    assert loss_factor_from_decrement(1e6) == pytest.approx(2.0, rel=1e-10)
    assert loss_factor_from_decrement(2 * math.pi) == pytest.approx(math.sqrt(2.0), rel=1e-15)


def test_a_noisy_decay_is_fitted_over_all_its_peaks():
    """Peaks with 2 % scatter: the least-squares decrement over 12 peaks is within 0.5 % of the
    true one (measured 0.07 %), where the first and last alone give 0.56 % (seeded)."""
    rng = np.random.default_rng(4)
    delta = 0.3
    clean = np.exp(-delta * np.arange(12))
    noisy = clean * (1 + 0.02 * rng.uniform(-1, 1, 12))
    fit = fit_free_decay(noisy.tolist())
    assert fit.log_decrement == pytest.approx(delta, rel=5e-3)
    ends = math.log(noisy[0] / noisy[-1]) / 11
    assert abs(fit.log_decrement - delta) < abs(ends - delta)
    assert 0.005 < fit.max_rel_residual < 0.05   # measured 0.022: the scatter shows


def _with(**stiffness):
    raw = load_raw()
    for k, v in stiffness.items():
        raw = set_dotted(raw, f"stiffness.{k}", v)
    return design_from_dict(raw)


def test_a_design_gives_its_loss_factor_to_the_flow_and_an_option_overrides_it():
    from mehpp_cad.flow.api import design_verdict
    from mehpp_cad.flow.setup import FlowSettings, pump_model, wall_loss_factor

    peaks, eta = _decay_peaks(0.05, 5)
    decay = _with(decay_peaks_mm=peaks)
    decay_loss = design_loss_factor(decay).value
    given = _with(wall_loss_factor=decay_loss)
    assert decay_loss == pytest.approx(eta, rel=1e-9)
    base = load_design(DESIGNS / "baseline.toml")
    assert design_loss_factor(base).source is LossFactorSource.UNDAMPED and design_loss_factor(base).value == 0
    assert design_loss_factor(given).source is LossFactorSource.GIVEN
    verdict = design_verdict(base, None)
    s = FlowSettings(cells_left=1, cells_right=1)
    damping = {name: pump_model(d, verdict, s).wall_damping for name, d in
               (("base", base), ("decay", decay), ("given", given))}
    assert damping["base"] == 0.0 and damping["decay"] > 0 and damping["decay"] == damping["given"]
    # the settings' own value wins (simulate --wall-loss-factor, a sweep's [flow] table), 0 included
    assert pump_model(decay, verdict, FlowSettings(cells_left=1, cells_right=1, wall_loss_factor=0.0)
                      ).wall_damping == 0.0
    over = wall_loss_factor(decay, FlowSettings(wall_loss_factor=0.2))
    assert over.source is LossFactorSource.OVERRIDE and over.value == 0.2
    # c_w = eta k_w / (2 pi f): proportional to eta, inverse to the frequency
    s2 = FlowSettings(cells_left=1, cells_right=1, frequency=2.0)
    assert pump_model(given, verdict, s2).wall_damping == pytest.approx(damping["given"] / 2, rel=1e-12)


def test_a_design_without_the_keys_keeps_its_hash():
    """The keys came after designs' hashes were stored: unset, they leave the hash alone (the
    section bench's per-design error bars, written before them, still find the shipped designs);
    set, they are part of it."""
    from pathlib import Path

    import mehpp_cad.section as section

    text = (Path(section.__file__).parent / "bench_errors.json").read_text()
    for name in ("baseline", "paper", "too_strong"):
        assert load_design(DESIGNS / f"{name}.toml").content_hash in text
    base = load_design(DESIGNS / "baseline.toml").content_hash
    hashes = {base, _with(wall_loss_factor=0.1).content_hash, _with(wall_loss_factor=0.2).content_hash,
              _with(decay_peaks_mm=[1.0, 0.5]).content_hash}
    assert len(hashes) == 4


@pytest.mark.parametrize("stiffness, key, rule", [
    ({"decay_peaks_mm": [1.0]}, "stiffness.decay_peaks_mm", "needs at least 2"),
    ({"decay_peaks_mm": [1.0, 1.0]}, "stiffness.decay_peaks_mm", "must decrease strictly"),
    ({"decay_peaks_mm": [1.0, 0.0]}, "stiffness.decay_peaks_mm", "must be positive"),
    ({"wall_loss_factor": 10.5}, "stiffness.wall_loss_factor", "at most 10"),
    ({"wall_loss_factor": -0.1}, "stiffness.wall_loss_factor", "must not be negative"),
    ({"wall_loss_factor": 0.1, "decay_peaks_mm": [1.0, 0.5]}, "stiffness.wall_loss_factor", "not both"),
])
def test_bad_damping_keys_name_the_key_and_the_rule(stiffness, key, rule):
    with pytest.raises(BadInput) as exc:
        _with(**stiffness)
    assert exc.value.key == key and rule in exc.value.rule


def test_simulate_says_where_its_loss_factor_comes_from(write_design, capsys):
    from mehpp_cad.cli import main

    path = write_design(set_dotted(load_raw(), "stiffness.wall_loss_factor", 0.1))
    assert main(["simulate", str(path), "--tier", "quasi-static", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["wall_loss_factor"] == 0.1 and data["wall_loss_factor_source"] == "given"
    assert main(["simulate", str(path), "--tier", "quasi-static", "--json", "--wall-loss-factor", "0"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["wall_loss_factor"] == 0.0 and data["wall_loss_factor_source"] == "override"
    # the text names the fit's decrement where a free decay gave it
    path = write_design(set_dotted(load_raw(), "stiffness.decay_peaks_mm", [0.5, 0.25]), "decay")
    assert main(["simulate", str(path), "--tier", "quasi-static"]) == 0
    log2 = math.log(2)
    assert (f"wall loss factor {loss_factor_from_decrement(log2):.3g} (free decay of 2 peaks: log "
            f"decrement {log2:.3g}") in capsys.readouterr().out


def _sweep(tmp_path, base, values: str, extra: str, *options: str) -> int:
    """`mehpp sweep` into tmp_path/out of base with stiffness.wall_loss_factor over values (TOML)."""
    from mehpp_cad.cli import main

    spec = tmp_path / "eta.toml"
    spec.write_text(f'name = "eta"\nbase = "{base.as_posix()}"\n[vary]\n'
                    f'"stiffness.wall_loss_factor" = {values}\n{extra}')
    return main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--workers", "1", *options])


def test_a_sweep_over_the_designs_loss_factor_equals_simulate(tmp_path, capsys):
    """Varying stiffness.wall_loss_factor in a sweep (no [flow] loss factor: each design's own):
    each row's net volume is simulate's for that design, by a path that shares no state."""
    import csv

    from mehpp_cad.flow.api import Tier, simulate
    from mehpp_cad.flow.setup import FlowSettings

    assert _sweep(tmp_path, DESIGNS / "baseline.toml", "[0.0, 0.1]", '[flow]\ntier = "lumped"\n') == 0
    assert "flow (lumped tier, 1 Hz, wall loss factor each design's own)" in capsys.readouterr().out
    report = (tmp_path / "out" / "report.md").read_text()
    assert "wall loss factor each design's own, undamped unless it gives one" in report
    with (tmp_path / "out" / "results.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["stiffness.wall_loss_factor"]) for r in rows] == [0.0, 0.1]
    for r in rows:
        assert float(r["flow.wall_loss_factor"]) == float(r["stiffness.wall_loss_factor"])
        d = _with(wall_loss_factor=float(r["stiffness.wall_loss_factor"]))
        direct = simulate(d, FlowSettings(cells_left=1, cells_right=1), Tier.LUMPED).to_dict()
        assert float(r["flow.net_volume_ul"]) == pytest.approx(direct["net_volume_per_cycle_ul"], rel=1e-12)
        assert r["flow.periodicity"] == direct["periodicity"]
    assert rows[0]["flow.net_volume_ul"] != rows[1]["flow.net_volume_ul"]


from hypothesis import given, settings, strategies as st  # noqa: E402


@settings(max_examples=200, deadline=None)
@given(delta=st.floats(1e-9, 50.0), n=st.integers(2, 100), scale=st.floats(1e-6, 1e3))
def test_any_geometric_decay_gives_a_finite_loss_factor_below_two(delta, n, scale):
    """Exact peaks x_k = scale e^(-delta k), the whole range a design file allows (2-100 peaks):
    the decrement comes back (to 1e-9 absolute plus 1e-9 relative: the logs' rounding), eta is
    finite and in (0, 2), and the residual is at rounding."""
    peaks = (scale * np.exp(-delta * np.arange(n))).tolist()
    if not all(b < a for a, b in zip(peaks, peaks[1:])) or peaks[-1] < np.finfo(float).tiny:
        return   # rounding made two peaks equal, or the last is subnormal (e^-708: no measurement)
    fit = fit_free_decay(peaks)
    assert math.isfinite(fit.value) and 0 < fit.value < 2
    assert fit.log_decrement == pytest.approx(delta, rel=1e-9, abs=1e-9)
    assert fit.max_rel_residual < 1e-8


def test_a_sweep_whose_points_all_fail_says_why(tmp_path, capsys, write_design):
    """A base design with a free decay and a varied wall_loss_factor: the two keys may not go
    together, so every point is an error row; the summary names the commonest error line."""
    base = write_design(set_dotted(load_raw(), "stiffness.decay_peaks_mm", [0.5, 0.25]), "decay")
    assert _sweep(tmp_path, base, "[0.1, 0.1, 0.2]", "", "--no-report", "--quiet") == 0
    out = capsys.readouterr().out
    assert "3 points, 0 valid designs" in out and "3 errors" in out
    assert ("commonest error (2 of 3): stiffness.wall_loss_factor = 0.1: give either wall_loss_factor or "
            "decay_peaks_mm (which fits it), not both") in out
