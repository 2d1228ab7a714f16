"""Cameras from the config: the one intrinsics builder, and the configured camera.

Reference focal lengths in pixels are computed here from the field of view and from
the sensor's width in millimetres.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rastergen.cameras import Camera, CameraError, camera_from_sensor, look_at
from rastergen.cameras.from_spec import camera_from_options, camera_from_spec, intrinsics
from rastergen.spec.render import CameraSpec, RenderOptions

BOUNDS = np.array([[0.0, 0.0, 0.0], [12.0, 7.6, 9.2]])


def test_pinhole_intrinsics_from_the_field_of_view():
    K = intrinsics(CameraSpec(sensor=None, hfov_deg=90.0), 64, 48)
    np.testing.assert_allclose(K, [[32.0, 0, 31.5], [0, 32.0, 23.5], [0, 0, 1]], atol=1e-12)
    R, t = np.eye(3), np.zeros(3)
    assert np.array_equal(K, Camera.from_fov(64, 48, 90.0, R, t).K)


@pytest.mark.parametrize(
    ("sensor", "focal", "size", "sensor_mm"),
    [
        ("dji_phantom3", None, (4000, 3000), (6.17, 4.55)),
        ("nikon_d3300", 35.0, (1920, 1080), (23.5, 15.6)),
    ],
)
def test_sensor_intrinsics_match_the_preset(sensor, focal, size, sensor_mm):
    spec = CameraSpec(sensor=sensor, focal_mm=focal)
    K = intrinsics(spec, *size)
    f_mm = 3.61 if focal is None else focal
    mm_per_px = min(sensor_mm[0] / size[0], sensor_mm[1] / size[1])  # the crop fits
    assert K[0, 0] == pytest.approx(f_mm / mm_per_px)
    assert K[0, 0] == K[1, 1]
    assert (K[0, 2], K[1, 2]) == ((size[0] - 1) / 2, (size[1] - 1) / 2)
    R, t = np.eye(3), np.zeros(3)
    assert np.array_equal(K, camera_from_sensor(sensor, *size, R, t, focal_mm=focal).K)


def test_camera_from_spec_carries_clip_range_distortion_and_name():
    R, t = look_at([20.0, 3.0, 5.0], [6.0, 3.8, 4.0])
    spec = CameraSpec(sensor="nikon_d3300", near=0.5, far=80.0, distortion=[-0.1, 0.01, 0, 0, 0])
    cam = camera_from_spec(spec, 600, 400, R, t)
    assert (cam.near, cam.far, cam.name) == (0.5, 80.0, "nikon_d3300")
    assert cam.distortion == (-0.1, 0.01, 0.0, 0.0, 0.0)
    assert np.array_equal(cam.R, R) and np.array_equal(cam.t, t)
    assert camera_from_spec(CameraSpec(sensor=None), 600, 400, R, t).name == "pinhole"
    with pytest.raises(CameraError, match=r"focal_mm: 70\.0 for nikon_d3300; allowed: 18\.0"):
        camera_from_spec(CameraSpec(sensor="nikon_d3300", focal_mm=70.0), 600, 400, R, t)


def test_default_orbit_frames_the_building():
    opts = RenderOptions(width=320, height=200, camera=CameraSpec(sensor=None, hfov_deg=50.0))
    cam = camera_from_options(opts, BOUNDS)
    corners = np.array(
        [[x, y, z] for x in BOUNDS[:, 0] for y in BOUNDS[:, 1] for z in BOUNDS[:, 2]]
    )
    uvz = cam.project(corners)
    assert np.all(uvz[:, 2] > 0)
    assert np.all((uvz[:, 0] > -0.5) & (uvz[:, 0] < 319.5))
    assert np.all((uvz[:, 1] > -0.5) & (uvz[:, 1] < 199.5))
    # the bounding sphere fills the narrower (vertical) field of view, with 5 % margin
    radius = float(np.linalg.norm(BOUNDS[1] - BOUNDS[0]) / 2)
    half = math.atan(100 / cam.K[1, 1])
    distance = np.linalg.norm(cam.center - BOUNDS.mean(axis=0))
    assert distance == pytest.approx(radius / math.sin(half) * 1.05)
