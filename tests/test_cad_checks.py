"""Mesh checks: good meshes pass, each kind of deliberately broken mesh fails its check."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from mehpp_cad.cad import layout
from mehpp_cad.cad.build import part_solids, part_spec
from mehpp_cad.cad.checks import PartSpec, load_mesh, run_checks, wall_thickness
from mehpp_cad.cad.export import stl_bytes
from mehpp_cad.design import load_design

TOL = 0.01
FORM4 = (200.0, 125.0, 210.0)


@pytest.fixture(scope="module")
def baseline():
    """(design, layout, {part: (mesh, spec)}) of the baseline membrane and body."""
    design = load_design("designs/baseline.toml")
    lay = layout(design)
    out = {}
    for part, solid in part_solids(design, ("membrane", "housing_body")).items():
        mesh = load_mesh(stl_bytes(solid, TOL))
        out[part] = (mesh, part_spec(design, lay, part, solid.Volume(), TOL))
    return design, lay, out


def _failed(results) -> set[str]:
    return {k for k, r in results.items() if not r.passed}


def _plain_spec(mesh, min_wall=0.4, room=FORM4, volume=None) -> PartSpec:
    return PartSpec("test", float(mesh.volume if volume is None else volume), min_wall, room, TOL)


def test_exported_parts_pass_every_check(baseline):
    _, _, parts = baseline
    for part, (mesh, spec) in parts.items():
        assert _failed(run_checks(mesh, spec)) == set(), part


def test_deleted_faces_fail_watertight(baseline):
    mesh, spec = baseline[2]["membrane"]
    broken = mesh.copy()
    broken.update_faces(np.arange(len(broken.faces)) != 7)
    failed = _failed(run_checks(broken, spec))
    assert "watertight" in failed


def test_flipped_faces_fail_winding(baseline):
    mesh, spec = baseline[2]["membrane"]
    broken = mesh.copy()
    faces = broken.faces.copy()
    faces[:5] = faces[:5, ::-1]
    broken = trimesh.Trimesh(broken.vertices, faces, process=False)
    failed = _failed(run_checks(broken, spec))
    assert "winding_consistent" in failed


def test_internal_void_shell_fails(baseline):
    """A closed inverted shell inside the collar wall: watertight, but trapped resin."""
    _, lay, parts = baseline
    mesh, spec = parts["membrane"]
    x = lay.x_min + lay.flange / 2
    y = (lay.lumen_width / 2 + lay.collar_half_width) / 2
    void = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    void.apply_translation((x, y, 0.0))
    void.invert()
    broken = trimesh.util.concatenate([mesh, void])
    results = run_checks(broken, spec)
    assert results["watertight"].passed  # the void is closed: watertight alone misses it
    assert not results["no_internal_voids"].passed
    assert results["no_internal_voids"].value == 1


def test_second_body_fails_one_body(baseline):
    mesh, spec = baseline[2]["membrane"]
    extra = trimesh.creation.box(extents=(1, 1, 1))
    extra.apply_translation((0, 0, 50))
    assert "one_body" in _failed(run_checks(trimesh.util.concatenate([mesh, extra]), spec))


def test_volume_must_match_the_cad_solid(baseline):
    mesh, spec = baseline[2]["membrane"]
    off = PartSpec(spec.part, spec.cad_volume * 1.006, spec.min_wall, spec.build_volume,
                   spec.tolerance, spec.pockets, spec.probes)
    assert _failed(run_checks(mesh, off)) == {"volume"}


def test_thin_pocket_floor_is_caught_among_thick_walls():
    """A 30 x 30 x 6 mm block whose one 3 x 3 mm pocket leaves a 0.3 mm floor."""
    import cadquery as cq

    block = cq.Solid.makeBox(30, 30, 6)
    pocket = cq.Solid.makeBox(3, 3, 5.7, pnt=cq.Vector(13.5, 13.5, 0.3))
    mesh = load_mesh(stl_bytes(block.cut(pocket), TOL))
    res = run_checks(mesh, _plain_spec(mesh))
    assert _failed(res) == {"min_wall"}
    assert res["min_wall"].value["min"] == pytest.approx(0.3, abs=1e-3)
    # the same block with a 0.5 mm floor passes
    ok = cq.Solid.makeBox(30, 30, 6).cut(cq.Solid.makeBox(3, 3, 5.5, pnt=cq.Vector(13.5, 13.5, 0.5)))
    mesh = load_mesh(stl_bytes(ok, TOL))
    res = run_checks(mesh, _plain_spec(mesh))
    assert res["min_wall"].passed and res["min_wall"].value["min"] == pytest.approx(0.5, abs=1e-3)


def test_thin_plate_fails_and_grazing_rays_do_not_fake_thin_walls():
    plate = trimesh.creation.box(extents=(20, 20, 0.3))
    assert _failed(run_checks(plate, _plain_spec(plate))) == {"min_wall"}
    cube = trimesh.creation.box(extents=(10, 10, 10))
    res = run_checks(cube, _plain_spec(cube))
    assert res["min_wall"].passed
    assert res["min_wall"].value["min"] == pytest.approx(10.0, abs=1e-6)


def test_wall_thickness_of_a_tube():
    tube = trimesh.creation.annulus(r_min=2.0, r_max=2.5, height=10, sections=256)
    pts, faces = trimesh.sample.sample_surface(tube, 400, seed=1)
    th = wall_thickness(tube, pts, tube.face_normals[faces])
    th = th[np.isfinite(th)]
    assert np.median(th) == pytest.approx(0.5, abs=0.01)
    assert np.sort(th)[2] > 0.45


@pytest.mark.parametrize("length, fits", [(205.0, True), (215.0, False)])
def test_build_volume_in_any_axis_orientation(length, fits):
    bar = trimesh.creation.box(extents=(10, length, 10))  # too long for y (125), fits z (210)
    res = run_checks(bar, _plain_spec(bar))
    assert res["fits_build_volume"].passed is fits


def test_shifted_pockets_fail_the_geometry_check(baseline):
    mesh, spec = baseline[2]["membrane"]
    moved = mesh.copy()
    moved.apply_translation((0.0, 0.0, 0.05))  # 5 x the tessellation tolerance
    res = run_checks(moved, spec)
    assert _failed(res) == {"geometry"}
    assert "pocket" in res["geometry"].detail
    # a stop surface that is not where the design puts it
    mesh, spec = baseline[2]["housing_body"]
    wrong = [p if not p.name.startswith("stop_surface_upper") else
             type(p)(p.name, p.origin, p.direction, p.expected_z + 0.05) for p in spec.probes]
    spec2 = PartSpec(spec.part, spec.cad_volume, spec.min_wall, spec.build_volume,
                     spec.tolerance, spec.pockets, tuple(wrong))
    res = run_checks(mesh, spec2)
    assert _failed(res) == {"geometry"} and "stop_surface_upper" in res["geometry"].detail


def test_missing_pocket_fails_the_geometry_check(baseline):
    from mehpp_cad.cad.checks import PocketSpec

    mesh, spec = baseline[2]["membrane"]
    p = spec.pockets
    more = PocketSpec(p.role, p.xs + (p.xs[-1] + 1.0,), p.z_centre, p.magnet_thickness,
                      p.footprint, p.depth)
    spec2 = PartSpec(spec.part, spec.cad_volume, spec.min_wall, spec.build_volume,
                     spec.tolerance, more, spec.probes)
    res = run_checks(mesh, spec2)
    assert "expected" in res["geometry"].detail and not res["geometry"].passed


def test_checks_module_does_not_need_cadquery():
    import subprocess
    import sys

    code = ("import sys, trimesh; from mehpp_cad.cad.checks import run_checks, PartSpec; "
            "m = trimesh.creation.box(extents=(5, 5, 5)); "
            "r = run_checks(m, PartSpec('b', 125.0, 0.4, (200, 125, 210), 0.01)); "
            "print(all(c.passed for c in r.values()), 'cadquery' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["True", "False"]


def test_plugged_bore_fails_the_geometry_check():
    """The OCC pitfall the parts avoid: a plug left in a bore must not pass the checks."""
    from mehpp_cad.cad.housing import cap_from_layout
    from mehpp_cad.cad.membrane import cylinder

    design = load_design("designs/baseline.toml")
    lay = layout(design)
    cap = cap_from_layout(lay, "inlet")
    plug = cylinder(lay.fluid_bore / 2 + 0.01, (lay.x_min - 1.0, 0, 0), (1, 0, 0), 0.5)
    plugged = cap.fuse(plug).clean()
    mesh = load_mesh(stl_bytes(plugged, TOL))
    spec = part_spec(design, lay, "cap_inlet", plugged.Volume(), TOL)
    res = run_checks(mesh, spec)
    assert not res["geometry"].passed and "fluid_bore is blocked" in res["geometry"].detail
