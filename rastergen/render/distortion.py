"""OpenCV lens distortion applied to rendered images, identically for every pass.

A distorted camera is rendered as an ideal pinhole camera (same focal length, a
canvas large enough to cover every distorted pixel's ray), then warped: each
output pixel takes the render's value along its own ray, found with
``cv2.undistortPoints``. RGB is resampled bilinearly; labels, depth and normals
take the nearest render pixel, so a label pixel is still the label of one surface
point.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from rastergen.cameras import Camera


@dataclass(frozen=True)
class DistortionWarp:
    render_camera: Camera  # the ideal camera to render with
    map_x: np.ndarray  # (H, W) float32 render-pixel x for each output pixel
    map_y: np.ndarray

    def apply(self, array: np.ndarray, nearest: bool) -> np.ndarray:
        interp = cv2.INTER_NEAREST if nearest else cv2.INTER_LINEAR
        if nearest:  # exact pixel choice, independent of OpenCV's fixed-point maps
            xi = np.clip(np.rint(self.map_x).astype(np.int64), 0, array.shape[1] - 1)
            yi = np.clip(np.rint(self.map_y).astype(np.int64), 0, array.shape[0] - 1)
            return array[yi, xi]
        return cv2.remap(array, self.map_x, self.map_y, interp, borderMode=cv2.BORDER_REPLICATE)


def distortion_warp(camera: Camera) -> DistortionWarp:
    h, w = camera.height, camera.width
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    pts = np.stack([u.ravel(), v.ravel()], -1)[:, None, :]
    norm = cv2.undistortPoints(pts, camera.K, np.asarray(camera.distortion)).reshape(-1, 2)
    fx, fy = camera.K[0, 0], camera.K[1, 1]
    px, py = norm[:, 0] * fx, norm[:, 1] * fy  # pixel offsets from the principal point
    x0, x1 = np.floor(px.min()) - 1, np.ceil(px.max()) + 1
    y0, y1 = np.floor(py.min()) - 1, np.ceil(py.max()) + 1
    K = np.array([[fx, 0, -x0], [0, fy, -y0], [0, 0, 1.0]])
    render = Camera(
        K,
        int(x1 - x0) + 1,
        int(y1 - y0) + 1,
        camera.R,
        camera.t,
        camera.near,
        camera.far,
        name=f"{camera.name}-undistorted",
    )
    map_x = (px - x0).reshape(h, w).astype(np.float32)
    map_y = (py - y0).reshape(h, w).astype(np.float32)
    return DistortionWarp(render, map_x, map_y)
