"""The sky both backends show: the raster background against ``sky_radiance`` at known
pixel directions (real EGL context, tiny frames), and the Cycles environment image
against ``sky_radiance`` at the directions of Blender's equirectangular mapping."""

from __future__ import annotations

import numpy as np
import pytest

from rastergen.cameras import Camera, look_at
from rastergen.core.colour import linear_to_srgb
from rastergen.core.scene import Scene
from rastergen.core.sky import Sky, Sun, sky_radiance
from rastergen.render.cycles import _sky_image
from rastergen.scene import scene_from_building

SUN = Sun((-0.45, -0.55, 0.70), (3.2, 3.0, 2.7))
SKIES = {
    "clear 12": Sky(),
    "overcast 1": Sky(zenith=(0.34, 0.35, 0.37), horizon=(0.97,) * 3, overcast=True),
    "partly cloudy 7, clouds": Sky(cie_type=7, cloud_cover=0.5, cloud_offset=(17.3, 41.9)),
    "turbid 14, clouds": Sky(cie_type=14, cloud_cover=0.2, cloud_offset=(3.0, 200.5)),
}


def _tonemap8(radiance: np.ndarray, exposure: float) -> np.ndarray:
    """The raster backend's 8-bit output transform (shaders/common/tonemap.glsl: ACES
    filmic fit, sRGB), written out independently."""
    x = np.maximum(radiance * exposure, 0)
    y = np.clip((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0, 1)
    return np.round(np.clip(linear_to_srgb(y), 0, 1) * 255).astype(int)


@pytest.fixture(scope="module")
def building_scene(small_building):
    return scene_from_building(small_building)


def _up_camera(scene: Scene, offset, width: int = 64, height: int = 40) -> Camera:
    """Beside the building, looking up over it into the sky."""
    lo, hi = scene.bounds(casters_only=True)
    centre = (lo + hi) / 2
    R, t = look_at(centre + np.asarray(offset), centre + np.array([0.0, 0.0, 14.0]))
    return Camera.from_fov(width, height, 70.0, R, t, near=0.5, far=500.0)


def _open_sky(frame, dirs: np.ndarray) -> np.ndarray:
    """(H, W) bool: sky pixels clear of the horizon and of geometry (by a pixel)."""
    sky = frame["component_class"] == 0
    pad = np.pad(sky, 1, constant_values=False)
    inner = sky & pad[:-2, 1:-1] & pad[2:, 1:-1] & pad[1:-1, :-2] & pad[1:-1, 2:]
    return inner & (dirs[..., 2] > 0.05)


@pytest.mark.gl
@pytest.mark.parametrize("name", SKIES, ids=list(SKIES))
def test_raster_sky_background_is_sky_radiance_at_the_pixel_directions(
    renderer, building_scene, name
):
    sky = SKIES[name]
    scene = Scene(building_scene.meshes, SUN, sky)
    for offset in ((-14.0, -20.0, -3.0), (20.0, 16.0, -3.0)):  # towards / away from the sun
        cam = _up_camera(scene, offset)
        frame = renderer.render(scene, cam, ["rgb", "component_class"])
        _, dirs = cam.rays()
        open_sky = _open_sky(frame, dirs)
        assert open_sky.sum() > 0.5 * open_sky.size
        rgb = frame["rgb"].astype(int)[open_sky]
        ref = _tonemap8(sky_radiance(sky, SUN, dirs[open_sky]), scene.exposure)
        diff = np.abs(rgb - ref).max(-1)
        # the cloudless part is interpolated between grid vertices (a cell is about a
        # pixel here), the clouds are evaluated per pixel in float32; measured: max 1
        assert np.quantile(diff, 0.99) <= 1, name
        assert diff.max() <= 3, name
        if sky.cloud_cover > 0:  # clouds are really there: the image is not the clear sky
            bare = Sky(sky.zenith, sky.horizon, cie_type=sky.cie_type)
            ref_bare = _tonemap8(sky_radiance(bare, SUN, dirs[open_sky]), scene.exposure)
            assert np.abs(rgb - ref_bare).max() > 20


@pytest.mark.gl
def test_the_linear_raster_sky_is_sky_radiance_in_float32(building_scene):
    """The camera model's linear output: radiance itself, no tone curve in between."""
    from rastergen.render.raster import RasterRenderer

    sky = SKIES["partly cloudy 7, clouds"]
    scene = Scene(building_scene.meshes, SUN, sky)
    cam = _up_camera(scene, (-14.0, -20.0, -3.0))
    with RasterRenderer(linear_rgb=True) as linear:
        frame = linear.render(scene, cam, ["rgb", "component_class"])
    _, dirs = cam.rays()
    open_sky = _open_sky(frame, dirs)
    ref = sky_radiance(sky, SUN, dirs[open_sky])
    rel = np.abs(frame.radiance[open_sky] - ref).max(-1) / ref.max(-1)
    assert np.quantile(rel, 0.99) < 0.01 and rel.max() < 0.05


@pytest.mark.gl
def test_raster_clouds_are_fixed_by_their_offset(renderer, building_scene):
    cam = _up_camera(building_scene, (20.0, 16.0, -3.0))

    def render(offset):
        sky = Sky(cie_type=8, cloud_cover=0.5, cloud_offset=offset)
        return renderer.render(Scene(building_scene.meshes, SUN, sky), cam, ["rgb"])["rgb"]

    a, b, c = render((5.0, 9.0)), render((5.0, 9.0)), render((120.0, 31.0))
    assert np.array_equal(a, b)
    assert np.abs(a.astype(int) - c.astype(int)).max() > 20


@pytest.mark.parametrize("name", SKIES, ids=list(SKIES))
def test_cycles_environment_is_sky_radiance_in_blenders_mapping(name):
    sky = SKIES[name]
    img = _sky_image(Scene((), SUN, sky))
    h, w, _ = img.shape
    assert w == (2048 if sky.cloud_cover > 0 else 512) and h == w // 2
    rows = np.array([0, h // 5, h // 3, h // 2 - 1, h // 2, 3 * h // 4, h - 1])
    cols = np.array([0, w // 7, w // 4, w // 2, 5 * w // 8, w - 1])
    i, j = np.meshgrid(rows, cols, indexing="ij")
    u, v = (j + 0.5) / w, 1 - (i + 0.5) / h  # pixel centres; row 0 at the top
    azimuth = (0.5 - u) * 2 * np.pi  # Blender: u = 0.5 - atan2(y, x) / 2 pi
    elevation = (v - 0.5) * np.pi  # v = atan2(z, |xy|) / pi + 0.5
    dirs = np.stack(
        [
            np.cos(elevation) * np.cos(azimuth),
            np.cos(elevation) * np.sin(azimuth),
            np.sin(elevation),
        ],
        -1,
    )
    np.testing.assert_allclose(img[i, j], sky_radiance(sky, SUN, dirs), rtol=2e-5, atol=1e-6)


@pytest.mark.gl
def test_cycles_shows_the_same_clouds_as_the_raster_backend(renderer, building_scene):
    """A real Cycles frame (Blender's Python: RASTERGEN_BLENDER_PYTHON) of a cloudy sky."""
    import os

    from rastergen.render.cycles import INSTALL_HINT, CyclesRenderer, blender_python

    if blender_python() is None:
        if os.environ.get("CI"):  # CI installs the extra: its absence is a failure there
            pytest.fail(INSTALL_HINT)
        pytest.skip(INSTALL_HINT)
    sky = SKIES["partly cloudy 7, clouds"]
    scene = Scene(building_scene.meshes, SUN, sky)
    cam = _up_camera(scene, (20.0, 16.0, -3.0))
    ras = renderer.render(scene, cam, ["rgb", "component_class"])
    with CyclesRenderer(samples=4) as cycles:
        cyc = cycles.render(scene, cam, ["rgb", "component_class"])
    _, dirs = cam.rays()
    open_sky = _open_sky(ras, dirs) & (cyc["component_class"] == 0)
    assert open_sky.sum() > 0.5 * open_sky.size
    gap = np.abs(cyc["rgb"][open_sky].astype(int) - ras["rgb"][open_sky].astype(int)).max(-1)
    # Cycles filters over 1.5 px and reads an 8-bit-mantissa HDR image of the sky
    assert np.median(gap) <= 3 and np.quantile(gap, 0.9) <= 12  # measured: 1 and 5
    bare = Sky(sky.zenith, sky.horizon, cie_type=sky.cie_type)
    ref_bare = _tonemap8(sky_radiance(bare, SUN, dirs[open_sky]), scene.exposure)
    assert np.abs(cyc["rgb"][open_sky].astype(int) - ref_bare).max() > 20  # clouds in Cycles


def _ggx_reflection(sky: Sky, sun: Sun, n, v, f0, alpha: float, k: int = 256) -> np.ndarray:
    """The light a GGX metal (height-correlated Smith, Schlick Fresnel) reflects towards
    ``v`` from ``sky_radiance`` over the whole sphere (the ground's radiance below the
    horizon), by quadrature in numpy; with the light that bounces between microfacets
    more than once, 1 + f0 (1 / E - 1) of it, E the lobe's single-scattering albedo
    (Fdez-Aguera 2019)."""
    theta = (np.arange(k) + 0.5) / k * np.pi
    phi = (np.arange(2 * k) + 0.5) / (2 * k) * 2 * np.pi
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    d = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    nol = d @ n
    nov = float(v @ n)
    h = d + v
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    noh, voh = h @ n, h @ v
    a2 = alpha * alpha
    dist = a2 / (np.pi * (noh * noh * (a2 - 1) + 1) ** 2)
    gv = nol * np.sqrt(nov * nov * (1 - a2) + a2)
    gl = nov * np.sqrt(nol * nol * (1 - a2) + a2)
    vis = 0.5 / np.maximum(gv + gl, 1e-9)
    fresnel = f0 + (1 - f0) * ((1 - voh) ** 5)[..., None]
    w = np.where(nol > 0, dist * vis * nol, 0.0) * np.sin(th) * (np.pi / k) ** 2
    single = (fresnel * (w[..., None] * sky_radiance(sky, sun, d))).sum((0, 1))
    return single * (1 + f0 * (1 / w.sum() - 1))


def test_a_rough_metal_reflects_the_sky_above_and_the_ground_below(box_mesh):
    """A rough metal plate (roughness 0.5) facing the camera under an overcast sky, the
    sun behind it: seen from below, its lobe reflects the bright sky; from above, at the
    same angle, the dark ground. The image pass looks the sky's irradiance up along the
    lobe's dominant direction, so the two views differ as the GGX integral over the sky
    (numpy) says: each view within 10 % and their ratio within 10 %. The irradiance of
    the plate's normal, the same in both views, would give a ratio of 1 (and Karis'
    analytic environment BRDF, used before ``rastergen.render.brdf``, each view 20-25 %
    low)."""
    from rastergen.render.raster import RasterRenderer

    base = np.array([0.9, 0.8, 0.7])
    plate = box_mesh(
        "plate", (-4.0, 0.0, -2.0), (4.0, 0.2, 8.0), 0, base, roughness=0.5, metallic=1.0
    )
    sky = Sky(zenith=(0.34, 0.35, 0.37), horizon=(0.97,) * 3, overcast=True)
    sun = Sun((0.0, 0.8, 0.6), (3.2, 3.0, 2.7))  # behind the plate
    target = np.array([0.0, 0.0, 3.0])
    n = np.array([0.0, -1.0, 0.0])
    seen, expected = {}, {}
    with RasterRenderer(linear_rgb=True) as r:
        for name, height in (("below", 0.2), ("above", 5.8)):
            eye = np.array([0.0, -3.0, height])
            R, t = look_at(eye, target)
            cam = Camera.from_fov(32, 32, 10.0, R, t, near=0.1, far=100.0)
            frame = r.render(Scene((plate,), sun, sky), cam, ("rgb", "depth"))
            assert (frame["depth"] > 0).all()
            seen[name] = frame.radiance[12:20, 12:20].reshape(-1, 3).mean(0)
            view = (eye - target) / np.linalg.norm(eye - target)
            expected[name] = _ggx_reflection(sky, sun, n, view, base, 0.25)
    np.testing.assert_allclose(seen["below"], expected["below"], rtol=0.10)
    np.testing.assert_allclose(seen["above"], expected["above"], rtol=0.10)
    ratio, want = seen["below"] / seen["above"], expected["below"] / expected["above"]
    np.testing.assert_allclose(ratio, want, rtol=0.10)
    assert (want > 1.5).all()  # the test tells the lobe from the normal


def test_the_ambient_light_from_below_is_the_scenes_own_ground(box_mesh):
    """The SH ambient term's ground below the horizon reflects the albedo of the scene's
    own ground meshes (area-weighted, their texture's mean included), not a fixed 0.15
    grey: the underside of a white slab 2 m above a red ground, seen from below, takes
    the ground's colour, as the closed form says (a uniform lower hemisphere of radiance
    albedo x (E_sun sin(elevation) / pi + zenith), times the slab's albedo) within 10 %."""
    from rastergen.core.sky import clear_radiance
    from rastergen.labels import SCENE
    from rastergen.render.raster import RasterRenderer, ground_albedo

    red = np.zeros((8, 8, 3), np.uint8)
    red[..., 0] = 200  # sRGB 200: linear 0.578
    meshes = (
        box_mesh(
            "ground", (-50, -50, -0.1), (50, 50, 0), "ground", (0.8,) * 3, 1.0, base_color_map=red
        ),
        box_mesh("road", (-50, -1, 0.0), (50, 1, 0.01), "road", (0.1,) * 3, 1.0),
        box_mesh("slab", (-3, -3, 2.0), (3, 3, 2.2), "building", (0.9,) * 3, 1.0),
    )
    albedo = np.array(ground_albedo(meshes))
    # the textured ground's 100 x 100 m (its top, sides and bottom) against the road's
    # 100 x 2 m: the road's share of the area is about 1 %
    assert albedo[0] > 0.4 and albedo[1] < 0.01 and albedo[2] < 0.01
    sky = Sky()
    sun = Sun((0.3, -0.5, 0.81), (3.2, 3.0, 2.7))
    R, t = look_at(np.array([0.0, -0.5, 1.0]), np.array([0.0, 0.0, 2.0]))
    cam = Camera.from_fov(32, 32, 20.0, R, t, near=0.1, far=100.0)
    with RasterRenderer(linear_rgb=True) as r:
        frame = r.render(Scene(meshes, sun, sky), cam, ("rgb", "scene"))
    assert (frame["scene"] == SCENE.by_name("building").id).all()
    seen = frame.radiance.reshape(-1, 3).mean(0)
    below = clear_radiance(sky, sun, np.array([[0.0, 0.0, -1.0]]), tuple(albedo))[0]
    # within 10 %, or 1 % of the red where the ground sends almost nothing (the SH's
    # ringing leaks a little of the sky above into the nadir)
    np.testing.assert_allclose(seen, 0.9 * below, rtol=0.10, atol=0.01 * seen[0])
    grey = clear_radiance(sky, sun, np.array([[0.0, 0.0, -1.0]]))[0]
    assert seen[0] / seen[2] > 3 * grey[0] / grey[2]  # the test tells the ground apart
