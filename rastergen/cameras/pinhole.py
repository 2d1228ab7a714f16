"""Pinhole cameras in the OpenCV convention, with OpenCV lens distortion.

Camera axes: x right, y down, z forward (optical axis). A pose is the world-to-
camera transform ``x_cam = R @ x_world + t``. Intrinsics ``K`` follow OpenCV:
the centre of the top-left pixel is at (0, 0), so a point at camera coordinates
``(X, Y, Z)`` lands at pixel ``(fx X/Z + cx, fy Y/Z + cy)`` before distortion.
``distortion`` holds OpenCV's ``(k1, k2, p1, p2, k3)``; a distorted camera's
images are those of the ideal camera warped by that model (``cv2.projectPoints``
gives the pixel of a world point).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rastergen.errors import RastergenError

#: OpenCV's lens distortion coefficients (k1, k2, p1, p2, k3)
Distortion = tuple[float, float, float, float, float]


class CameraError(RastergenError, ValueError):
    """An impossible camera: names the field and what is allowed (bad input, exit 2)."""

    exit_code = 2


@dataclass(frozen=True)
class Camera:
    K: np.ndarray  # (3, 3) float64 intrinsics
    width: int
    height: int
    R: np.ndarray  # (3, 3) float64, world -> camera rotation
    t: np.ndarray  # (3,) float64, world -> camera translation
    near: float = 0.1
    far: float = 1000.0
    distortion: Distortion = (0.0, 0.0, 0.0, 0.0, 0.0)
    name: str = field(default="pinhole", compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", np.asarray(self.K, np.float64).reshape(3, 3))
        object.__setattr__(self, "R", np.asarray(self.R, np.float64).reshape(3, 3))
        object.__setattr__(self, "t", np.asarray(self.t, np.float64).reshape(3))
        object.__setattr__(self, "distortion", tuple(float(x) for x in self.distortion))
        _validate(self)

    @classmethod
    def from_fov(
        cls,
        width: int,
        height: int,
        hfov_deg: float,
        R: np.ndarray,
        t: np.ndarray,
        near: float = 0.1,
        far: float = 1000.0,
        distortion: Distortion = (0.0, 0.0, 0.0, 0.0, 0.0),
    ) -> Camera:
        """A camera with square pixels, principal point at the centre, horizontal FOV."""
        K = fov_intrinsics(width, height, hfov_deg)
        return cls(K, width, height, R, t, near, far, distortion)

    @property
    def center(self) -> np.ndarray:
        """Camera centre in world coordinates (3,)."""
        return -self.R.T @ self.t

    @property
    def distorted(self) -> bool:
        return any(abs(x) > 0 for x in self.distortion)

    def view_matrix(self) -> np.ndarray:
        """(4, 4) world -> OpenCV camera coordinates."""
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = self.R, self.t
        return m

    def gl_projection(self, reversed_z: bool = False) -> np.ndarray:
        """(4, 4) OpenCV camera coordinates -> GL clip space for this K and image size.

        GL window row r is image row r (window y = v + 0.5 for pixel row v), so a
        framebuffer read back with ``glReadPixels`` is already in image order, row 0 at
        the top, with no flip. That mirror reverses triangle winding: faces that are
        counter-clockwise seen from outside are clockwise in window space, so the
        front face is ``cw``.

        ``reversed_z``: for a [0, 1] clip depth range (``glClipControl`` with
        ``GL_ZERO_TO_ONE``), the near plane at depth 1 and the far plane at 0 (depth
        test ``>``). Into a float depth buffer this keeps 24 bits of relative precision
        at every distance (depth = near / z after the division by w), where the standard
        mapping loses it with distance (about 1.5 mm at 50 m with near 0.1 m in 24-bit
        depth): the raster backend's label and image passes use it, so that surfaces a
        fraction of a millimetre apart keep their order and surfaces meeting at a seam
        practically never tie in the depth test.
        """
        (fx, _, cx), (_, fy, cy) = self.K[0], self.K[1]
        w, h, n, f = self.width, self.height, self.near, self.far
        depth = (
            [-n / (f - n), f * n / (f - n)]
            if reversed_z
            else [(f + n) / (f - n), -2 * f * n / (f - n)]
        )
        return np.array(
            [
                [2 * fx / w, 0, 2 * (cx + 0.5) / w - 1, 0],
                [0, 2 * fy / h, 2 * (cy + 0.5) / h - 1, 0],
                [0, 0, *depth],
                [0, 0, 1, 0],
            ]
        )

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 3): pixel u, v (ideal pinhole) and depth z (m)."""
        cam = np.asarray(points, float) @ self.R.T + self.t
        uv = cam @ self.K.T
        return np.column_stack([uv[:, 0] / uv[:, 2], uv[:, 1] / uv[:, 2], cam[:, 2]])

    def rays(self) -> tuple[np.ndarray, np.ndarray]:
        """Ray origin (3,) and unit world directions (H, W, 3) through every pixel centre,
        for the ideal (undistorted) camera."""
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
        pix = np.stack([u, v, np.ones_like(u)], -1).astype(np.float64)
        d_cam = pix @ np.linalg.inv(self.K).T
        d = d_cam @ self.R  # R^T applied to row vectors
        return self.center, d / np.linalg.norm(d, axis=-1, keepdims=True)

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "width": self.width,
            "height": self.height,
            "K": self.K.tolist(),
            "distortion": {
                "k1": self.distortion[0],
                "k2": self.distortion[1],
                "p1": self.distortion[2],
                "p2": self.distortion[3],
                "k3": self.distortion[4],
            },
            "R_world_to_camera": self.R.tolist(),
            "t_world_to_camera": self.t.tolist(),
            "center_world": self.center.tolist(),
            "near": self.near,
            "far": self.far,
            "convention": "OpenCV: x right, y down, z forward; x_cam = R x_world + t; "
            "top-left pixel centre at (0, 0); depth = z_cam in metres",
        }


def fov_intrinsics(width: int, height: int, hfov_deg: float) -> np.ndarray:
    """(3, 3) float64 K of a pinhole with horizontal field of view ``hfov_deg`` for a
    ``width`` x ``height`` image: square pixels, principal point at the centre."""
    if not 0 < hfov_deg < 180:
        raise CameraError(f"hfov_deg: {hfov_deg}; allowed: 0 < hfov_deg < 180")
    fx = (width / 2) / np.tan(np.radians(hfov_deg) / 2)
    return np.array([[fx, 0, (width - 1) / 2], [0, fx, (height - 1) / 2], [0, 0, 1.0]])


def hfov_deg(K: np.ndarray, width: int) -> float:
    """The horizontal field of view (deg) of intrinsics ``K`` across ``width`` pixels
    (``fov_intrinsics``'s inverse)."""
    return float(np.degrees(2 * np.arctan((width / 2) / K[0, 0])))


def _validate(cam: Camera) -> None:
    if not (isinstance(cam.width, int | np.integer) and isinstance(cam.height, int | np.integer)):
        raise CameraError(f"image size: {cam.width}x{cam.height}; allowed: integers")
    if cam.width < 1 or cam.height < 1 or cam.width > 16384 or cam.height > 16384:
        raise CameraError(f"image size: {cam.width}x{cam.height}; allowed: 1..16384 per side")
    if not (np.isfinite(cam.near) and np.isfinite(cam.far)) or cam.near <= 0:
        raise CameraError(f"near: {cam.near}; allowed: finite, > 0")
    if cam.far <= cam.near:
        raise CameraError(f"near {cam.near} >= far {cam.far}; allowed: near < far")
    fx, fy = cam.K[0, 0], cam.K[1, 1]
    if not (fx > 0 and fy > 0) or cam.K[2, 2] != 1 or np.any(cam.K[1:, 0]) or cam.K[2, 1] != 0:
        raise CameraError(
            f"K: {cam.K.tolist()}; allowed: [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0"
        )
    if not np.allclose(cam.R @ cam.R.T, np.eye(3), atol=1e-6) or np.linalg.det(cam.R) < 0:
        raise CameraError("R: not a rotation (orthonormal with determinant +1)")
    if not np.all(np.isfinite(cam.t)) or not np.all(np.isfinite(cam.distortion)):
        raise CameraError("t and distortion must be finite")


def look_at(
    eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)
) -> tuple[np.ndarray, np.ndarray]:
    """World -> camera (R, t) for a camera at ``eye`` (3,) looking at ``target`` (3,)."""
    e, g, u = (np.asarray(x, float) for x in (eye, target, up))
    z = g - e
    if np.linalg.norm(z) < 1e-12:
        raise CameraError("look_at: eye and target coincide")
    z /= np.linalg.norm(z)
    x = np.cross(z, u)
    if np.linalg.norm(x) < 1e-9:
        raise CameraError("look_at: viewing direction is parallel to 'up'")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)  # down in the image
    R = np.stack([x, y, z])
    return R, -R @ e
