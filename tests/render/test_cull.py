"""The frame camera's culling (``rastergen.render.cull``): conservative, so every pass
is the same bit for bit with and without it, and it does cull.

The reference for "could this triangle show" is computed per triangle here, in float64,
independently of the chunks: a triangle can make a fragment only if it faces the camera
(GL culls back faces in both passes) and no plane of the clip volume has all three of its
corners outside."""

from __future__ import annotations

import numpy as np
import pytest

from rastergen.cameras import Camera, look_at
from rastergen.render import PASSES
from rastergen.render.cull import chunk_groups, runs, visible
from rastergen.render.raster import RasterRenderer
from rastergen.render.upload import plan_upload
from rastergen.scene import Material, Scene, SceneMesh

pytestmark = pytest.mark.gl


def _relief(seed: int, origin, u, v, n, cells=(40, 24), cell=0.03, depth=0.06) -> SceneMesh:
    """A spall-relief-like heightfield: a grid sunk along -n by a rough depth field
    (steep cavity walls), triangles in row order as rastergen.materials.relief makes."""
    rng = np.random.default_rng(seed)
    nx, ny = cells
    d = rng.random((ny + 1, nx + 1)) * depth
    jj, ii = np.mgrid[: ny + 1, : nx + 1]
    o, u, v, n = (np.asarray(x, np.float64) for x in (origin, u, v, n))
    pos = o + (ii * cell)[..., None] * u + (jj * cell)[..., None] * v - d[..., None] * n
    index = np.arange((ny + 1) * (nx + 1)).reshape(ny + 1, nx + 1)
    c00, c10 = index[:-1, :-1].ravel(), index[:-1, 1:].ravel()
    c11, c01 = index[1:, 1:].ravel(), index[1:, :-1].ravel()
    faces = np.stack([c00, c10, c11, c00, c11, c01], -1).reshape(-1, 3)
    k = len(pos.reshape(-1, 3))
    return SceneMesh(
        f"relief{seed}",
        pos.reshape(-1, 3).astype(np.float32),
        np.tile(np.float32(n), (k, 1)),
        np.zeros((k, 2), np.float32),
        faces.astype(np.uint32),
        Material(f"relief{seed}", base_color=(0.5, 0.45, 0.4, 1.0)),
        instance_id=seed + 1,
        scene_class=1,
    )


@pytest.fixture(scope="module")
def scene(box_mesh):
    """Boxes and reliefs on the four sides of a block, one facing each way."""
    meshes = [box_mesh("ground", (-20, -20, -0.1), (20, 20, 0), "ground")]
    meshes += [
        box_mesh(f"b{i}", (x - 1, y - 1, 0), (x + 1, y + 1, 2 + i % 3), "neighbour")
        for i, (x, y) in enumerate([(-8, -8), (8, -8), (-8, 8), (8, 8), (0, 12)])
    ]
    meshes += [
        _relief(0, (-0.6, -3.0, 0.5), (1, 0, 0), (0, 0, 1), (0, -1, 0)),  # faces -y
        _relief(1, (0.6, 3.0, 0.5), (-1, 0, 0), (0, 0, 1), (0, 1, 0)),  # faces +y
        _relief(2, (3.0, -0.6, 0.5), (0, 1, 0), (0, 0, 1), (1, 0, 0)),  # faces +x
        _relief(3, (-3.0, 0.6, 0.5), (0, -1, 0), (0, 0, 1), (-1, 0, 0)),  # faces -x
    ]
    return Scene(tuple(meshes))


def _cameras() -> list[Camera]:
    """Around the block at several heights and ranges, some close enough to leave most
    of it out of view, one grazing a relief's plane."""
    cams = []
    for k, az in enumerate(np.linspace(0, 2 * np.pi, 9)[:-1]):
        for r, z in ((6.0, 1.2), (14.0, 6.0), (1.5, 1.0)):
            eye = (r * np.cos(az), r * np.sin(az), z)
            target = (0.0, 0.0, 0.8) if k % 2 else (0.4 * np.cos(az), 0.4 * np.sin(az), 0.5)
            R, t = look_at(eye, target)
            cams.append(Camera.from_fov(96, 64, 60.0, R, t, near=0.05, far=200.0))
    R, t = look_at((-0.6, -3.0 - 1e-4, 1.0), (2.0, -3.0 - 1e-4, 1.0))  # in relief 0's plane
    cams.append(Camera.from_fov(96, 64, 60.0, R, t, near=0.05, far=200.0))
    return cams


def _could_show(tri: np.ndarray, clip: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """(T,) bool, per triangle (T, 3, 3): front-facing and not wholly outside one clip
    plane (the same volume as GL's: -w <= x, y <= w, 0 <= z <= w)."""
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    front = np.einsum("ij,ij->i", cross, eye - tri[:, 0]) > 0
    h = np.concatenate([tri, np.ones((*tri.shape[:2], 1))], axis=-1) @ clip.T  # (T, 3, 4)
    x, y, z, w = h[..., 0], h[..., 1], h[..., 2], h[..., 3]
    outside = np.zeros(len(tri), bool)
    for side in (w + x, w - x, w + y, w - y, z, w - z):
        outside |= np.all(side < 0, axis=1)
    return front & ~outside


def test_a_culled_chunk_holds_no_triangle_that_could_show(scene):
    """Against the per-triangle reference, over 25 cameras: no culled chunk holds a
    triangle that could make a fragment, and culling removes a good share."""
    plan = plan_upload(scene.meshes)
    vertices, indices = plan.vertices[:, 0:3], plan.indices
    chunks = chunk_groups(
        vertices, indices, [(g.first, g.count, k, -1) for k, g in enumerate(plan.groups)]
    )
    tri = vertices[indices.reshape(-1, 3)].astype(np.float64)
    culled, total = 0, 0
    for cam in _cameras():
        clip = cam.gl_projection(reversed_z=True) @ cam.view_matrix()
        shown = visible(chunks, clip, cam.center)
        could = _could_show(tri, clip, cam.center)
        for c in np.flatnonzero(~shown):
            t0, n = chunks.first[c] // 3, chunks.count[c] // 3
            assert not could[t0 : t0 + n].any(), (cam.center, c)
        culled += int(chunks.count[~shown].sum() // 3)
        total += len(tri)
    assert culled > 0.3 * total  # behind the camera, off to the side, facing away
    # a camera in relief 0's plane (it faces -y at y = -3): none of its chunks is culled
    # by facing, though every triangle is nearly edge-on (the margin)
    cam = _cameras()[-1]
    shown = visible(chunks, cam.gl_projection(reversed_z=True) @ cam.view_matrix(), cam.center)
    mine = (chunks.hi[:, 1] < -2.9) & (chunks.lo[:, 1] > -3.1) & (chunks.lo[:, 2] > 0.3)
    assert mine.sum() >= 10 and shown[mine].all()


def test_every_pass_is_the_same_with_and_without_culling(renderer, scene):
    """Tiny frames of the synthetic block from every camera: all passes bit for bit."""
    with RasterRenderer(cull=False) as whole:
        for cam in _cameras():
            a = renderer.render(scene, cam, PASSES)
            b = whole.render(scene, cam, PASSES)
            for p in PASSES:
                assert np.array_equal(a[p], b[p]), (p, cam.center)


def test_runs_keep_the_buffer_order_and_join_neighbours():
    """Shown chunks become (first, count) runs per group, in order, joined where they
    touch and split at a group's end or a culled chunk."""
    positions = np.zeros((3, 3), np.float32)
    positions[1, 0] = positions[2, 1] = 1.0
    indices = np.tile(np.uint32([0, 1, 2]), 10)  # ten triangles
    chunks = chunk_groups(positions, indices, [(0, 12, 0, -1), (12, 18, 1, 7)], size=2)
    assert chunks.first.tolist() == [0, 6, 12, 18, 24]
    assert chunks.count.tolist() == [6, 6, 6, 6, 6]
    assert chunks.group.tolist() == [0, 0, 1, 1, 1]
    assert chunks.unit.tolist() == [-1, -1, 7, 7, 7]
    shown = np.array([True, True, True, False, True])
    assert runs(chunks, shown, 2) == [[(0, 12)], [(12, 6), (24, 6)]]
    assert runs(chunks, np.zeros(5, bool), 2) == [[], []]


def test_the_quickstart_views_are_the_same_with_and_without_culling(renderer, quickstart_run):
    """The main job's 55 views at their real size: every label pass bit for bit, and
    the image of every fifth view; the close-ups draw far fewer triangles."""
    from rastergen.generate import frame_jobs

    run = quickstart_run
    labels = tuple(p for p in PASSES if p != "rgb")
    drawn = []
    try:  # one renderer, culling switched per frame: the scene is uploaded once
        for k, job in enumerate(frame_jobs([run])):
            scene = run.survey_scene(job.survey)
            passes = PASSES if k % 5 == 0 else labels
            cam = job.view.camera
            renderer.cull = True
            a = renderer.render(scene, cam, passes)
            gpu = renderer._scene
            culled = sum(c for d in renderer._draws(gpu, cam) for _, c in d)
            renderer.cull = False
            b = renderer.render(scene, cam, passes)
            # against the same levels of detail drawn whole
            drawn.append(culled / sum(c for d in renderer._draws(gpu, cam) for _, c in d))
            for p in passes:
                assert np.array_equal(a[p], b[p]), (job.frame, p)
            if "rgb" in passes:  # an image alone (its depth buffer only): the same image
                alone = renderer.render(scene, cam, ("rgb",))
                assert np.array_equal(alone["rgb"], a["rgb"]), job.frame
    finally:
        renderer.cull = True
    assert min(drawn) < 0.5  # a close-up leaves most of the block out


def test_a_frame_draws_one_level_of_each_mesh_by_its_pixels_a_metre():
    """Two meshes with two coarser levels each (drawn below 100 and 50 px/m): from
    a camera with fx = 1000 the level follows the distance to each mesh's box."""
    from rastergen.render.cull import lod_rows
    from rastergen.render.upload import LodTable

    box = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    lo = np.array([box[0], box[0], box[0], box[0] + 30, box[0] + 30, box[0] + 30])
    table = LodTable(
        group=np.zeros(6, np.int64),
        first=np.arange(6, dtype=np.int64) * 3,
        count=np.full(6, 3, np.int64),
        mesh=np.array([0, 0, 0, 1, 1, 1]),
        level=np.array([0, 1, 2, 0, 1, 2]),
        below=np.array([np.inf, 100.0, 50.0] * 2),
        lo=lo,
        hi=lo + 1.0,
    )

    def drawn(x: float) -> list[int]:
        R, t = look_at((x, 0.5, 0.5), (x + 1.0, 0.5, 0.5))
        cam = Camera(np.array([[1000.0, 0, 32], [0, 1000.0, 32], [0, 0, 1]]), 64, 64, R, t)
        return table.level[lod_rows(table, cam)].tolist()

    assert drawn(-5.0) == [0, 2]  # 5 m: 200 px/m, level 0; 35 m from the second: 2
    assert drawn(-15.0) == [1, 2]  # 15 m: 67 px/m
    assert drawn(-25.0) == [2, 2]
    assert drawn(0.5) == [0, 2]  # inside the first box


def test_a_view_of_nothing_is_refused_whatever_the_passes(renderer, box_mesh):
    """An image alone learns that nothing is in view from the depth pre-pass's samples
    query (it reads no depth back); labels and depth from the depth they read."""
    from rastergen.render.frame import NothingInView

    scene = Scene((box_mesh("b", (0, 0, 0), (1, 1, 1), "building"),))
    R, t = look_at((5.0, 5.0, 5.0), (0.5, 0.5, 0.5))
    seen = Camera.from_fov(64, 48, 60.0, R, t)
    image = renderer.render(scene, seen, ("rgb",))["rgb"]
    assert image.std() > 0  # the box and the sky
    assert np.array_equal(image, renderer.render(scene, seen, PASSES)["rgb"])
    R, t = look_at((5.0, 5.0, 5.0), (15.0, 15.0, 15.0))  # looking away
    away = Camera.from_fov(64, 48, 60.0, R, t)
    for passes in (("rgb",), ("rgb", "depth"), ("instance",), ("depth",)):
        with pytest.raises(NothingInView, match="sees no scene geometry"):
            renderer.render(scene, away, passes)
    # and the renderer goes on: the next image is the one before
    assert np.array_equal(renderer.render(scene, seen, ("rgb",))["rgb"], image)
