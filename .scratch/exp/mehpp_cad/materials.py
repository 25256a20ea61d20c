"""Material, magnet-grade and printer tables, each number with its source.

SI units throughout: moduli in Pa, lengths in m, polarizations in T.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "Material",
    "Printer",
    "MATERIALS",
    "PRINTERS",
    "GRADE_REMANENCE_T",
    "GRADE_REMANENCE_HALF_RANGE_T",
    "shore_a_to_youngs_modulus",
]


def shore_a_to_youngs_modulus(shore_a: float) -> float:
    """Young's modulus (Pa) of a rubber from its Shore A hardness.

    Gent's empirical relation, A. N. Gent, "On the relation between
    indentation hardness and Young's modulus", Trans. Inst. Rubber Ind. 34,
    46-57 (1958): E [MPa] = 0.0981 (56 + 7.62336 S) / (0.137505 (254 - 2.54 S)).
    Valid for roughly 20 < S < 80; Shore 40A gives E = 1.69 MPa.
    """
    if not 0.0 < shore_a < 100.0:
        raise ValueError(f"Shore A hardness must lie in (0, 100); instead received {shore_a}")
    e_mpa = 0.0981 * (56.0 + 7.62336 * shore_a) / (0.137505 * (254.0 - 2.54 * shore_a))
    return e_mpa * 1e6


@dataclass(frozen=True)
class Material:
    """A printable resin: name, Young's modulus (Pa), Poisson ratio, minimum wall (m).

    shore_a: the datasheet hardness the modulus came from (None: a measured modulus).
    """

    key: str
    name: str
    youngs_modulus: float
    poisson_ratio: float
    min_wall: float
    source: str
    shore_a: float | None = None


MATERIALS: dict[str, Material] = {
    "silicone_40a": Material(
        key="silicone_40a",
        name="Formlabs Silicone 40A",
        # The datasheet gives Shore 40A (tensile strength 5.1 MPa, elongation at
        # break 230 %) but no small-strain modulus: convert hardness with Gent (1958).
        youngs_modulus=shore_a_to_youngs_modulus(40.0),
        shore_a=40.0,
        # Silicone elastomers are nearly incompressible; 0.49 is the usual value.
        poisson_ratio=0.49,
        # Formlabs' Silicone 40A design guidelines: walls of at least 0.6 mm.
        min_wall=0.6e-3,
        source=(
            "Formlabs Silicone 40A Resin technical data sheet (Shore 40A); "
            "modulus from Shore A by Gent, Trans. IRI 34:46 (1958); "
            "min wall from Formlabs Silicone 40A design guidelines"
        ),
    ),
    "clear_v4": Material(
        key="clear_v4",
        name="Formlabs Clear V4",
        # Clear V4 technical data sheet, post-cured: tensile modulus 2.8 GPa.
        youngs_modulus=2.8e9,
        # Not on the datasheet; 0.35 is typical of cured acrylate resins.
        poisson_ratio=0.35,
        # Formlabs SLA design guide, standard resins: unsupported wall >= 0.4 mm
        # (supported walls 0.2 mm); the unsupported value is the safe one.
        min_wall=0.4e-3,
        source=(
            "Formlabs Clear V4 technical data sheet (tensile modulus, post-cured); "
            "Formlabs SLA design guide (minimum unsupported wall 0.4 mm)"
        ),
    ),
}


@dataclass(frozen=True)
class Printer:
    """An SLA printer's build volume (m) along x, y, z."""

    key: str
    name: str
    build_volume: tuple[float, float, float]
    source: str


PRINTERS: dict[str, Printer] = {
    "form3": Printer("form3", "Formlabs Form 3/3+", (145e-3, 145e-3, 185e-3),
                     "Formlabs Form 3+ tech specs: 14.5 x 14.5 x 18.5 cm"),
    "form4": Printer("form4", "Formlabs Form 4", (200e-3, 125e-3, 210e-3),
                     "Formlabs Form 4 tech specs: 20.0 x 12.5 x 21.0 cm"),
    "form4l": Printer("form4l", "Formlabs Form 4L", (353e-3, 196e-3, 350e-3),
                      "Formlabs Form 4L tech specs: 35.3 x 19.6 x 35.0 cm"),
}

#: Nominal remanence Br (T) of sintered NdFeB grades: the middle of the
#: Br range in the grade tables of IEC 60404-8-1 as reproduced by magnet
#: vendors' datasheets (e.g. K&J Magnetics, Arnold Magnetic Technologies
#: "Neodymium Iron Boron magnet grades"). For a magnet near saturation the
#: polarization J equals Br.
GRADE_REMANENCE_T: dict[str, float] = {
    "N35": 1.195,
    "N38": 1.235,
    "N40": 1.265,
    "N42": 1.30,
    "N45": 1.35,
    "N48": 1.40,
    "N50": 1.425,
    "N52": 1.455,
}

#: Half the width of each grade's Br range in the same tables (T): a magnet of the
#: grade is sold anywhere in GRADE_REMANENCE_T +- this (N52: 1.43-1.48 T).
GRADE_REMANENCE_HALF_RANGE_T: dict[str, float] = {
    "N35": 0.025,
    "N38": 0.015,
    "N40": 0.015,
    "N42": 0.02,
    "N45": 0.03,
    "N48": 0.02,
    "N50": 0.025,
    "N52": 0.025,
}
