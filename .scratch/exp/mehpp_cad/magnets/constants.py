"""Physical constants of the magnet models, in one place.

mu_0 is written out instead of imported from `scipy.constants`: that module
parses the whole CODATA table on import (about 0.4 s), which every sweep
worker paid for one number. tests/test_constants.py holds it equal to
scipy's value (CODATA 2022, 1.25663706127e-06 N A^-2).
"""

from __future__ import annotations

__all__ = ["MU_0"]

#: vacuum permeability (N/A^2 = T m / A), CODATA 2022 as in scipy.constants.mu_0
MU_0 = 1.25663706127e-06
