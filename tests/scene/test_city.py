"""The procedural city context: labels, ids, clearances, obstacles, orientation, render."""

import numpy as np
import pytest
from pydantic import ValidationError

from rastergen.cameras import Camera, look_at
from rastergen.core.primitives import box
from rastergen.core.scene import Material, Scene, SceneMesh
from rastergen.labels import SceneClass
from rastergen.scene.city import CLEARANCE, FIRST_INSTANCE_ID, city
from rastergen.spec.city import CitySpec

BOUNDS = np.array([[0.0, 0.0, 0.0], [20.0, 15.0, 13.0]])
SOLID = {SceneClass.NEIGHBOUR, SceneClass.TREE, SceneClass.POLE, SceneClass.VEHICLE}
FLAT = {SceneClass.GROUND, SceneClass.ROAD, SceneClass.ROAD_MARKING, SceneClass.SIDEWALK}


@pytest.fixture(scope="module")
def town():
    return city(BOUNDS, CitySpec(), np.random.default_rng(7))


def _boxes_hit(lo, hi, boxes) -> np.ndarray:
    return np.all((boxes[:, 0] < hi) & (boxes[:, 1] > lo), axis=1)


def test_same_seed_same_city_and_another_seed_another():
    a, b = (city(BOUNDS, CitySpec(), np.random.default_rng(3)) for _ in range(2))
    assert len(a.meshes) == len(b.meshes)
    for m, n in zip(a.meshes, b.meshes, strict=True):
        assert m.name == n.name and m.instance_id == n.instance_id
        for k in ("vertices", "normals", "uvs", "faces"):
            np.testing.assert_array_equal(getattr(m, k), getattr(n, k))
    np.testing.assert_array_equal(a.obstacles, b.obstacles)
    c = city(BOUNDS, CitySpec(), np.random.default_rng(4))
    assert not np.array_equal(a.obstacles, c.obstacles)


def test_labels_and_instance_ids(town):
    classes = {int(c) for c in SceneClass} - {SceneClass.NONE, SceneClass.BUILDING}
    owner: dict[int, str] = {}
    for m in town.meshes:
        assert m.scene_class in classes and m.component_class == 0
        assert m.instance_id >= FIRST_INSTANCE_ID
        obj = m.name.rsplit("_", 1)[0]  # the meshes of one object share its id
        assert owner.setdefault(m.instance_id, obj) == obj
        assert m.vertices.dtype == m.normals.dtype == m.uvs.dtype == np.float32
        assert m.faces.dtype == np.uint32 and m.uvs.shape == (len(m.vertices), 2)
        np.testing.assert_allclose(np.linalg.norm(m.normals, axis=1), 1.0, atol=1e-5)
    assert {m.scene_class for m in town.meshes} == classes
    assert sum(len(m.faces) for m in town.meshes) < 60_000
    assert len({id(m.material) for m in town.meshes}) <= 24  # one material per kind


def test_nothing_touches_the_building_or_stands_before_its_facades(town):
    keep_out = BOUNDS + np.array([[-1.0], [1.0]]) * CLEARANCE
    spec = CitySpec()
    curb = spec.setback + spec.sidewalk_width  # the street starts here
    before = BOUNDS + np.array([[-curb, -curb, -1.0], [curb, curb, 100.0]])
    for m in town.meshes:
        lo, hi = m.bounds()
        if m.scene_class in {*FLAT, SceneClass.CURB}:
            assert hi[2] <= BOUNDS[0, 2] + 0.02  # under or beside the building, never in it
            continue
        assert not _boxes_hit(lo, hi, keep_out[None]).any(), m.name
        assert not _boxes_hit(lo, hi, before[None]).any(), m.name
    assert not _boxes_hit(*before, town.obstacles).any()


def test_the_ground_reaches_the_uav_horizon(town):
    flat = [m for m in town.meshes if m.scene_class in FLAT]
    lo = np.min([m.bounds()[0] for m in flat], axis=0)
    hi = np.max([m.bounds()[1] for m in flat], axis=0)
    centre = BOUNDS.mean(axis=0)
    assert np.all(centre[:2] - lo[:2] >= 150) and np.all(hi[:2] - centre[:2] >= 150)


def test_obstacles_cover_every_solid_mesh(town):
    boxes = town.obstacles
    assert boxes.ndim == 3 and boxes.shape[1:] == (2, 3) and np.all(boxes[:, 1] > boxes[:, 0])
    for m in town.meshes:
        if m.scene_class in SOLID:
            v = m.vertices[:, None].astype(float)
            inside = np.all((v >= boxes[None, :, 0] - 1e-4) & (v <= boxes[None, :, 1] + 1e-4), 2)
            assert inside.any(axis=1).all(), m.name
    lo, hi = boxes[0]
    assert town.blocked(np.stack([(lo + hi) / 2, [1e4, 1e4, 1e4]])).tolist() == [True, False]


def _face_normals(m: SceneMesh) -> np.ndarray:
    t = m.vertices[m.faces].astype(float)
    return np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])


def test_faces_wind_outward(town):
    for m in town.meshes:
        along = np.einsum("ij,ij->i", _face_normals(m), m.normals[m.faces].mean(axis=1))
        assert np.all(along > 0), m.name  # counter-clockwise seen from the normal's side
        if m.scene_class in SOLID | {SceneClass.CABLE}:  # closed: positive signed volume
            t = m.vertices[m.faces].astype(float)
            assert np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() > 0, m.name


def test_box_is_closed_and_outward():
    v, n, f = box([1, 2, 3], [2, 4, 7])
    t = v[f]
    volume = np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6
    assert volume == pytest.approx(8.0)
    geometric = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    assert np.all(np.einsum("ij,ij->i", geometric, n[f[:, 0]]) > 0)


def test_disabled_city_is_empty():
    empty = city(BOUNDS, CitySpec(enabled=False), np.random.default_rng(0))
    assert empty.meshes == () and empty.obstacles.shape == (0, 2, 3)


@pytest.mark.parametrize(
    ("patch", "field"),
    [
        ({"street_width": -1.0}, "street_width"),
        ({"tree_probability": 1.5}, "tree_probability"),
        ({"neighbour_stories": [4, 2]}, "neighbour_stories"),
        ({"neighbour_colours": ["red"]}, "neighbour_colours"),
        ({"trees": True}, "trees"),
    ],
)
def test_bad_spec_values_name_their_field(patch, field):
    with pytest.raises(ValidationError, match=field):
        CitySpec.model_validate(patch)


def _stand_in() -> SceneMesh:
    v, n, f = box(BOUNDS[0], BOUNDS[1])
    return SceneMesh(
        "inspected",
        v.astype(np.float32),
        n.astype(np.float32),
        np.zeros((len(v), 2), np.float32),
        f.astype(np.uint32),
        Material("stand_in", (0.5, 0.5, 0.5, 1.0)),
        instance_id=1,
        scene_class=int(SceneClass.BUILDING),
    )


@pytest.mark.gl
def test_a_uav_view_shows_the_city(renderer, town):
    scene = Scene((_stand_in(), *town.meshes))
    centre = BOUNDS.mean(axis=0)
    R, t = look_at(centre + np.array([-35.0, -45.0, 30.0]), centre)
    camera = Camera.from_fov(96, 64, 75, R, t, 0.1, 1000.0)
    frame = renderer.render(scene, camera, ["scene", "instance", "depth"])
    labels = frame["scene"]
    seen = set(np.unique(labels).tolist())
    wanted = {SceneClass.BUILDING, SceneClass.ROAD, SceneClass.SIDEWALK, SceneClass.NEIGHBOUR}
    assert wanted | {SceneClass.TREE} <= seen
    assert np.all(labels[32:] != SceneClass.NONE)  # the ground covers the lower image
    context = labels > SceneClass.BUILDING
    assert np.all(frame["instance"][context] >= FIRST_INSTANCE_ID)
    assert np.all(np.isfinite(frame["depth"][context]))
