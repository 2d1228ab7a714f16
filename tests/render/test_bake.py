"""The ambient-occlusion bake (rastergen.render.bake) against closed forms, and what the
image pass does with it: RGB only, labels untouched."""

import math
from dataclasses import replace

import numpy as np
import pytest

from rastergen.core.primitives import box
from rastergen.labels import SCENE
from rastergen.render.bake import AO_STEP, bake_ambient, is_baked
from rastergen.render.upload import plan_upload
from rastergen.scene import Material, SceneMesh

pytestmark = pytest.mark.gl

GROUND = SCENE.by_name("ground").id
NEIGHBOUR = SCENE.by_name("neighbour").id
BUILDING = SCENE.by_name("building").id


def _mesh(name, v, n, f, scene_class, material=None, uvs=None):
    return SceneMesh(
        name,
        np.asarray(v, np.float32),
        np.asarray(n, np.float32),
        np.zeros((len(v), 2), np.float32) if uvs is None else np.asarray(uvs, np.float32),
        np.asarray(f, np.uint32),
        material or Material(name),
        scene_class=scene_class,
    )


def _box(name, lo, hi, scene_class):
    return _mesh(name, *box(lo, hi), scene_class)


def _quad(name, lo, hi, z, scene_class, material=None):
    """An upward-facing rectangle at height z with UVs over [0, 1]."""
    (x0, y0), (x1, y1) = lo, hi
    v = [(x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z)]
    uvs = [(0, 0), (1, 0), (1, 1), (0, 1)]
    f = [(0, 1, 2), (0, 2, 3)]
    return _mesh(name, v, [(0, 0, 1)] * 4, f, scene_class, material, uvs)


def _ground_ao(plan, x: float, y: float) -> np.ndarray:
    """AO, sky visibility and the two sky bands' of the ground map's texel at world (x, y)."""
    level = plan.textures[plan.ground_ao].levels[0]
    x0, y0, x1, y1 = plan.ground_rect
    h, w = level.shape[:2]
    i = min(int((y - y0) / (y1 - y0) * h), h - 1)
    j = min(int((x - x0) / (x1 - x0) * w), w - 1)
    return level[i, j] / 255.0


def test_ground_beside_a_long_wall_sees_the_closed_form_sky():
    """A point of the ground at distance d from a long wall of height H sees the wall
    over elevations up to atan(H / d): the wall takes (1 - cos a) / 2 of the cosine-
    weighted hemisphere (the view factor of an infinite strip), so AO = (1 + cos a) / 2.
    The ground itself does not occlude (it is what the sky below the horizon stands
    for); the bake is within 5 % of the closed form."""
    height = 5.0
    meshes = (
        _quad("ground", (-150, -150), (150, 150), 0.0, GROUND),
        _box("wall", (-100, 0, 0), (100, 0.3, height), NEIGHBOUR),
    )
    plan = bake_ambient(plan_upload(meshes))
    assert is_baked(plan) and plan.ground_ao is not None
    # the ground's draw (its 2 triangles) is shaded by the ground map, the wall's is not
    assert [g.ground_ao for g in plan.groups] == [g.count == 6 for g in plan.groups]
    for d in (1.0, 2.0, 4.0, 8.0):
        cos_a = d / math.hypot(d, height)
        expected = (1 + cos_a) / 2
        ao, sky = _ground_ao(plan, 0.0, -d)[:2]
        assert abs(ao - expected) <= 0.05 * expected, (d, ao, expected)
        assert abs(sky - ao) <= 2 / 255  # an upward face: all of its hemisphere is sky
        low, high = _ground_ao(plan, 0.0, -d)[2:]
        want_low, want_high = _bands_beside_a_wall(d, height)
        assert abs(low - want_low) <= BAND_TOLERANCE, (d, low, want_low)
        assert abs(high - want_high) <= BAND_TOLERANCE, (d, high, want_high)
    # far from anything the ground sees the whole sky
    assert _ground_ao(plan, 0.0, -9.9)[0] >= 0.9


#: the bands' visibilities against their closed forms: fewer of the bake's directions
#: fall in the low band (its cosine weight on the ground is sin^2 15 deg = 7 %)
BAND_TOLERANCE = 0.08


def _bands_beside_a_wall(d: float, height: float) -> tuple[float, float]:
    """The visibility of the sky's low band (elevations below SKY_LOW_DEG) and of the
    sky above it, for a horizontal point at distance ``d`` from an infinite wall of
    ``height``: towards azimuth phi from the wall's normal the wall reaches elevation
    e = atan(height cos phi / d), and elevations [e1, e2] carry a cosine weight of
    (sin^2 e2 - sin^2 e1) / 2 per radian of azimuth (the whole hemisphere: pi)."""
    from rastergen.constants import SKY_LOW_DEG

    phi = (np.arange(4000) + 0.5) / 4000 * np.pi - np.pi / 2
    top = np.sin(np.arctan(height * np.cos(phi) / d)) ** 2
    cut = np.sin(np.radians(SKY_LOW_DEG)) ** 2
    step = np.pi / len(phi)
    hidden_low = (np.minimum(top, cut) / 2).sum() * step
    hidden_high = (np.maximum(top - cut, 0) / 2).sum() * step
    return 1 - hidden_low / (np.pi * cut), 1 - hidden_high / (np.pi * (1 - cut))


def _atlas_ao(plan, point) -> np.ndarray:
    """AO and sky visibility of the AO atlas at a world ``point`` on an upward face:
    the atlas UVs of the triangle under it, interpolated, and the nearest texel."""
    (group,) = {g.ao for g in plan.groups if g.ao_atlas}
    level = plan.textures[group].levels[0]
    faces = plan.indices.reshape(-1, 3)
    v = plan.vertices
    for tri in faces:
        a, b, c = v[tri, :3].astype(np.float64)
        if v[tri, 5].min() < 0.99 or abs(a[2] - point[2]) > 1e-4:
            continue  # not an upward face at that height
        m = np.array([[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]])
        s, t = np.linalg.solve(m, np.asarray(point[:2]) - a[:2])
        if s >= 0 and t >= 0 and s + t <= 1:
            uv = (1 - s - t) * v[tri[0], 24:26] + s * v[tri[1], 24:26] + t * v[tri[2], 24:26]
            h, w = level.shape[:2]
            return level[min(int(uv[1] * h), h - 1), min(int(uv[0] * w), w - 1)] / 255.0
    raise AssertionError(f"no upward face at {point}")


def test_a_city_roof_beside_a_taller_wall_sees_the_closed_form_sky_in_the_atlas():
    """City meshes (off the pages) are baked into one AO atlas: a flat roof 3 m up at
    distance d from a long wall rising 5 m above it sees the sky as the ground beside
    a wall does, AO = (1 + cos a) / 2 with tan a = 5 / d, within 5 %."""
    roof_z, height = 3.0, 8.0
    meshes = (
        _quad("ground", (-150, -150), (150, 150), 0.0, GROUND),
        _box("low", (-100, -20, 0), (100, 0, roof_z), NEIGHBOUR),
        _box("tall", (-100, 0, 0), (100, 0.3, height), NEIGHBOUR),
    )
    plan = bake_ambient(plan_upload(meshes))
    assert [g.ao_atlas for g in plan.groups] == [False, True, True]
    for d in (1.0, 2.0, 4.0, 8.0):
        cos_a = d / math.hypot(d, height - roof_z)
        expected = (1 + cos_a) / 2
        ao, sky = _atlas_ao(plan, (0.0, -d, roof_z))[:2]
        assert abs(ao - expected) <= 0.05 * expected, (d, ao, expected)
        assert abs(sky - ao) <= 2 / 255
    assert _atlas_ao(plan, (0.0, -19.0, roof_z))[0] >= 0.9


def test_the_atlas_keeps_every_triangle_and_its_place():
    """xatlas splits the city meshes' vertices along its charts' seams: every index of
    the plan still points at a vertex with the same position, normal, UVs, ids and the
    rest, in the same order (so every pass draws the same triangles), and every atlas
    UV lies inside the atlas; a second bake lays it out the same."""
    meshes = (
        _quad("ground", (-20, -20), (20, 20), 0.0, GROUND),
        _box("a", (-5, -5, 0), (-1, 5, 6), NEIGHBOUR),
        _box("b", (1, -2, 0), (4, 2, 1.5), SCENE.by_name("vehicle").id),
    )
    before = plan_upload(meshes)
    after = bake_ambient(before, directions=32)
    assert len(after.indices) == len(before.indices)
    old = before.vertices[before.indices][:, :24]
    new = after.vertices[after.indices][:, :24]
    assert np.array_equal(old, new)
    uv = after.vertices[after.indices][:, 24:26]
    atlas = [i for i, g in enumerate(after.groups) if g.ao_atlas]
    on = np.zeros(len(after.indices), bool)
    for i in atlas:
        g = after.groups[i]
        on[g.first : g.first + g.count] = True
    assert on.sum() == 72  # the two boxes' 24 triangles
    assert (uv[on] > 0).all() and (uv[on] < 1).all()
    again = bake_ambient(before, directions=32)
    assert np.array_equal(again.vertices, after.vertices)
    for x, y in zip(again.textures, after.textures, strict=True):
        assert np.array_equal(x.levels[0], y.levels[0])


def _opening_view_factor(a: float, b: float, h: float) -> float:
    """View factor from the centre of an a x b floor to the parallel a x b opening at
    height h above it (four corner rectangles, each the classic differential-element
    formula)."""
    x, y = a / 2 / h, b / 2 / h
    sx, sy = math.sqrt(1 + x * x), math.sqrt(1 + y * y)
    quarter = (x / sx * math.atan(y / sx) + y / sy * math.atan(x / sy)) / (2 * math.pi)
    return 4 * quarter


@pytest.mark.parametrize("depth", [1.0, 2.5])
def test_the_floor_of_an_open_box_sees_the_sky_through_its_opening(depth):
    """The floor of an open box (a 4 x 3 m floor inside walls ``depth`` high), baked in
    its texture page's UV space: AO at its centre is the view factor to the opening,
    within 5 %."""
    a, b = 4.0, 3.0
    base_map = np.full((64, 64, 3), 200, np.uint8)  # maps make it go onto a page
    material = Material("floor", base_color_map=base_map)
    floor = _quad("floor", (0, 0), (a, b), 0.0, BUILDING, material)
    t = 0.2
    walls = [
        _box("w-", (-t, -t, -0.1), (0, b + t, depth), BUILDING),
        _box("w+", (a, -t, -0.1), (a + t, b + t, depth), BUILDING),
        _box("s-", (0, -t, -0.1), (a, 0, depth), BUILDING),
        _box("s+", (0, b, -0.1), (a, b + t, depth), BUILDING),
    ]
    plan = bake_ambient(plan_upload((floor, *walls)))
    (group,) = [g for g in plan.groups if g.page]
    assert group.ao is not None
    rect = plan.sources[0].base
    level = plan.textures[group.ao].levels[0]
    row = int((rect.y + rect.height / 2) / AO_STEP)
    col = int((rect.x + rect.width / 2) / AO_STEP)
    ao, sky = level[row, col, :2] / 255.0
    expected = _opening_view_factor(a, b, depth)
    assert abs(ao - expected) <= 0.05 * expected, (ao, expected)
    assert abs(sky - ao) <= 2 / 255


def test_ambient_occlusion_darkens_rgb_and_leaves_every_label_as_it_was(renderer):
    """The image pass with the bake: every label pass bit for bit the same as the
    renderer without it, a neighbour and a car beside the building (the AO atlas, whose
    charts split their vertices) too. Under an overcast sky of uniform radiance (CIE
    type 5), the only light, over a white ground (below the horizon as bright as the
    sky), whatever occludes a surface is darker than what it hides: corners darker, the
    neighbour and the car too, nothing brighter. (In sunlight an occluder in the sun may
    send more light than the sky it hides: tests/render/test_cycles.py, the street's
    bounce; so may one that hides the dim horizon of a CIE overcast sky or a dark
    ground, as the car before the neighbour's foot over the default ground: the image
    pass lights the sky's low band, the sky above it and the ground each through its
    own visibility.)"""
    from rastergen.cameras import Camera, look_at
    from rastergen.geometry import build_building
    from rastergen.render.raster import RasterRenderer
    from rastergen.scene import Sky, Sun, scene_from_building
    from rastergen.spec import BuildingSpec

    spec = BuildingSpec.model_validate({"stories": 2, "bays_x": 2, "bays_y": 1})
    building = build_building(spec, texel_mm=40.0)
    plain_scene = scene_from_building(building)
    lo, hi = building.bounds()
    c = (lo + hi) / 2
    city = (
        _box("neighbour", (lo[0] - 9, lo[1], 0), (lo[0] - 3, hi[1], 8), NEIGHBOUR),
        _box("car", (lo[0] - 8, lo[1] - 2.2, 0), (lo[0] - 4, lo[1] - 0.4, 1.5),
             SCENE.by_name("vehicle").id),  # parked against the neighbour's front
    )  # fmt: skip
    sunlit = replace(plain_scene, meshes=(*plain_scene.meshes, *city))
    white = tuple(  # the scene's ground, painted white
        replace(m, material=replace(m.material, base_color=(1.0, 1.0, 1.0, 1.0)))
        if m.scene_class == GROUND else m
        for m in sunlit.meshes
    )  # fmt: skip
    overcast = replace(  # sunless: the sky is the only light
        sunlit,
        meshes=white,
        sun=Sun((0.3, -0.4, 0.87), (0.0, 0.0, 0.0)),
        sky=Sky(zenith=(0.34, 0.35, 0.37), horizon=(1.0,) * 3, overcast=True, cie_type=5),
        exposure=2.0,
    )
    R, t = look_at(c + np.array([6.0, -16.0, 3.0]), c)
    cam = Camera.from_fov(160, 120, 55, R, t, near=0.3, far=300)
    with RasterRenderer(ambient_occlusion=True) as occluded:
        for scene in (sunlit, overcast):
            plain = renderer.render(scene, cam)
            baked = occluded.render(scene, cam)
            for name in plain.arrays:
                if name != "rgb":
                    assert np.array_equal(plain[name], baked[name]), name
    drawn = plain["depth"] > 0
    darker = plain["rgb"].astype(int).sum(-1) - baked["rgb"].astype(int).sum(-1)
    # never brighter beyond rounding: 2 levels a channel, and edge pixels (0.14 %, 0.12 %
    # before the bake split the sky in bands) 4; one pixel on the building's corner 8
    # (its AO lookup mixes the two faces' texels, the same before the bands)
    assert (darker[drawn] < -12).sum() <= 2
    assert (darker[drawn] >= -30).all()
    assert (darker[drawn] < -6).mean() < 0.002
    assert (darker[drawn] > 6).mean() > 0.05  # somewhere clearly occluded
    for name in ("neighbour", "vehicle"):
        on = plain["scene"] == SCENE.by_name(name).id
        assert on.sum() > 100, name
        assert (darker[on] > 6).mean() > 0.05, name  # the atlas occludes it


def _hemicube(renderer, scene, point, normal, size: int = 48) -> np.ndarray:
    """The irradiance / pi at ``point`` facing ``normal`` (a vertical one), gathered from
    five 90 deg views of the linear radiance the renderer draws around it: the light
    the surface there receives from everything it sees, the truth its ambient term
    stands for."""
    from rastergen.cameras import Camera, look_at

    n = np.asarray(normal, np.float64)
    side = np.cross(n, (0.0, 0.0, 1.0))
    up = np.cross(side, n)
    total = np.zeros(3)
    for axis, roll in ((n, up), (side, n), (-side, n), (up, n), (-up, n)):
        cam = Camera.from_fov(size, size, 90.0, *look_at(point, point + axis, roll), 0.01, 500)
        radiance = renderer.render(scene, cam, ("rgb",)).radiance[..., :3].astype(np.float64)
        f, c = cam.K[0, 0], cam.K[0, 2]
        u, v = np.meshgrid(np.arange(size) + 0.5, np.arange(size) + 0.5)
        ray = np.stack([(u - c) / f, (v - c) / f, np.ones_like(u)], -1)
        length = np.linalg.norm(ray, axis=-1)
        cos = np.maximum((ray / length[..., None]) @ cam.R @ n, 0.0)
        total += ((cos / (f * f * length**3))[..., None] * radiance).sum((0, 1))
    return total / np.pi


def test_a_street_walls_ambient_light_is_what_a_hemicube_gathers_there():
    """A 10 m street between a 9 m building and a 12 m neighbour, under the sky alone
    (the sun's light off) of a 12 deg and a 53 deg sun: the ambient light of the
    building's wall at 1, 4 and 8 m (the radiance of a white and a grey wall apart,
    over their albedos apart: the reflection cancels) against a hemicube gathered in
    front of it. The neighbour hides the low sky, the brightest of a clear one, from
    the wall's foot; one open fraction for the whole sky gave 1.90 and 1.87 times the
    gathered light at 1 m and 1.33 and 1.27 at 4 m. The two bands of the sky's
    visibility and the street's own open sky for the ground below the wall's horizon
    (GROUND_SKY) give 1.06 and 1.06 at 1 m, 0.95 and 0.96 at 4 m, 1.08 and 1.05 at 8 m
    (the bands alone: 1.08 and 1.18 at 1 m)."""
    from rastergen.cameras import Camera, look_at
    from rastergen.render.raster import RasterRenderer
    from rastergen.scene import Scene
    from rastergen.scene.solar import daylight_at

    def scene_of(albedo, sun, sky):
        meshes = (
            _mesh("ground", *box((-100, -100, -0.2), (100, 100, 0.0)), GROUND,
                  Material("ground", (0.2, 0.2, 0.2, 1.0), roughness=0.9)),
            _mesh("building", *box((-20, -3, 0), (20, 3, 9)), BUILDING,
                  Material("building", (albedo, albedo, albedo, 1.0), roughness=0.9)),
            _mesh("across", *box((-40, -16, 0), (40, -13, 12)), NEIGHBOUR,
                  Material("across", (0.5, 0.45, 0.4, 1.0), roughness=0.9)),
        )  # fmt: skip
        return Scene(meshes, replace(sun, radiance=(1e-6,) * 3), sky)

    south = np.array([0.0, -1.0, 0.0])
    view = np.array([0.3, -1.0, 0.0]) / np.hypot(0.3, 1.0)
    for azimuth, elevation in ((240.0, 12.0), (198.0, 53.0)):
        sun, sky = daylight_at(azimuth, elevation, False)
        white, grey = scene_of(0.7, sun, sky), scene_of(0.35, sun, sky)
        with RasterRenderer(ambient_occlusion=True, linear_rgb=True) as renderer:
            for z in (1.0, 4.0, 8.0):
                p = np.array([0.0, -3.0, z])
                cam = Camera.from_fov(9, 9, 2.0, *look_at(p + 5 * view, p), 0.1, 500)
                wall = [renderer.render(s, cam, ("rgb",)).radiance[4, 4, :3] for s in (white, grey)]
                ambient = (wall[0] - wall[1]) / (0.7 - 0.35)
                gathered = _hemicube(renderer, white, p + 0.05 * south, south)
                ratio = ambient / gathered
                assert np.all(np.abs(ratio - 1) <= 0.1), (elevation, z, ratio.round(3))
