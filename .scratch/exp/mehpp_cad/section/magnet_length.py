"""How far the plane models' smearing of a magnet along its pitch could move the switching pressures.

Every section model is a plane slice through a magnet: the inclusion is a continuous strip
along the channel and the force per magnet is spread over the pitch, f = F / pitch. In the
pump a magnet of length L fills phi = L / pitch of it; between the magnets (the gap) the wall
has no inclusion. From three plane curves at the same heights z (the magnet's in the right
section; the wall's mid-span in the left one, the same material point with the same lumen
closure z_in):

- p_right(z): the right section as modelled (inclusion and f);
- E_m(z): the same section without the magnet forces (the inclusion alone);
- E_g(z): the wall without inclusion or forces (the left section's curve);

and the split p_right = E_m - M (M: the magnet forces' share at z; exact for a linear(ized)
wall by superposition at fixed z, first order beyond), three cases of the axial coupling:

- *modelled* (strong coupling): the short gap wall between two rigid magnets bonded to
  their pockets takes the inclusion's profile, so every slice is the plane model's;
- *independent* (no coupling, the outer bound): each slice on its own, so the magnet's
  slice alone carries the force F / L: p = E_m - M / phi = p_right - (1/phi - 1)(E_m - p_right);
- *centre-tied* (an illustrative middle case): the slices' centre heights tied, their
  profiles free, a pitch's pressure the length-weighted mean of its slices':
  p = phi E_m + (1 - phi) E_g - M = p_right - (1 - phi)(E_m - E_g) (the weights should be
  the slices' swept areas per height, not their lengths: a first-order version).

Where the truth lies between them: a linear plate cell of one pitch (`pitch_cell`) gives the
fractions of the centre-tied softening (alpha_stiffness) and of the independent force
concentration (alpha_force) the real wall shows; the *estimate* applies them to the two
shifts, p_right - a_s (1 - phi)(E_m - E_g) - a_f (1/phi - 1)(E_m - p_right). For the baseline
the cell gives 0.11 and 0.011: the wall is nearly the plane model. (An independent review's
shape-resolved toy, two large-deflection strips tied node by node by springs of guessed
stiffness, had put it at 35-56 % of the centre-tied shift; the cell resolves the coupling the
springs guessed.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import BadInput

__all__ = ["MagnetLengthLimits", "magnet_length_limits", "design_magnet_length_limits"]


@dataclass(frozen=True)
class MagnetLengthLimits:
    """The right section's switching pressures (Pa) as modelled and in the other two cases.

    fill: L / pitch; modelled, centre_tied, independent: (p_close, p_open) of the right
    section's loop on the same path; estimate: with the plate cell's fractions (None without
    them), coupling: (alpha_stiffness, alpha_force) or None."""

    fill: float
    modelled: tuple[float, float]
    centre_tied: tuple[float, float]
    independent: tuple[float, float]
    estimate: tuple[float, float] | None = None
    coupling: tuple[float, float] | None = None

    def shifts(self) -> dict[str, tuple[float, float]]:
        """Each case's (closing, opening) shift from the modelled pressures, Pa."""
        return {name: (lim[0] - self.modelled[0], lim[1] - self.modelled[1])
                for name, lim in (("centre_tied", self.centre_tied), ("independent", self.independent))}


def _loop(z: np.ndarray, p: np.ndarray, z0: float, scale: float) -> tuple[float, float]:
    from ..loops import sampled_loops

    loops = sampled_loops((z / z0)[None, :], (p / scale)[None, :])
    return float(loops.p_close[0]) * scale, float(loops.p_open[0]) * scale


def magnet_length_limits(fill: float, z_path: np.ndarray, p_path: np.ndarray,
                         z_inclusion: np.ndarray, p_inclusion: np.ndarray,
                         z_bare: np.ndarray, p_bare: np.ndarray, z0: float,
                         pressure_scale: float,
                         coupling: tuple[float, float] | None = None) -> MagnetLengthLimits:
    """The three cases on the right section's reached path (z_path m, p_path Pa, increasing z,
    its fold points included): E_m from (z_inclusion, p_inclusion), E_g from (z_bare, p_bare),
    each a reached path interpolated linearly to z_path; loops in units z0 (m) and
    pressure_scale (Pa); coupling: (alpha_stiffness, alpha_force) for the estimate. BadInput
    where either curve does not cover the right path."""
    if not 0.0 < fill <= 1.0:
        raise BadInput("magnets.inner", f"fill {fill:.4g}", "the magnet length over its pitch must be in (0, 1]")
    for name, zc in (("the section without magnet forces", z_inclusion), ("the bare wall", z_bare)):
        if len(zc) < 2 or z_path[0] < zc[0] - 1e-12 or z_path[-1] > zc[-1] + 1e-12:
            raise BadInput("section", name, f"its path ({1e3 * zc[0]:.4g}-{1e3 * zc[-1]:.4g} mm) must cover "
                           f"the right section's ({1e3 * z_path[0]:.4g}-{1e3 * z_path[-1]:.4g} mm)")
    e_m = np.interp(z_path, z_inclusion, p_inclusion)
    e_g = np.interp(z_path, z_bare, p_bare)
    softening = (1.0 - fill) * (e_m - e_g)
    concentration = (1.0 / fill - 1.0) * (e_m - p_path)
    estimate = None
    if coupling is not None:
        estimate = _loop(z_path, p_path - coupling[0] * softening - coupling[1] * concentration, z0,
                         pressure_scale)
    return MagnetLengthLimits(fill=fill, modelled=_loop(z_path, p_path, z0, pressure_scale),
                              centre_tied=_loop(z_path, p_path - softening, z0, pressure_scale),
                              independent=_loop(z_path, p_path - concentration, z0, pressure_scale),
                              estimate=estimate, coupling=coupling)


def design_magnet_length_limits(design, verdict) -> MagnetLengthLimits:
    """`magnet_length_limits` of a design's section verdict (`verdict.SectionVerdict`), with the
    section without magnet forces traced by the verdict's own model at its heights and, for a
    rectangular lumen, the plate cell's coupling (`pitch_cell.coupling`; a ring has none)."""
    from ..verdict import _geometries
    from .geometry import CrossSection
    from .models import section_reach_folds

    right = _geometries(design, verdict.model)[0]      # with a calibrated modulus where given
    if verdict.right_range is None or right.magnet is None:
        raise BadInput("magnets.inner", "none", "the right section has no magnet to smear")
    if design.stiffness.k_e is not None:
        raise BadInput("stiffness.k_e_kpa_per_mm", "given", "a given k_e is one spring for the whole wall: "
                       "it has no inclusion to take apart")
    z = np.asarray(verdict.z, float)
    p_m, reached, _ = section_reach_folds(verdict.model, [right], z[None, :], np.zeros((1, len(z))))
    z_path, p_path = verdict.path("right")
    z_bare, p_bare = verdict.path("left")
    keep = reached[0]
    order = np.argsort(z[keep])
    inside = (z >= z_path[0]) & (z <= z_path[-1])
    if np.any(inside & ~keep):
        raise BadInput("section", "the section without magnet forces",
                       f"its path misses {int(np.sum(inside & ~keep))} heights within the right section's")
    cell = None
    if right.cross_section is CrossSection.RECTANGULAR and design.inner.length < design.inner.pitch:
        from .pitch_cell import coupling

        c = coupling(right.lumen_width, right.thickness, design.inner.pitch, design.inner.length,
                     min(design.inner.width, right.lumen_width))
        cell = (c.alpha_stiffness, c.alpha_force)
    return magnet_length_limits(design.inner.length / design.inner.pitch, z_path, p_path,
                                z[keep][order], p_m[0][keep][order], z_bare, p_bare, right.z0,
                                verdict.pressure_scale, cell)
