"""How the FE's continuation ends: a fold only with evidence, a Newton failure said as such.

Small meshes (2 elements through t, 1 for the labelling test): seconds each.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from mehpp_cad.section import CrossSection, MagnetInclusion, SectionGeometry, Support, section_geometry
from mehpp_cad.section import fe
from mehpp_cad.section.fe import FEMesh, PathEnd, fe_section_trace

DESIGNS = Path(__file__).resolve().parents[1] / "designs"
E, NU = 1.69e6, 0.49
T = 1.2e-3


def _too_strong_inward():
    """too_strong's right section, the heights from z0 down to z_in, with its magnet force."""
    from mehpp_cad.design import load_design
    from mehpp_cad.screen import magnet_curves
    from mehpp_cad.verdict import net_force_per_length

    d = load_design(DESIGNS / "too_strong.toml")
    c = magnet_curves(d)
    g = section_geometry(d, with_magnet=True)
    f = net_force_per_length(d, c.closing, c.opening)
    sel = c.z <= g.z0 + 1e-12
    return g, c.z[sel], f[sel]


def test_too_strong_inward_path_converges_with_the_smoothing():
    """too_strong's inward path at 2 elements through t (the pocket corner refined to 1/8 t, as the
    default mesh's) reaches z_in past the housing and pocket-wall contacts' onsets, on the branch
    the finer meshes find, and the pressures converge as the contacts' switch-on width goes to 0.

    Measured: max change over the path 1.2 % of max |p| between 1 % and 0.1 % of the clearance;
    p at z_in 2.389 kPa, against 2.430 kPa at 4 elements (refined corner) and 2.429 kPa at 6 (not
    refined): the FE's values, at meshes this test does not run. With the corner at 1/6 t here
    (pocket_refinement 3, its neighbours 3x larger) p at z_in is 0.46 kPa: the other branch."""
    g, z, f = _too_strong_inward()
    mesh = FEMesh(2, pocket_refinement=4)
    tr = fe_section_trace(g, z, f, mesh=mesh)
    assert np.all(tr.reached)
    assert tr.end("inward").kind is PathEnd.COMPLETE
    assert tr.p[np.argmin(z)] == pytest.approx(2430.0, rel=0.05)
    fine = fe_section_trace(g, z, f, mesh=mesh, smoothing=0.1 * fe.CONTACT_SMOOTHING)
    assert np.all(fine.reached)
    scale = np.max(np.abs(fine.p))
    assert np.max(np.abs(tr.p - fine.p)) / scale < 0.04


class _ArcSolver:
    """A stand-in for fe._Solver on a path with a known fold: p = u, z = 1 - (u - 1)^2 (units of t, mu).

    Displacement control (z given) has u = 1 - sqrt(1 - z) and no solution past the limit point
    z = 1, where dz/du = 0; stall_window: heights its Newton is made to fail to step into or across
    though the path goes on (a Newton failure of displacement control, which arc-length must pass).
    """

    stall_window = (2.0, 2.0)
    max_du = 1.0        #: a Newton correction larger than this is a failure (another branch)

    def __init__(self, m, lumen_p, follower):
        self.m = m
        self.last = 0.0
        self.free_u = np.zeros(1, int)    # pack = (u, p, z): fe._arc_weight gives (1, 1, 1)

    @staticmethod
    def z_of(u):
        return 1 - (u - 1) ** 2

    @staticmethod
    def dz_du(u):
        return -2 * (u - 1)

    def newton(self, s, fm):
        lo, hi = self.stall_window
        if min(self.last, s.z) < hi and max(self.last, s.z) > lo:
            return None
        self.last = s.z
        u = float(s.u[0])
        for _ in range(30):
            f, df = self.z_of(u) - s.z, self.dz_du(u)
            if df == 0:
                return None
            du = -f / df
            u += du
            if abs(du) > self.max_du:
                return None
            if abs(du) < 1e-12:
                return fe._State(s.z, np.array([u]), np.zeros(0), u, {})
        return None

    def pack(self, s):
        return np.array([s.u[0], s.p, s.z])

    def _unpack(self, y):
        return fe._State(float(y[2]), np.array([y[0]]), np.zeros(0), float(y[1]), {})

    def tangent(self, s, force_nd):
        u = float(s.u[0])
        t = np.cross([-1.0, 1.0, 0.0], [-self.dz_du(u), 0.0, 1.0])    # null vector of the path's Jacobian
        t = t / np.linalg.norm(t)
        return t if t[2] >= 0 else -t

    def path_tangent(self, s, prev, force_nd, weight):
        t = self.tangent(s, force_nd)
        t = t if t @ (weight * prev) > 0 else -t
        return t / np.sqrt(t @ (weight * t))

    def arc_newton(self, s, tan, ds, force_nd, weight=None):
        y0 = self.pack(s)
        y = y0 + ds * tan
        wt = tan if weight is None else tan * weight
        for _ in range(30):
            u, p, z = y
            r = np.array([p - u, z - self.z_of(u), wt @ (y - y0) - ds])
            jac = np.array([[-1.0, 1.0, 0.0], [-self.dz_du(u), 0.0, 1.0], wt])
            dy = np.linalg.solve(jac, -r)
            y = y + dy
            if np.max(np.abs(dy)) < 1e-12:
                self.last = float(y[2])
                return self._unpack(y)
        return None


class _SnapBackSolver(_ArcSolver):
    """A path that is an S in z: p = u, z = u^3 - 1.5 u^2 + 0.6 u. z rises to 0.0729 at u = 0.276,
    falls back to 0.0275 at u = 0.724 and rises again, passing 0.0729 at u = 0.946 (a snap-back:
    under a rising p the wall jumps from the first limit point to that height)."""

    max_du = 0.1

    @staticmethod
    def z_of(u):
        return u ** 3 - 1.5 * u ** 2 + 0.6 * u

    @staticmethod
    def dz_du(u):
        return 3 * u ** 2 - 3 * u + 0.6


def _fake_model():
    from types import SimpleNamespace

    return SimpleNamespace(dims=SimpleNamespace(z0=0.0, circular=False), n_u=1, n_q=0,
                           q_used=np.zeros(0, int))


def test_true_fold_is_labelled_a_fold(monkeypatch):
    """A path with a limit point in z at z = 1 (stand-in solver, exact): the outward branch ends
    there as a FOLD (the arc-length path turns back), at the turning point (z, p) = (1, 1): the
    vertex of z(p) through the states around the farthest one (the farthest alone is off by up
    to an arc step)."""
    monkeypatch.setattr(fe, "_Solver", _ArcSolver)
    targets = np.array([-0.2, 0.0, 0.25, 0.5, 0.75, 0.9, 0.98, 1.1, 1.3])
    states, _, ends = fe._trace(_fake_model(), targets, lambda z: 0.0, 0.0, True)
    kind, z_end, p_end, evidence = ends["outward"]
    assert kind is PathEnd.FOLD, evidence
    assert "turns back in z" in evidence
    # the stand-in's path is exactly a parabola z(p), so its vertex is exact (to rounding)
    assert z_end == pytest.approx(1.0, abs=1e-9)
    assert p_end == pytest.approx(1.0, abs=1e-6)
    assert sorted(states) == [-0.2, 0.0, 0.25, 0.5, 0.75, 0.9, 0.98]
    assert ends["inward"][0] is PathEnd.COMPLETE


def test_snap_back_is_passed_and_the_heights_take_their_first_arrival(monkeypatch):
    """An S-shaped path in z (stand-in solver, exact): the branch is not a fold; it completes, the
    snap-back stated, the heights before the turn on the first rise of the S and those beyond it
    on the last (p = u, the root of z(u) = z on that rise). Ending at the turn, as the FE did
    before, made too_strong's opening pressure move 16 % with the mesh."""
    monkeypatch.setattr(fe, "_Solver", _SnapBackSolver)
    targets = np.array([0.0, 0.02, 0.05, 0.07, 0.1, 0.2])
    states, _, ends = fe._trace(_fake_model(), targets, lambda z: 0.0, 0.0, True)
    kind, z_end, p_end, evidence = ends["outward"]
    assert kind is PathEnd.COMPLETE, evidence
    assert "snaps back" in evidence
    assert sorted(states) == list(targets)
    u_turn, u_back = (3 - np.sqrt(1.8)) / 6, (3 + np.sqrt(1.8)) / 6     # dz/du = 0
    for zt in targets[1:]:
        roots = np.roots([1.0, -1.5, 0.6, -zt])
        real = np.sort(roots[np.abs(roots.imag) < 1e-9].real)
        first = real[0] if zt < _SnapBackSolver.z_of(u_turn) else real[real > u_back][0]
        assert states[zt].p == pytest.approx(first, abs=1e-9), zt


def test_stall_of_displacement_control_is_passed(monkeypatch):
    """Where displacement control fails but the path goes on (forced in a window of heights), the
    arc-length probe carries it past and the branch completes, the stall stated."""
    monkeypatch.setattr(fe, "_Solver", _ArcSolver)
    monkeypatch.setattr(_ArcSolver, "stall_window", (0.3, 0.4))
    targets = np.array([0.0, 0.1, 0.2, 0.3, 0.5, 0.75, 0.9])
    states, _, ends = fe._trace(_fake_model(), targets, lambda z: 0.0, 0.0, True)
    kind, z_end, p_end, evidence = ends["outward"]
    assert kind is PathEnd.COMPLETE and "stalled" in evidence
    assert sorted(states) == list(targets)
    assert states[0.75].p == pytest.approx(1 - np.sqrt(0.25), abs=1e-9)     # u = p = 1 - sqrt(1 - z)


def test_too_strong_outward_fold_is_labelled_a_fold():
    """too_strong's outward path (the magnet pulled toward its outer magnet) ends at a fold before
    the stop, found by the arc-length probe at 2 and 4 elements through t (4.38 and 4.41 mm,
    z_out = 4.5 mm) and unchanged by the contact smoothing (regression pin of the fold's height)."""
    from mehpp_cad.design import load_design
    from mehpp_cad.screen import magnet_curves
    from mehpp_cad.verdict import net_force_per_length

    d = load_design(DESIGNS / "too_strong.toml")
    c = magnet_curves(d)
    g = section_geometry(d, with_magnet=True)
    f = net_force_per_length(d, c.closing, c.opening)
    sel = c.z >= g.z0 - 1e-12
    tr = fe_section_trace(g, c.z[sel], f[sel], mesh=FEMesh(2))
    end = tr.end("outward")
    assert end.kind is PathEnd.FOLD, end
    assert end.z == pytest.approx(4.3815e-3, abs=0.02e-3)
    assert any("FOLD" in n for n in tr.notes)


def _strip() -> SectionGeometry:
    h = 3.05e-3
    zm = h + T / 2
    return SectionGeometry(
        cross_section=CrossSection.RECTANGULAR, support=Support.CLAMPED, lumen_width=16e-3, half_opening=h,
        thickness=T, z0=zm, z_in=zm - h, z_out=zm + 1.5e-3, stop_height=h + T + 1.5e-3 + T / 2,
        side_clearance=1e-3, youngs_modulus=E, poisson_ratio=NU, magnet=None)


def test_persistent_newton_failure_is_not_called_a_fold(monkeypatch):
    """Where neither displacement nor arc-length control converges (forced here below a height),
    the branch ends as NEWTON_FAILURE, stated in the notes, never as a fold."""
    g = _strip()
    z_fail = (g.z0 - 0.3 * T) / T
    newton, arc = fe._Solver.newton, fe._Solver.arc_newton
    monkeypatch.setattr(fe._Solver, "newton", lambda self, s, fm: None if s.z < z_fail else newton(self, s, fm))
    monkeypatch.setattr(fe._Solver, "arc_newton",
                        lambda self, s, tan, ds, fn, w=None: (lambda r: None if r is None or r.z < z_fail else r)(
                            arc(self, s, tan, ds, fn, w)))
    z = g.z0 - T * np.array([0.1, 0.2, 0.5, 0.8])
    tr = fe_section_trace(g, z, mesh=FEMesh(1, 2.0))
    assert list(tr.reached) == [True, True, False, False]
    end = tr.end("inward")
    assert end.kind is PathEnd.NEWTON_FAILURE
    assert z_fail * T <= end.z < g.z0 - 0.2 * T
    assert any("NEWTON FAILURE" in n and "NOT shown to be a fold" in n for n in tr.notes)
    assert not any("FOLD" in n for n in tr.notes)


def test_smoothing_is_checked():
    from mehpp_cad.errors import BadInput

    with pytest.raises(BadInput):
        fe_section_trace(_strip(), np.array([_strip().z0]), smoothing=0.0)


def test_a_located_fold_ends_the_loop_whatever_the_height_grid():
    """too_strong at 2 elements through t: its right section's outward path folds at 4.417 mm, just
    past the grid height 4.415 mm. The verdict's loop ends at the fold's turning point (the FE's
    arc-length states around it), so its closing pressure hardly depends on the grid: on the full
    grid and on one without 4.415 mm (and every other height), with the same magnet force on both
    (interpolated from the coarser grid: removing heights also changes the force's
    interpolation, by 3 % of the fold's pressure here), the closing pressures are 50.72 and
    51.98 kPa (measured: 2.5 %, the turning point's interpolation from arc steps that fall
    differently). Ending at the last grid height, as before, the coarser grid would close at
    42.59 kPa (18 % low); dropping a fold 2.5 um past a grid height, as before, closed the full
    grid at 49.70 kPa."""
    from mehpp_cad.design import load_design
    from mehpp_cad.screen import magnet_curves
    from mehpp_cad.section.models import fe_mesh
    from mehpp_cad.verdict import section_verdict

    d = load_design(DESIGNS / "too_strong.toml")
    c = magnet_curves(d)
    coarse = np.r_[0:39:2, 40]
    closing = np.interp(c.z, c.z[coarse], c.closing[coarse])
    opening = np.interp(c.z, c.z[coarse], c.opening[coarse])
    closes, traced, last = [], [], []
    with fe_mesh(FEMesh(2)):
        for sel in (slice(None), coarse):
            v = section_verdict(d, c.z[sel], closing[sel], opening[sel], "fe")
            (z_fold, p_fold), = v.right_folds
            assert 4.40e-3 < z_fold < 4.43e-3
            assert v.right_range[1] == z_fold
            z_path, p_path = v.path("right")
            assert z_path[-1] == z_fold and p_path[-1] == p_fold
            assert z_path[-2] <= 4.33e-3 + 1e-12     # the height 2.5 um before the fold gave way
            assert any("turning point" in n for n in v.notes)
            closes.append(v.kpa(v.right.p_close))
            traced.append(v.kpa(v.right_loop.p_close))
            last.append(p_path[-2] / 1e3)
    assert closes[0] == pytest.approx(closes[1], rel=0.08)
    assert min(closes) > 1.12 * last[1]
    assert traced == pytest.approx(closes, rel=1e-9)      # the tracer runs on the same path
