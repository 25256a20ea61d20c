"""The design-file schema: every key, its type, unit, default and rule.

One table drives loading, validation, defaults and the key reference in
`designs/README.md` (a test checks the two agree). Lengths are millimetres in
files (`_mm`), pressures kilopascals (`_kpa`), polarizations tesla (`_t`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from .materials import GRADE_REMANENCE_T, MATERIALS, PRINTERS

MAX_LOSS_FACTOR = 10.0      #: the largest wall loss factor a design or a run may give (dimensionless)

__all__ = ["REQUIRED", "KeySpec", "SCHEMA", "all_keys", "MAX_LENGTH_MM"]

#: upper bound of every length (mm): the longest side of the largest printer's
#: build volume (Form 4L, 353 mm); no printed part or magnet pocket can be longer.
MAX_LENGTH_MM = max(max(p.build_volume) for p in PRINTERS.values()) * 1e3


class _Required:
    def __repr__(self) -> str:
        return "(required)"


REQUIRED = _Required()


@dataclass(frozen=True)
class KeySpec:
    """One design-file key.

    kind: "float", "int", "str", "floats" (a list of numbers), "numbers" (a
    number or a list of numbers, stored as a list).
    positive: numbers must be > 0. choices: allowed strings.
    lengths: allowed list lengths for "floats".
    default: a value, REQUIRED, or None (optional, no value).
    """

    name: str
    kind: str
    default: object
    doc: str
    positive: bool = True
    choices: tuple[str, ...] | None = None
    lengths: tuple[int, ...] | None = None
    maximum: float | None = None


def _magnet_keys(role: str) -> tuple[KeySpec, ...]:
    where = "membrane (inner)" if role == "inner" else "rigid wall (outer)"
    return (
        KeySpec("shape", "str", "cuboid", f"Shape of each {where} magnet.",
                choices=("cuboid", "cylinder")),
        KeySpec("size_mm", "floats", REQUIRED,
                "cuboid: [length along the channel, width across it, thickness]; "
                "cylinder (disc, axis along z): [diameter, height].",
                lengths=(2, 3)),
        KeySpec("grade", "str", None,
                "NdFeB grade; sets the polarization from the remanence table. "
                "Give either grade or polarization_t.",
                choices=tuple(GRADE_REMANENCE_T)),
        KeySpec("polarization_t", "float", None,
                "Explicit magnetic polarization J (T), instead of grade.", maximum=1.6),
        KeySpec("count", "int", 1 if role == "inner" else None,
                "Number of magnets along the right section"
                + ("." if role == "inner" else "; default: the inner count (one facing each).")),
        KeySpec("pitch_mm", "float", None,
                "Centre-to-centre spacing along the channel; default: right_length_mm / count"
                + ("." if role == "inner" else ", or the inner pitch.")),
        KeySpec("pocket_depth_mm", "float", None,
                "Pocket depth; default: the magnet thickness (flush)."
                if role == "inner" else
                "Pocket depth from the housing's outer face; default: the magnet thickness."),
        KeySpec("pocket_clearance_mm", "float", 0.1,
                "Clearance per side between magnet and pocket wall (more than 2 mm "
                "would leave the magnet loose).", positive=False, maximum=2.0),
    )


SCHEMA: dict[str, tuple[KeySpec, ...]] = {
    "": (
        KeySpec("name", "str", None, "Design name, also its export folder's name; default: the "
                "file name without .toml. One path component: letters of any script, digits, "
                "spaces and punctuation, but no path separator, none of the characters Windows "
                "forbids in file names, no control characters; not empty, '.' or '..'; no "
                "trailing dot or space; at most 80 characters."),
        KeySpec("description", "str", "", "Free text."),
        KeySpec("printer", "str", "form4", "Target printer (build volume check).",
                choices=tuple(PRINTERS)),
    ),
    "channel": (
        KeySpec("cross_section", "str", "rectangular", "Lumen cross-section.",
                choices=("rectangular", "circular")),
        KeySpec("lumen_width_mm", "float", None,
                "Lumen width across the channel (rectangular only; a circular lumen's "
                "diameter is its opening 2 (z0 - z_in))."),
        KeySpec("z0_mm", "float", REQUIRED,
                "Height of the inner magnets' centres above the channel mid-plane in the "
                "unstressed, as-printed membrane (the model's length unit)."),
        KeySpec("membrane_thickness_mm", "float", REQUIRED, "Membrane wall thickness."),
        KeySpec("left_length_mm", "float", 20.0, "Length of the left section (no magnets)."),
        KeySpec("right_length_mm", "float", 30.0, "Length of the right section (magnets)."),
        KeySpec("flange_length_mm", "float", 5.0,
                "Length of the bonding collar at each end of the membrane tube."),
        KeySpec("material", "str", "silicone_40a", "Membrane material.",
                choices=tuple(MATERIALS)),
    ),
    "magnets.inner": _magnet_keys("inner"),
    "magnets.outer": _magnet_keys("outer"),
    "housing": (
        KeySpec("stop_gap_mm", "float", REQUIRED,
                "Travel from rest to the outer stop: gap between the membrane's outer "
                "surface (as printed) and the housing's stop surface. z_out = z0 + stop_gap."),
        KeySpec("skin_thickness_mm", "float", REQUIRED,
                "Housing material between the stop surface and the outer magnets' pocket "
                "floor. z1 = stop surface + skin + outer magnet thickness / 2."),
        KeySpec("wall_thickness_mm", "float", 2.0, "Chamber wall thickness."),
        KeySpec("side_clearance_mm", "float", 1.0,
                "Gap between the membrane's side walls and the chamber's side walls."),
        KeySpec("port_bore_mm", "float", 2.0, "Bore of the pneumatic port."),
        KeySpec("port_barb_od_mm", "float", 4.4,
                "Barb outer diameter of the pneumatic port (for a 4 mm ID urethane hose)."),
        KeySpec("fluid_bore_mm", "float", 3.0, "Bore of the inlet and outlet connectors."),
        KeySpec("fluid_barb_od_mm", "float", 5.0, "Barb outer diameter of the inlet and outlet."),
        KeySpec("barb_length_mm", "float", 8.0, "Length of each hose barb."),
        KeySpec("bond_gap_mm", "float", 0.1,
                "Clearance per side at the bonded joints (membrane collar in the housing "
                "body, body end in the end cap's socket), filled by the adhesive.",
                positive=False, maximum=1.0),
        KeySpec("material", "str", "clear_v4", "Rigid-part material.", choices=tuple(MATERIALS)),
    ),
    "section": (
        KeySpec("support", "str", "free_tube",
                "How the membrane wall is supported in the section mechanics: the whole "
                "tube deforming inside the chamber (its corners rotate and move in), or "
                "the classical plate strip clamped at the lumen's edges.",
                choices=("free_tube", "clamped")),
        KeySpec("model", "str", "auto",
                "Section model that gives the wall law p(z): auto (fe in `mehpp run`, frame in "
                "screens, sweeps and simulations; linear for a circular lumen), "
                "linear (small-deflection plate), frame (large-deflection 1-D wall), "
                "fe (plane-strain finite elements).",
                choices=("auto", "linear", "frame", "fe")),
    ),
    "stiffness": (
        KeySpec("youngs_modulus_mpa", "float", None,
                "Override of the membrane material's Young's modulus (at most diamond's, "
                "1.2e6 MPa). Not together with k_e_kpa_per_mm or a calibration, which "
                "replace the modulus.", maximum=1.2e6),
        KeySpec("k_e_kpa_per_mm", "float", None,
                "Override of the membrane stiffness k_e (pressure per deflection).",
                maximum=1e6),
        KeySpec("calibration_pressure_kpa", "numbers", None,
                "Measured chamber pressure(s) of calibration points on the magnet-free left "
                "section (a number or a list; with calibration_deflection_mm; each at most "
                "1000 kPa, beyond any printed chamber's burst pressure). They fit the "
                "membrane's modulus through the section model (README: calibration).",
                maximum=1000.0),
        KeySpec("calibration_deflection_mm", "numbers", None,
                "Measured inward mid-span deflection(s) of the left section's upper wall at "
                "calibration_pressure_kpa (one per pressure)."),
        KeySpec("wall_loss_factor", "float", None,
                "Loss factor eta of the membrane wall (dimensionless, 0-10) for the flow's "
                "dynamic tiers (a Kelvin-Voigt wall, eta at the drive frequency); default: "
                "undamped, for want of Silicone 40A loss data. Not together with decay_peaks_mm.",
                positive=False, maximum=MAX_LOSS_FACTOR),
        KeySpec("decay_peaks_mm", "numbers", None,
                "Measured free decay of the printed wall: successive peak amplitudes of the "
                "same sign, one period apart (a list of at least 2 positive numbers, strictly "
                "decreasing; only their ratios count). They give the wall loss factor through "
                "the log decrement (README: wall damping). Not together with wall_loss_factor."),
    ),
    "tolerances": (
        KeySpec("magnet_polarization_t", "float", None,
                "Tolerance of each magnet family's polarization (T, half width of a uniform "
                "spread, inner and outer drawn independently); default: half the grade's Br "
                "range (N52: 0.025), or 1.7 % of an explicit polarization_t.",
                positive=False, maximum=0.5),
        KeySpec("magnet_size_mm", "float", 0.05,
                "Tolerance of every magnet dimension (half width; vendors' standard +-0.05 mm "
                "for small sintered NdFeB).", positive=False, maximum=1.0),
        KeySpec("membrane_thickness_mm", "float", 0.05,
                "Tolerance of the printed membrane's wall thickness (half width).",
                positive=False, maximum=1.0),
        KeySpec("print_position_mm", "float", 0.05,
                "Tolerance of printed positions: the inner magnets' height z0 (their pocket), "
                "the stop gap and the housing skin (each drawn independently, half width).",
                positive=False, maximum=1.0),
        KeySpec("modulus_fraction", "float", None,
                "Relative tolerance of the membrane's Young's modulus (half width); default: "
                "Shore hardness +-3 points through Gent's relation (Silicone 40A: +-11 %), "
                "or 3 % when calibration points fit the modulus.", positive=False, maximum=0.9),
    ),
}


def _bounded(specs: tuple[KeySpec, ...]) -> tuple[KeySpec, ...]:
    """Every length without a tighter bound gets MAX_LENGTH_MM."""
    return tuple(replace(s, maximum=MAX_LENGTH_MM)
                 if s.name.endswith("_mm") and s.maximum is None and s.kind in ("float", "floats")
                 else s for s in specs)


SCHEMA = {table: _bounded(specs) for table, specs in SCHEMA.items()}


def all_keys() -> list[str]:
    """Every dotted key of the schema, e.g. 'magnets.inner.size_mm'."""
    return [f"{table}.{spec.name}" if table else spec.name
            for table, specs in SCHEMA.items() for spec in specs]
