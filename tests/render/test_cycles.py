"""The Cycles backend against the raster backend on a tiny damaged building."""

import os

import cv2
import numpy as np
import pytest

from rastergen.cameras import Camera, look_at
from rastergen.core.colour import srgb_to_linear
from rastergen.render.cycles import INSTALL_HINT, CyclesRenderer, blender_python

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def cycles():
    if blender_python() is None:
        if os.environ.get("CI"):  # CI installs the extra: its absence is a failure there
            pytest.fail(INSTALL_HINT)
        pytest.skip(INSTALL_HINT)
    with CyclesRenderer(samples=8) as r:
        yield r


@pytest.fixture(scope="module")
def damaged_scene(tmp_path_factory):
    from rastergen.damage.building import damage_building
    from rastergen.geometry import build_building
    from rastergen.materials.compose import textured_meshes
    from rastergen.scene import building_scene
    from rastergen.seeding import Seeds
    from rastergen.spec import BuildingSpec
    from rastergen.spec.damage import DamageOptions
    from rastergen.spec.structure import LocalOptions
    from rastergen.structure.components import analyse_walls

    spec = BuildingSpec.model_validate(
        {
            "stories": 2,
            "story_heights": 3.0,
            "bays_x": 1,
            "bay_widths_x": 4.0,
            "bays_y": 1,
            "bay_widths_y": 3.5,
            "finish": {"frame_paint": "#b0b4b8"},
        }
    )
    cache = str(tmp_path_factory.mktemp("cache"))
    types = analyse_walls(spec, LocalOptions(mesh_m=0.3, step_mm=2.0, grid=32, cache_dir=cache))
    building = build_building(spec, texel_mm=20.0)
    seeds = Seeds(11).child("building", 0)
    drifts = {"x": [0.02, 0.012], "y": [0.015, 0.01]}
    damage = damage_building(
        building, drifts, types, DamageOptions(rebar_probability=[0, 1, 1, 1]), seeds
    )
    return building, building_scene(building, textured_meshes(building, seeds, damage))


def _camera(building, offset, size=(64, 48), hfov=50.0):
    lo, hi = building.bounds()
    c = (lo + hi) / 2
    R, t = look_at(c + np.asarray(offset), c)
    return Camera.from_fov(*size, hfov, R, t, near=0.5, far=300.0)


@pytest.mark.parametrize("offset", [(-9.0, -12.0, 6.0), (11.0, 8.0, 3.0)])
def test_cycles_agrees_with_the_raster_backend(cycles, renderer, damaged_scene, offset):
    building, scene = damaged_scene
    cam = _camera(building, offset)
    ras = renderer.render(scene, cam)
    cyc = cycles.render(scene, cam)
    assert cyc.backend == "cycles" and set(cyc.arrays) == set(ras.arrays)
    for name in ("component_class", "component", "instance", "damage_state", "scene"):
        assert (cyc[name] == ras[name]).mean() >= 0.99, name
    both = (cyc["depth"] > 0) & (ras["depth"] > 0)
    assert both.mean() > 0.5
    rel = np.abs(cyc["depth"][both] / ras["depth"][both] - 1)
    assert np.mean(rel < 0.01) >= 0.99
    # damage labels from the same damage textures and crack fields
    assert (cyc["damage"] == ras["damage"]).mean() >= 0.99
    spall = ras["damage"] >= 2
    if spall.any():
        assert (cyc["damage"][spall] == ras["damage"][spall]).mean() > 0.9
    # mean colour of each class over its interior pixels (Cycles filters over 1.5 px)
    for cl in np.unique(ras["component_class"]):
        mask = (ras["component_class"] == cl).astype(np.uint8)
        inner = cv2.erode(mask, np.ones((3, 3), np.uint8)).astype(bool)
        inner &= cyc["component_class"] == cl
        if inner.sum() >= 40:
            gap = cyc["rgb"][inner].mean(0) - ras["rgb"][inner].mean(0)
            assert np.abs(gap).max() <= 12, (int(cl), gap)


def test_cycles_reports_its_passes_and_refuses_what_it_cannot(cycles, damaged_scene):
    from rastergen.render import PASSES
    from rastergen.render.frame import RenderError

    building, scene = damaged_scene
    assert cycles.supported_passes == frozenset(PASSES)
    frame = cycles.render(scene, _camera(building, (-9.0, -12.0, 6.0)), ["rgb"])
    assert set(frame.arrays) == {"rgb"} and frame.arrays["rgb"].shape == (48, 64, 3)
    cam = _camera(building, (-9.0, -12.0, 6.0))
    distorted = Camera(cam.K, 64, 48, cam.R, cam.t, distortion=(-0.2, 0, 0, 0, 0))
    with pytest.raises(RenderError, match="pinhole"):
        cycles.render(scene, distorted)


def test_a_missing_blender_names_the_extra(monkeypatch, tmp_path):
    from rastergen.errors import EnvironmentProblem

    monkeypatch.setenv("RASTERGEN_BLENDER_PYTHON", str(tmp_path / "no-python"))
    assert blender_python() is None
    with pytest.raises(EnvironmentProblem, match=r"rastergen\[cycles\]"):
        CyclesRenderer()


def test_generate_with_the_cycles_backend_records_it(cycles, tmp_path):
    import json

    import yaml

    from rastergen.cli import main

    cfg = tmp_path / "c.yaml"
    cfg.write_text(
        yaml.safe_dump(
            {
                "seed": 2,
                "building": {"stories": 1, "bays_x": 1, "bays_y": 1},
                "geometry": {"texel_mm": 50.0},
                "render": {"width": 48, "height": 32, "cycles": {"samples": 2}},
                "scene": {"city": {"enabled": False}},
                "dataset": {
                    "damaged": False,
                    "surveys": [{"plan": {"kind": "uav_survey", "rings": 1, "views_per_ring": 2}}],
                },
            }
        )
    )
    out = tmp_path / "ds"
    assert main(["generate", str(cfg), "--out", str(out), "--backend", "cycles"]) == 0
    lines = [json.loads(x) for x in (out / "manifest.jsonl").read_text().splitlines()]
    assert len(lines) == 2 and {e["backend"] for e in lines} == {"cycles"}
    assert all((out / f).is_file() for e in lines for f in e["files"].values())


def test_cycles_draws_and_labels_the_cracks_of_the_distance_field(cycles, renderer, damaged_scene):
    building, scene = damaged_scene
    wall = next(m for m in scene.meshes if m.crack_map is not None and m.component_class == 4)
    comp = next(c for c in building.components if c.name == wall.name)
    p = comp.panel
    o, u, v = (np.asarray(x, float) for x in (p.origin, p.u, p.v))
    centre = o + u * p.width / 2 + v * p.height / 2
    R, t = look_at(centre + np.cross(u, v) * 2.5, centre)
    cam = Camera.from_fov(160, 120, 60.0, R, t, near=0.3, far=100.0)
    ras, cyc = renderer.render(scene, cam), cycles.render(scene, cam)
    crack_r, crack_c = ras["damage"] == 1, cyc["damage"] == 1
    assert crack_r.sum() > 30
    assert (crack_r & crack_c).sum() / (crack_r | crack_c).sum() >= 0.95  # same crack pixels
    assert (ras["damage"] == cyc["damage"]).mean() >= 0.995
    # darker in the Cycles image too: the same pixels without the crack fields
    from dataclasses import replace

    from rastergen.scene import Scene

    plain = Scene(tuple(replace(m, crack_map=None) for m in scene.meshes), scene.sun, scene.sky)
    without = cycles.render(plain, cam, ["rgb"])["rgb"].astype(float).mean(-1)
    lum = cyc["rgb"].astype(float).mean(-1)
    assert lum[crack_c].mean() < without[crack_c].mean() - 8
    assert np.abs(lum[~crack_c] - without[~crack_c]).mean() < 1.0  # and only there


def test_the_worker_reads_the_shared_constants_from_the_scene_json(damaged_scene, tmp_path):
    """The worker imports nothing of rastergen: every shared constant it uses comes in
    scene.json, with the value rastergen.constants has (the shaders' #defines)."""
    import json
    import re

    from rastergen import constants
    from rastergen.render.cycles import _WORKER, export_scene

    _, scene = damaged_scene
    export_scene(scene, tmp_path)
    sent = json.loads((tmp_path / "scene.json").read_text())["constants"]
    assert sent == constants.worker_constants() == {c.name: c.value for c in constants.SHARED}
    assert sent["CORNER_SLACK"] == constants.CORNER_SLACK
    assert sent["DAMAGE_SPALL"] == constants.DAMAGE_ID["spall"]
    source = _WORKER.read_text()
    assert not re.search(r"^\s*(import|from)\s+rastergen", source, re.M)
    used = set(re.findall(r'\bk\["(\w+)"\]', source))
    assert used <= set(sent)
    expected = {"CORNER_SLACK", "FOOT_SPREAD", "CRACK_ZERO", "CRACK_STEPS", "CRACK_ALBEDO"}
    assert used >= expected | {"DAMAGE_NONE", "DAMAGE_CRACK", "DAMAGE_SPALL", "DAMAGE_REBAR"}


def _sun_from(azimuth_deg: float, elevation_deg: float) -> tuple[float, float, float]:
    """Unit vector towards a sun at a compass azimuth (from north, clockwise) and elevation."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    return (float(np.sin(az) * np.cos(el)), float(np.cos(az) * np.cos(el)), float(np.sin(el)))


def test_the_backends_agree_on_sunlit_and_shaded_walls_under_low_and_high_suns(
    cycles, renderer, damaged_scene
):
    """One renderer per backend renders the same meshes under a high sun, a low one and
    the high one again (as the surveys of one building follow each other): the mean
    linear radiance of the sunlit south wall and of the shaded east wall agrees within
    15 % (sunlit) and 25 % (shaded: sky light only, where Cycles' bounces from the
    ground add what the raster backend's analytic ground term approximates).

    A Cycles renderer that kept the first survey's sun for the next (the issue-17
    finding: a south facade in sun under the raster backend and in shade under
    Cycles) fails here on the low sun."""
    from rastergen.core.colour import srgb_to_linear
    from rastergen.scene import Scene, Sky, Sun

    building, scene = damaged_scene
    cam = _camera(building, (8.0, -10.0, 2.0), size=(240, 180), hfov=55.0)
    walls = {"south (sunlit)": (0.0, -1.0, 0.0), "east (shaded)": (1.0, 0.0, 0.0)}
    suns = {"high": _sun_from(200, 72), "low": _sun_from(200, 12)}
    for name in ("high", "low", "high"):
        lit = Scene(scene.meshes, Sun(suns[name], (3.2, 3.0, 2.7)), Sky(), scene.exposure)
        ras, cyc = renderer.render(lit, cam), cycles.render(lit, cam)
        for wall, normal in walls.items():
            facing = (ras["normals"] @ np.asarray(normal, np.float32)) > 0.8  # normal maps
            mask = facing & (ras["component_class"] == 4) & (ras["damage"] == 0)
            inner = cv2.erode(mask.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
            inner &= cyc["component_class"] == 4
            assert inner.sum() >= 200, (name, wall, int(inner.sum()))
            r = srgb_to_linear(ras["rgb"][inner] / 255.0).mean(0)
            c = srgb_to_linear(cyc["rgb"][inner] / 255.0).mean(0)
            tol = 0.15 if "sunlit" in wall else 0.25
            assert np.all(np.abs(c / r - 1) <= tol), (name, wall, r.round(3), c.round(3))


def test_the_backends_show_the_same_room_behind_a_sunlit_window(cycles):
    """Cycles gets the raster backend's rooms as real surfaces behind clear glass
    (rastergen.render.windows): through a sunlit south window both show the same room,
    the labels agree on the pane, and its mean display-linear value agrees within 30 %
    (measured: 0.0548 raster, 0.0555 Cycles; ROOM_LIGHT is set by it. Cycles adds the
    sun's patch on the floor, the raster rooms the sun's share of the facade's light)."""
    from rastergen.core.colour import srgb_to_linear
    from rastergen.core.sky import Sun
    from rastergen.geometry import build_building
    from rastergen.render.raster import RasterRenderer
    from rastergen.render.windows import cell_meshes, room_meshes
    from rastergen.scene import scene_from_building
    from rastergen.spec import BuildingSpec

    spec = {
        "stories": 2,
        "bays_x": 2,
        "bays_y": 1,
        "openings": {"south": {"typical": {"kind": "window", "width": 2.0, "height": 1.6}}},
    }
    building = build_building(BuildingSpec.model_validate(spec), texel_mm=40.0)
    pane = next(c for c in building.components if c.name == "window_pane/south/s1/b0")
    c = pane.mesh.vertices.mean(0)
    scene = scene_from_building(building, sun=Sun((-0.262, -0.7198, 0.6428)))
    mesh = next(m for m in scene.meshes if m.instance_id == pane.instance_id)
    assert room_meshes(mesh) and cell_meshes([mesh], building.bounds())
    R, t = look_at(c + np.array([1.0, -4.0, 0.3]), c, (0, 0, 1))
    cam = Camera.from_fov(120, 90, 50, R, t, near=0.2, far=200)
    with RasterRenderer(windows="interior") as raster:
        ras = raster.render(scene, cam, passes=("rgb", "instance"))
    ref = cycles.render(scene, cam, passes=("rgb", "instance"))
    on_pane = ras["instance"] == pane.instance_id
    assert on_pane.sum() > 1000
    assert (ref["instance"][on_pane] == pane.instance_id).mean() > 0.995
    a = srgb_to_linear(ras["rgb"][on_pane] / 255.0).mean()
    b = srgb_to_linear(ref["rgb"][on_pane] / 255.0).mean()
    assert abs(a - b) <= 0.3 * b, (a, b)


def test_cycles_cuts_spalls_by_the_same_field_below_a_texel(
    cycles, renderer, damaged_scene, ray_uvs
):
    """Zoomed in to ten pixels a texel on a spall's outline, Cycles cuts the hole and
    labels it where the raster passes do (the spall field's bilinear zero crossing),
    not on the nearest texels' staircase."""
    _, scene = damaged_scene
    face = next(m for m in scene.meshes if m.cut and m.component_class == 4)
    assert face.spall_field is not None
    ids = face.damage_map[::-1]  # GL orientation: row 0 at v = 0
    h, w = ids.shape
    spall = ids == 2
    edge = spall & ~(cv2.erode(spall.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)
    rows, cols = np.nonzero(edge)
    k = len(rows) // 2
    target = np.array([(cols[k] + 0.5) / w, (rows[k] + 0.5) / h])
    tri = face.uvs[face.faces].astype(np.float64)  # (F, 3, 2)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    det = np.where(np.abs(det) < 1e-12, 1e-12, det)
    l1 = (
        (target[0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (target[1] - a[:, 1])
    ) / det
    l2 = (
        (b[:, 0] - a[:, 0]) * (target[1] - a[:, 1]) - (target[0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    ) / det
    hit = np.nonzero((l1 >= 0) & (l2 >= 0) & (l1 + l2 <= 1))[0][0]
    corner = face.vertices[face.faces[hit]].astype(np.float64)
    spot = corner[0] + l1[hit] * (corner[1] - corner[0]) + l2[hit] * (corner[2] - corner[0])
    normal = face.normals[face.faces[hit][0]].astype(np.float64)
    R, t = look_at(spot + normal * 1.0, spot)
    K = np.array([[500.0, 0, 32], [0, 500.0, 32], [0, 0, 1]])
    cam = Camera(K, 64, 64, R, t, near=0.05, far=50.0)  # 2 mm pixels, 20 mm texels
    passes = ["damage", "instance"]
    ras, cyc = renderer.render(scene, cam, passes), cycles.render(scene, cam, passes)
    on = ras["instance"] == cyc["instance"]
    assert on.mean() > 0.95
    both = (ras["damage"] == 2) & on
    assert both.sum() > 100 and (~both & on).sum() > 100
    assert (ras["damage"][on] == cyc["damage"][on]).mean() >= 0.99
    pix, uv = ray_uvs(face, cam)
    texel = np.clip(np.floor(uv * (w, h)).astype(int), 0, (w - 1, h - 1))
    staircase = ids[texel[:, 1], texel[:, 0]] == 2
    assert ((cyc["damage"].reshape(-1)[pix] == 2) != staircase).sum() > 10


def test_a_sunlit_facade_lights_the_shaded_wall_across_the_street_in_both_backends(
    cycles, box_mesh
):
    """The inspected building's north wall in shade, facing a long neighbour facade 8 m
    across the street in the sun: in Cycles most of the wall's light bounces off that
    facade. The raster backend's occluded share of the wall's hemisphere takes the
    light of what stands around the building in the environment map (BOUNCE). The
    wall's linear radiance agrees within 15 %, and painting the facade nearly black
    darkens the wall in both backends by the same within 15 % (Cycles at 256 samples).
    Light bounced between occluders of the wall's own albedo (multi-bounce) would not
    change the raster wall at all; the block's mean with the ground in it (the street
    in front of the facade, the ground under the left-out building) darkened it by a
    third less than Cycles."""
    from rastergen.labels import SCENE
    from rastergen.render.raster import RasterRenderer
    from rastergen.scene import Scene, Sky, Sun

    e = np.radians(35.0)
    sun = Sun((0.0, -np.cos(e), np.sin(e)), (3.2, 3.0, 2.7))  # from the south
    R, t = look_at(np.array([0.0, 9.0, 1.6]), np.array([0.0, 3.0, 3.5]))
    cam = Camera.from_fov(96, 72, 60.0, R, t, near=0.1, far=300.0)
    wall = {}
    with RasterRenderer(ambient_occlusion=True) as raster, CyclesRenderer(samples=256) as path:
        for paint, colour in (("light", (0.7, 0.68, 0.62)), ("black", (0.02, 0.02, 0.02))):
            meshes = (
                box_mesh("ground", (-60, -60, -0.2), (60, 60, 0.0), "ground", (0.2, 0.2, 0.2)),
                box_mesh("building", (-3, -3, 0), (3, 3, 9), "building", (0.6, 0.6, 0.6)),
                box_mesh("facade", (-40, 11, 0), (40, 14, 12), "neighbour", colour),
            )
            scene = Scene(meshes, sun, Sky())
            ras, cyc = raster.render(scene, cam), path.render(scene, cam)
            north = (ras["normals"] @ np.array([0, 1, 0], np.float32)) > 0.99
            north &= ras["scene"] == SCENE.by_name("building").id
            north &= cyc["scene"] == SCENE.by_name("building").id
            assert north.sum() > 1500
            wall[paint] = [srgb_to_linear(f["rgb"][north] / 255.0).mean(0) for f in (ras, cyc)]
    r, c = wall["light"]
    assert np.all(np.abs(c / r - 1) <= 0.15), (r.round(4), c.round(4))
    drop_raster = wall["light"][0] - wall["black"][0]
    drop_cycles = wall["light"][1] - wall["black"][1]
    assert np.all(drop_raster > 0.5 * wall["light"][0]), drop_raster
    assert np.all(np.abs(drop_cycles / drop_raster - 1) <= 0.15), (drop_raster, drop_cycles)
