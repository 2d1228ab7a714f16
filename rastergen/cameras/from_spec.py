"""Cameras from a run config's ``render.camera`` section."""

from __future__ import annotations

import numpy as np

from rastergen.cameras.pinhole import Camera, look_at
from rastergen.cameras.sensors import camera_from_sensor
from rastergen.spec.render import Orbit, RenderOptions


def _intrinsics_camera(opts: RenderOptions, R, t) -> Camera:
    c = opts.camera
    if c.sensor is None:
        return Camera.from_fov(
            opts.width, opts.height, c.hfov_deg, R, t, c.near, c.far, tuple(c.distortion)
        )
    return camera_from_sensor(
        c.sensor, opts.width, opts.height, R, t, c.focal_mm, c.near, c.far, tuple(c.distortion)
    )


def camera_from_options(opts: RenderOptions, bounds: np.ndarray) -> Camera:
    """The configured camera; an orbit (the default) frames ``bounds`` (2, 3) when it has
    no distance."""
    c = opts.camera
    if c.look_at is not None:
        R, t = look_at(c.look_at.eye, c.look_at.target)
        return _intrinsics_camera(opts, R, t)
    orbit = c.orbit or Orbit()
    centre = (bounds[0] + bounds[1]) / 2 if orbit.target is None else np.asarray(orbit.target)
    az, el = np.radians(orbit.azimuth_deg), np.radians(orbit.elevation_deg)
    direction = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    distance = orbit.distance_m
    if distance is None:  # fit the bounding sphere in the narrower field of view
        probe = _intrinsics_camera(opts, np.eye(3), np.zeros(3))
        half = min(
            np.arctan(opts.width / 2 / probe.K[0, 0]), np.arctan(opts.height / 2 / probe.K[1, 1])
        )
        radius = float(np.linalg.norm(bounds[1] - bounds[0]) / 2)
        distance = radius / np.sin(half) * 1.05
    R, t = look_at(centre + distance * direction, centre)
    return _intrinsics_camera(opts, R, t)
