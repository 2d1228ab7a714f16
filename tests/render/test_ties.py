"""No pixel depends on a depth tie: the tie detector and what it checks.

The detector renders the label pass twice, once keeping the first of two fragments at
exactly equal depth (``depth_ties="first"``, how frames are made) and once the last
(``"last"``); a pixel that differs between the two depends on a tie, so on the draw
order, which is what made two runs of one config differ.

On main before the float depth buffer (24-bit fixed-point depth with the standard
z mapping: about 1.5 mm of depth resolution at 50 m) this detector found 33 tie pixels
over the 30 quickstart views: the ground against neighbours and parked cars where they
stand on it, slabs against columns, beams and parapets, walls against window frames
and beams, panes against frames. With reversed z in a 32-bit float depth buffer it
finds none.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rastergen.cameras import Camera, look_at
from rastergen.render.raster import RasterRenderer
from rastergen.scene import Material, Scene, SceneMesh

pytestmark = pytest.mark.gl

REPO = Path(__file__).resolve().parents[2]
LABELS = ("component_class", "instance", "damage_state", "damage", "scene", "depth")


@pytest.fixture(scope="module")
def last_wins():
    with RasterRenderer(depth_ties="last") as r:
        yield r


def _ties(first: RasterRenderer, last: RasterRenderer, scene: Scene, camera: Camera) -> int:
    a = first.render(scene, camera, LABELS)
    b = last.render(scene, camera, LABELS)
    return int(np.sum(np.any([a[p] != b[p] for p in LABELS], axis=0)))


def _quad(name: str, z: float, instance: int, half: float = 20.0) -> SceneMesh:
    v = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]])
    return SceneMesh(
        name=name,
        vertices=v.astype(np.float32),
        normals=np.tile(np.float32([0, 0, 1]), (4, 1)),
        uvs=np.zeros((4, 2), np.float32),
        faces=np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
        material=Material(name),
        instance_id=instance,
    )


def _down(height: float, size: int = 48) -> Camera:
    R, t = look_at((0.3, 0.2, height), (0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0))
    return Camera.from_fov(size, size, 40.0, R, t, near=0.1, far=2000.0)


def test_the_detector_finds_coincident_surfaces(renderer, last_wins):
    """Two quads in one plane: every pixel of them is a tie, and the detector sees it."""
    scene = Scene((_quad("a", 0.0, 1), _quad("b", 0.0, 2)))
    cam = _down(10.0)
    assert _ties(renderer, last_wins, scene, cam) == cam.width * cam.height
    first = renderer.render(scene, cam, ["instance"])["instance"]
    last = last_wins.render(scene, cam, ["instance"])["instance"]
    assert set(np.unique(first)) == {1} and set(np.unique(last)) == {2}


@pytest.mark.parametrize("height, gap_mm", [(60.0, 0.3), (300.0, 2.0)])
def test_surfaces_a_fraction_of_a_millimetre_apart_are_ordered_far_away(
    renderer, last_wins, height, gap_mm
):
    """Float reversed z resolves what 24-bit depth could not (about 2.2 mm at 60 m and
    54 mm at 300 m with near 0.1 m): the nearer quad wins whichever is drawn first."""
    gap = gap_mm / 1000
    cam = _down(height)
    for order in ((0.0, gap), (gap, 0.0)):
        scene = Scene(tuple(_quad(f"q{k}", z, 10 + k, height) for k, z in enumerate(order)))
        near = 10 + int(np.argmax(order))
        for r in (renderer, last_wins):
            assert set(np.unique(r.render(scene, cam, ["instance"])["instance"])) == {near}


def test_the_bundled_presets_default_views_have_no_ties(renderer, last_wins):
    """``rastergen render``'s scene (a building on its ground plane) and default camera
    for three presets, at the default 640x360."""
    from rastergen.cameras.from_spec import camera_from_options
    from rastergen.geometry import build_building
    from rastergen.scene import scene_from_building
    from rastergen.spec import load_config

    for preset in ("corner-1", "narrow-2", "commercial-3"):
        config = load_config(REPO / "configs" / "buildings" / f"{preset}.yaml")
        building = build_building(config.building_spec(), texel_mm=config.geometry.texel_mm)
        camera = camera_from_options(config.render, building.bounds())
        scene = scene_from_building(building)
        assert _ties(renderer, last_wins, scene, camera) == 0, preset


def test_the_quickstart_views_have_no_ties(renderer, last_wins, quickstart_run):
    """Every view of the main job at its real size: the damaged, textured building
    (spall reliefs, rebar, crack fields) in its city block."""
    from rastergen.generate import frame_jobs

    run = quickstart_run
    jobs = frame_jobs([run])
    assert len(jobs) == 55  # UAV survey, ground views, close-ups
    counts = {}
    for job in jobs:
        scene = run.survey_scene(job.survey)
        counts[job.frame] = _ties(renderer, last_wins, scene, job.view.camera)
    assert sum(counts.values()) == 0, {k: v for k, v in counts.items() if v}
