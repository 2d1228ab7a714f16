"""The preview on the real EGL context: the building is where the camera says it is."""

import numpy as np
import pytest

from rastergen.render.preview import _SKY_RGB, preview_camera, render_preview

pytestmark = pytest.mark.gl


def _srgb8(rgb) -> np.ndarray:
    return np.round(np.asarray(rgb) * 255).astype(int)


def test_preview_shows_the_building_inside_its_projected_bounds(small_building):
    w, h = 96, 72
    img = render_preview(small_building, w, h).astype(int)
    assert img.shape == (h, w, 3)
    cam = preview_camera(small_building, w, h)
    lo, hi = small_building.bounds()
    corners = np.array(
        [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    uvz = cam.project(corners)
    assert (uvz[:, 2] > 0).all()
    u0, v0 = np.floor(uvz[:, :2].min(0)).astype(int)
    u1, v1 = np.ceil(uvz[:, :2].max(0)).astype(int)
    assert u0 >= 0 and u1 < w and v0 >= 0 and v1 < h  # framed
    sky = _srgb8(_SKY_RGB)
    ground = img[h - 1, 0]  # a flat, uniformly lit plane: one colour
    # background is sky, ground, or (anti-aliased horizon) a blend of the two
    d = ground - sky
    t = np.clip(((img - sky) @ d) / (d @ d), 0, 1)
    background = np.abs(img - (sky + t[..., None] * d)).max(-1) <= 2
    inside = np.zeros((h, w), bool)
    inside[v0 : v1 + 1, u0 : u1 + 1] = True
    assert background[~inside].all()  # nothing of the building outside its bounds
    centre = cam.project(((lo + hi) / 2)[None])[0]
    assert not background[round(centre[1]), round(centre[0])]
    assert (np.abs(img[0, 0] - sky) <= 1).all()  # the top-left corner is sky
