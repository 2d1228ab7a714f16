"""Camera poses of flight plans: ``Pose`` and ``View``, and yaw/pitch/roll <-> rotation.

A ``Pose`` is a camera centre and its angles as six plain numbers; a ``View`` is the
camera made from one (OpenCV convention) plus the plan's name, the view's index and
its waypoint. Angles follow ``rastergen.spec.plans``: yaw in degrees counter-clockwise
from +x, pitch positive up, roll about the optical axis positive right side down; the
camera's right axis is horizontal when roll is 0 (as in ``look_at`` with Z up), also
looking straight down, where yaw then says where the image's top points (its ``-y``
axis is the horizontal direction ``yaw``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rastergen.cameras.from_spec import camera_from_spec
from rastergen.cameras.pinhole import Camera
from rastergen.errors import RastergenError
from rastergen.spec.render import CameraSpec

#: x, y, z (m), yaw, pitch, roll (degrees)
Pose = tuple[float, float, float, float, float, float]
#: the keys of a view's waypoint, in ``Pose`` order
WAYPOINT_KEYS = ("x", "y", "z", "yaw_deg", "pitch_deg", "roll_deg")


class PlanError(RastergenError, ValueError):
    """An impossible flight plan or waypoint file (bad input, exit 2)."""

    exit_code = 2


@dataclass(frozen=True)
class View:
    camera: Camera
    plan: str  # name of the plan that made it
    index: int  # position in the plan, from 0
    waypoint: dict[str, float]  # WAYPOINT_KEYS: plain floats


def rotation_from_angles(yaw_deg: float, pitch_deg: float, roll_deg: float = 0.0) -> np.ndarray:
    """(3, 3) world -> camera rotation of a camera with this yaw, pitch and roll."""
    y, p, r = np.radians([yaw_deg, pitch_deg, roll_deg])
    z = np.array([np.cos(p) * np.cos(y), np.cos(p) * np.sin(y), np.sin(p)])
    x0 = np.array([np.sin(y), -np.cos(y), 0.0])  # horizontal right, also at +-90 deg pitch
    y0 = np.cross(z, x0)
    x = np.cos(r) * x0 + np.sin(r) * y0
    return np.stack([x, np.cross(z, x), z])


def angles_from_rotation(R: np.ndarray) -> tuple[float, float, float]:
    """Yaw, pitch, roll (degrees) of a world -> camera rotation (3, 3)."""
    R = np.asarray(R, np.float64)
    x, z = R[0], R[2]
    horizontal = math.hypot(z[0], z[1])
    pitch = math.atan2(z[2], horizontal)
    # straight up or down: yaw from the right axis, roll 0
    yaw = math.atan2(z[1], z[0]) if horizontal > 1e-9 else math.atan2(x[0], -x[1])
    x0 = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    y0 = np.cross(z, x0)
    roll = math.atan2(float(x @ y0), float(x @ x0))
    return math.degrees(yaw), math.degrees(pitch), math.degrees(roll)


def waypoint(pose: Pose) -> dict[str, float]:
    """A pose as a waypoint: ``WAYPOINT_KEYS`` -> plain floats (JSON-ready)."""
    return {k: float(v) for k, v in zip(WAYPOINT_KEYS, pose, strict=True)}


def view_from_pose(
    plan: str, index: int, pose: Pose, spec: CameraSpec, width: int, height: int
) -> View:
    """The view of plan ``plan`` at ``pose``, with ``spec``'s intrinsics (its pose fields
    are ignored) for a ``width`` x ``height`` image."""
    x, y, z, yaw, pitch, roll = (float(v) for v in pose)
    R = rotation_from_angles(yaw, pitch, roll)
    cam = camera_from_spec(spec, width, height, R, -R @ np.array([x, y, z]))
    return View(cam, plan, index, waypoint((x, y, z, yaw, pitch, roll)))
