"""The FE section reference against plate theory, itself, and its invariances.

Small meshes (2 elements through t unless stated). References are
independent closed forms: the clamped strip with shear deformation (small
load) and Timoshenko & Woinowsky-Krieger's cylindrical bending with membrane
tension (large deflection), solved here from their beam-column equation.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from mehpp_cad.errors import BadInput
from mehpp_cad.section import CrossSection, SectionGeometry, Support, section_geometry
from mehpp_cad.section.fe import FEMesh, fe_convergence_study, fe_deformed_shape, fe_section_curve

E, NU = 1.69e6, 0.49
T = 1.2e-3
B = 16e-3
H = 3.05e-3


def strip(b: float = B, t: float = T, support: Support = Support.CLAMPED) -> SectionGeometry:
    """A wall without magnet, tracked at its mid-surface (so w is the plate's deflection)."""
    zm = H + t / 2
    return SectionGeometry(
        cross_section=CrossSection.RECTANGULAR, support=support, lumen_width=b, half_opening=H,
        thickness=t, z0=zm, z_in=zm - H, z_out=zm + 1.5e-3, stop_height=H + t + 1.5e-3 + t / 2,
        side_clearance=1e-3, youngs_modulus=E, poisson_ratio=NU, magnet=None)


def plate_d(t: float = T) -> float:
    return E * t ** 3 / (12 * (1 - NU ** 2))


def test_small_load_matches_plate_theory_with_shear():
    """w = q b^4 / (384 D) + q b^2 / (8 k G t), k = 5/6 (Timoshenko beam, plane strain D)."""
    g = strip()
    w = 0.005 * T
    c = fe_section_curve(g, np.array([g.z0 - w]), mesh=FEMesh(4, 1.0), error_estimate=False)
    shear = 5.0 / 6.0 * g.shear_modulus * T
    q_ref = w / (B ** 4 / (384 * plate_d()) + B ** 2 / (8 * shear))
    q_thin = w * 384 * plate_d() / B ** 4
    # measured: FE / reference = 1.029 (1.028 at 8 elements through t); FE / thin plate = 0.930,
    # i.e. thin-plate theory is 7.5 % stiff at b/t = 13.3
    assert c.p[0] == pytest.approx(q_ref, rel=0.1)
    assert 0.88 < c.p[0] / q_thin < 0.97


def twk_pressure(w: float, b: float, t: float) -> float:
    """Uniform load q giving mid-span deflection w of a strip with built-in, immovable edges.

    Timoshenko & Woinowsky-Krieger, Theory of Plates and Shells, sec. 3: the
    plate strip obeys D w'''' - S w'' = q with the membrane force S set by the
    stretch, S (1 - nu^2) b / (E t) = 1/2 int w'^2 dx; u = (b/2) sqrt(S/D).
    Solved here from the closed-form beam-column deflection (x from mid-span),
    w(x) = A + B cosh(k x) - q x^2 / (2 S), w = w' = 0 at x = b/2.
    """
    d = plate_d(t)

    def shape(u: float):
        s = 4 * u ** 2 * d / b ** 2
        k = 2 * u / b
        bb = b / (2 * s * k * math.sinh(u))            # per unit q
        slope = lambda x: bb * k * math.sinh(k * x) - x / s  # noqa: E731
        xg, wg = np.polynomial.legendre.leggauss(200)     # smooth integrand: Gauss is exact here
        xs = (xg + 1) * b / 4
        stretch = float(np.sum(wg * np.array([slope(x) ** 2 for x in xs])) * b / 4)  # half span
        # both halves: 1/2 * 2 * stretch * q^2 = S (1 - nu^2) b / (E t)
        q = math.sqrt(s * (1 - NU ** 2) * b / (E * t) / stretch)
        wmid = q * (b ** 2 / (8 * s) - bb * (math.cosh(u) - 1))
        return q, wmid

    u = brentq(lambda uu: shape(uu)[1] - w, 1e-3, 30.0, xtol=1e-14)
    q, _ = shape(u)
    # TWK's own closed form for the mid-span deflection: w = q b^4/(384 D) f1(u)
    f1 = 24 / u ** 4 * (u ** 2 / 2 + u / math.sinh(u) - u / math.tanh(u))
    assert q * b ** 4 / (384 * d) * f1 == pytest.approx(w, rel=1e-8)
    return q


def test_large_deflection_strip_matches_timoshenko():
    """Clamped thin strip (b/t = 53) at w = 1.5 t: membrane tension makes it 2.6x stiffer than linear.

    Thin on purpose: TWK is a thin-plate theory. On the baseline's b/t = 13.3 the FE is 25 %
    below TWK at 1.5 t (thick-wall effects, 9 % already at 0.3 t), converging to it as b/t grows:
    FE / TWK at w = 1.5 t is 0.75, 0.93, 0.993 at b/t = 13, 27, 53.
    """
    b = 64e-3
    g = strip(b=b)
    w = 1.5 * T
    c = fe_section_curve(g, np.array([g.z0 - w]), mesh=FEMesh(2, 4.0), error_estimate=False,
                         follower=False)
    q_twk = twk_pressure(w, b, T)
    q_lin = w * 384 * plate_d() / b ** 4
    assert q_twk > 2.5 * q_lin                     # the regime where the linear plate fails
    # measured: FE / TWK = 0.9927 (dead load, as TWK)
    assert c.p[0] == pytest.approx(q_twk, rel=0.03)


def test_mesh_convergence_decreases():
    """Two refinements (1, 2, 4 elements through t) of the magnet-free wall converge fast; the magnet
    section, whose pocket contact engages on the way in, converges more slowly but stays small."""
    free = section_geometry_baseline(False)
    z = np.array([free.z_in, free.z0 - 1.5e-3, free.z0 - 0.5e-3])
    res = fe_convergence_study(free, z, levels=(1, 2, 4))
    p = [r[3] for r in res]
    d1 = np.max(np.abs(p[1] - p[0]))
    d2 = np.max(np.abs(p[2] - p[1]))
    # measured (of max |p| = 1.92 kPa): d1 = 0.72 %, d2 = 0.084 % (ratio 0.12)
    assert d2 < 0.3 * d1
    assert d2 < 0.005 * np.max(np.abs(p[2]))
    assert [r[0] for r in res] == [1, 2, 4]
    assert res[0][1] < res[1][1] < res[2][1]
    mag = section_geometry_baseline(True)
    p = [r[3] for r in fe_convergence_study(mag, np.array([mag.z_in, mag.z0 - 1.5e-3]), levels=(2, 4))]
    # measured (of max |p| = 3.33 kPa): 0.56 % at z0 - 1.5 mm (the pocket wall pressing the magnet),
    # 0.03 % at z_in
    assert np.max(np.abs(p[1] - p[0])) < 0.02 * np.max(np.abs(p[1]))


def test_follower_vs_dead_load_at_large_deflection():
    """A thin strip is a membrane: under follower pressure it bends into a circular arc, which takes
    less pressure than the dead load's (near) parabola at the same sag. A brute-force extensible
    string (60 segments, both loads, solved by Newton) gives 1 - p_follower / p_dead = 1.49 % at
    sag / span = 0.1; bending reduces it (and reverses it on the thick baseline wall: pinned)."""
    def pair(b: float, w: float, aspect: float):
        g = dataclasses.replace(strip(b=b), half_opening=w + T, z0=w + 1.5 * T, z_in=0.5 * T,
                                z_out=w + 3 * T, stop_height=w + 5 * T)
        zz = np.array([g.z0 - w])
        fol = fe_section_curve(g, zz, mesh=FEMesh(2, aspect), error_estimate=False).p[0]
        dead = fe_section_curve(g, zz, mesh=FEMesh(2, aspect), error_estimate=False, follower=False).p[0]
        return 1 - fol / dead

    thin = pair(100 * T, 10 * T, 4.0)
    assert 0.0 < thin < 0.0149                     # measured 0.60 %
    # regression pin (this code): baseline wall b/t = 13.3 at 2 t of sag, follower 5.5 % stiffer
    assert pair(B, 2 * T, 2.0) == pytest.approx(-0.055, abs=0.01)


def section_geometry_baseline(with_magnet: bool, support: Support | None = None) -> SectionGeometry:
    from mehpp_cad.design import load_design
    from tests.conftest import DESIGNS

    return section_geometry(load_design(DESIGNS / "baseline.toml"), with_magnet, support=support)


def test_scaling_and_modulus():
    g = section_geometry_baseline(True)
    z = np.array([g.z_in, g.z0 - 0.8e-3, g.z0 + 0.5e-3])
    base = fe_section_curve(g, z, mesh=1, error_estimate=False).p
    big = fe_section_curve(g.scaled(3.7), 3.7 * z, mesh=1, error_estimate=False).p
    np.testing.assert_allclose(big, base, rtol=1e-9)
    stiff = dataclasses.replace(g, youngs_modulus=2.3 * g.youngs_modulus)
    np.testing.assert_allclose(fe_section_curve(stiff, z, mesh=1, error_estimate=False).p, 2.3 * base,
                               rtol=1e-12)


@pytest.mark.parametrize("with_magnet", [False, True])
def test_baseline_free_tube_curve(with_magnet):
    g = section_geometry_baseline(with_magnet)
    z = np.linspace(g.z_in, g.z_out, 9)
    z[np.argmin(np.abs(z - g.z0))] = g.z0
    z = np.sort(z)
    c = fe_section_curve(g, z[::-1], mesh=2)
    p = c.p[::-1]
    assert np.all(np.isfinite(p)) and c.model == "fe"
    assert np.all(np.diff(p) < 0)
    assert p[z == g.z0][0] == 0.0
    assert 0 < c.rel_error_estimate < 0.05
    # regression pin (this code, 2 elements through t): p(z_in) in kPa
    assert p[0] / 1e3 == pytest.approx(3.3 if with_magnet else 1.9, rel=0.1)


def test_deformed_shape_and_bad_input():
    g = section_geometry_baseline(True)
    s = fe_deformed_shape(g, g.z0 - 1e-3, 0.0, mesh=1)
    assert s.magnet is not None and len(s.silicone) == 1
    loop = s.silicone[0]
    assert np.allclose(loop[0], loop[-1]) and np.all(np.isfinite(loop))
    circ = dataclasses.replace(g, cross_section=CrossSection.CIRCULAR)
    with pytest.raises(BadInput):   # the baseline's 6 mm magnet's land is wider than a 6.1 mm lumen
        fe_section_curve(circ, np.array([g.z0]))
    with pytest.raises(BadInput):
        fe_section_curve(g, np.array([g.z_out + 1e-3]))


# the circular lumen's tests: test_section_fe_circular.py


def test_magnet_force_balanced_by_pressure_at_small_load():
    """Clamped strip held at z0 under a small outward magnet force f per length: a central line
    load and a uniform load give the same mid-span deflection when p = 2 f / b (clamped beam,
    b^3/192 vs b^4/384, and the shear terms b/4 vs b^2/8 have the same ratio). The magnet here
    is narrow (width b/10), so the load is nearly a line load."""
    from mehpp_cad.section import MagnetInclusion

    mag = MagnetInclusion(half_width=0.05 * B, thickness=0.25 * T, pocket_depth=0.25 * T,
                          clearance=0.05 * T, length=5e-3, pitch=8e-3)
    z0 = H + T - 0.125 * T
    g = dataclasses.replace(strip(), z0=z0, z_in=z0 - H, z_out=z0 + 1e-3, magnet=mag)
    f = 1e-4 * E * T                                 # N/m: a deflection of ~1e-3 t if free
    c = fe_section_curve(g, np.array([z0]), np.array([f]), mesh=FEMesh(2, 1.0), error_estimate=False)
    # measured: p b / (2 f) = 0.9916 (0.9913 at 2 elements through t; 1.038 for a b/25 magnet)
    assert c.p[0] * B / (2 * f) == pytest.approx(1.0, rel=0.05)


def test_no_state_at_all_is_nothing_reached_not_a_crash():
    # a path with no converged state (not even the first height) used to raise ValueError in argmin
    from mehpp_cad.section import fe

    g = strip(support=Support.FREE_TUBE)
    z = np.linspace(g.z_in, g.z0, 4)
    p, reached = fe._pressures({}, z, g)
    assert not reached.any() and np.all(p == 0.0)
