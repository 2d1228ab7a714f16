"""Cameras from a run config's camera section (``rastergen.spec.render.CameraSpec``).

``intrinsics`` is the one place that turns a ``CameraSpec`` and an image size into K:
a sensor preset (``rastergen.cameras.sensors``) or, without one, a pinhole with the
horizontal field of view ``hfov_deg`` (``rastergen.cameras.pinhole``).
``camera_from_spec`` adds a pose; flight plans and ``camera_from_options`` use it.
"""

from __future__ import annotations

import numpy as np

from rastergen.cameras.pinhole import Camera, fov_intrinsics, look_at
from rastergen.cameras.sensors import sensor_intrinsics
from rastergen.spec.render import CameraSpec, Orbit, RenderOptions


def intrinsics(spec: CameraSpec, width: int, height: int) -> np.ndarray:
    """(3, 3) float64 K of ``spec``'s camera for a ``width`` x ``height`` image."""
    if spec.sensor is None:
        return fov_intrinsics(width, height, spec.hfov_deg)
    return sensor_intrinsics(spec.sensor, width, height, spec.focal_mm)


def camera_from_spec(
    spec: CameraSpec, width: int, height: int, R: np.ndarray, t: np.ndarray
) -> Camera:
    """A camera with ``spec``'s intrinsics, clip range and distortion and the pose R, t
    (world -> camera); named after the sensor preset, else ``pinhole``."""
    k1, k2, p1, p2, k3 = spec.distortion
    K = intrinsics(spec, width, height)
    name = "pinhole" if spec.sensor is None else spec.sensor
    return Camera(K, width, height, R, t, spec.near, spec.far, (k1, k2, p1, p2, k3), name=name)


def camera_from_options(opts: RenderOptions, bounds: np.ndarray) -> Camera:
    """The configured camera; an orbit (the default) frames ``bounds`` (2, 3) when it has
    no distance."""
    c = opts.camera
    if c.look_at is not None:
        R, t = look_at(c.look_at.eye, c.look_at.target)
        return camera_from_spec(c, opts.width, opts.height, R, t)
    orbit = c.orbit or Orbit()
    centre = (bounds[0] + bounds[1]) / 2 if orbit.target is None else np.asarray(orbit.target)
    az, el = np.radians(orbit.azimuth_deg), np.radians(orbit.elevation_deg)
    direction = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    distance = orbit.distance_m
    if distance is None:  # fit the bounding sphere in the narrower field of view
        K = intrinsics(c, opts.width, opts.height)
        half = min(np.arctan(opts.width / 2 / K[0, 0]), np.arctan(opts.height / 2 / K[1, 1]))
        radius = float(np.linalg.norm(bounds[1] - bounds[0]) / 2)
        distance = radius / np.sin(half) * 1.05
    R, t = look_at(centre + distance * direction, centre)
    return camera_from_spec(c, opts.width, opts.height, R, t)
