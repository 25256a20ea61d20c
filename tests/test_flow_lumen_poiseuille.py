"""The exact lumen conductance (`flow.lumen_poiseuille`) against closed forms: the rectangular
duct's series (Shah & London 1978, `duct.rect_duct_conductance`, itself an independent formula)
and the elliptic duct's G = pi a^3 b^3 / (4 mu (a^2 + b^2)) (White 2006, section 3-3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mehpp_cad.errors import BadInput
from mehpp_cad.flow.duct import rect_duct_conductance
from mehpp_cad.flow.lumen_poiseuille import quarter_face_conductance


def rect_face(width: float, height: float) -> np.ndarray:
    """The quarter face of a width x height rectangle: the top wall, then the side wall."""
    return np.array([[0.0, height / 2], [width / 2, height / 2], [width / 2, 0.0]])


def ellipse_face(a: float, b: float, n: int = 2000) -> np.ndarray:
    th = np.linspace(np.pi / 2, 0.0, n)
    face = np.column_stack([a * np.cos(th), b * np.sin(th)])
    face[0, 0], face[-1, 1] = 0.0, 0.0
    return face


@pytest.mark.parametrize("width, height", [(6e-3, 6e-3), (6e-3, 2e-3), (6e-3, 0.3e-3), (2e-3, 6e-3)])
def test_rectangle_matches_the_duct_series(width, height):
    # measured: 4e-7 (square, 40 cells) to 3e-4 (the 20:1 slit, whose gap holds 2 mesh cells)
    mu = 1.0e-3
    got = quarter_face_conductance(rect_face(width, height), mu)
    assert got == pytest.approx(float(rect_duct_conductance(width, height, mu)), rel=2e-3)


def test_rectangle_converges_at_fourth_order():
    # quadratic triangles: the integral of phi converges as h^4 (measured 4.1 and 3.9)
    ref = float(rect_duct_conductance(6e-3, 2e-3, 1.0))
    err = [abs(quarter_face_conductance(rect_face(6e-3, 2e-3), 1.0, c) / ref - 1) for c in (10, 20, 40)]
    orders = np.log2(np.array(err[:-1]) / np.array(err[1:]))
    assert np.all(orders > 3.0), orders


@pytest.mark.parametrize("a, b", [(3e-3, 1e-3), (2e-3, 2e-3)])
def test_ellipse_matches_its_closed_form(a, b):
    # measured 2e-6 with the 2000-point face (the polygon's own area error is of that order)
    ref = math.pi * a**3 * b**3 / (4.0 * (a * a + b * b))
    assert quarter_face_conductance(ellipse_face(a, b), 1.0) == pytest.approx(ref, rel=2e-5)


def test_face_in_contact_leaves_only_its_lobe():
    # the face lies on the mirror plane over y < 2 mm, then bounds the quarter 1 x 1 mm lobe
    face = np.array([[0.0, 0.0], [2e-3, 0.0], [2e-3, 1e-3], [3e-3, 1e-3], [3e-3, 0.0]])
    # the lobe is the rectangle 1 mm wide x 2 mm tall (mirrored in z); two of them (mirrored in y)
    ref = 2.0 * float(rect_duct_conductance(1e-3, 2e-3, 1.0))
    assert quarter_face_conductance(face, 1.0) == pytest.approx(ref, rel=2e-3)


def test_closed_face_conducts_nothing():
    face = np.array([[0.0, 0.0], [3e-3, 0.0]])
    assert quarter_face_conductance(face, 1.0) == 0.0


def test_penetration_below_the_mirror_plane_is_clipped():
    face = rect_face(6e-3, 2e-3)
    dipped = np.vstack([[0.0, -1e-5], [1e-3, -1e-5], face[1:]])
    a = quarter_face_conductance(dipped, 1.0)
    assert np.isfinite(a) and 0.0 <= a < quarter_face_conductance(face, 1.0)


@pytest.mark.parametrize("face, key", [
    (np.array([[0.0, 1.0]]), "lumen face"),
    (np.array([[0.0, np.nan], [1.0, 0.0]]), "lumen face"),
    (np.array([[1e-3, 1e-3], [2e-3, 0.0]]), "lumen face"),      # does not start on y = 0
    (np.array([[0.0, 1e-3], [2e-3, 1e-3]]), "lumen face"),      # does not end on z = 0
])
def test_bad_faces_are_refused(face, key):
    with pytest.raises(BadInput, match=key):
        quarter_face_conductance(face, 1.0)
