"""Cracks as vector distance fields: geometry of the field, and a 1 mm crack rendered at
2 m whose labelled width is the image's and the crack's own."""

import cv2
import numpy as np
import pytest

from rastergen.constants import CRACK_ALBEDO, CRACK_ALBEDO_RIM, CRACK_WIDTH_STEPS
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
    """Stored texels of ``off`` at a width factor of 1 everywhere."""
    from rastergen.materials.cracks import encode

    width = np.full((*off.shape[:2], 1), CRACK_WIDTH_STEPS, np.uint8)
    return np.concatenate([encode(off, reach), width], -1)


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
    # a crack's dark opening (shaders/common/crack.glsl): its mean albedo across the width
    albedo = CRACK_ALBEDO + (CRACK_ALBEDO_RIM - CRACK_ALBEDO) / 3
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


# -- widths that vary along a crack ----------------------------------------------------------
def _station_widths(cmap, p0, p1, size, step=1.0):
    """(distance along the line (texels), the width (texels) of the crack across it there)
    at stations ``step`` apart on the straight line p0 -> p1 (texel coordinates)."""
    from rastergen.materials.cracks import crack_sample

    a, b = np.asarray(p0, float), np.asarray(p1, float)
    length = np.linalg.norm(b - a)
    u = (b - a) / length
    n = np.array([-u[1], u[0]])
    across = np.arange(-4.0, 4.0, 0.01)
    s = np.arange(0.0, length + 1e-9, step)
    pts = (a + u * s[:, None])[:, None] + across[None, :, None] * n
    inside, _, _ = crack_sample(cmap, (pts.reshape(-1, 2) + 0.5) / size)
    return s, inside.reshape(len(s), -1).sum(-1) * 0.01


def test_the_width_varies_along_a_crack_around_its_sampled_width_and_tapers_at_its_tips():
    p0, p1 = (10, 30), (390, 50)
    mask = _line_mask((80, 400), p0, p1)
    width_mm = 3.0
    cmap = crack_map([(mask, (0, 0))], (400, 80), width_mm, 5.0, np.random.default_rng(3))
    s, width = _station_widths(cmap, p0, p1, (400, 80))
    width_mm_at = width * 5.0
    assert width_mm_at.mean() == pytest.approx(width_mm, rel=0.15)  # the sampled W
    assert width_mm_at.std() / width_mm_at.mean() > 0.15  # not a constant stroke
    assert width_mm_at.max() < 1.7 * width_mm
    tip = (s < 1.5) | (s > s[-1] - 1.5)
    assert width_mm_at[tip].max() < 0.6 * width_mm  # thin at both tips
    # smooth along the crack: neighbouring stations (1 texel apart) differ by little
    assert np.abs(np.diff(width_mm_at)).mean() < 0.15 * width_mm
    # the field is the seed's: the same seed gives the same bytes, another seed others
    again = crack_map([(mask, (0, 0))], (400, 80), width_mm, 5.0, np.random.default_rng(3))
    other = crack_map([(mask, (0, 0))], (400, 80), width_mm, 5.0, np.random.default_rng(4))
    assert np.array_equal(again.offsets, cmap.offsets)
    assert not np.array_equal(other.offsets[..., 2], cmap.offsets[..., 2])
    assert np.array_equal(other.offsets[..., :2], cmap.offsets[..., :2])  # same centre line


def test_the_width_factor_is_constant_across_a_crack():
    """Stored per texel at its foot on the centre line: the same on both sides."""
    from rastergen.materials.cracks import decode, decode_width

    p0, p1 = (10, 30), (390, 50)
    mask = _line_mask((80, 400), p0, p1)
    cmap = crack_map([(mask, (0, 0))], (400, 80), 6.0, 5.0, np.random.default_rng(5))
    stored = cmap.offsets[::-1]
    o, f = decode(stored, cmap.range), decode_width(stored)
    xx = np.mgrid[0:80, 0:400][1]
    mid = (xx > 40) & (xx < 360)
    near = mid & (np.linalg.norm(o, axis=-1) < 1.5)
    # texels whose feet are the same point of the line hold the same factor
    foot = np.round(xx + o[..., 0]).astype(int)
    for x in range(60, 340, 7):
        at = near & (foot == x)
        assert np.ptp(f[at]) < 0.08


def _wall(width_mm, line, seed, texel=0.005):
    """A 1 m wall (front face of a box) whose front chart holds a crack along ``line``
    ((x0, y0), (x1, y1): chart texels from the chart's corner, row = v)."""
    from rastergen.geometry.mesh import MeshBuilder
    from rastergen.scene import Material, SceneMesh

    b = MeshBuilder(texel)
    b.box("", (-0.5, 0.0, 0.0), (0.5, 0.2, 1.0))
    m, charts, (w, h) = b.build()
    front = next(c for c in charts if np.allclose(np.cross(c.u, c.v), (0, -1, 0)))
    ox, oy = (int(x) for x in front.offset)
    (x0, y0), (x1, y1) = line
    p0, p1 = (ox + x0, oy + y0), (ox + x1, oy + y1)
    mask = _line_mask((h, w), p0, p1)
    cmap = crack_map([(mask, (0, 0))], (w, h), width_mm, texel * 1000, np.random.default_rng(seed))
    grey = Material("plaster", (0.7, 0.68, 0.64, 1.0), 0.9)
    v, n, uv = (np.asarray(a, np.float32) for a in (m.vertices, m.normals, m.uvs))
    mesh = SceneMesh("wall", v, n, uv, m.faces.astype(np.uint32), grey, 4, 1, 2, crack_map=cmap)
    return m, front, mesh, (p0, p1, (w, h))


def _facing(front, at, distance, size, footprint_mm):
    """A camera ``distance`` m in front of the chart point ``at`` (metres along u, v)
    whose pixels are ``footprint_mm`` wide there; ``size`` (width, height) pixels."""
    from rastergen.cameras import Camera, look_at

    hfov = np.degrees(2 * np.arctan(size[0] * footprint_mm / 1000 / 2 / distance))
    u, v = np.asarray(front.u) / np.linalg.norm(front.u), np.asarray(front.v)
    v = v / np.linalg.norm(v)
    centre = np.asarray(front.origin) + u * at[0] + v * at[1]
    R, t = look_at(centre + np.cross(u, v) * distance, centre)
    return Camera.from_fov(size[0], size[1], hfov, R, t, near=0.2, far=10.0)


@pytest.mark.gl
def test_labels_follow_the_varying_width_as_the_numpy_twin_does(renderer, ray_uvs):
    """The whole crack in a 480 x 96 label pass at 2 mm pixels: the labels are the numpy
    twin's at every pixel (bar pixels on the threshold), and the labelled width across
    the crack, column by column, varies around the sampled W and thins at the tips."""
    from rastergen.materials.cracks import crack_sample
    from rastergen.scene import Scene

    width_mm = 10.0
    m, front, mesh, (p0, p1, _) = _wall(width_mm, ((10, 90), (190, 110)), seed=7)
    cam = _facing(front, (0.5, 0.5), 2.0, (480, 96), 2.0)
    f = renderer.render(Scene((mesh,)), cam, ["damage", "instance"])
    crack = f["damage"] == 1
    assert (f["instance"] == 1).all() and crack.any()
    ray, uvs = ray_uvs(m, cam)
    expect, dist, half = np.zeros(480 * 96, bool), np.full(480 * 96, np.inf), np.ones(480 * 96)
    expect[ray], dist[ray], half[ray] = crack_sample(mesh.crack_map, uvs)
    sure = np.abs(dist - half) > 0.01
    assert (crack.reshape(-1) == expect)[sure].all()
    # column widths (mm) across the slanted line, where the crack is in the column
    cols = crack.sum(0).astype(float)
    slope = (p1[1] - p0[1]) / (p1[0] - p0[0])
    seen = np.nonzero(cols)[0]
    inner = seen[3:-3]  # columns wholly along the crack, tips apart
    widths = cols[inner] * 2.0 / np.sqrt(1 + slope**2)
    assert widths.mean() == pytest.approx(width_mm, rel=0.15)
    assert widths.std() / widths.mean() > 0.15
    tips = cols[seen[[0, 1, -2, -1]]] * 2.0
    assert tips.max() < 0.6 * width_mm


def _linear(rgb):
    return _radiance(rgb).mean(-1)


@pytest.mark.gl
def test_the_image_darkens_the_labelled_pixels_deepest_on_the_line_with_lighter_lips(
    renderer, ray_uvs
):
    """A 3 mm crack at 0.3 mm pixels: against the same wall without the crack field,
    every labelled pixel is darkened by at least half its depth's darkness and no other
    pixel as much; the opening is darkest on the centre line; its lips are lighter."""
    from dataclasses import replace

    from rastergen.materials.cracks import crack_sample
    from rastergen.scene import Scene

    m, front, mesh, _ = _wall(3.0, ((10, 95), (190, 105)), seed=11)
    cam = _facing(front, (0.5, 0.5), 1.5, (128, 128), 0.3)
    f = renderer.render(Scene((mesh,)), cam, ["rgb", "damage"])
    plain = renderer.render(Scene((replace(mesh, crack_map=None),)), cam, ["rgb"])
    crack = (f["damage"] == 1).reshape(-1)
    assert crack.sum() > 500
    ratio = (_linear(f["rgb"]) / np.maximum(_linear(plain["rgb"]), 1e-6)).reshape(-1)
    rim = 0.5 * (1 + CRACK_ALBEDO_RIM)  # a labelled pixel's albedo is at most this
    assert ratio[crack].max() < rim + 0.03 and ratio[~crack].min() > rim - 0.05
    ray, uvs = ray_uvs(m, cam)
    _, d, half = crack_sample(mesh.crack_map, uvs)
    r = np.full(len(ratio), np.inf)
    r[ray] = d / half  # distance from the line, in local half widths
    assert ratio[r < 0.3].mean() < ratio[(r > 0.7) & (r < 0.95)].mean() - 0.1  # deeper: darker
    assert ratio[r < 0.3].mean() < 2 * CRACK_ALBEDO + 0.05
    lips = (r > 1.1) & (r < 1.3)
    assert lips.sum() > 50 and ratio[lips].mean() > 1.02  # the chipped lips: lighter
    assert np.abs(ratio[r > 3.5] - 1).max() < 0.02  # and nothing beyond
