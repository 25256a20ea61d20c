"""CAD parts: valid solids, all mesh checks pass, pockets where the model puts the magnets.

Each design is built once for the module (STL only, in memory); the
expectations below come from `design.geometry` (SI), not from the CAD
layout, so they test the CAD against the model.
"""

from __future__ import annotations

import copy
import subprocess
import sys

import pytest

from mehpp_cad.cad import PRINTABLE_PARTS
from mehpp_cad.cad.build import build
from mehpp_cad.design import design_from_dict, load_design
from mehpp_cad.errors import BadInput, InternalError

from conftest import SMALL_DESIGN

BASE = SMALL_DESIGN


def variant(name: str, **changes) -> dict:
    """BASE with changes given as table__key=value (None removes the key)."""
    d = copy.deepcopy(BASE)
    d["name"] = name
    for path, value in changes.items():
        node = d
        keys = path.split("__")
        for k in keys[:-1]:
            node = node.setdefault(k, {})
        if value is None:
            node.pop(keys[-1], None)
        else:
            node[keys[-1]] = value
    return d


#: extreme but valid designs
EXTREMES = {
    # the smallest magnets worth naming (the validator has no lower size bound), 30 of them
    # at the closest pitch the validator accepts (pocket + 0.6 mm wall), walls at the minimum
    "tiny_many": variant(
        "tiny_many", magnets__inner__size_mm=[0.3, 0.3, 0.1], magnets__outer__size_mm=[0.3, 0.3, 0.1],
        magnets__inner__count=30, magnets__inner__pitch_mm=1.0,
        magnets__inner__pocket_clearance_mm=0.05, magnets__outer__pocket_clearance_mm=0.05,
        channel__membrane_thickness_mm=0.7, channel__z0_mm=2.0, channel__lumen_width_mm=3.0,
        housing__skin_thickness_mm=0.4, housing__wall_thickness_mm=0.4,
        housing__fluid_bore_mm=1.0, housing__fluid_barb_od_mm=1.8,
        housing__port_bore_mm=1.0, housing__port_barb_od_mm=1.8),
    # one magnet as large as the validator accepts for this channel: as wide as the lumen
    # and as long as the right section allows
    "huge_single": variant(
        "huge_single", magnets__inner__size_mm=[40.0, 40.0, 5.0],
        magnets__outer__size_mm=[40.0, 40.0, 5.0], magnets__inner__count=1,
        magnets__inner__pitch_mm=None, channel__right_length_mm=40.8,
        channel__lumen_width_mm=40.2, channel__membrane_thickness_mm=5.6, channel__z0_mm=6.0,
        housing__stop_gap_mm=3.0, housing__skin_thickness_mm=1.0),
    "circular_discs": variant(
        "circular_discs", channel__cross_section="circular", channel__lumen_width_mm=None,
        magnets__inner__shape="cylinder", magnets__inner__size_mm=[3.0, 1.0],
        magnets__outer__shape="cylinder", magnets__outer__size_mm=[3.0, 1.0]),
    "circular_one_cuboid": variant(
        "circular_one_cuboid", channel__cross_section="circular", channel__lumen_width_mm=None,
        magnets__inner__count=1, magnets__inner__pitch_mm=None,
        magnets__inner__size_mm=[5.0, 5.0, 1.0], magnets__outer__size_mm=[5.0, 5.0, 1.0],
        channel__z0_mm=5.0),
}

NAMES = ["baseline", "paper", *EXTREMES]


def _design(name: str):
    if name in EXTREMES:
        return design_from_dict(EXTREMES[name])
    return load_design(f"designs/{name}.toml")


@pytest.fixture(scope="module")
def builds():
    """name -> BuildResult, each design built once (STL only; raises on a failed check)."""
    return {name: build(_design(name), formats=("stl",)) for name in NAMES}


@pytest.mark.parametrize("name", NAMES)
def test_every_part_is_one_valid_solid(builds, name):
    result = builds[name]
    assert set(result.solids) == set(PRINTABLE_PARTS)
    for part, solid in result.solids.items():
        assert solid.isValid(), part
        assert len(solid.Solids()) == 1, part
        assert solid.Volume() > 0, part


@pytest.mark.parametrize("name", NAMES)
def test_all_checks_pass_and_are_recorded(builds, name):
    parts = builds[name].manifest["parts"]
    for part in PRINTABLE_PARTS:
        checks = parts[part]["checks"]
        assert set(checks) >= {"watertight", "winding_consistent", "one_body", "no_internal_voids",
                               "volume", "fits_build_volume", "min_wall", "geometry"}
        assert all(c["passed"] for c in checks.values()), (part, checks)
        wall = checks["min_wall"]["value"]
        assert wall["min"] <= wall["median"]


@pytest.mark.parametrize("name", NAMES)
def test_pockets_are_where_the_model_puts_the_magnets(builds, name):
    design = builds[name].design
    g = design.geometry
    tol = 0.01 + 1e-5
    right = design.channel.right_length * 1e3
    for part, spec, z_model in (("membrane", design.inner, g.z0), ("housing_body", design.outer, g.z1)):
        role = "inner" if part == "membrane" else "outer"
        found = builds[name].manifest["parts"][part]["checks"]["geometry"]["value"][f"{role}_pockets"]
        xs = sorted(right / 2 + x * 1e3 for x in spec.x_positions)
        for side, sign in (("upper", 1), ("lower", -1)):
            mine = sorted((p for p in found if p["side"] == side), key=lambda p: p["x"])
            assert len(mine) == spec.count, (part, side)
            for p, x in zip(mine, xs):
                assert p["x"] == pytest.approx(x, abs=tol)
                assert p["y"] == pytest.approx(0.0, abs=tol)
                assert p["magnet_centre_z"] == pytest.approx(sign * z_model * 1e3, abs=tol)
                want = (spec.length + 2 * spec.pocket_clearance) * 1e3
                assert p["outline"][0] == pytest.approx(want, abs=2 * tol)


@pytest.mark.parametrize("name", NAMES)
def test_model_heights_measured_on_the_meshes(builds, name):
    g = builds[name].design.geometry
    model = builds[name].manifest["model"]
    assert model["passed"]
    measured = model["measured"]
    for key, value in (("z0", g.z0), ("z_in", g.z_in), ("z_out", g.z_out), ("z1", g.z1),
                       ("stop_surface", g.stop_surface)):
        assert measured[key] == pytest.approx(value * 1e3, abs=0.01 + 1e-5), key


def test_magnets_sit_in_their_pockets_without_interference(builds):
    from mehpp_cad.cad.magnet_solids import magnet_placements, magnet_solid

    result = builds["baseline"]
    design = result.design
    placed = magnet_placements(design)
    assert len(placed) == 4 * design.inner.count
    for m in placed:
        solid = magnet_solid(m)
        host = result.solids["membrane" if m.role == "inner" else "housing_body"]
        assert host.intersect(solid).Volume() < 1e-6, m.name
        # resting on the pocket floor: moved 0.01 mm towards the floor it collides
        shift = -0.01 if m.side == "upper" else 0.01
        assert host.intersect(solid.translate((0, 0, shift))).Volume() > 0, m.name
        for part in ("cap_inlet", "cap_outlet"):
            assert result.solids[part].intersect(solid).Volume() < 1e-9


def test_printed_parts_do_not_overlap(builds):
    s = builds["paper"].solids
    names = list(s)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert s[a].intersect(s[b]).Volume() < 1e-6, (a, b)


def test_membrane_slides_into_the_body(builds):
    """Every membrane cross-section fits the chamber opening (assembly step 2)."""
    for name in ("baseline", "circular_discs"):
        d = builds[name].design
        bb = builds[name].solids["membrane"].BoundingBox()
        g = d.geometry
        chamber_half_w = g.lumen_width * 1e3 / 2 + d.channel.membrane_thickness * 1e3 \
            + d.housing.side_clearance * 1e3
        assert bb.ymax < chamber_half_w and bb.zmax < g.stop_surface * 1e3


def test_port_that_does_not_fit_is_refused_naming_the_key():
    from mehpp_cad.cad import layout

    d = design_from_dict(variant("short", channel__left_length_mm=3.0))
    with pytest.raises(BadInput, match="channel.left_length_mm"):
        layout(d)


def test_failed_fillet_names_feature_and_radius():
    import cadquery as cq

    from mehpp_cad.cad.membrane import fillet_or_fail

    box = cq.Solid.makeBox(1, 1, 1)
    with pytest.raises(InternalError, match=r"demo edges \(r = 5 mm\)"):
        fillet_or_fail(box, box.Edges(), 5.0, "demo edges")


def test_importing_the_cad_package_does_not_load_cadquery():
    code = ("import sys, mehpp_cad.cad, mehpp_cad.cad.checks, mehpp_cad.cad.build, "
            "mehpp_cad.cad.membrane, mehpp_cad.cad.housing, mehpp_cad.cad.assembly; "
            "print('cadquery' in sys.modules, 'OCP' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


@pytest.mark.parametrize("name", ["baseline", "circular_discs"])
def test_chamber_is_sealed_except_for_the_port_and_the_fluid_path(builds, name):
    """Air of the assembled pump, up to the barb tips: three separate regions.

    The outside; the fluid path (lumen + both fluid bores, reaching both barb
    tips); the chamber (stop gaps + side gaps + J1 bond gaps + port bore,
    reaching the port barb tip). Touching faces count as bonded joints.
    """
    import cadquery as cq

    from mehpp_cad.cad import layout
    from mehpp_cad.cad.membrane import box

    result = builds[name]
    lay = layout(result.design)
    x0 = lay.x_min - lay.cap_plate - lay.barb_length
    x1 = lay.x_max + lay.cap_plate + lay.barb_length
    y1 = lay.body_half_width + lay.barb_length
    room = box(x0, x1, -lay.cap_half_width - 1, y1, -lay.cap_half_height - 1, lay.cap_half_height + 1)
    solids = list(result.solids.values())
    air = room.cut(solids[0].fuse(*solids[1:])).Solids()
    where = {"chamber": (lay.port_x, 0, (lay.outer + lay.stop) / 2),
             "side_gap": (lay.right / 2, (lay.tube_half_width + lay.chamber_half_width) / 2, 0),
             "lumen": (0, 0, 0), "outside": (0, 0, lay.top + 0.5)}
    regions = {k: [i for i, s in enumerate(air) if s.isInside(cq.Vector(*p))] for k, p in where.items()}
    assert all(len(v) == 1 for v in regions.values()), regions
    assert len(air) == 3
    assert regions["chamber"] == regions["side_gap"]  # upper and lower chamber joined
    assert len({regions[k][0] for k in ("chamber", "lumen", "outside")}) == 3
    lumen = air[regions["lumen"][0]].BoundingBox()
    assert lumen.xmin == pytest.approx(x0, abs=1e-2) and lumen.xmax == pytest.approx(x1, abs=1e-2)
    chamber = air[regions["chamber"][0]].BoundingBox()
    assert chamber.ymax == pytest.approx(y1, abs=1e-2)  # through the port barb
