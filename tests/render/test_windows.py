"""Windows (rastergen.render.windows): rooms behind the glass by interior mapping, the
block mirrored in it; RGB only, every label as it was."""

import numpy as np
import pytest

from rastergen.cameras import Camera, look_at
from rastergen.core.sky import Sun
from rastergen.geometry import build_building
from rastergen.geometry.scene_mesh import window_rooms
from rastergen.labels import SCENE, ComponentClass
from rastergen.render.raster import RasterRenderer
from rastergen.render.windows import OPEN_REACH, street_box
from rastergen.scene import Scene, scene_from_building
from rastergen.spec import BuildingSpec

pytestmark = pytest.mark.gl

NEIGHBOUR = SCENE.by_name("neighbour").id
SPEC = {
    "stories": 2,
    "bays_x": 2,
    "bays_y": 1,
    "openings": {"south": {"typical": {"kind": "window", "width": 2.0, "height": 1.6}}},
}


@pytest.fixture(scope="module")
def building():
    return build_building(BuildingSpec.model_validate(SPEC), texel_mm=40.0)


@pytest.fixture(scope="module")
def interiors():
    with RasterRenderer(windows="interior") as r:
        yield r


def _pane(building, story: int, bay: int):
    name = f"window_pane/south/s{story}/b{bay}"
    return next(c for c in building.components if c.name == name)


def _wall(box_mesh, name: str, x0: float, x1: float, y: float, height: float, colour):
    """A neighbour's facade: a thin box across the street, casting no shadow."""
    lo, hi = (x0, y - 0.2, 0.0), (x1, y + 0.2, height)
    return box_mesh(name, lo, hi, NEIGHBOUR, colour, casts_shadow=False)


def test_every_pane_has_the_room_behind_its_wall_panel(small_building):
    """A room spans its wall's panel and runs along the facade as seen from outside
    (along = up x outward normal, the frame window.glsl rebuilds from the normal)."""
    rooms = window_rooms(small_building)
    panes = [c for c in small_building.components if c.cls == ComponentClass.WINDOW_PANE]
    assert panes and set(rooms) == {c.instance_id for c in panes}
    walls = {c.instance_id: c for c in small_building.components}
    for pane in panes:
        room, wall = rooms[pane.instance_id], walls[pane.parent]
        outward = np.cross(wall.panel.u, wall.panel.v)
        assert np.allclose(room.along, np.cross((0.0, 0.0, 1.0), outward))
        assert np.isclose((pane.mesh.normals @ outward).max(), 1.0)  # its front faces out
        xy = room.coordinates(pane.mesh.vertices)
        assert (xy >= -1e-4).all() and (xy[:, 0] <= room.width + 1e-4).all()
        assert (xy[:, 1] <= room.height + 1e-4).all()


def _pane_view(building, eye_x: float, size=(200, 150)):
    """A camera 4 m in front of the ground story's first south window, looking north,
    and the pane's rectangle in its image."""
    pane = _pane(building, 1, 0)
    lo, hi = pane.mesh.vertices.min(0), pane.mesh.vertices.max(0)
    centre = (lo + hi) / 2
    eye = np.array([centre[0] + eye_x, centre[1] - 4.0, centre[2]])
    R, t = look_at(eye, eye + np.array([0.0, 1.0, 0.0]), (0, 0, 1))
    return Camera.from_fov(*size, 50, R, t, near=0.2, far=200), pane.instance_id


def _in_pane_frame(frame, iid: int) -> np.ndarray:
    """The pane's pixels from its left edge on (the eye moves parallel to a facade that
    faces it: the whole pane moves in the image by the same number of pixels)."""
    rows, cols = np.nonzero(frame["instance"] == iid)
    r0, r1, c0 = rows.min() + 3, rows.max() - 3, cols.min() + 3
    return frame["rgb"][r0:r1, c0 : c0 + 70].astype(float).mean(-1)


def test_rooms_shift_with_the_view_while_every_label_stays(building, interiors, renderer):
    """Parallax: moving the eye 0.5 m along the facade, the room's image moves across the
    pane in the same direction, by what its back wall's depth gives (the closed form of
    a point that far behind the glass); plain glass shows no such motion. Labels are the plain
    renderer's, bit for bit."""
    scene = scene_from_building(building, sun=Sun((-0.2620, -0.7198, 0.6428)))
    a_cam, iid = _pane_view(building, 0.0)
    step = 0.5
    b_cam, _ = _pane_view(building, step)
    f = a_cam.K[0, 0]
    best = {}
    for name, r in (("interior", interiors), ("plain", renderer)):
        a, b = r.render(scene, a_cam), r.render(scene, b_cam)
        pa, pb = _in_pane_frame(a, iid), _in_pane_frame(b, iid)
        # the room's content in B is A's shifted right by k pixels of the pane frame
        costs = [np.abs(pb[:, k + 5 : k + 45] - pa[:, 5:45]).mean() for k in range(0, 20)]
        best[name] = (int(np.argmin(costs)), costs)
        if name == "interior":
            labels = {p: a[p] for p in a.arrays if p != "rgb"}
    plain = renderer.render(scene, a_cam)
    for p, arr in labels.items():
        assert np.array_equal(arr, plain[p]), p
    k, costs = best["interior"]
    # a point z behind the glass moves by step * z / (4 m + z) across the pane: most of
    # this pane shows the room's back wall, D behind the glass
    depth = window_rooms(building)[iid].depth
    back_px = step * depth / (4.0 + depth) * f / 4.0
    assert abs(k - back_px) <= 1.5, (k, back_px, costs)
    assert costs[k] < 0.6 * costs[0]  # clearly better than no motion at all
    # flat glass: the same (a smooth sky) from either eye, within a grey level
    assert max(best["plain"][1]) < 2.0, best["plain"]
    assert costs[0] > 3.0  # the rooms move clearly


def test_the_glass_mirrors_the_block_across_the_street(building, interiors, renderer, box_mesh):
    """A neighbour facade behind the camera shows in the panes in its own colour
    (red or blue) with rooms on, and not at all in plain glass (which mirrors the sky)."""
    lo, hi = building.bounds()
    pane = _pane(building, 2, 1)
    c = pane.mesh.vertices.mean(0)
    # a grazing view from the south-west: the mirror ray leaves towards the south-east
    eye = c + np.array([-5.0, -3.0, 0.0])
    R, t = look_at(eye, c, (0, 0, 1))
    cam = Camera.from_fov(160, 120, 40, R, t, near=0.2, far=300)
    frames = {}
    for colour, rgb in (("red", (0.8, 0.02, 0.02)), ("blue", (0.02, 0.02, 0.8))):
        wall = _wall(box_mesh, "across", lo[0] - 30, hi[0] + 30, lo[1] - 12.0, 20.0, rgb)
        base = scene_from_building(building, sun=Sun((0.1710, 0.4698, 0.8660)))
        scene = Scene((*base.meshes, wall), sun=base.sun, sky=base.sky)
        for name, r in (("interior", interiors), ("plain", renderer)):
            frames[name, colour] = r.render(scene, cam, passes=("rgb", "instance"))
    mask = frames["plain", "red"]["instance"] == pane.instance_id
    assert mask.sum() > 200
    assert np.array_equal(frames["plain", "red"]["rgb"][mask], frames["plain", "blue"]["rgb"][mask])
    red = frames["interior", "red"]["rgb"][mask].astype(float)
    blue = frames["interior", "blue"]["rgb"][mask].astype(float)
    # red minus blue: positive in the red street, negative in the blue one
    assert (red[:, 0] - red[:, 2]).mean() - (blue[:, 0] - blue[:, 2]).mean() > 10.0


def test_the_street_space_reaches_the_facades_across_it(box_mesh):
    """The proxy box stops at the nearest neighbour facade facing each side, and reaches
    OPEN_REACH where none stands across."""
    building = np.array([[0.0, 0.0, 0.0], [10.0, 8.0, 9.0]])
    south = _wall(box_mesh, "s", -5.0, 15.0, -12.0, 14.0, (0.5, 0.5, 0.5))
    far_south = _wall(box_mesh, "s2", -5.0, 15.0, -20.0, 30.0, (0.5, 0.5, 0.5))
    aside = _wall(box_mesh, "x", 30.0, 40.0, -9.0, 8.0, (0.5, 0.5, 0.5))  # not across from it
    centre, lo, hi = street_box((south, far_south, aside), building)
    assert np.allclose(centre, (5.0, 4.0, 4.5))
    assert np.isclose(lo[1], -11.8)  # the near facade of the nearest wall
    assert np.isclose(lo[0], -OPEN_REACH) and np.isclose(hi[0], 10.0 + OPEN_REACH)
    assert np.isclose(hi[1], 8.0 + OPEN_REACH)
    assert lo[2] == 0.0 and hi[2] == 30.0


def test_rooms_are_the_same_in_every_renderer(building, interiors):
    """Every room is drawn from its pane's id: a second renderer gives the same bits."""
    scene = scene_from_building(building, sun=Sun((0.2962, -0.8138, 0.5000)))
    cam, _ = _pane_view(building, 0.5, (120, 90))
    first = interiors.render(scene, cam, passes=("rgb",))["rgb"]
    with RasterRenderer(windows="interior") as other:
        assert np.array_equal(other.render(scene, cam, passes=("rgb",))["rgb"], first)


def test_an_unknown_window_mode_is_refused():
    from rastergen.render.frame import RenderError

    with pytest.raises(RenderError, match="windows: 'glass'; allowed: 'plain', 'interior'"):
        RasterRenderer(windows="glass")


def test_panes_into_one_grid_cell_share_its_room(building):
    """A corner room opens on two facades and, one bay deep, on both long sides: its
    panes share a cell id and reach from their glass to the column faces across."""
    rooms = window_rooms(building)
    by_name = {c.name: rooms[c.instance_id] for c in building.components if c.instance_id in rooms}
    corner = {by_name[f"window_pane/{f}/s1/b0"].cell for f in ("south", "north")}
    assert len(corner) == 1
    assert by_name["window_pane/south/s1/b0"].cell != by_name["window_pane/south/s1/b1"].cell
    assert by_name["window_pane/south/s2/b0"].cell != by_name["window_pane/south/s1/b0"].cell
    half = building.spec.column.width_y / 2
    depth = building.spec.y_lines[1] - half  # the glass stands on the facade's grid line
    assert by_name["window_pane/south/s1/b0"].depth == pytest.approx(depth, abs=0.01)
