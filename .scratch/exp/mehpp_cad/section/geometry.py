"""The membrane tube's cross-section at one station, as the section models see it (SI).

Plane strain in the (y, z) plane of the cross-section: y across the channel,
z up, the channel's mid-plane at z = 0 and its centre line at y = 0; the
section is uniform along the channel x. Both mirror planes (y = 0, z = 0)
are symmetry planes, so models may work on the quarter y >= 0, z >= 0.

Rectangular lumen (as `cad.membrane` builds it): inner half-width b/2,
inner half-height h (the lumen's half opening as printed), wall thickness t
all round, so the tube's outer face is at z = h + t and y = b/2 + t, with
sharp corners. Circular lumen: a ring of inner radius h and wall t; its
magnets sit in a flat-topped land whose top is at the crown's height h + t.

The magnet station (right section): the inner magnet (half-width
`magnet.half_width` across the channel, thickness `magnet.thickness`)
sits on the floor of a pocket `magnet.pocket_depth` deep in the outer face
of the upper wall, centred on y = 0, with `magnet.clearance` between its
sides and the pocket's walls; its centre is at z0 as printed. The left
section has no magnet and no pocket (`magnet` is None).

The tracked height z is the height of the material point that sits at
(y = 0, z = z0) as printed: the inner magnet's centre in the right section,
the same point of the wall at mid-span in the left one. The lumen closes
when z reaches z_in (the upper wall's lumen face meets the mid-plane), the
outer stop is reached when z reaches z_out (the outer face meets the
housing's stop surface at `stop_height`). The housing's side faces are at
y = b/2 + t + side_clearance.

Loads, each per unit channel length: the chamber pressure p on the tube's
outer surface and the lumen pressure inside, both follower loads (normal to
the deformed surface, positive p pushes the wall inward); the net magnet force
f on the inner magnet of the upper wall (N/m, positive = outward, +z): the
force per magnet divided by the pitch, i.e. the 3-D magnet of length L within
a pitch is smeared into a continuous strip along the channel carrying the
same force per length (the inclusion's stiffness is that of a continuous
strip: it over-stiffens the wall between magnets by the fraction
1 - L / pitch of the length).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from ..design import Design

__all__ = ["CrossSection", "Support", "MagnetInclusion", "SectionGeometry", "SectionCurve",
           "section_geometry"]


class CrossSection(enum.Enum):
    RECTANGULAR = "rectangular"
    CIRCULAR = "circular"


class Support(enum.Enum):
    """How the wall is held: the free tube (default) or the classical clamped strip."""

    FREE_TUBE = "free_tube"      #: the whole tube deforms; corners rotate and move
    CLAMPED = "clamped"          #: the upper wall alone, clamped at y = b/2 (lumen edge)


@dataclass(frozen=True)
class MagnetInclusion:
    """The inner magnet in its pocket (m): a stiff inclusion bonded to the pocket floor."""

    half_width: float      #: half the magnet's extent across the channel (y)
    thickness: float       #: extent along z
    pocket_depth: float    #: from the wall's outer face to the pocket floor
    clearance: float       #: gap between the magnet's side and the pocket wall, per side
    length: float          #: extent along the channel (x), for the 3-D note
    pitch: float           #: magnet spacing along the channel (x)


@dataclass(frozen=True)
class SectionGeometry:
    """One section's cross-section, material and heights (SI: m, Pa).

    See the module docstring for the frame, the tracked height and the loads.
    """

    cross_section: CrossSection
    support: Support
    lumen_width: float          #: b (rectangular); 2 h for a circular lumen
    half_opening: float         #: h, inner half-height of the lumen as printed
    thickness: float            #: t, wall thickness
    z0: float                   #: tracked height as printed
    z_in: float                 #: tracked height at lumen closure
    z_out: float                #: tracked height at the outer stop
    stop_height: float          #: housing stop surface (z of the face the wall meets)
    side_clearance: float       #: gap between the tube's side wall and the housing
    youngs_modulus: float       #: E (Pa), small-strain
    poisson_ratio: float
    magnet: MagnetInclusion | None
    #: circular lumen with a magnet: half width of the flat-topped land over the magnets
    #: (the CAD's `magnet_land`: the pocket plus 1.5 soft minimum walls, at most the tube's)
    land_half_width: float | None = None

    @property
    def shear_modulus(self) -> float:
        """mu = E / (2 (1 + nu)) (Pa): the neo-Hookean shear modulus."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def travel_in(self) -> float:
        """z0 - z_in (m): the closing travel."""
        return self.z0 - self.z_in

    def scaled(self, factor: float) -> "SectionGeometry":
        """Every length times factor (p(z/factor) is unchanged for these models)."""
        m = self.magnet
        mag = None if m is None else MagnetInclusion(*(v * factor for v in (
            m.half_width, m.thickness, m.pocket_depth, m.clearance, m.length, m.pitch)))
        return SectionGeometry(
            cross_section=self.cross_section, support=self.support,
            lumen_width=self.lumen_width * factor, half_opening=self.half_opening * factor,
            thickness=self.thickness * factor, z0=self.z0 * factor, z_in=self.z_in * factor,
            z_out=self.z_out * factor, stop_height=self.stop_height * factor,
            side_clearance=self.side_clearance * factor, youngs_modulus=self.youngs_modulus,
            poisson_ratio=self.poisson_ratio, magnet=mag,
            land_half_width=None if self.land_half_width is None else self.land_half_width * factor)


@dataclass(frozen=True)
class SectionCurve:
    """Equilibrium chamber pressure p (Pa) at tracked heights z (m), one section.

    model: the model's name; rel_error_estimate: its error bar on p relative to
    the pressure scale (from the bench, or the model's own estimate);
    notes: plain-language remarks (contacts reached, limits of validity).
    """

    z: np.ndarray
    p: np.ndarray
    model: str
    rel_error_estimate: float
    notes: tuple[str, ...] = ()


def section_geometry(design: Design, with_magnet: bool, support: Support | None = None,
                     youngs_modulus: float | None = None) -> SectionGeometry:
    """The right (with_magnet) or left section of a design; support from the design by default."""
    ch, g, mi, hs = design.channel, design.geometry, design.inner, design.housing
    e_mod = youngs_modulus
    if e_mod is None:
        e_mod = (design.stiffness.youngs_modulus if design.stiffness.youngs_modulus is not None
                 else ch.material.youngs_modulus)
    mag = None
    if with_magnet:
        mag = MagnetInclusion(half_width=mi.width / 2, thickness=mi.thickness,
                              pocket_depth=mi.pocket_depth, clearance=mi.pocket_clearance,
                              length=mi.length, pitch=mi.pitch)
    sup = support if support is not None else Support(design.section.support)
    land = None
    if with_magnet and ch.cross_section == CrossSection.CIRCULAR.value:
        land = min(mi.width / 2 + mi.pocket_clearance + 1.5 * ch.material.min_wall,
                   g.lumen_half_opening + ch.membrane_thickness)
    if not math.isfinite(e_mod) or e_mod <= 0:  # pragma: no cover - validated upstream
        raise ValueError(f"youngs_modulus must be positive; instead received {e_mod}")
    return SectionGeometry(
        cross_section=CrossSection(ch.cross_section), support=sup,
        lumen_width=g.lumen_width, half_opening=g.lumen_half_opening,
        thickness=ch.membrane_thickness, z0=g.z0, z_in=g.z_in, z_out=g.z_out,
        stop_height=g.stop_surface, side_clearance=hs.side_clearance,
        youngs_modulus=e_mod, poisson_ratio=ch.material.poisson_ratio, magnet=mag,
        land_half_width=land)
