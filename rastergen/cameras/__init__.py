"""Cameras and flight plans (stage ``cameras``). Public poses use the OpenCV convention."""

from rastergen.cameras.pinhole import Camera, look_at

__all__ = ["Camera", "look_at"]
