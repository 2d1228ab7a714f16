"""Poses: yaw/pitch/roll <-> rotation, and the view a pose makes.

The optical axis and the right axis are computed here from the angle conventions of
``rastergen.spec.plans`` (yaw counter-clockwise from +x, pitch up, right axis
horizontal at roll 0), not with the module's helpers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rastergen.cameras.poses import (
    WAYPOINT_KEYS,
    angles_from_rotation,
    rotation_from_angles,
    view_from_pose,
)
from rastergen.spec.render import CameraSpec


def axis(yaw_deg: float, pitch_deg: float) -> np.ndarray:
    y, p = math.radians(yaw_deg), math.radians(pitch_deg)
    return np.array([math.cos(p) * math.cos(y), math.cos(p) * math.sin(y), math.sin(p)])


def test_rotation_follows_the_angle_conventions_and_round_trips():
    rng = np.random.default_rng(3)
    for yaw, pitch, roll in zip(
        rng.uniform(-179, 179, 50),
        rng.uniform(-89, 89, 50),
        rng.uniform(-179, 179, 50),
        strict=True,
    ):
        R = rotation_from_angles(yaw, pitch, roll)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(R[2], axis(yaw, pitch), atol=1e-12)
        np.testing.assert_allclose(angles_from_rotation(R), (yaw, pitch, roll), atol=1e-9)
        level = rotation_from_angles(yaw, pitch)
        assert abs(level[0, 2]) < 1e-12  # roll 0: image x axis horizontal
        # positive roll turns the image's right side down: towards the unrolled image's +y
        assert R[0] @ level[1] == pytest.approx(math.sin(math.radians(roll)), abs=1e-12)
    rolled = rotation_from_angles(0.0, 0.0, 10.0)
    assert rolled[0, 2] == pytest.approx(-math.sin(math.radians(10.0)))  # right side lower


def test_straight_down_yaw_says_where_the_image_top_points():
    R = rotation_from_angles(30.0, -90.0)
    np.testing.assert_allclose(R[2], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(-R[1], axis(30.0, 0.0), atol=1e-12)  # image up
    np.testing.assert_allclose(angles_from_rotation(R), (30.0, -90.0, 0.0), atol=1e-9)


def test_view_from_pose_places_the_camera_and_keeps_plain_float_waypoints():
    spec = CameraSpec(sensor=None, hfov_deg=70.0)
    pose = (np.float64(3.0), 4.0, 5.5, 90.0, -20.0, 0.0)
    view = view_from_pose("survey", 7, pose, spec, 64, 48)
    np.testing.assert_allclose(view.camera.center, [3.0, 4.0, 5.5], atol=1e-12)
    np.testing.assert_allclose(view.camera.R[2], axis(90.0, -20.0), atol=1e-12)
    assert (view.plan, view.index) == ("survey", 7)
    assert list(view.waypoint) == list(WAYPOINT_KEYS)
    assert list(view.waypoint.values()) == [3.0, 4.0, 5.5, 90.0, -20.0, 0.0]
    assert all(type(v) is float for v in view.waypoint.values())
    assert (view.camera.width, view.camera.height, view.camera.name) == (64, 48, "pinhole")
