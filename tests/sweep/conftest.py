"""Synthetic buildings for the sweep's scoring tests: walls as boxes with known faces."""

from __future__ import annotations

import numpy as np
import pytest


def _box(name, lo, hi, instance, texel_m=0.005, state=1, width_mm=None, cls=4):
    """A box component (``MeshBuilder``); with ``width_mm`` a straight horizontal crack
    across its south face at mid-height, as wide as that."""
    import cv2

    from rastergen.geometry.mesh import MeshBuilder
    from rastergen.labels import SceneClass
    from rastergen.materials.cracks import crack_map
    from rastergen.scene import Material, SceneMesh

    b = MeshBuilder(texel_m)
    b.box("", lo, hi)
    m, charts, (w, h) = b.build()
    cmap = None
    if width_mm is not None:
        front = next(c for c in charts if np.allclose(np.cross(c.u, c.v), (0, -1, 0)))
        fw, fh = (round(x / texel_m) for x in front.size)
        ox, oy = (int(x) for x in front.offset)
        line = np.zeros((h, w), np.uint8)
        cv2.line(line, (ox + 4, oy + fh // 2), (ox + fw - 5, oy + fh // 2), 1, 1)
        cmap = crack_map([(line > 0, (0, 0))], (w, h), width_mm, texel_m * 1000)
    grey = Material("plaster", (0.7, 0.68, 0.64, 1.0), 0.9)
    v, n, uv = (np.asarray(a, np.float32) for a in (m.vertices, m.normals, m.uvs))
    return SceneMesh(
        name,
        v,
        n,
        uv,
        m.faces.astype(np.uint32),
        grey,
        cls,
        instance,
        state,
        crack_map=cmap,
        scene_class=int(SceneClass.BUILDING),
    )


@pytest.fixture(scope="session")
def box_mesh():
    """``box_mesh(name, lo, hi, instance, ...)``: a building component as a box."""
    return _box


@pytest.fixture(scope="session")
def facing_camera():
    """``facing_camera(x, z, distance, width, height, f)``: a pinhole at (x, -distance, z)
    looking north (+y) at the plane y = 0, focal length ``f`` px, centred principal point."""
    from rastergen.cameras import Camera, look_at

    def make(x, z, distance, width, height, f):
        eye = np.array([x, -distance, z])
        R, t = look_at(eye, eye + np.array([0.0, 1.0, 0.0]))
        K = np.array([[f, 0, (width - 1) / 2], [0, f, (height - 1) / 2], [0, 0, 1.0]])
        return Camera(K, width, height, R, t, near=0.05, far=100.0)

    return make
