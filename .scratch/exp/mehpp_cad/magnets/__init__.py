"""Magnet force models: exact closed forms and the far-field (dipole) limit.

SI units (m, T, N); magnets are uniformly magnetised along +z, forces are on
the target. Each name lives in its own module; import from here.

The names are loaded on first use (PEP 562 `__getattr__`): importing one
submodule (a sweep's workers use `scenes`, `engine` and the cuboid closed
form) does not import the others' dependencies (scipy.special for the
cylinder, magpylib's meshes).
"""

from __future__ import annotations

import importlib
from typing import Any

#: public name -> the submodule that defines it
_WHERE = {
    "cuboid_force": "analytic_cuboid",
    "cuboid_force_with_error": "analytic_cuboid",
    "cylinder_axial_force": "analytic_cylinder",
    "cylinder_axial_force_bessel": "analytic_cylinder",
    "cylinder_axial_force_with_error": "analytic_cylinder",
    "cuboid_moments": "dipole",
    "cylinder_moments": "dipole",
    "dipole_force": "dipole",
    "far_field_error_bound": "dipole",
    "far_field_force": "dipole",
    # the force engine: general methods, method choice, design scenes
    "ForceCurve": "engine",
    "pair_force": "engine",
    "offset_forces": "engine",
    "surface_force": "surface_charge",
    "mesh_force": "mesh_ft",
    "ArrayForces": "scenes",
    "array_forces": "scenes",
    "build_scene": "scenes",
    "inner_pair": "scenes",
    "inner_outer_pair": "scenes",
    "z_grid": "scenes",
}

__all__ = list(_WHERE)


def __getattr__(name: str) -> Any:
    mod = _WHERE.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{mod}"), name)
    globals()[name] = value   # later look-ups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_WHERE))
