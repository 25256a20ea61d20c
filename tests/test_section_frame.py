"""The frame section model against independent references: Timoshenko beam theory,
a unit-load (Castigliano) linear frame, a brute-force nonlinear strip BVP, its own
convergence rate, exact scalings and batching."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from mehpp_cad.design import load_design
from mehpp_cad.errors import BadInput
from mehpp_cad.membrane import bending_stiffness
from mehpp_cad.section import frame as fr
from mehpp_cad.section.frame import (AxialLaw, frame_deformed_midline, frame_section_curve,
                                     frame_section_curves)
from mehpp_cad.section.geometry import (CrossSection, MagnetInclusion, SectionGeometry, Support,
                                        section_geometry)

from conftest import DESIGNS

E, NU, K_SHEAR = 1.69e6, 0.49, 5.0 / 6.0


def strip(support: Support = Support.CLAMPED, b: float = 16e-3, t: float = 1.2e-3,
          h: float = 3.05e-3, magnet: MagnetInclusion | None = None) -> SectionGeometry:
    """A bare wall (no magnet) of the baseline's size; z0 at the wall's mid-line."""
    z0 = h + t / 2
    return SectionGeometry(cross_section=CrossSection.RECTANGULAR, support=support,
                           lumen_width=b, half_opening=h, thickness=t, z0=z0, z_in=z0 - h,
                           z_out=z0 + 1.5e-3, stop_height=h + t + 1.5e-3, side_clearance=0.5e-3,
                           youngs_modulus=E, poisson_ratio=NU, magnet=magnet)


def baseline(with_magnet: bool, support: Support = Support.FREE_TUBE) -> SectionGeometry:
    return section_geometry(load_design(DESIGNS / "baseline.toml"), with_magnet, support=support)


def shear_stiffness(t: float) -> float:
    return K_SHEAR * E / (2 * (1 + NU)) * t


# ------------------------------------------------------------------ (1) small-load limits

def test_clamped_strip_small_load_matches_timoshenko_beam_with_shear():
    g = strip()
    b, t = g.lumen_width, g.thickness
    d = bending_stiffness(E, t, NU)
    # clamped-clamped Timoshenko beam under uniform load: w = q b^4/(384 D) + q b^2/(8 kGt)
    k_ref = 1.0 / (b**4 / (384 * d) + b**2 / (8 * shear_stiffness(t)))
    delta = 1e-6 * t
    p = frame_section_curve(g, np.array([g.z0 - delta]), elements=40).p[0]
    # measured: 5.7e-4 (the h^2 discretisation error at 40 elements; thin-plate k is 10.6 % stiffer)
    assert p / delta == pytest.approx(k_ref, rel=2e-3)


def _frame_reference_stiffness(g: SectionGeometry, rigidity: float) -> float:
    """Independent linear frame: p / w of the quarter rectangular frame under uniform
    pressure by the unit-load method (Castigliano), with axial and shear flexibility.

    Quarter: A (mid-span, y = 0) -> C (corner, y = a) -> F (foot, z = 0) along the
    mid-lines; symmetry at A (u_y = 0, rotation 0; horizontal force H, moment M0)
    and F (u_z = 0, rotation 0; no horizontal force). Loads: p on the mid-lines
    plus the corner block's two t/2 overhangs, a force p t/2 inward and downward
    at C. The mid-lines inside the corner block (t/2 each side of C) are
    `rigidity` times stiffer (as the model's corner block). One redundant (M0)
    by dU/dM0 = 0; w = dU/dQ for a unit downward force at A reacted at F.
    """
    b, t, h = g.lumen_width, g.thickness, g.half_opening
    a, zc, p = b / 2 + t / 2, h + t / 2, 1.0
    pc = p * t / 2
    hh = p * (zc + t / 2)                      # horizontal force at A (y equilibrium)
    ei, ea, ga = bending_stiffness(E, t, NU), E * t / (1 - NU**2), shear_stiffness(t)
    xg, wg = np.polynomial.legendre.leggauss(8)

    def pieces():
        # (s-points, weights, M_p, N, V, m, n, v, stiffness factor) on each straight piece
        for lo, hi, kf in ((0.0, b / 2, 1.0), (b / 2, a, rigidity)):
            y = 0.5 * (hi - lo) * xg + 0.5 * (hi + lo)
            w = 0.5 * (hi - lo) * wg
            mp = p * y**2 / 2
            ry, rz = np.full_like(y, hh), -p * y    # resultant on [A, s]; tangent (1, 0)
            yield w, mp, ry, rz, y, 0.0, -1.0, kf, (1.0, 0.0)
        for lo, hi, kf in ((h, zc, rigidity), (0.0, h, 1.0)):
            z = 0.5 * (hi - lo) * xg + 0.5 * (hi + lo)
            w = 0.5 * (hi - lo) * wg
            dzc = zc - z
            mp = -dzc * hh + p * a**2 / 2 + dzc * pc + p * dzc**2 / 2
            ry, rz = hh - pc - p * dzc, np.full_like(z, -p * a - pc)
            yield w, mp, ry, rz, np.full_like(z, a), 0.0, -1.0, kf, (0.0, -1.0)

    num = den = 0.0
    for w, mp, *_, kf, _tn in pieces():
        num += np.sum(w * mp / (kf * ei))
        den += np.sum(w / (kf * ei))
    m0 = -num / den
    defl = 0.0
    for w, mp, ry, rz, m_q, qy, qz, kf, (tx, tz) in pieces():
        mm = m0 + mp
        n_act, v_act = ry * tx + rz * tz, -ry * tz + rz * tx
        n_q, v_q = qy * tx + qz * tz, -qy * tz + qz * tx
        defl += np.sum(w * (mm * m_q / (kf * ei) + n_act * n_q / (kf * ea) + v_act * v_q / (kf * ga)))
    return p / defl


@pytest.mark.parametrize("b, t, h", [(16e-3, 1.2e-3, 3.05e-3), (10e-3, 1.6e-3, 2.0e-3)])
def test_free_tube_small_load_matches_unit_load_frame(b, t, h):
    g = strip(Support.FREE_TUBE, b=b, t=t, h=h)
    k_ref = _frame_reference_stiffness(g, fr.CORNER_RIGIDITY)
    delta = 1e-6 * t
    p = frame_section_curve(g, np.array([g.z0 - delta]), elements=80).p[0]
    # measured: 2.7e-4 and 4.8e-4 at 80 elements (2.9e-3, 2.4e-3 at 24: h^2 discretisation)
    assert p / delta == pytest.approx(k_ref, rel=2e-3)


# ------------------------------------------------------------------ (2) large deflection

def _bvp_strip(g: SectionGeometry, p: float) -> float:
    """Mid-span deflection (m) of the clamped strip under follower pressure p by
    scipy's solve_bvp of the Reissner strip equations (linear stretching law),
    continuation in p. State (y, z, phi, Fy, Fz, M) along the half strip s in
    [0, b/2], in units of b and E (so the tolerances mean the same for every state).
    """
    b, t = g.lumen_width, g.thickness
    ei = bending_stiffness(E, t, NU) / (E * b**3)
    ea, ga = t / (1 - NU**2) / b, shear_stiffness(t) / (E * b)
    tau, zc = t / (2 * b), (g.half_opening + t / 2) / b

    def rhs(s, y, pp):
        _, _, phi, fy, fz, m = y
        c, sn = np.cos(phi), np.sin(phi)
        eps = (fy * c + fz * sn) / ea
        gam = (-fy * sn + fz * c) / ga
        kap = m / ei
        dy = (1 + eps) * c - gam * sn
        dz = (1 + eps) * sn + gam * c
        # pressure on the outer face, per reference length: p Rm(r' + tau d')
        qn = -(1 + eps - tau * kap) * pp          # along n = (-sin, cos)
        qt = gam * pp                              # along t = (cos, sin)
        qy, qz = -qn * sn + qt * c, qn * c + qt * sn
        return np.vstack([dy, dz, kap, -qy, -qz, -(dy * fz - dz * fy)])

    def bc(ya, yb):
        return np.array([ya[0], ya[2], ya[4], yb[0] - 0.5, yb[1] - zc, yb[2]])

    s = np.linspace(0, 0.5, 101)
    y = np.zeros((6, s.size))
    y[0], y[1] = s, zc
    for pp in np.linspace(p / 10, p, 10) / E:
        sol = solve_bvp(lambda s_, y_: rhs(s_, y_, pp), bc, s, y, tol=1e-8, max_nodes=20000)
        assert sol.success, sol.message
        s, y = sol.x, sol.y
    return (zc - float(y[1, 0])) * b


@pytest.mark.parametrize("p_kpa", [8.0, 25.0])
def test_clamped_strip_large_deflection_matches_bvp(p_kpa):
    g = strip()
    w = _bvp_strip(g, p_kpa * 1e3)
    assert w > (1.4 if p_kpa < 10 else 2.4) * g.thickness   # well past the linear range
    p = frame_section_curve(g, np.array([g.z0 - w]), elements=60, law=AxialLaw.LINEAR).p[0]
    # measured: 3.2e-5 (8 kPa, w = 1.5 t) and 8.1e-5 (25 kPa, w = 2.5 t) at 60 elements,
    # falling as h^2 (1.3e-4 / 3.2e-4 at 30 elements)
    assert p == pytest.approx(p_kpa * 1e3, rel=5e-4)


# ------------------------------------------------------------------ (3) convergence

@pytest.mark.parametrize("support", [Support.CLAMPED, Support.FREE_TUBE])
def test_element_convergence_is_second_order(support):
    g = strip(support)
    z = np.array([g.z0 - 2.0 * g.thickness])
    ps = [frame_section_curve(g, z, elements=n).p[0] for n in (20, 40, 80, 320)]
    errs = np.abs(np.array(ps[:3]) - ps[3])
    # measured ratios ~4 (h^2): assert the rate, not the constant
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.25)
    assert errs[1] / errs[2] == pytest.approx(4.0, rel=0.25)
    assert errs[1] / abs(ps[3]) < 3e-3


# ------------------------------------------------------------------ (4) exact scalings

def test_pressure_proportional_to_e_and_invariant_under_length_scaling():
    g = baseline(True)
    z = np.linspace(g.z_in, g.z_out, 7)
    f = np.linspace(2.0, -1.0, 7)                       # N/m, a made-up magnet force
    p = frame_section_curve(g, z, f).p
    g2 = dataclasses.replace(g, youngs_modulus=3 * g.youngs_modulus)
    assert np.allclose(frame_section_curve(g2, z, 3 * f).p, 3 * p, rtol=1e-9, atol=0)
    s = 2.5
    assert np.allclose(frame_section_curve(g.scaled(s), s * z, s * f).p, p, rtol=1e-9, atol=0)


# ------------------------------------------------------------------ (5) batching

def test_batch_equals_one_by_one():
    gs = [baseline(True), baseline(False), strip(), baseline(True, Support.CLAMPED),
          dataclasses.replace(baseline(True), thickness=1.5e-3, lumen_width=12e-3)]
    z = np.array([np.linspace(g.z_in, g.z_out, 9)[::-1] for g in gs])
    f = np.zeros_like(z)
    f[0] = np.linspace(-1.0, 3.0, 9)
    batch = frame_section_curves(gs, z, f)
    for i, g in enumerate(gs):
        one = frame_section_curves([g], z[i:i + 1], f[i:i + 1])
        # bitwise: a sweep's rows must not depend on the chunk they were screened in
        assert np.array_equal(batch[i], one[0])


def test_a_dense_path_stays_on_the_branch_a_sparse_one_follows():
    """A wide magnet (7.9 mm in a 15.4 mm lumen, the section bench's random2): sampled
    densely, the path once jumped at z = 5.52 mm to a branch with the side wall snapped
    inward (20 kPa where the FE has 0.6-2.7 kPa). An equilibrium on one branch does not
    depend on how densely the path to it is sampled."""
    g = section_geometry(load_design(DESIGNS / "baseline.toml"), True)
    g = dataclasses.replace(g, lumen_width=15.37e-3, thickness=1.022e-3, z0=5.779e-3, z_in=0.8445e-3,
                            half_opening=4.9345e-3, z_out=7.298e-3, stop_height=7.4755e-3,
                            magnet=MagnetInclusion(half_width=3.9495e-3, thickness=0.355e-3,
                                                   pocket_depth=0.355e-3, clearance=1e-4,
                                                   length=7.899e-3, pitch=9.899e-3))
    dense = np.linspace(5.685e-3, 2.135e-3, 23)
    force = lambda z: 21.4 - 28.6 * (5.685e-3 - z) / 3.55e-3           # N/m, about random2's
    p_dense = frame_section_curve(g, dense, force(dense)).p
    sparse = dense[[0, 11, 22]]
    p_sparse = frame_section_curve(g, sparse, force(sparse)).p
    assert np.allclose(p_dense[[0, 11, 22]], p_sparse, rtol=0.01)
    assert np.all(p_dense < 4e3)     # the FE's branch stays below 3.3 kPa over these heights


# ------------------------------------------------------------------ (6) sanity

def test_bare_free_tube_is_monotone_with_zero_at_z0():
    g = baseline(False)
    z = np.r_[np.linspace(g.z_in, g.z_out, 25), g.z0]
    p = frame_section_curve(g, z).p
    assert np.all(np.isfinite(p))
    assert p[-1] == pytest.approx(0.0, abs=1e-9)
    assert np.all(np.diff(p[:-1]) < 0)           # pressing in takes more pressure


def test_curves_are_finite_with_contact_and_magnet_force():
    g = baseline(True)
    z = np.linspace(g.z_in, g.z_out, 31)
    c = frame_section_curve(g, z, np.full(31, 4.0))
    assert np.all(np.isfinite(c.p)) and c.model == "frame"
    assert any("pocket wall" in n for n in c.notes)   # the clearance closes on the way in


def test_deformed_midline_starts_at_mid_span_and_ends_on_the_mirror_plane():
    g = baseline(True)
    y, z = frame_deformed_midline(g, g.z_in)
    assert y[0] == 0.0 and z[-1] == pytest.approx(0.0, abs=1e-12)
    assert z[0] == pytest.approx(g.z_in - (g.z0 - g.half_opening - g.thickness / 2), rel=1e-9)
    assert np.all(np.isfinite(y)) and np.all(np.isfinite(z))


def test_bad_input_raises():
    g = baseline(False)
    with pytest.raises(BadInput):
        frame_section_curves([g], np.array([1e-3, 2e-3]))
    with pytest.raises(BadInput):
        frame_section_curves([g], np.array([[np.nan]]))
    with pytest.raises(BadInput):
        frame_section_curve(dataclasses.replace(g, cross_section=CrossSection.CIRCULAR),
                            np.array([g.z0]))
    with pytest.raises(BadInput):
        frame_section_curve(g, np.array([g.z0]), elements=3)
    with pytest.raises(BadInput):
        frame_section_curve(g, np.array([g.z0]), np.array([1.0]))   # no magnet to pull
    assert math.isfinite(frame_section_curve(g, np.array([g.z0])).p[0])


def test_side_wall_stops_at_the_housing():
    g = dataclasses.replace(baseline(False), side_clearance=0.02e-3)
    z = np.array([g.z_in])
    p_free = frame_section_curve(baseline(False), z).p[0]
    p_held = frame_section_curve(g, z).p[0]
    # the housing pushes the bulging side wall in, which compresses the upper wall further:
    # measured 2.6 % less pressure at the closing travel
    assert abs(p_held / p_free - 1) > 0.01
    y, _ = frame_deformed_midline(g, g.z_in)
    # outer face within the housing up to the penalty's penetration (1e-3 of t)
    house = g.lumen_width / 2 + g.thickness + g.side_clearance
    assert np.max(y) + g.thickness / 2 < house + 1e-3 * g.thickness


def test_baseline_close_to_the_fe_reference():
    """Regression pin of the calibration: the FE's baseline curves (fe.py at its first
    commit, 4 Q2 elements through t, copied) are the data the three calibrated
    constants were fitted to, so this guards the fit, it does not validate it."""
    fe_kpa = {False: (1.916, 0.273, -1.512), True: (3.332, 0.339, -2.112)}  # z_in, z0 - 0.4 mm, z_out
    for mag, ref in fe_kpa.items():
        g = baseline(mag)
        z = np.array([g.z_in, np.linspace(g.z_in, g.z_out, 13)[7], g.z_out])
        p = frame_section_curve(g, z).p / 1e3
        # measured: +1.2 %, +0.1 %, -0.5 % (no magnet); +1.4 %, +1.8 %, -6.8 % (magnet: the
        # suction end is the model's worst point on the baseline, pinned at 3x)
        tol = np.array([0.04, 0.04, 0.04]) if not mag else np.array([0.06, 0.06, 0.2])
        assert np.all(np.abs(p / np.array(ref) - 1) < tol)
