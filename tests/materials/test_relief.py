"""Spall holes on the real renderer: an outline below a texel (the spall field), the same
in the label and image passes, and a relief behind that leaves no gap."""

import cv2
import numpy as np
import pytest

from rastergen.cameras import Camera, look_at
from rastergen.constants import SPALL_ZERO
from rastergen.damage.building import damage_building
from rastergen.geometry import build_building
from rastergen.labels import DAMAGE
from rastergen.seeding import Seeds
from rastergen.spec import BuildingSpec
from rastergen.spec.damage import DamageOptions
from rastergen.spec.structure import LocalOptions
from rastergen.structure.components import analyse_walls

SPALL = DAMAGE.by_name("spall").id
SPEC = BuildingSpec.model_validate(
    {"stories": 1, "story_heights": 3.0, "bays_x": 1, "bay_widths_x": 4.0, "bays_y": 1}
)
SEEDS = Seeds(11).child("building", 0)

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def spalled(tmp_path_factory):
    """A one-story building at 10 mm texels, its walls spalled, as a scene."""
    from rastergen.materials.compose import textured_meshes
    from rastergen.scene import building_scene

    opts = LocalOptions(
        mesh_m=0.3, step_mm=2.0, grid=32, cache_dir=str(tmp_path_factory.mktemp("cache"))
    )
    building = build_building(SPEC, texel_mm=10.0)
    dmg = damage_building(
        building, {"x": [0.02], "y": [0.02]}, analyse_walls(SPEC, opts), DamageOptions(), SEEDS
    )
    wall = max((d for d in dmg if d.cls == "wall"), key=lambda d: d.share("spall"))
    assert wall.share("spall") > 0.01
    comp = next(c for c in building.components if c.name == wall.name)
    scene = building_scene(building, textured_meshes(building, SEEDS, dmg))
    face = next(m for m in scene.meshes if m.name == wall.name and m.cut)
    assert face.spall_field is not None
    return scene, comp, wall, face


def _edge_spot(comp, wall):
    """A world point on the outline of the wall's largest spall (its right end on the
    row through its deepest texel) and the panel's axes."""
    p = comp.panel
    o, u, v = (np.asarray(x, float) for x in (p.origin, p.u, p.v))
    m = wall.masks.spall
    inner = cv2.distanceTransform(m.astype(np.uint8), cv2.DIST_L2, 3)
    r, c = np.unravel_index(np.argmax(inner), inner.shape)
    while c + 1 < m.shape[1] and m[r, c + 1]:
        c += 1
    t_m = comp.texel_mm / 1000
    return o + u * (c + 1.0) * t_m + v * (m.shape[0] - r - 0.5) * t_m, u, v, np.cross(u, v)


def _camera(eye, target, f, size):
    R, t = look_at(eye, target)
    K = np.array([[f, 0, size / 2], [0, f, size / 2], [0, 0, 1.0]])
    return Camera(K, size, size, R, t, near=0.05, far=50.0)


def _field_at(face, uv):
    """The spall field interpolated bilinearly at ``uv`` (N, 2), as ``cut_here`` does:
    the numpy twin of shaders/common/cut.glsl on the mesh's own atlas."""
    q = face.spall_field[::-1].astype(np.float64)  # GL orientation: row 0 at v = 0
    h, w = q.shape
    st = uv * (w, h) - 0.5
    i0 = np.floor(st).astype(int)
    f = st - i0
    x0, y0 = np.clip(i0[:, 0], 0, w - 1), np.clip(i0[:, 1], 0, h - 1)
    x1, y1 = np.clip(i0[:, 0] + 1, 0, w - 1), np.clip(i0[:, 1] + 1, 0, h - 1)
    top = q[y0, x0] * (1 - f[:, 0]) + q[y0, x1] * f[:, 0]
    bottom = q[y1, x0] * (1 - f[:, 0]) + q[y1, x1] * f[:, 0]
    return top * (1 - f[:, 1]) + bottom * f[:, 1]


def test_the_spall_outline_runs_below_a_texel_in_the_labels(spalled, renderer, ray_uvs):
    """Zoomed in to five pixels a texel, the spall label is the numpy twin's outline
    (the field's bilinear zero crossing) pixel for pixel, not the texels' staircase."""
    scene, comp, wall, face = spalled
    spot, _, _, n = _edge_spot(comp, wall)
    cam = _camera(spot + n * 1.0, spot, 500.0, 96)  # 2 mm pixels, 10 mm texels
    f = renderer.render(scene, cam, passes=("damage", "instance"))
    hit, uv = ray_uvs(face, cam)
    value = _field_at(face, uv)
    labelled = (f["damage"] == SPALL).reshape(-1)[hit]
    on_wall = f["instance"].reshape(-1)[hit] == comp.instance_id
    sure = on_wall & (np.abs(value - SPALL_ZERO) > 1e-3)  # off the float rounding's ties
    expected = value > SPALL_ZERO
    assert expected[sure].any() and (~expected[sure]).any()
    assert np.array_equal(labelled[sure], expected[sure])
    # the nearest-texel staircase is not what the label shows
    h, w = face.damage_map.shape
    texel = np.clip(np.floor(uv * (w, h)).astype(int), 0, (w - 1, h - 1))
    staircase = face.damage_map[::-1][texel[:, 1], texel[:, 0]] == SPALL
    assert (staircase[sure] != labelled[sure]).sum() > 20


def test_image_holes_are_the_labelled_spall(spalled, renderer):
    """The image pass cuts where the label pass labels spall: with the relief drawn
    black and the face white, dark pixels are spall pixels (RGB is anti-aliased: the
    two differ only on the outline's pixels)."""
    from dataclasses import replace

    from rastergen.core.scene import Material, Scene

    scene, comp, wall, _ = spalled
    black = Material("black", (0.0, 0.0, 0.0, 1.0), 1.0, 0.0)
    white = Material("white", (1.0, 1.0, 1.0, 1.0), 1.0, 0.0)
    meshes = tuple(
        replace(m, material=black if m.inside_spall else white)
        if m.instance_id == comp.instance_id
        else m
        for m in scene.meshes
    )
    flat = Scene(meshes, scene.sun, scene.sky, scene.exposure)
    spot, _, _, n = _edge_spot(comp, wall)
    cam = _camera(spot + n * 1.0, spot, 500.0, 96)
    f = renderer.render(flat, cam, passes=("rgb", "damage", "instance"))
    on = f["instance"] == comp.instance_id
    spall = (f["damage"] == SPALL) & on
    dark = (f["rgb"].astype(np.float32).mean(axis=-1) < 60) & on
    ring = cv2.dilate(spall.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    ring &= ~(cv2.erode(spall.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)
    assert spall.sum() > 100 and (~spall & on).sum() > 100
    assert not ((dark != spall) & ~ring).any()


def test_nothing_shows_through_the_wall_around_a_spall(spalled, renderer):
    """Seen obliquely from either side, every pixel whose ray meets the wall's panel
    (away from its opening and edges) shows the wall, its face or its relief, or what
    stands in front of it: never the sky, the ground or what stands behind."""
    scene, comp, wall, _ = spalled
    spot, u, v, n = _edge_spot(comp, wall)
    p = comp.panel
    o = np.asarray(p.origin, float)
    for side in (-1.0, 1.0):
        cam = _camera(spot + n * 0.6 + u * 0.35 * side + v * 0.2, spot, 120.0, 96)
        f = renderer.render(scene, cam, passes=("instance", "depth"))
        origin, rays = cam.rays()
        dist = (n @ (o - origin)) / (rays @ n)
        at = origin + rays * dist[..., None] - o
        a, b = at @ u, at @ v
        inside = (a > 0.05) & (a < p.width - 0.05) & (b > 0.05) & (b < p.height - 0.05)
        # away from the opening (its reveals show other components)
        _, op = SPEC.opening_at(comp.facade, comp.story, comp.bay)
        if op.kind != "none":
            centre = SPEC.clear_span(comp.facade, comp.bay) / 2 + op.offset
            in_opening = (
                (np.abs(a - centre) < op.width / 2 + 0.05)
                & (b > op.sill - 0.05)
                & (b < op.sill + op.height + 0.05)
            )
            inside &= ~in_opening
        assert inside.sum() > 1000
        # the wall, or something in front of its plane (a column's edge): nothing behind
        plane = dist * (rays @ cam.R[2])
        seen = (f["instance"] == comp.instance_id) | (f["depth"] < plane - 1e-3)
        assert (f["instance"][inside] == comp.instance_id).mean() > 0.5
        assert seen[inside].all()


def test_a_distant_camera_draws_a_coarser_relief_with_no_gap(spalled, renderer):
    """The relief's coarser levels (6 and 12 cm cells, ``relief_levels``): a camera far
    enough for the 12 cm level draws it, the hole's pixels take its depth (a ray cast
    onto that level's triangles), and nothing shows through the wall around the spall;
    a close camera draws the finest level."""
    import trimesh

    from rastergen.materials.relief import LOD_FACTORS, LOD_PX, relief_step
    from rastergen.render.cull import lod_rows

    scene, comp, wall, _ = spalled
    relief = next(m for m in scene.meshes if m.name == f"{wall.name}/relief")
    assert len(relief.coarser) == len(LOD_FACTORS)
    cell = relief_step(comp.texel_mm) * comp.texel_mm / 1000
    assert relief.coarser[0].below_px_per_m == pytest.approx(LOD_PX / cell)
    assert relief.coarser[1].below_px_per_m == pytest.approx(LOD_PX / (cell * LOD_FACTORS[0]))
    assert len(relief.coarser[1].faces) < len(relief.faces) / 8
    spot, u, v, n = _edge_spot(comp, wall)
    eye = spot + n * 12.0 + u * 2.0 + v * 1.0
    far = _camera(eye, spot, 600.0, 96)  # about 50 px a metre at the wall: level 2
    renderer.render(scene, far, ("depth",))
    gpu = renderer._scene
    drawn = lod_rows(gpu.lods, far)
    mine = next(i for i, m in enumerate(scene.meshes) if m is relief)
    rows = np.flatnonzero(gpu.lods.mesh == mine)
    assert gpu.lods.level[rows[drawn[rows]]].tolist() == [2]
    f = renderer.render(scene, far, ("instance", "depth"))
    origin, rays = far.rays()
    lod = relief.coarser[1]
    o = np.asarray(comp.panel.origin, float)
    behind = (n @ (o - origin)) / (rays @ n) * (rays @ far.R[2])  # the face plane's depth
    hole = (f["instance"] == comp.instance_id) & (f["depth"] > behind + 1e-3)
    assert hole.sum() > 30
    rows_, cols = np.nonzero(hole)

    def cast(mesh_v, mesh_f):
        hit = trimesh.Trimesh(mesh_v, mesh_f, process=False)
        locs, ray_ids, _ = hit.ray.intersects_location(
            np.repeat(origin[None], len(rows_), 0), rays[rows_, cols], multiple_hits=False
        )
        z = np.zeros(len(rows_))
        z[ray_ids] = (locs - origin) @ far.R[2]
        return z

    z, fine = cast(lod.vertices, lod.faces), cast(relief.vertices, relief.faces)
    depth = f["depth"][rows_, cols]
    assert np.mean(np.abs(z - depth) < 1e-3) > 0.97
    apart = np.abs(z - fine) > 3e-3  # where the levels differ, the 12 cm one is drawn
    assert apart.sum() > 10 and np.mean(np.abs(z - depth)[apart] < 1e-3) > 0.97
    # nothing behind the wall shows through around the spall
    dist = (n @ (o - origin)) / (rays @ n)
    at = origin + rays * dist[..., None] - o
    a, b = at @ u, at @ v
    p = comp.panel
    inside = (a > 0.05) & (a < p.width - 0.05) & (b > 0.05) & (b < p.height - 0.05)
    _, op = SPEC.opening_at(comp.facade, comp.story, comp.bay)
    if op.kind != "none":
        centre = SPEC.clear_span(comp.facade, comp.bay) / 2 + op.offset
        inside &= ~(
            (np.abs(a - centre) < op.width / 2 + 0.05)
            & (b > op.sill - 0.05)
            & (b < op.sill + op.height + 0.05)
        )
    seen = (f["instance"] == comp.instance_id) | (f["depth"] < dist * (rays @ far.R[2]) - 1e-3)
    assert inside.sum() > 1000 and seen[inside].all()
    near = _camera(spot + n * 0.6, spot, 240.0, 96)  # 3 cm cells 12 px wide: over LOD_PX
    drawn = lod_rows(gpu.lods, near)
    assert gpu.lods.level[rows[drawn[rows]]].tolist() == [0]
