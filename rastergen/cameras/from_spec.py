"""Cameras from a run config's camera section (``rastergen.spec.render.CameraSpec``).

``intrinsics`` is the one place that turns a ``CameraSpec`` and an image size into K:
a sensor preset (``rastergen.cameras.sensors``) or, without one, a pinhole with the
horizontal field of view ``hfov_deg`` (``rastergen.cameras.pinhole``).
``camera_from_spec`` adds a pose; flight plans and ``camera_from_options`` use it.
"""

from __future__ import annotations

import numpy as np

from rastergen.cameras.pinhole import Camera, CameraError, fov_intrinsics, hfov_deg, look_at
from rastergen.cameras.sensors import SENSORS, sensor_intrinsics
from rastergen.spec.render import CameraSpec, Orbit, RenderOptions


def intrinsics(spec: CameraSpec, width: int, height: int) -> np.ndarray:
    """(3, 3) float64 K of ``spec``'s camera for a ``width`` x ``height`` image."""
    if spec.sensor is None:
        return fov_intrinsics(width, height, spec.hfov_deg)
    return sensor_intrinsics(spec.sensor, width, height, spec.focal_mm)


def spec_hfov(spec: CameraSpec, width: int, height: int) -> float:
    """The horizontal field of view (deg) of ``spec``'s camera at this image size."""
    return hfov_deg(intrinsics(spec, width, height), width)


def hfov_range(spec: CameraSpec, width: int, height: int) -> tuple[float, float]:
    """The narrowest and widest horizontal field of view (deg) ``spec``'s lens zooms to
    at this image size (equal for a prime lens; any for a pinhole without a sensor)."""
    if spec.sensor is None:
        return 1.0 + 1e-6, 179.0 - 1e-6
    lo, hi = SENSORS[spec.sensor].focal_range_mm
    wide = spec.model_copy(update={"focal_mm": lo})
    tele = spec.model_copy(update={"focal_mm": hi})
    return spec_hfov(tele, width, height), spec_hfov(wide, width, height)


def zoomed(spec: CameraSpec, width: int, height: int, hfov_deg: float | None) -> CameraSpec:
    """``spec`` zoomed to a horizontal field of view of ``hfov_deg`` at this image size
    (None: ``spec`` as it is): the pinhole's ``hfov_deg``, or the sensor's focal length
    that gives it (``CameraError`` outside the lens's zoom range)."""
    if hfov_deg is None:
        return spec
    if spec.sensor is None:
        if not 1 < hfov_deg < 179:
            raise CameraError(f"hfov: {hfov_deg}; allowed: 1 < hfov < 179 degrees")
        return spec.model_copy(update={"hfov_deg": float(hfov_deg)})
    narrow, wide = hfov_range(spec, width, height)
    if not narrow - 1e-6 <= hfov_deg <= wide + 1e-6:
        raise CameraError(
            f"hfov: {hfov_deg:.4g} deg for {spec.sensor} at {width}x{height}; "
            f"allowed: {narrow:.4g}..{wide:.4g} deg (its lens's zoom range)"
        )
    base = spec.model_copy(update={"focal_mm": None})
    f0 = SENSORS[spec.sensor].focal_mm
    fx0 = intrinsics(base, width, height)[0, 0]  # pixels at the default focal length
    fx = (width / 2) / np.tan(np.radians(hfov_deg) / 2)
    lo, hi = SENSORS[spec.sensor].focal_range_mm
    return spec.model_copy(update={"focal_mm": float(np.clip(f0 * fx / fx0, lo, hi))})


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
