"""Downpipes and facade cables on the inspected building: labels, placement, render."""

import numpy as np
import pytest
from pydantic import ValidationError

from rastergen.cameras import Camera, look_at
from rastergen.core.scene import Scene
from rastergen.geometry import build_building
from rastergen.labels import ComponentClass, SceneClass
from rastergen.scene.building import plain_meshes
from rastergen.scene.city import FIRST_INSTANCE_ID
from rastergen.scene.fixtures import FIRST_FIXTURE_ID, fixtures
from rastergen.spec.building import BuildingSpec, Fixtures

OPENINGS = (
    ComponentClass.WINDOW_PANE,
    ComponentClass.WINDOW_FRAME,
    ComponentClass.DOOR,
    ComponentClass.BALCONY,
    ComponentClass.RAILING,
)


@pytest.fixture(scope="module")
def fitted(small_building):
    return fixtures(small_building, np.random.default_rng(5))


def _kind(name: str) -> str:
    return name.split("/")[1]


def test_fixtures_are_labelled_as_what_they_are_never_as_damage(fitted, small_building):
    kinds = {_kind(m.name) for m in fitted}
    assert {"downpipe", "cable"} <= kinds
    for m in fitted:
        want = SceneClass.CABLE if _kind(m.name) == "cable" else SceneClass.FIXTURE
        assert m.scene_class == want, m.name
        assert m.component_class == 0 and m.damage_state == 0, m.name
        assert m.damage_map is None and m.crack_map is None and not m.cut, m.name
        assert FIRST_FIXTURE_ID <= m.instance_id < FIRST_INSTANCE_ID
    ids = [m.instance_id for m in fitted]
    assert len(set(ids)) == len(ids)
    pipes = [m for m in fitted if _kind(m.name) == "downpipe"]
    assert len(pipes) == small_building.spec.fixtures.downpipes
    hi = small_building.bounds()[1]
    for m in pipes:  # from the roof edge down to the ground
        b = m.bounds()
        assert b[0][2] < 0.2 and b[1][2] > hi[2] - 1.0


def test_no_fixture_meets_an_opening_a_balcony_or_another_fixture(fitted, small_building):
    held = [c.mesh.vertices for c in small_building.components if c.cls in OPENINGS]
    boxes = np.array([[v.min(0), v.max(0)] for v in held])
    for m in fitted:  # triangle by triangle (a cable run with its drop is an L)
        t = m.vertices[m.faces]
        lo, hi = t.min(axis=1), t.max(axis=1)
        hit = np.all((boxes[None, :, 0] < hi[:, None]) & (boxes[None, :, 1] > lo[:, None]), 2)
        assert not hit.any(), m.name
    pipes = [m.bounds() for m in fitted if _kind(m.name) == "downpipe"]
    for i, a in enumerate(pipes):
        for b in pipes[i + 1 :]:
            assert np.any((a[1] < b[0]) | (b[1] < a[0]))
    # the south facade has balconies in its bays 0 and 2 (every column line is next to
    # one): no downpipe there
    assert not any(_kind(m.name) == "downpipe" and "/south/" in m.name for m in fitted)


def test_fixtures_stand_off_the_facade_but_close_to_it(fitted, small_building):
    cols = np.concatenate([c.mesh.vertices for c in small_building.of_class(ComponentClass.COLUMN)])
    lo, hi = cols.min(axis=0), cols.max(axis=0)  # the column faces (balconies project)
    for m in fitted:
        b = m.bounds()
        outside = np.maximum(np.maximum(lo[:2] - b[0][:2], b[1][:2] - hi[:2]), 0)
        assert 0 < outside.max() < 0.35, m.name  # in front of a face, within 35 cm


def test_same_seed_same_bits_other_seed_other_places(small_building):
    a, b = (fixtures(small_building, np.random.default_rng(11)) for _ in range(2))
    assert [m.name for m in a] == [m.name for m in b]
    for m, n in zip(a, b, strict=True):
        for k in ("vertices", "normals", "faces"):
            assert getattr(m, k).tobytes() == getattr(n, k).tobytes()
    names = {
        tuple(m.name for m in fixtures(small_building, np.random.default_rng(s))) for s in range(6)
    }
    assert len(names) > 1


def test_fixtures_off(small_spec):
    spec = small_spec.model_copy(update={"fixtures": Fixtures(downpipes=0, cables=0)})
    assert fixtures(build_building(spec), np.random.default_rng(0)) == []


@pytest.mark.parametrize(
    ("patch", "field"),
    [
        ({"downpipes": -1}, "downpipes"),
        ({"downpipe_diameter": 1.0}, "downpipe_diameter"),
        ({"cable_clip_spacing": 0.0}, "cable_clip_spacing"),
        ({"formwork_panel": [0.6]}, "formwork_panel"),
        ({"rain_stains": 3.0}, "rain_stains"),
        ({"downpipe_colour": "grey"}, "downpipe_colour"),
        ({"gutters": True}, "gutters"),
    ],
)
def test_bad_fixture_values_name_their_field(patch, field):
    with pytest.raises(ValidationError, match=field):
        BuildingSpec.model_validate({"fixtures": patch})


def test_faces_wind_outward(fitted):
    for m in fitted:
        t = m.vertices[m.faces].astype(float)
        geometric = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
        along = np.einsum("ij,ij->i", geometric, m.normals[m.faces].mean(axis=1))
        assert np.all(along > 0), m.name


@pytest.mark.gl
def test_a_downpipe_renders_as_fixture_with_no_damage(renderer, fitted, small_building):
    pipe = next(m for m in fitted if _kind(m.name) == "downpipe")
    lo, hi = pipe.bounds()
    centre = (lo + hi) / 2
    centre[2] = 1.5
    lo_b, hi_b = small_building.bounds()
    mid = (lo_b + hi_b) / 2
    out = np.zeros(3)
    k = int(np.argmax(np.maximum(lo_b[:2] - lo[:2], hi[:2] - hi_b[:2])))
    out[k] = 1.0 if hi[k] > hi_b[k] else -1.0
    assert (centre - mid)[k] * out[k] > 0
    R, t = look_at(centre + 1.2 * out, centre)
    camera = Camera.from_fov(33, 33, 40, R, t, 0.05, 100.0)
    scene = Scene((*plain_meshes(small_building), *fitted))
    frame = renderer.render(scene, camera, ["scene", "component", "damage", "instance"])
    c = 16  # the image centre sees the pipe's axis
    assert frame["scene"][c, c] == SceneClass.FIXTURE
    assert frame["instance"][c, c] == pipe.instance_id
    on = frame["scene"] == SceneClass.FIXTURE
    assert on.sum() > 20
    assert np.all(frame["damage"][on] == 0) and np.all(frame["component"][on] == 0)
    assert (frame["scene"] == SceneClass.BUILDING).any()  # the column behind it
