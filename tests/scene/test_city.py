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
    # fixtures sit on the inspected building (rastergen.scene.fixtures), not in the city
    classes = {int(c) for c in SceneClass} - {
        SceneClass.NONE,
        SceneClass.BUILDING,
        SceneClass.FIXTURE,
    }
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
    volume: dict[int, float] = {}
    for m in town.meshes:
        along = np.einsum("ij,ij->i", _face_normals(m), m.normals[m.faces].mean(axis=1))
        assert np.all(along > 0), m.name  # counter-clockwise seen from the normal's side
        if m.scene_class in SOLID | {SceneClass.CABLE}:
            t = m.vertices[m.faces].astype(float)
            v = np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum()
            volume[m.instance_id] = volume.get(m.instance_id, 0.0) + v
    # closed: positive signed volume of each object (a neighbour's walls and the glass
    # in their openings are one surface between them)
    assert all(v > 0 for v in volume.values())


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


def _objects(town, cls: SceneClass) -> dict[int, dict[str, SceneMesh]]:
    """Per instance id of class ``cls``: its meshes by material name."""
    out: dict[int, dict[str, SceneMesh]] = {}
    for m in town.meshes:
        if m.scene_class == cls:
            out.setdefault(m.instance_id, {})[m.material.name] = m
    return out


def _parts(m: SceneMesh) -> int:
    """Connected parts of a mesh (vertices that share a position are one)."""
    _, key = np.unique(np.round(m.vertices, 5), axis=0, return_inverse=True)
    parent = np.arange(key.max() + 1)

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b, c in key.ravel()[m.faces.astype(np.int64)]:
        for x, y in ((a, b), (a, c)):
            parent[root(x)] = root(y)
    return len({root(i) for i in range(len(parent))})


def test_cars_have_a_body_a_glass_cabin_and_four_wheels(town):
    cars = _objects(town, SceneClass.VEHICLE)
    assert len(cars) >= 10
    for parts in cars.values():
        body = next(
            m
            for name, m in parts.items()
            if name.startswith("city_car_") and name not in ("city_car_glass", "city_car_tyre")
        )
        glass, tyres = parts["city_car_glass"], parts["city_car_tyre"]
        assert glass.material.roughness < 0.2 and max(glass.material.base_color[:3]) < 0.05
        assert _parts(tyres) == 4
        lo, hi = body.bounds()
        g_lo, g_hi = glass.bounds()
        t_lo = tyres.bounds()[0]
        assert t_lo[2] == pytest.approx(lo[2] - 0.3, abs=1e-3)  # the wheels stand on the road
        assert g_lo[2] > lo[2] + 0.5 and g_hi[2] < hi[2]  # the cabin sits under the roof
        # a greenhouse: narrower at the top than at its sill line
        top = glass.vertices[glass.vertices[:, 2] > g_hi[2] - 1e-3]
        low = glass.vertices[glass.vertices[:, 2] < g_lo[2] + 1e-3]
        assert np.ptp(top[:, :2], axis=0).min() < np.ptp(low[:, :2], axis=0).min()
        assert len(body.faces) + len(glass.faces) + len(tyres.faces) < 400


def test_trees_have_a_trunk_branches_and_a_crown_of_lobes(town):
    trees = _objects(town, SceneClass.TREE)
    assert len(trees) >= 10
    for parts in trees.values():
        trunk, crown = parts["city_trunk"], parts["city_crown"]
        assert 3 <= _parts(trunk) <= 4  # the trunk and two or three branches
        assert 3 <= _parts(crown) <= 4  # overlapping lobes
        # lobes are irregular: their corners do not lie on one sphere
        first = crown.vertices[:42].astype(float)
        r = np.linalg.norm(first - first.mean(axis=0), axis=1)
        assert r.std() / r.mean() > 0.03
        assert trunk.bounds()[0][2] < crown.bounds()[0][2]
        assert crown.material.base_color_map is not None  # leaves


def _ray_hits(mesh: SceneMesh, origins: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """(N,) distance along ``direction`` to the first face of ``mesh`` (inf: none)."""
    import trimesh

    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    dirs = np.tile(direction, (len(origins), 1))
    loc, ray, _ = tm.ray.intersects_location(origins, dirs, multiple_hits=False)
    out = np.full(len(origins), np.inf)
    out[ray] = np.einsum("ij,j->i", loc - origins[ray], direction)
    return out


def _south_facade(walls: SceneMesh) -> float:
    """The y of a neighbour's south wall plane: where most of its south-facing area lies."""
    tri = walls.vertices[walls.faces].astype(float)
    south = walls.normals[walls.faces[:, 0], 1] < -0.99
    ys, counts = np.unique(np.round(tri[south, 0, 1], 4), return_counts=True)
    return float(ys[np.argmax(counts)])


def test_neighbour_windows_sit_behind_their_facade_over_sills(town):
    seen = 0
    for parts in _objects(town, SceneClass.NEIGHBOUR).values():
        glass = parts["city_windows"]
        walls = next(m for n, m in parts.items() if n.startswith("city_facade_"))
        south = glass.normals[glass.faces[:, 0], 1] < -0.99
        if not south.any():
            continue  # a party wall
        facade = _south_facade(walls)
        # rays from the street towards +y through the centres of the south windows
        centres = glass.vertices[glass.faces[south]].astype(float).mean(axis=1)
        origins = centres + np.array([0.0, -5.0, 0.0])
        d = np.array([0.0, 1.0, 0.0])
        to_glass, to_wall = _ray_hits(glass, origins, d), _ray_hits(walls, origins, d)
        assert np.all(np.isinf(to_wall) | (to_wall > to_glass))  # nothing covers the glass
        np.testing.assert_allclose(origins[:, 1] + to_glass - facade, 0.14, atol=1e-4)
        # under each window a sill projects 6 cm from the wall
        below = origins - np.array([0.0, 0.0, 0.02])
        below[:, 2] = glass.vertices[glass.faces[south]][:, :, 2].min(axis=1) - 0.02
        np.testing.assert_allclose(
            origins[:, 1] + _ray_hits(walls, below, d), facade - 0.06, atol=1e-4
        )
        roof = parts["city_roof"]
        assert np.all(roof.bounds()[0][:2] < walls.bounds()[0][:2] - 0.1)  # a cornice
        seen += 1
    assert seen >= 5
