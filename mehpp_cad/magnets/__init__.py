"""Magnet force models: exact closed forms and the far-field (dipole) limit.

SI units (m, T, N); magnets are uniformly magnetised along +z, forces are on
the target. Each name lives in its own module; import from here.
"""

from mehpp_cad.magnets.analytic_cuboid import cuboid_force, cuboid_force_with_error
from mehpp_cad.magnets.analytic_cylinder import (
    cylinder_axial_force,
    cylinder_axial_force_bessel,
    cylinder_axial_force_with_error,
)
from mehpp_cad.magnets.dipole import (
    cuboid_moments,
    cylinder_moments,
    dipole_force,
    far_field_error_bound,
    far_field_force,
)
from mehpp_cad.magnets.engine import ForceCurve, offset_forces, pair_force
from mehpp_cad.magnets.mesh_ft import mesh_force
from mehpp_cad.magnets.scenes import (ArrayForces, array_forces, build_scene, inner_outer_pair,
                                      inner_pair, z_grid)
from mehpp_cad.magnets.surface_charge import surface_force

__all__ = [
    "cuboid_force",
    "cuboid_force_with_error",
    "cylinder_axial_force",
    "cylinder_axial_force_bessel",
    "cylinder_axial_force_with_error",
    "cuboid_moments",
    "cylinder_moments",
    "dipole_force",
    "far_field_error_bound",
    "far_field_force",
    # the force engine: general methods, method choice, design scenes
    "ForceCurve",
    "pair_force",
    "offset_forces",
    "surface_force",
    "mesh_force",
    "ArrayForces",
    "array_forces",
    "build_scene",
    "inner_pair",
    "inner_outer_pair",
    "z_grid",
]
