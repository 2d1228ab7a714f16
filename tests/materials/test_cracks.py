"""Cracks as vector distance fields: geometry of the field, and a 1 mm crack rendered at
2 m whose labelled width is the image's and the crack's own."""

import cv2
import numpy as np
import pytest

from rastergen.constants import CRACK_ALBEDO
from rastergen.materials.cracks import CORNER_SLACK, crack_at, crack_map, crack_offsets
from rastergen.scene import CrackMap


def _line_mask(shape, p0, p1):
    m = np.zeros(shape, np.uint8)
    cv2.line(m, p0, p1, 1, 1)
    return m > 0


def _distance_to_line(x, y, p0, p1):
    a, b = np.asarray(p0, float), np.asarray(p1, float)
    n = np.array([a[1] - b[1], b[0] - a[0]]) / np.linalg.norm(b - a)
    return np.abs((x - a[0]) * n[0] + (y - a[1]) * n[1])


@pytest.mark.parametrize("p1", [(75, 10), (75, 40), (45, 58), (8, 58)])
def test_offsets_point_to_the_line_and_interpolate_its_distance(p1):
    p0 = (5, 10)
    mask = _line_mask((60, 80), p0, p1)
    off = crack_offsets(mask, 2.0)
    yy, xx = np.mgrid[0:60, 0:80]
    true = _distance_to_line(xx, yy, p0, p1)
    along = np.hypot(xx - (p0[0] + p1[0]) / 2, yy - (p0[1] + p1[1]) / 2)
    inner = along < 0.4 * np.hypot(p1[0] - p0[0], p1[1] - p0[1])  # away from the ends
    band = inner & (true < 1.5)
    # the mask is the line rasterised (+-0.5 texel): its centre line is that close
    err = np.abs(np.linalg.norm(off, axis=-1)[band] - true[band])
    assert err.max() < 0.4 and err.mean() < 0.2
    # texel centre + offset lands on the line
    tip_x, tip_y = xx + off[..., 0], yy + off[..., 1]
    assert _distance_to_line(tip_x, tip_y, p0, p1)[band].max() < 0.4
    # between texels: the interpolated distance is the distance to the line
    cmap = CrackMap(_encode(off)[::-1].copy(), 0.1, 2.0)
    rng = np.random.default_rng(1)
    pts = rng.uniform([0, 0], [79, 59], (100_000, 2))
    _, d = crack_at(cmap, (pts + 0.5) / [80, 60])
    true_p = _distance_to_line(pts[:, 0], pts[:, 1], p0, p1)
    mid = np.hypot(pts[:, 0] - (p0[0] + p1[0]) / 2, pts[:, 1] - (p0[1] + p1[1]) / 2)
    sel = (true_p < 1.0) & (mid < 0.4 * np.hypot(p1[0] - p0[0], p1[1] - p0[1]))
    assert np.abs(d[sel] - true_p[sel]).max() < 0.4
    assert np.abs(d[sel] - true_p[sel]).mean() < 0.2


def _encode(off, reach=2.0):
    from rastergen.materials.cracks import encode

    return encode(off, reach)


@pytest.mark.parametrize("width_mm", [0.5, 1.0, 3.0, 12.0, 25.0])
def test_a_crack_is_as_wide_as_its_width_at_5_mm_texels(width_mm):
    p0, p1 = (6, 12), (90, 47)
    mask = _line_mask((64, 96), p0, p1)
    cmap = crack_map([(mask, (0, 0))], (96, 64), width_mm, 5.0)
    assert cmap.half_width == pytest.approx(width_mm / 10)
    rng = np.random.default_rng(2)
    pts = rng.uniform([20, 0], [76, 64], (400_000, 2))  # a stretch away from the ends
    inside, _ = crack_at(cmap, (pts + 0.5) / [96, 64])
    # the crack's area over the stretch / its length there = its width
    length = 56 * np.hypot(p1[0] - p0[0], p1[1] - p0[1]) / (p1[0] - p0[0])
    width_texels = inside.mean() * 56 * 64 / length
    assert width_texels * 5 == pytest.approx(width_mm, rel=0.1)
    true = _distance_to_line(pts[:, 0], pts[:, 1], p0, p1)
    assert (true[inside] < width_mm / 10 + 0.2).all()  # nothing far from the line


def test_no_crack_appears_between_two_cracks():
    mask = _line_mask((40, 60), (5, 14), (55, 14)) | _line_mask((40, 60), (5, 19), (55, 19))
    cmap = crack_map([(mask, (0, 0))], (60, 40), 20.0, 5.0)  # half width 2 texels
    xs = np.linspace(10, 50, 400)
    for y in np.linspace(15.0, 18.0, 31):
        inside, _ = crack_at(cmap, (np.stack([xs, np.full_like(xs, y)], -1) + 0.5) / [60, 40])
        dist = min(abs(y - 14), abs(y - 19))
        if dist < 1.8:  # in either crack
            assert inside.all()
        if dist > 2.2:  # between them: the medial axis, where the offsets flip
            assert not inside.any()
    assert np.sqrt(2) / 2 < CORNER_SLACK


@pytest.mark.gl
@pytest.mark.parametrize("footprint_mm", [0.35, 1.4])
def test_a_1_mm_crack_at_2_m_is_a_sharp_line_as_wide_as_its_label(renderer, ray_uvs, footprint_mm):
    """A wall with 5 mm texels and a 1 mm crack, 2 m away; the pixel footprint of a
    close-up camera (0.35 mm) and of the Phantom 3 at 1080p (about 1.7 mm)."""
    from rastergen.cameras import Camera, look_at
    from rastergen.geometry.mesh import MeshBuilder
    from rastergen.scene import Material, Scene, SceneMesh

    b = MeshBuilder(0.005)
    b.box("", (-0.5, 0.0, 0.0), (0.5, 0.2, 1.0))
    m, charts, (w, h) = b.build()
    front = next(c for c in charts if np.allclose(np.cross(c.u, c.v), (0, -1, 0)))
    # the crack: a slanted line across the front face's chart (chart texels, row = v)
    fw, fh = (round(x / 0.005) for x in front.size)  # texels
    ox, oy = (int(x) for x in front.offset)
    line = np.zeros((h, w), np.uint8)
    cv2.line(line, (ox + 10, oy + fh // 2 - 25), (ox + fw - 10, oy + fh // 2 + 25), 1, 1)
    cmap = crack_map([(line > 0, (0, 0))], (w, h), 1.0, 5.0)
    grey = Material("plaster", (0.7, 0.68, 0.64, 1.0), 0.9)
    v, n, uv = (np.asarray(a, np.float32) for a in (m.vertices, m.normals, m.uvs))
    mesh = SceneMesh("wall", v, n, uv, m.faces.astype(np.uint32), grey, 4, 1, 2, crack_map=cmap)
    scene = Scene((mesh,))
    size = 96
    hfov = np.degrees(2 * np.arctan(size * footprint_mm / 2000 / 2))
    centre = np.asarray(front.origin) + np.asarray(front.u) * 0.5 + np.asarray(front.v) * 0.5
    normal = np.cross(front.u, front.v)
    R, t = look_at(centre + normal * 2.0, centre)
    cam = Camera.from_fov(size, size, hfov, R, t, near=0.5, far=10.0)
    f = renderer.render(scene, cam, ["rgb", "damage", "instance"])
    crack = f["damage"] == 1
    assert (f["instance"] == 1).all() and crack.any()
    # labels = the numpy twin of the shader at ray-cast UVs (bar pixels on the threshold)
    ray, uvs = ray_uvs(m, cam)
    expect = np.zeros(size * size, bool)
    dist = np.full(size * size, np.inf)
    expect[ray], dist[ray] = crack_at(cmap, uvs)
    sure = np.abs(dist - cmap.half_width) > 0.01
    assert (crack.reshape(-1) == expect)[sure].all()
    # the labelled width: crack area / crack length = 1 mm (not a 5 mm texel)
    px_mm = 2000 * 2 * np.tan(np.radians(hfov) / 2) / size
    length_px = np.hypot(fw - 20, 50) * 5 / px_mm  # in frame if the line is inside it
    seen = min(1.0, size / (np.hypot(fw - 20, 50) * 5 / px_mm))
    label_width_mm = crack.sum() * px_mm**2 / (length_px * seen * px_mm)
    assert label_width_mm == pytest.approx(1.0, rel=0.25)
    # the image: darker along the line, and its darkness (in linear radiance, tone curve
    # and sRGB undone) integrates to the same width
    radiance = _radiance(f["rgb"]).mean(-1)
    band = cv2.dilate(crack.astype(np.uint8), np.ones((9, 9), np.uint8)) > 0
    background = np.median(radiance[~band])
    darkness = np.where(band, 1 - radiance / background, 0)
    albedo = CRACK_ALBEDO  # a crack's dark opening (shaders/pbr.glsl)
    image_width_mm = darkness.sum() * px_mm**2 / (length_px * seen * px_mm) / (1 - albedo)
    assert image_width_mm == pytest.approx(1.0, rel=0.3)
    lum = f["rgb"].astype(np.float32).mean(-1)
    background = np.median(lum[~band])
    if footprint_mm < 1:  # resolved: a sharp line, dark at the labelled pixels
        assert lum[crack].mean() < 0.75 * background and lum[crack].min() < 0.5 * background
        beside = ~cv2.dilate(crack.astype(np.uint8), np.ones((3, 3))).astype(bool)
        assert np.abs(lum[beside] / background - 1).max() < 0.1  # and only there


def _radiance(rgb):
    """Scene radiance (x exposure) of 8-bit output: sRGB decoded, the renderer's ACES
    curve (Narkowicz fit) inverted."""
    c = rgb.astype(np.float64) / 255
    y = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    a, b, k = 2.43 * y - 2.51, 0.59 * y - 0.03, 0.14 * y  # a x^2 + b x + k = 0
    return (-b - np.sqrt(np.maximum(b * b - 4 * a * k, 0))) / (2 * a)
