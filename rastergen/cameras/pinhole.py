"""Pinhole cameras in the OpenCV convention.

Camera axes: x right, y down, z forward (optical axis). A pose is the world-to-
camera transform ``x_cam = R @ x_world + t``. Intrinsics ``K`` follow OpenCV:
the centre of the top-left pixel is at (0, 0), so a point at camera coordinates
``(X, Y, Z)`` lands at pixel ``(fx X/Z + cx, fy Y/Z + cy)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Camera:
    K: np.ndarray  # (3, 3) float64 intrinsics
    width: int
    height: int
    R: np.ndarray  # (3, 3) float64, world -> camera rotation
    t: np.ndarray  # (3,) float64, world -> camera translation
    near: float = 0.1
    far: float = 1000.0

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float, R, t, near=0.1, far=1000.0):
        fx = (width / 2) / np.tan(np.radians(hfov_deg) / 2)
        K = np.array([[fx, 0, (width - 1) / 2], [0, fx, (height - 1) / 2], [0, 0, 1.0]])
        return cls(K, width, height, np.asarray(R, float), np.asarray(t, float), near, far)

    @property
    def center(self) -> np.ndarray:
        """Camera centre in world coordinates (3,)."""
        return -self.R.T @ self.t

    def view_matrix(self) -> np.ndarray:
        """(4, 4) world -> OpenCV camera coordinates."""
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = self.R, self.t
        return m

    def gl_projection(self) -> np.ndarray:
        """(4, 4) OpenCV camera coordinates -> GL clip space for this K and image size.

        The image's row 0 ends up at the top of the GL framebuffer's *last* row, so a
        read-back must be flipped vertically once to give OpenCV row order. The y flip
        also mirrors triangle winding: world CCW triangles are CW in window space.
        """
        (fx, _, cx), (_, fy, cy) = self.K[0], self.K[1]
        w, h, n, f = self.width, self.height, self.near, self.far
        return np.array(
            [
                [2 * fx / w, 0, 2 * (cx + 0.5) / w - 1, 0],
                [0, -2 * fy / h, 1 - 2 * (cy + 0.5) / h, 0],
                [0, 0, (f + n) / (f - n), -2 * f * n / (f - n)],
                [0, 0, 1, 0],
            ]
        )

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 3) pixel u, v and depth z (m)."""
        cam = points @ self.R.T + self.t
        uv = cam @ self.K.T
        return np.column_stack([uv[:, 0] / uv[:, 2], uv[:, 1] / uv[:, 2], cam[:, 2]])


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> tuple[np.ndarray, np.ndarray]:
    """World -> camera (R, t) for a camera at ``eye`` looking at ``target``."""
    eye, target, up = (np.asarray(x, float) for x in (eye, target, up))
    z = target - eye
    if np.linalg.norm(z) < 1e-12:
        raise ValueError("look_at: eye and target coincide")
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("look_at: viewing direction is parallel to 'up'")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)  # down in the image
    R = np.stack([x, y, z])
    return R, -R @ eye
