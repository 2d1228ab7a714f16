"""The sun's shadow on the inspected building against the closed-form shadow line, in a
city block large enough that one shadow map over every caster could not resolve it."""

import math

import numpy as np
import pytest

from rastergen.cameras import Camera, look_at
from rastergen.labels import SCENE
from rastergen.scene import Scene, Sky, Sun

pytestmark = pytest.mark.gl


@pytest.mark.parametrize("elevation", [25.0, 50.0])
def test_a_ledge_casts_its_closed_form_shadow_line_on_the_wall_below(renderer, box_mesh, elevation):
    """A 0.3 m ledge at 3 m on a wall facing the sun (due south of it, at ``elevation``)
    shades the wall down to 3 - 0.3 tan(elevation); the block around it (a 400 m ground
    and a neighbour 150 m away) makes one shadow map over every caster 20 cm a texel,
    coarser than the shadow band. The building's own cascade puts the shadow's edge
    within 1.5 cm of the line (at about 2 mm a pixel)."""
    building, ground = SCENE.by_name("building").id, SCENE.by_name("ground").id
    neighbour = SCENE.by_name("neighbour").id
    meshes = (
        box_mesh("ground", (-200, -200, -0.1), (200, 200, 0.0), ground),
        box_mesh("neighbour", (140, 140, 0.0), (150, 150, 10.0), neighbour),
        box_mesh("wall", (-5, 0, 0), (5, 0.2, 6), building),
        box_mesh("ledge", (-5, -0.3, 3.0), (5, 0.0, 3.1), building),
    )
    e = math.radians(elevation)
    sun = Sun((0.0, -math.cos(e), math.sin(e)), (3.2, 3.0, 2.7))
    scene = Scene(meshes, sun, Sky())
    R, t = look_at(np.array([0.0, -2.5, 2.6]), np.array([0.0, 0.0, 2.6]))
    cam = Camera.from_fov(120, 400, 12.0, R, t, near=0.1, far=600.0)
    frame = renderer.render(scene, cam, ("rgb", "depth", "component_class"))
    col = cam.width // 2
    depth = frame["depth"][:, col].astype(float)
    v = np.arange(cam.height) + 0.5
    rays = np.linalg.inv(cam.K) @ np.stack([np.full_like(v, col + 0.5), v, np.ones_like(v)])
    world = (rays * depth).T @ cam.R - cam.t @ cam.R  # camera -> world, per row
    on_wall = (depth > 0) & (np.abs(world[:, 1]) < 1e-3)  # the wall's face, y = 0
    z = world[on_wall, 2]
    lum = frame["rgb"][on_wall, col].astype(float).mean(-1)
    line = 3.0 - 0.3 * math.tan(e)
    below = z < 3.0
    lit = np.median(lum[z < line - 0.05])
    shade = np.median(lum[below & (z > line + 0.02)])
    assert lit - shade > 40  # a clear shadow
    # the edge: the highest lit-side row below the ledge where the wall turns dark
    dark = below & (lum < (lit + shade) / 2)
    edge = z[dark].min()
    assert abs(edge - line) <= 0.015, (edge, line)
    assert (lum[below & (z < line - 0.05)] > (lit + shade) / 2).all()  # lit below the band
    assert (lum[below & (z > line + 0.05)] < (lit + shade) / 2).all()  # shaded inside it


@pytest.mark.parametrize("elevation", [12.0, 40.0])
def test_a_shadow_hides_the_sky_around_the_sun_with_the_sun(box_mesh, elevation):
    """A wall facing the sun (due east, at ``elevation``) in the shadow of a slab in
    front of it: a caster that hides the sun hides the sky around it too (under a low
    sun the brightest part of a clear sky), so the shaded wall's sky light is the whole
    sky's irradiance less that of the sky around the sun (``around_sun``). Its linear
    radiance against the same wall's under an overcast sky (no sky around the sun to
    lose) matches that ratio of irradiances, integrated here over the sphere in numpy (an
    independent reference for the image pass's spherical harmonics), within 4 %; the
    whole sky would give a ratio about 30 % (40 deg) to 70 % (12 deg) higher."""
    from rastergen.core.sky import around_sun, sky_radiance
    from rastergen.render.raster import RasterRenderer

    building = SCENE.by_name("building").id
    e = math.radians(elevation)
    sun_dir = (math.cos(e), 0.0, math.sin(e))
    slab_height = 5.0 + 4.0 * math.tan(e)  # its shadow covers the wall
    meshes = (
        box_mesh("wall", (-0.2, -3.0, 0.0), (0.0, 3.0, 3.0), building, (0.5, 0.5, 0.5)),
        box_mesh("slab", (4.0, -40.0, 0.0), (4.2, 40.0, slab_height), building),
    )
    R, t = look_at(np.array([2.0, -0.5, 1.5]), np.array([0.0, 0.0, 1.5]))
    cam = Camera.from_fov(96, 72, 50.0, R, t, near=0.1, far=100.0)
    n = np.array([1.0, 0.0, 0.0])
    # the irradiance of the wall's face by quadrature over the sphere
    k = 256
    theta = (np.arange(k) + 0.5) / k * np.pi
    phi = (np.arange(2 * k) + 0.5) / (2 * k) * 2 * np.pi
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    d = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    w = np.sin(th) * (np.pi / k) ** 2 * np.maximum(d @ n, 0.0)
    radiance, irradiance, whole = {}, {}, {}
    with RasterRenderer(linear_rgb=True) as r:
        for kind, sky in (("clear", Sky(cie_type=12)), ("overcast", Sky(cie_type=1))):
            sun = Sun(sun_dir, (3.2, 3.0, 2.7))
            frame = r.render(Scene(meshes, sun, sky), cam, ("rgb", "normals", "depth"))
            face = (frame["normals"] @ n.astype(np.float32)) > 0.99
            assert face.sum() > 2000
            radiance[kind] = frame.radiance[face].mean(0)
            sky_light = sky_radiance(sky, sun, d)
            lost = around_sun(sky, sun, d) * (d[..., 2] > 0)
            irradiance[kind] = (sky_light * (w * (1 - lost))[..., None]).sum((0, 1))
            whole[kind] = (sky_light * w[..., None]).sum((0, 1))
    ratio = radiance["clear"] / radiance["overcast"]
    expected = irradiance["clear"] / irradiance["overcast"]
    np.testing.assert_allclose(ratio, expected, rtol=0.04)
    np.testing.assert_allclose(whole["overcast"], irradiance["overcast"])  # none to lose
    assert (whole["clear"] / irradiance["clear"] > 1.25).all()  # the test tells them apart


def test_a_shadow_map_too_large_for_the_gl_is_refused_by_name(renderer):
    """The two cascades share one texture twice as wide as a map: a size whose double
    the GL cannot hold is refused naming the option and the range, not at the first
    frame."""
    from rastergen.render import RenderError
    from rastergen.render.raster import RasterRenderer

    widest = renderer.ctx.info["GL_MAX_TEXTURE_SIZE"] // 2
    with pytest.raises(
        RenderError, match=rf"shadow_map_size: {2 * widest}; allowed: 16 to {widest}"
    ):
        RasterRenderer(shadow_map_size=2 * widest)
