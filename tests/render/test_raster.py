"""The raster backend on the real EGL context, checked against independent references:
trimesh ray casting, analytic depth, projections of known points."""

from __future__ import annotations

from pathlib import Path

import cv2
import moderngl
import numpy as np
import pytest
import trimesh

from rastergen.cameras import Camera, CameraError, camera_from_sensor, look_at
from rastergen.geometry.mesh import MeshBuilder
from rastergen.labels import COMPONENT, ComponentClass
from rastergen.render.frame import PASSES, RenderError
from rastergen.scene import Material, Scene, SceneMesh, Sun, scene_from_building

pytestmark = pytest.mark.gl
GOLDEN = Path(__file__).parent / "golden"
W, H = 64, 48


def test_the_damage_labels_reach_the_gl_as_an_integer_texture_of_the_base_alpha(renderer):
    """The cut test and the damage label read ``context.damage_texture``: the base map's
    alpha alone, every byte as it is (an odd width: rows one byte aligned), integer and
    nearest, whatever the colour channels hold."""
    from rastergen.render.context import damage_texture

    rng = np.random.default_rng(5)
    base = rng.integers(0, 256, (9, 13, 4), dtype=np.uint8)
    with renderer.ctx:
        tex = damage_texture(renderer.ctx, base)
        try:
            assert (tex.components, tex.dtype, tex.size) == (1, "u1", (13, 9))
            assert tex.filter == (moderngl.NEAREST, moderngl.NEAREST)
            got = np.frombuffer(tex.read(alignment=1), np.uint8).reshape(9, 13)
        finally:
            tex.release()
    assert np.array_equal(got, base[..., 3])


@pytest.fixture(scope="module")
def scene(small_building):
    return scene_from_building(small_building)


def _mesh(name, m, material, cls, instance, **kw) -> SceneMesh:
    """A scene mesh from a ``MeshBuilder`` result."""
    return SceneMesh(
        name,
        m.vertices.astype(np.float32),
        m.normals,
        m.uvs,
        m.faces.astype(np.uint32),
        material,
        cls,
        instance,
        **kw,
    )


def corner_camera(building, width=W, height=H, offset=(-14.0, -20.0, 9.0), **kw) -> Camera:
    lo, hi = building.bounds()
    centre = (lo + hi) / 2
    R, t = look_at(centre + np.array(offset), centre)
    return Camera.from_fov(width, height, 60.0, R, t, near=1.0, far=200.0, **kw)


def ray_cast(scene: Scene, cam: Camera):
    """Independent reference: instance id, depth and normal of the first hit per pixel."""
    mesh, owner = scene_trimesh(scene)
    origin, dirs = cam.rays()
    d = dirs.reshape(-1, 3)
    tri, ray, loc = mesh.ray.intersects_id(
        np.repeat(origin[None], len(d), 0), d, multiple_hits=False, return_locations=True
    )
    inst = np.zeros(len(d), np.int64)
    depth = np.zeros(len(d))
    normal = np.zeros((len(d), 3))
    inst[ray] = owner[tri]
    depth[ray] = (loc - origin) @ cam.R[2]
    normal[ray] = mesh.face_normals[tri]
    return inst.reshape(H, W), depth.reshape(H, W), normal.reshape(H, W, 3)


def scene_trimesh(scene: Scene):
    verts = np.concatenate([m.vertices for m in scene.meshes]).astype(np.float64)
    faces, owner, base = [], [], 0
    for m in scene.meshes:
        faces.append(m.faces.astype(np.int64) + base)
        owner.append(np.full(len(m.faces), m.instance_id))
        base += len(m.vertices)
    return trimesh.Trimesh(verts, np.concatenate(faces), process=False), np.concatenate(owner)


def clearly_seen(scene: Scene, cam: Camera, point, uv, instance: int) -> bool:
    """Ray casting says: the point is the first surface on its ray, and the rays through
    the four corners of its pixel hit the same component (no edge within the pixel)."""
    mesh, owner = scene_trimesh(scene)
    c = cam.center
    dist = np.linalg.norm(point - c)
    u, v = np.rint(uv)
    corners = [(u - 0.5, v - 0.5), (u + 0.5, v - 0.5), (u - 0.5, v + 0.5), (u + 0.5, v + 0.5)]
    dirs = [(point - c) / dist]
    for cu, cv in corners:
        d = cam.R.T @ np.linalg.solve(cam.K, [cu, cv, 1.0])
        dirs.append(d / np.linalg.norm(d))
    tri, ray, loc = mesh.ray.intersects_id(
        np.repeat(c[None], 5, 0), np.array(dirs), multiple_hits=False, return_locations=True
    )
    if len(ray) < 5:
        return False
    hit = dict(zip(ray, zip(tri, loc, strict=True), strict=True))
    first = np.linalg.norm(hit[0][1] - c)
    return abs(first - dist) < 1e-5 * dist and all(owner[hit[k][0]] == instance for k in hit)


def _boundary(labels: np.ndarray) -> np.ndarray:
    """Pixels with a 4-neighbour of another label: the silhouettes."""
    edge = np.zeros_like(labels, bool)
    edge[:-1] |= labels[:-1] != labels[1:]
    edge[1:] |= labels[:-1] != labels[1:]
    edge[:, :-1] |= labels[:, :-1] != labels[:, 1:]
    edge[:, 1:] |= labels[:, :-1] != labels[:, 1:]
    return edge


def test_labels_and_depth_agree_with_ray_casting(renderer, scene, small_building):
    cam = corner_camera(small_building)
    frame = renderer.render(scene, cam)
    inst, depth, normal = ray_cast(scene, cam)
    agree = frame["instance"] == inst
    assert agree.mean() >= 0.995
    assert (~agree <= _boundary(inst) | _boundary(frame["instance"])).all()  # only silhouettes
    hit = agree & (depth > 0)  # the reference ray hit a surface (component or ground)
    np.testing.assert_allclose(frame["depth"][hit], depth[hit], rtol=1e-4)
    np.testing.assert_allclose(frame["normals"][hit], normal[hit], atol=2e-3)
    sky = agree & (depth == 0)
    assert sky.sum() > 50 and (frame["depth"][sky] == 0).all()
    # class and paper-key labels follow the instance labels
    cls = {c.instance_id: int(c.cls) for c in small_building.components}
    on = frame["instance"] > 0
    expect = np.vectorize(cls.get)(frame["instance"][on])
    assert (frame["component_class"][on] == expect).all()
    assert (
        frame["component"][frame["component_class"] == ComponentClass.WALL].max()
        == COMPONENT.by_name("wall").id
    )


def test_box_and_ground_give_the_analytic_depth(renderer):
    b = MeshBuilder(0.01)
    b.box("", (-1.0, 5.0, 0.0), (1.0, 7.0, 2.0))
    m, _, _ = b.build()
    box = _mesh("box", m, Material("m"), 1, 7)
    g = np.array([[-50, -50, 0], [50, -50, 0], [50, 50, 0], [-50, 50, 0]], np.float32)
    ground = SceneMesh(
        "ground",
        g,
        np.tile(np.float32([0, 0, 1]), (4, 1)),
        np.zeros((4, 2), np.float32),
        np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
        Material("g"),
        casts_shadow=False,
    )
    eye = np.array([0.0, 0.0, 1.0])
    R, t = look_at(eye, (0.0, 5.0, 0.6))
    cam = Camera.from_fov(W, H, 50.0, R, t, near=0.5, far=100.0)
    frame = renderer.render(Scene((box, ground)), cam, ["depth", "instance"])
    on_box = frame["instance"] == 7
    _, dirs = cam.rays()
    # front face of the box is the plane y = 5: depth = (5 - eye_y) / (ray_y / ray_z_cam)
    d_cam = dirs @ cam.R.T
    depth_box = (5.0 - eye[1]) / (dirs[..., 1] / d_cam[..., 2])
    np.testing.assert_allclose(frame["depth"][on_box], depth_box[on_box], rtol=1e-5)
    on_ground = (frame["instance"] == 0) & (frame["depth"] > 0)
    depth_ground = eye[2] / (-dirs[..., 2] / d_cam[..., 2])
    assert on_ground.sum() > 100 and on_box.sum() > 100
    np.testing.assert_allclose(frame["depth"][on_ground], depth_ground[on_ground], rtol=1e-4)


def test_projected_points_land_on_their_component(renderer, scene, small_building):
    cam = corner_camera(small_building, 160, 120)
    frame = renderer.render(scene, cam, ["instance", "depth"])
    checked = 0
    for comp in small_building.components:
        if comp.cls not in (ComponentClass.WALL, ComponentClass.PARAPET):
            continue  # panels many pixels wide: a point's pixel is well inside its panel
        p = comp.panel
        for fa, fb in ((0.25, 0.5), (0.5, 0.5), (0.75, 0.5), (0.5, 0.2), (0.5, 0.8)):
            point = (
                np.asarray(p.origin)
                + fa * p.width * np.asarray(p.u)
                + fb * p.height * np.asarray(p.v)
            )
            u, v, _ = cam.project(point[None])[0]
            ui, vi = round(u), round(v)
            if not (0 <= ui < 160 and 0 <= vi < 120):
                continue
            if not clearly_seen(scene, cam, point, (u, v), comp.instance_id):
                continue  # occluded, in an opening, or next to an edge
            assert frame["instance"][vi, ui] == comp.instance_id, comp.name
            checked += 1
    assert checked >= 20


def test_renders_are_deterministic(renderer, scene, small_building):
    cam = corner_camera(small_building)
    a = renderer.render(scene, cam)
    b = renderer.render(scene, cam)
    for name in PASSES:
        assert np.array_equal(a[name], b[name]), name


def test_rgb_matches_the_golden_image(renderer, scene, small_building, regen_golden):
    """Tolerance: mean absolute difference <= 1.5 levels, 99% of pixels within 8 levels."""
    rgb = renderer.render(scene, corner_camera(small_building), ["rgb"])["rgb"]
    path = GOLDEN / "small_building_64x48.png"
    if regen_golden:
        GOLDEN.mkdir(exist_ok=True)
        cv2.imwrite(str(path), rgb[:, :, ::-1])
    golden = cv2.imread(str(path))[:, :, ::-1].astype(int)
    diff = np.abs(rgb.astype(int) - golden)
    assert diff.mean() <= 1.5
    assert np.quantile(diff.max(-1), 0.99) <= 8


def test_rgb_shows_sun_shadow_and_sky(renderer, scene, small_building):
    cam = corner_camera(small_building, 128, 96, offset=(20.0, -16.0, 8.0))  # south and east
    frame = renderer.render(scene, cam, ["rgb", "normals", "component_class"])
    lum = frame["rgb"].astype(float).mean(-1)
    walls = frame["component_class"] == ComponentClass.WALL
    n = frame["normals"]
    sunlit = walls & (n @ scene.sun.unit() > 0.3)
    shaded = walls & (n @ scene.sun.unit() < -0.3)
    assert sunlit.any() and shaded.any()
    assert lum[sunlit].mean() > lum[shaded].mean() + 20
    sky = frame["component_class"] == 0
    sky &= np.arange(96)[:, None] < 10
    assert sky.any() and (frame["rgb"][sky][:, 2] > frame["rgb"][sky][:, 0]).all()  # blue


def test_damage_labels_are_sampled_nearest_from_the_label_texture(renderer, ray_uvs):
    b = MeshBuilder(0.01)
    b.box("", (-1.0, 5.0, 0.0), (1.0, 5.2, 2.0))
    m, _, atlas = b.build()
    dmg = np.zeros((atlas[1], atlas[0]), np.uint8)  # row 0 = v = 0 (bottom)
    yy, xx = np.mgrid[0 : atlas[1], 0 : atlas[0]]
    dmg[(xx // 7 + yy // 5) % 3 == 1] = 1
    dmg[(xx // 7 + yy // 5) % 3 == 2] = 2
    mesh = _mesh(
        "panel", m, Material("m"), 4, 9, damage_state=3, damage_map=dmg[::-1].copy()
    )  # images are stored top row first
    R, t = look_at((0.3, 0.0, 1.1), (0.0, 5.0, 1.0))
    cam = Camera.from_fov(W, H, 30.0, R, t, near=0.5, far=50.0)
    scene = Scene((mesh,))
    frame = renderer.render(scene, cam, ["damage", "damage_state", "instance"])
    # reference: ray-cast each pixel, interpolate the UV, look the texel up
    ray, uv = ray_uvs(m, cam)
    tx = np.clip(np.floor(uv * atlas).astype(int), 0, np.array(atlas) - 1)
    expect = np.zeros(W * H, np.uint8)
    expect[ray] = dmg[tx[:, 1], tx[:, 0]]
    got = frame["damage"].reshape(-1)
    inside = np.zeros(W * H, bool)
    inside[ray] = True
    assert set(np.unique(got[inside])) == {0, 1, 2}
    assert (got[inside] == expect[inside]).mean() >= 0.98  # texel-edge pixels may differ
    assert (frame["damage_state"][frame["instance"] == 9] == 3).all()


def test_lens_distortion_moves_labels_like_cv2_project_points(renderer, scene, small_building):
    base = corner_camera(small_building, 160, 120)
    cam = Camera(
        base.K,
        160,
        120,
        base.R,
        base.t,
        base.near,
        base.far,
        distortion=(-0.25, 0.08, 0.001, -0.001, 0.0),
    )
    frame = renderer.render(scene, cam, ["instance", "depth", "rgb"])
    ideal = renderer.render(scene, base, ["instance"])
    assert (frame["instance"] != ideal["instance"]).mean() > 0.02  # distortion did something
    rvec, _ = cv2.Rodrigues(cam.R)
    checked = 0
    for comp in small_building.of_class(ComponentClass.WALL):
        p = comp.panel
        for fa, fb in ((0.2, 0.5), (0.8, 0.5), (0.5, 0.15), (0.5, 0.85)):
            point = (
                np.asarray(p.origin)
                + fa * p.width * np.asarray(p.u)
                + fb * p.height * np.asarray(p.v)
            )
            uv, _ = cv2.projectPoints(point[None], rvec, cam.t, cam.K, np.asarray(cam.distortion))
            u, v = np.rint(uv.reshape(2)).astype(int)
            ideal_uv = cam.project(point[None])[0, :2]
            # visibility and distance to edges judged in the ideal image, then the label is
            # read where the lens puts the point
            if (
                0 <= u < 160
                and 0 <= v < 120
                and clearly_seen(scene, base, point, ideal_uv, comp.instance_id)
            ):
                assert frame["instance"][v, u] == comp.instance_id, comp.name
                checked += 1
    assert checked >= 10
    assert frame["rgb"].shape == (120, 160, 3)


def test_sensor_presets():
    R, t = look_at((0, -10, 2), (0, 0, 2))
    dji = camera_from_sensor("dji_phantom3", 4000, 3000, R, t)
    diag = 2 * np.degrees(np.arctan(np.hypot(2000, 1500) / dji.K[0, 0]))
    assert diag == pytest.approx(94, abs=2)  # DJI's stated diagonal field of view
    video = camera_from_sensor("dji_phantom3", 1920, 1080, R, t)
    assert video.K[0, 0] == pytest.approx(3.61 / (6.17 / 1920))  # 16:9 uses the full width
    nikon = camera_from_sensor("nikon_d3300", 6000, 4000, R, t, focal_mm=55)
    assert nikon.K[0, 0] == pytest.approx(55 / min(23.5 / 6000, 15.6 / 4000))
    with pytest.raises(CameraError, match="focal_mm"):
        camera_from_sensor("nikon_d3300", 600, 400, R, t, focal_mm=70)
    with pytest.raises(CameraError, match="allowed: dji_phantom3, nikon_d3300"):
        camera_from_sensor("gopro", 600, 400, R, t)


def test_bad_requests_are_clear_errors(renderer, scene, small_building):
    R, t = look_at((0, -30, 5), (5, 5, 5))
    with pytest.raises(CameraError, match="near"):
        Camera.from_fov(64, 48, 60, R, t, near=10.0, far=5.0)
    with pytest.raises(CameraError, match="image size"):
        Camera.from_fov(0, 48, 60, R, t)
    cam = corner_camera(small_building)
    with pytest.raises(RenderError, match="'albedo' is unknown"):
        renderer.render(scene, cam, ["rgb", "albedo"])
    R, t = look_at((0, -30, 5), (0, -60, 40))  # away from the building, into the sky
    away = Camera.from_fov(64, 48, 40, R, t, near=0.5, far=100.0)
    with pytest.raises(RenderError, match="sees no scene geometry"):
        renderer.render(scene, away)
    from rastergen.render.raster import RasterRenderer

    for bad in (0.5, 32.0):
        with pytest.raises(RenderError, match=r"anisotropy: .*allowed: 1 \(trilinear\) to 16"):
            RasterRenderer(anisotropy=bad)


def test_frame_reports_the_backend_and_its_passes(renderer, scene, small_building):
    frame = renderer.render(scene, corner_camera(small_building), ["rgb", "instance"])
    assert frame.backend == "raster" and set(frame.arrays) == {"rgb", "instance"}
    assert frame.supported_passes == frozenset(PASSES)
    assert frame["instance"].dtype == np.uint16 and frame["rgb"].dtype == np.uint8


def test_missing_egl_names_the_debian_packages(monkeypatch):
    import moderngl

    from rastergen.errors import EnvironmentProblem
    from rastergen.render import context

    def fail(**kw):
        raise Exception("libEGL.so.1: cannot open shared object file")

    monkeypatch.setattr(moderngl, "create_standalone_context", fail)
    with pytest.raises(EnvironmentProblem, match="apt-get install libegl1 libgl1-mesa-dri libgbm1"):
        context.create_context()


def _textured_wall(material: Material, texel_m: float = 0.01) -> SceneMesh:
    b = MeshBuilder(texel_m)
    b.box("", (-2.0, 0.0, 0.0), (2.0, 0.2, 3.0))
    m, _, _ = b.build()
    return _mesh("wall", m, material, 4, 1)


def test_textures_decode_srgb_and_filter_with_mipmaps(renderer):
    from rastergen.core.colour import hex_to_linear_rgba

    R, t = look_at((0.5, -6.0, 1.5), (0.0, 0.0, 1.5))
    cam = Camera.from_fov(W, H, 30.0, R, t, near=0.5, far=100.0)
    flat = np.full((64, 64, 3), (200, 100, 50), np.uint8)
    a = renderer.render(
        Scene((_textured_wall(Material("t", (1, 1, 1, 1), base_color_map=flat)),)),
        cam,
        ["rgb", "instance"],
    )
    b = renderer.render(
        Scene((_textured_wall(Material("f", hex_to_linear_rgba("#c86432"))),)), cam, ["rgb"]
    )
    on = a["instance"] == 1
    assert np.abs(a["rgb"][on].astype(int) - b["rgb"][on]).max() <= 1
    # a 1-texel black/white checker seen from afar averages to linear 0.5, without aliasing;
    # anisotropic filtering off, so that this is the mipmaps' doing alone
    from rastergen.render.raster import RasterRenderer

    yy, xx = np.mgrid[0:1024, 0:1024]
    checker = np.repeat((((xx + yy) % 2) * 255).astype(np.uint8)[..., None], 3, axis=2)
    R, t = look_at((0.0, -60.0, 1.5), (0.0, 0.0, 1.5))
    far = Camera.from_fov(W, H, 6.0, R, t, near=1.0, far=200.0)
    with RasterRenderer(anisotropy=1.0) as plain:
        grey = plain.render(
            Scene((_textured_wall(Material("g", (0.5, 0.5, 0.5, 1))),)), far, ["rgb", "instance"]
        )
        chk = plain.render(
            Scene((_textured_wall(Material("c", (1, 1, 1, 1), base_color_map=checker), 0.004),)),
            far,
            ["rgb"],
        )
    inner = grey["instance"] == 1
    inner[:, :2] = inner[:, -2:] = False
    diff = chk["rgb"][inner].astype(float) - grey["rgb"][inner]
    assert np.abs(diff.mean(axis=0)).max() <= 4 and diff.std(axis=0).max() <= 3


def test_anisotropic_filtering_resolves_stripes_at_a_grazing_view_and_keeps_their_mean():
    """The shader's anisotropic filter (pbr.glsl's ``base_map``): horizontal stripes 4
    texels apart on a wall seen at a grazing angle, where the footprint is long along
    the wall and short across the stripes. Trilinear filtering (``anisotropy=1``) picks
    the level of the long axis and blurs them grey; 8 taps keep their contrast. Both
    keep the mean: the linear radiance of a grey wall of the stripes' mean albedo."""
    from rastergen.render.raster import RasterRenderer

    yy = np.mgrid[0:1024, 0:1024][0]
    stripes = np.repeat((((yy // 2) % 2) * 255).astype(np.uint8)[..., None], 3, axis=2)
    R, t = look_at((-2.5, -0.25, 1.5), (2.0, 0.0, 1.5))
    cam = Camera.from_fov(160, 120, 40.0, R, t, near=0.05, far=100.0)
    striped = Material("s", (1, 1, 1, 1), base_color_map=stripes)
    grey = Material("g", (0.5, 0.5, 0.5, 1))
    contrast, mean = {}, {}
    for taps in (1.0, 8.0):
        with RasterRenderer(anisotropy=taps, linear_rgb=True) as r:
            f = r.render(Scene((_textured_wall(striped, 0.004),)), cam, ["rgb", "instance"])
            g = r.render(Scene((_textured_wall(grey, 0.004),)), cam, ["rgb"])
        assert f.radiance is not None and g.radiance is not None
        on = f["instance"] == 1
        lum = f.radiance[..., 1].astype(float)
        # each column's spread across the stripes over its mean (1 where resolved)
        cols = [lum[on[:, c], c] for c in range(on.shape[1]) if on[:, c].sum() > 20]
        assert len(cols) > 60
        contrast[taps] = float(np.median([c.std() / c.mean() for c in cols]))
        mean[taps] = float(lum[on].mean() / g.radiance[..., 1][on].mean())
    assert contrast[8.0] > 0.6 and contrast[1.0] < 0.2, contrast
    assert mean[1.0] == pytest.approx(1.0, abs=0.02) and mean[8.0] == pytest.approx(1.0, abs=0.02)


def test_msaa_smooths_rgb_and_leaves_labels_exact(scene, small_building, renderer):
    from rastergen.render.raster import RasterRenderer

    cam = corner_camera(small_building)
    plain = renderer.render(scene, cam)
    with RasterRenderer(msaa=4) as r4:
        ms = r4.render(scene, cam)
    for name in ("instance", "component_class", "depth", "damage"):
        assert np.array_equal(ms[name], plain[name]), name
    diff = np.abs(ms["rgb"].astype(int) - plain["rgb"]).max(-1)
    edges = _boundary(plain["instance"])
    assert diff[~edges].mean() < 1.0  # interiors as before
    assert diff[edges].mean() > diff[~edges].mean() + 2  # edges anti-aliased


def test_two_renderers_in_one_process_do_not_disturb_each_other(scene, small_building, renderer):
    from rastergen.render.raster import RasterRenderer

    cam = corner_camera(small_building)
    before = renderer.render(scene, cam, ["rgb", "instance"])
    other = RasterRenderer()
    other.render(scene, corner_camera(small_building, 32, 24), ["instance"])
    other.close()  # leaves no context current
    after = renderer.render(scene, cam, ["rgb", "instance"])
    assert np.array_equal(before["instance"], after["instance"])
    assert np.array_equal(before["rgb"], after["rgb"])


def test_normal_maps_follow_the_tangent_frame(renderer):
    R, t = look_at((0.0, -6.0, 1.5), (0.0, 0.0, 1.5))
    cam = Camera.from_fov(W, H, 30.0, R, t, near=0.5, far=100.0)
    sun_east = Sun((0.8, -0.3, 0.5))

    def render(normal_map):
        mat = Material("n", (0.5, 0.5, 0.5, 1.0), 0.9, normal_map=normal_map)
        scene = Scene((_textured_wall(mat),), sun=sun_east)
        return renderer.render(scene, cam, ["rgb", "instance"])

    flat = np.full((32, 32, 3), (128, 128, 255), np.uint8)  # (0, 0, 1) in tangent space
    tilt = np.full((32, 32, 3), (218, 128, 218), np.uint8)  # leaning towards +u (east here)
    plain = renderer.render(
        Scene((_textured_wall(Material("p", (0.5, 0.5, 0.5, 1.0), 0.9)),), sun=sun_east),
        cam,
        ["rgb", "instance"],
    )
    on = plain["instance"] == 1
    a, b = render(flat), render(tilt)
    assert np.abs(a["rgb"][on].astype(int) - plain["rgb"][on]).max() <= 2
    # the wall's front face has u = +x: tilting its normals east turns it towards the sun
    assert b["rgb"][on].astype(float).mean() > a["rgb"][on].astype(float).mean() + 15


def test_the_building_casts_its_shadow_where_ray_casting_puts_it(renderer, scene, small_building):
    cam = corner_camera(small_building, 128, 96, offset=(26.0, 22.0, 16.0))  # the shadow side
    frame = renderer.render(scene, cam, ["rgb", "depth", "instance", "component_class"])
    origin, dirs = cam.rays()
    ground = (frame["instance"] == 0) & (frame["depth"] > 0)
    d_cam = dirs @ cam.R.T
    points = origin + dirs * (frame["depth"] / d_cam[..., 2])[..., None]
    mesh, _ = scene_trimesh(Scene(tuple(m for m in scene.meshes if m.casts_shadow)))
    sun = scene.sun.unit()
    pts = points[ground] + sun * 1e-3
    hit = mesh.ray.intersects_any(pts, np.repeat(sun[None], len(pts), 0))
    lum = frame["rgb"][ground].astype(float).mean(-1)
    assert hit.sum() > 30 and (~hit).sum() > 30
    # away from shadow edges (the map is filtered) shadowed ground is much darker
    assert np.median(lum[hit]) < 0.6 * np.median(lum[~hit])
    assert (lum[hit] < np.median(lum[~hit])).mean() > 0.9


def test_metallic_roughness_maps_follow_gltf_channels(renderer):
    """glTF packs roughness in G and metallic in B: a map that says metal loses the
    diffuse light of a grey dielectric; one that says rough matches a rough factor."""
    R, t = look_at((0.0, -6.0, 1.5), (0.0, 0.0, 1.5))
    cam = Camera.from_fov(W, H, 30.0, R, t, near=0.5, far=100.0)

    def render(mat):
        return renderer.render(Scene((_textured_wall(mat),)), cam, ["rgb", "instance"])

    def mr(rough, metal):
        m = np.zeros((16, 16, 3), np.uint8)
        m[..., 0] = 77  # R (occlusion in glTF) must not matter
        m[..., 1], m[..., 2] = rough, metal
        return m

    grey = (0.5, 0.5, 0.5, 1.0)
    dielectric = render(Material("d", grey, 1.0, 1.0, metallic_roughness_map=mr(230, 0)))
    metal = render(Material("m", grey, 1.0, 1.0, metallic_roughness_map=mr(230, 255)))
    plain = render(Material("p", grey, 230 / 255, 0.0))
    plain_metal = render(Material("q", grey, 230 / 255, 1.0))
    on = plain["instance"] == 1

    def diff(a, b):
        return np.abs(a["rgb"][on].astype(int) - b["rgb"][on]).max()

    assert diff(dielectric, plain) <= 2  # G scales the roughness factor; R is ignored
    assert diff(metal, plain_metal) <= 2  # B scales the metallic factor
    assert metal["rgb"][on].mean() < 0.9 * dielectric["rgb"][on].mean()  # and it shows


def test_a_new_sun_over_the_same_meshes_reuses_the_upload(scene, small_building, renderer):
    cam = corner_camera(small_building)
    before = renderer.render(scene, cam, ["rgb", "instance"])
    gpu = renderer._scene
    low = Scene(scene.meshes, Sun((0.6, -0.2, 0.25), (2.0, 1.5, 1.0)), scene.sky)
    other = renderer.render(low, cam, ["rgb", "instance"])
    assert renderer._scene is gpu  # geometry and textures not uploaded again
    assert np.array_equal(other["instance"], before["instance"])
    assert np.abs(other["rgb"].astype(int) - before["rgb"]).mean() > 5  # new light
    again = renderer.render(scene, cam, ["rgb"])
    assert np.array_equal(again["rgb"], before["rgb"])  # shadows and ambient follow the sun


def test_every_label_reaches_its_own_target(renderer):
    """Each label of a surface, set to a value no other label has, reads back in its own
    pass only: label.glsl's output locations (LOC_*) and the renderer's targets follow
    one order (rastergen.constants.LABEL_TARGETS)."""
    from rastergen.constants import DAMAGE_ID, LABEL_TARGETS
    from rastergen.labels import PAPER_COMPONENT_LUT

    assert tuple(renderer._targets_for((W, H)).labels) == LABEL_TARGETS
    b = MeshBuilder(0.01)
    b.box("", (-1.0, 5.0, 0.0), (1.0, 5.2, 2.0))
    m, _, atlas = b.build()
    rebar = np.full((atlas[1], atlas[0]), DAMAGE_ID["rebar"], np.uint8)
    cls = ComponentClass.WINDOW_FRAME
    box = _mesh("box", m, Material("m"), cls, 300, damage_state=4, damage_map=rebar, scene_class=7)
    R, t = look_at((0.0, 0.0, 1.0), (0.0, 5.0, 1.0))
    cam = Camera.from_fov(W, H, 40.0, R, t, near=0.5, far=50.0)
    frame = renderer.render(Scene((box,)), cam)
    on = frame["instance"] > 0
    assert 0.2 < on.mean() < 0.8
    expect = {
        "component_class": int(cls),
        "component": int(PAPER_COMPONENT_LUT[cls]),
        "instance": 300,  # above 255: the 16-bit target
        "damage_state": 4,
        "damage": DAMAGE_ID["rebar"],
        "scene": 7,
    }
    assert len(set(expect.values())) == len(expect)  # so that a swapped target shows
    for name, value in expect.items():
        assert (frame[name][on] == value).all() and (frame[name][~on] == 0).all(), name
    np.testing.assert_allclose(frame["depth"][on], 5.0, rtol=1e-5)  # the face at y = 5
    assert (frame["depth"][~on] == 0).all()
    normals = frame["normals"][on]
    np.testing.assert_allclose(normals, np.broadcast_to([0.0, -1.0, 0.0], normals.shape), atol=1e-6)
    # without normals (a dataset that does not keep them) the pass draws into the
    # other targets only: every other label the same
    passes = [p for p in frame.arrays if p != "normals"]
    fewer = renderer.render(Scene((box,)), cam, passes)
    assert "normals" not in fewer
    for name in passes:
        assert np.array_equal(fewer[name], frame[name]), name
