"""The FE section reference for the circular lumen (a ring; the land section with its magnet).

Small meshes (1-2 elements through t). References: the Lame solution of a
thick ring under uniform external pressure (plane strain; small load), the
thin-ring buckling pressure 3 D / R^3, and the model's exact invariances.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mehpp_cad.section import CrossSection, MagnetInclusion, SectionGeometry, Support
from mehpp_cad.section import fe
from mehpp_cad.section.fe import FEMesh, PathEnd, fe_section_trace

E, NU = 1.69e6, 0.49
T = 1.2e-3


def ring(h: float, t: float = T, magnet: MagnetInclusion | None = None,
         land: float | None = None, z0: float | None = None) -> SectionGeometry:
    """A circular tube of inner radius h, tracked at the crown's mid-wall (or at z0)."""
    z0 = h + t / 2 if z0 is None else z0
    return SectionGeometry(
        cross_section=CrossSection.CIRCULAR, support=Support.FREE_TUBE, lumen_width=2 * h,
        half_opening=h, thickness=t, z0=z0, z_in=z0 - h, z_out=z0 + 1.5e-3,
        stop_height=h + t + 1.5e-3, side_clearance=5e-3, youngs_modulus=E, poisson_ratio=NU,
        magnet=magnet, land_half_width=land)


def land_section() -> SectionGeometry:
    """The right section of a circular tube (h = 3.05 mm, t = 1.2 mm): a 3 x 0.5 mm magnet flush in
    its pocket (0.1 mm clearance) in a flat land 5 mm wide over the crown."""
    mag = MagnetInclusion(half_width=1.5e-3, thickness=0.5e-3, pocket_depth=0.5e-3, clearance=0.1e-3,
                          length=3e-3, pitch=8e-3)
    h = 3.05e-3
    return ring(h, magnet=mag, land=2.5e-3, z0=h + T - 0.25e-3)


def lame_pressure(w: float, g: SectionGeometry) -> float:
    """External pressure giving the inward radial displacement w at the mid-wall radius R of a ring
    (inner radius a, outer b) in plane strain, lumen unloaded (Lame: u = A r + B / r)."""
    a, b = g.half_opening, g.half_opening + g.thickness
    mu = g.shear_modulus
    lam = 2 * mu * NU / (1 - 2 * NU)
    r = a + g.thickness / 2
    # per unit pressure: sigma_rr(a) = 0, sigma_rr(b) = -p
    bb = -1.0 / (2 * mu * (1 / a ** 2 - 1 / b ** 2))
    aa = mu * bb / ((lam + mu) * a ** 2)
    return w / -(aa * r + bb / r)


@pytest.mark.parametrize("h", [10 * T, 3.05e-3])
def test_small_load_is_lame_radial_compression(h, monkeypatch):
    """A perfect ring (no ovality seed) under a small pressure compresses radially as Lame's thick
    cylinder: thin ring (t/R = 0.095) and the thick ring of the example tube (t/R = 0.33)."""
    monkeypatch.setattr(fe, "OVALITY", 0.0)
    g = ring(h)
    w = 1e-3 * T
    tr = fe_section_trace(g, np.array([g.z0 - w]), mesh=FEMesh(2, 1.0))
    # measured: FE / Lame = 1.0006 (thin ring), 1.0049 (thick ring); at 4 elements through t
    # 1.0003, 1.0019 (the mesh error)
    assert tr.p[0] == pytest.approx(lame_pressure(w, g), rel=0.02)


def test_thin_ring_buckles_at_ring_pressure():
    """A thin ring (t/R = 0.095), seeded with the 1 % of t ovality, under follower pressure flattens
    at the ring buckling pressure 3 D / R^3 (Timoshenko & Gere, Theory of Elastic Stability, sec. 7.4)
    and stiffens after it (Flaherty, Keller & Rubinow 1972)."""
    h = 10 * T
    g = ring(h)
    r = h + T / 2
    d = E * T ** 3 / (12 * (1 - NU ** 2))
    p_cr = 3 * d / r ** 3
    z = g.z0 - r * np.array([0.2, 0.1])
    tr = fe_section_trace(g, z, mesh=FEMesh(2, 2.0))
    assert tr.reached.all()
    p = tr.p[::-1] / p_cr
    # measured: 1.0052 and 1.0277 at 0.1 R and 0.2 R of crown travel (as displacement control gave)
    assert p[0] == pytest.approx(1.0, abs=0.05)
    assert p[1] > p[0]


def test_path_passes_through_rest_at_zero_pressure():
    for g in (ring(3.05e-3), land_section()):
        z = np.array([g.z0 - 0.01 * T, g.z0, g.z0 + 0.2 * T])
        tr = fe_section_trace(g, z, mesh=FEMesh(1, 2.0))
        assert tr.reached[1] and abs(tr.p[1]) < 1e-9 * np.max(np.abs(tr.p))
        assert tr.p[0] > 0 > tr.p[2]


def test_scaling_and_modulus():
    """p(z) is unchanged under length scaling and proportional to E (exact for neo-Hookean)."""
    g = ring(3.05e-3)
    z = g.z0 - np.array([0.5, 0.1, 0.0, -0.5]) * T
    base = fe_section_trace(g, z, mesh=FEMesh(1, 2.0)).p
    big = fe_section_trace(g.scaled(2.5), 2.5 * z, mesh=FEMesh(1, 2.0)).p
    stiff = fe_section_trace(dataclasses.replace(g, youngs_modulus=3 * E), z, mesh=FEMesh(1, 2.0)).p
    assert np.allclose(big, base, rtol=1e-7, atol=1e-9 * np.max(np.abs(base)))
    assert np.allclose(stiff, 3 * base, rtol=1e-7, atol=1e-9 * np.max(np.abs(base)))


def test_land_section_snaps_back_and_its_curve_converges():
    """The land section: the magnet goes in a few micrometres, then the path turns back in z (the
    crown with the land and magnet rises while the flanks fall in), so the inward heights beyond the
    turn are not reached on the path from rest (a FOLD end with its note). The curve over the reached
    heights converges with the mesh (1, 2, 4 elements through t)."""
    g = land_section()
    z = g.z0 + np.array([-0.01, 0.0, 0.1, 0.2, 0.3]) * T
    z = np.concatenate([[g.z0 - 0.5 * T], z])
    curves = []
    for n in (1, 2, 4):
        tr = fe_section_trace(g, z, mesh=FEMesh(n, 2.0))
        end = tr.end("inward")
        assert end is not None and end.kind is PathEnd.FOLD
        assert g.z0 - 0.05 * T < end.z < g.z0 - 0.01 * T
        assert not tr.reached[0] and tr.reached[1:].all()
        assert any("turns back in z" in n_ for n_ in tr.notes)
        curves.append(tr.p[1:])
    scale = np.max(np.abs(curves[-1]))
    d1 = np.max(np.abs(curves[1] - curves[0])) / scale
    d2 = np.max(np.abs(curves[2] - curves[1])) / scale
    # measured: change 1 -> 2 elements 1.57 %, 2 -> 4 elements 0.62 % of the curve's largest |p|
    # (and 3 -> 4: 0.53 %); the turn at z0 - 0.0166 t (1 element) ... 0.0162 t (4)
    assert d2 < d1
    assert d2 < 0.03


def test_circular_design_fe_verdict_says_why_it_cannot_screen(monkeypatch):
    """Wiring: a circular design screened with the FE (at a 1-element mesh here) whose sections'
    paths turn or snap back in z is refused with the FE's own notes on its paths, not a bare
    'folds' (its bare wall's inward fold now sets the secant, with a note; the refusal is the right
    section's path ending at rest)."""
    from conftest import circular_raw

    from mehpp_cad.design import design_from_dict
    from mehpp_cad.errors import BadInput
    from mehpp_cad.screen import magnet_curves
    from mehpp_cad.section.models import resolve_model
    from mehpp_cad.verdict import _model_for, section_verdicts_or_errors

    monkeypatch.setattr(fe, "DEFAULT_MESH", FEMesh(1, 2.0))
    d = design_from_dict(circular_raw())
    assert _model_for(d, "auto") is resolve_model("linear")      # screens and sweeps: the linear ring
    c = magnet_curves(d)
    out = section_verdicts_or_errors([d], c.z, c.closing, c.opening, model="fe")[0]
    assert isinstance(out, BadInput), out
    msg = str(out)
    assert "cannot screen" in msg and "rest height" in msg
    assert "section (FE):" in msg and "back in z" in msg and "taken to the fold" in msg


def test_run_auto_is_the_fe_for_rectangular_and_the_linear_ring_for_circular():
    from conftest import DESIGNS, circular_raw

    from mehpp_cad.cli.run_cmd import verdict_model
    from mehpp_cad.design import design_from_dict, load_design

    assert verdict_model(load_design(DESIGNS / "baseline.toml"), None) == "fe"
    circ = design_from_dict(circular_raw())
    assert verdict_model(circ, None) == "linear"
    assert verdict_model(circ, "fe") == "fe"
