"""Cameras and flight plans (stage ``cameras``). Public poses use the OpenCV convention."""

from rastergen.cameras.pinhole import Camera, CameraError, look_at
from rastergen.cameras.sensors import SENSORS, camera_from_sensor

__all__ = ["SENSORS", "Camera", "CameraError", "camera_from_sensor", "look_at"]
