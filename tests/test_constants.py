"""The magnet models' mu_0 is scipy's CODATA value (written out so a sweep does not import
scipy.constants), and a linear cuboid sweep's modules leave scipy.constants and scipy.special
unimported."""

from __future__ import annotations

import subprocess
import sys

import scipy.constants

from mehpp_cad.magnets.constants import MU_0


def test_mu0_is_scipys():
    assert MU_0 == scipy.constants.mu_0   # exact: the closed forms' values must not move


def test_screen_modules_do_not_import_scipy_constants():
    code = ("import sys; import mehpp_cad.screen, mehpp_cad.sweep.runner, mehpp_cad.magnets.scenes, "
            "mehpp_cad.magnets.analytic_cuboid; "
            "print(sorted(m for m in ('scipy.constants', 'scipy.special') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
