"""Cameras of real sensors: the two the paper used for its real images (section 4.2).

A preset gives the sensor size and lens focal length; ``sensor_intrinsics`` makes
the pinhole K and ``camera_from_sensor`` the camera for an image of any size taken
with it. The image is the largest centred crop of the sensor with the requested
aspect ratio (a 16:9 video frame from a 4:3 sensor uses its full width), square
pixels, principal point at the centre. Lens distortion is zero unless given: the
presets' lenses have not been calibrated here, so their coefficients would be guesses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rastergen.cameras.pinhole import Camera, CameraError, Distortion


@dataclass(frozen=True)
class Sensor:
    name: str
    description: str
    sensor_mm: tuple[float, float]  # width, height of the active area
    native_px: tuple[int, int]  # full-resolution still image
    focal_mm: float  # default focal length
    focal_range_mm: tuple[float, float]  # zoom range (equal ends for a prime lens)


SENSORS: dict[str, Sensor] = {
    s.name: s
    for s in (
        Sensor(
            "dji_phantom3",
            "DJI Phantom 3 Professional: Sony EXMOR 1/2.3in, 12.4 MP, 3.61 mm (20 mm "
            "equivalent, 94 deg diagonal FOV) prime lens",
            (6.17, 4.55),
            (4000, 3000),
            3.61,
            (3.61, 3.61),
        ),
        Sensor(
            "nikon_d3300",
            "Nikon D3300: APS-C CMOS 23.5 x 15.6 mm, 24.2 MP, AF-P DX 18-55 mm zoom lens",
            (23.5, 15.6),
            (6000, 4000),
            18.0,
            (18.0, 55.0),
        ),
    )
}


def sensor_intrinsics(
    name: str, width: int, height: int, focal_mm: float | None = None
) -> np.ndarray:
    """(3, 3) float64 K of preset ``name`` at ``focal_mm`` (None: its default) for a
    ``width`` x ``height`` image (module docstring: crop, square pixels, centre)."""
    if name not in SENSORS:
        raise CameraError(f"camera preset: {name!r}; allowed: {', '.join(SENSORS)}")
    s = SENSORS[name]
    f = s.focal_mm if focal_mm is None else float(focal_mm)
    lo, hi = s.focal_range_mm
    if not lo - 1e-9 <= f <= hi + 1e-9:
        raise CameraError(f"focal_mm: {f} for {name}; allowed: {lo}..{hi} mm")
    if width < 1 or height < 1:
        raise CameraError(f"image size: {width}x{height}; allowed: >= 1 pixel per side")
    pitch = min(s.sensor_mm[0] / width, s.sensor_mm[1] / height)  # mm per pixel, crop fits
    fpx = f / pitch
    return np.array([[fpx, 0, (width - 1) / 2], [0, fpx, (height - 1) / 2], [0, 0, 1.0]])


def camera_from_sensor(
    name: str,
    width: int,
    height: int,
    R: np.ndarray,
    t: np.ndarray,
    focal_mm: float | None = None,
    near: float = 0.1,
    far: float = 1000.0,
    distortion: Distortion = (0.0, 0.0, 0.0, 0.0, 0.0),
) -> Camera:
    """The camera of preset ``name`` with pose R, t (world -> camera)."""
    K = sensor_intrinsics(name, width, height, focal_mm)
    return Camera(K, width, height, R, t, near, far, distortion, name=name)
