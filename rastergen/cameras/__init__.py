"""Cameras and flight plans (stage ``cameras``). Public poses use the OpenCV convention.

``pinhole`` (the ``Camera``), ``sensors`` (real sensor presets), ``from_spec`` (the one
builder of K from a config's camera), ``poses`` (``Pose``, ``View``, angles),
``plans`` (the plan generators and ``plan_views``), ``waypoints`` (CSV and
QGroundControl files), ``checks`` (every check on a plan and its views).
"""

from rastergen.cameras.pinhole import Camera, CameraError, look_at
from rastergen.cameras.sensors import SENSORS, camera_from_sensor

__all__ = ["SENSORS", "Camera", "CameraError", "camera_from_sensor", "look_at"]
