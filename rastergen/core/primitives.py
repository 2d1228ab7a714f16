"""Mesh primitives shared by every stage: boxes, tubes, cylinders, ellipsoids.

Each returns ``(vertices, normals, faces)``: (V, 3) float64 positions and unit normals
and (F, 3) int faces, counter-clockwise seen from outside (outward normals).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

Geometry = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]
_UP = np.array([0.0, 0.0, 1.0])


@lru_cache(maxsize=1)
def _unit_box() -> Geometry:
    """The unit cube's (24, 3) corners, normals and (12, 3) outward faces."""
    vs: list[NDArray[np.float64]] = []
    ns: list[NDArray[np.float64]] = []
    fs: list[NDArray[np.int64]] = []
    for a in range(3):
        b, c = (a + 1) % 3, (a + 2) % 3
        for s in (0, 1):
            u, w = (b, c) if s else (c, b)  # e_u x e_w = +-e_a: counter-clockwise outside
            p0 = np.zeros(3)
            p0[a] = s
            du, dw, normal = np.zeros(3), np.zeros(3), np.zeros(3)
            du[u], dw[w], normal[a] = 1.0, 1.0, 2 * s - 1
            vs.append(np.stack([p0, p0 + du, p0 + du + dw, p0 + dw]))
            ns.append(np.tile(normal, (4, 1)))
            fs.append(np.array([[0, 1, 2], [0, 2, 3]]) + 4 * len(fs))
    out = np.concatenate(vs), np.concatenate(ns), np.concatenate(fs)
    for x in out:
        x.setflags(write=False)
    return out


def box(lo: ArrayLike, hi: ArrayLike) -> Geometry:
    """(24, 3) vertices, (24, 3) normals and (12, 3) outward faces of an axis-aligned box
    from corner ``lo`` to ``hi``; the faces come in the order -x, +x, -y, +y, -z, +z."""
    v, n, f = _unit_box()
    lo = np.asarray(lo, float)
    return lo + v * (np.asarray(hi, float) - lo), n, f


def tube(points: NDArray[np.float64], radius: float, sides: int = 3) -> Geometry:
    """(vertices, normals, faces) of a closed thin tube along a nearly straight (P, 3)
    polyline: rings in the plane across the polyline's chord, capped at both ends."""
    d = points[-1] - points[0]
    d /= np.linalg.norm(d)
    helper = _UP if abs(d[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(d, helper)
    x /= np.linalg.norm(x)
    y = np.cross(d, x)
    ang = 2 * np.pi * np.arange(sides) / sides
    ring = np.cos(ang)[:, None] * x + np.sin(ang)[:, None] * y  # (sides, 3), CCW about d
    p = len(points)
    side_v = (points[:, None] + radius * ring[None]).reshape(-1, 3)
    side_n = np.tile(ring, (p, 1))
    i = np.arange(sides)
    j = (i + 1) % sides
    k = sides * np.arange(p - 1)[:, None]
    quads = [
        np.stack([k + i, k + j, k + sides + j], -1),
        np.stack([k + i, k + sides + j, k + sides + i], -1),
    ]
    side_f = np.concatenate([q.reshape(-1, 3) for q in quads])
    c0, c1 = len(side_v), len(side_v) + sides
    cap_v = np.concatenate([side_v[:sides], side_v[-sides:]])
    cap_n = np.concatenate([np.tile(-d, (sides, 1)), np.tile(d, (sides, 1))])
    fan = np.arange(1, sides - 1)
    cap_f = np.concatenate(
        [
            np.stack([c0 + 0 * fan, c0 + fan + 1, c0 + fan], -1),
            np.stack([c1 + 0 * fan, c1 + fan, c1 + fan + 1], -1),
        ]
    )
    return (
        np.concatenate([side_v, cap_v]),
        np.concatenate([side_n, cap_n]),
        np.concatenate([side_f, cap_f]),
    )


def _middle(verts: list[np.ndarray], mid: dict[tuple[int, int], int], i: int, j: int) -> int:
    """Index of the unit vertex between ``i`` and ``j``, added on first use."""
    key = (min(i, j), max(i, j))
    if key not in mid:
        p = verts[i] + verts[j]
        verts.append(p / np.linalg.norm(p))
        mid[key] = len(verts) - 1
    return mid[key]


@lru_cache(maxsize=4)
def _icosphere(subdivisions: int) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Unit icosphere: (V, 3) vertices and (F, 3) outward counter-clockwise faces."""
    t = (1 + 5**0.5) / 2
    v = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t]]
    v += [[0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    f = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4]]
    f += [[11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8]]
    f += [[3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    verts = [np.array(p, float) / np.linalg.norm(p) for p in v]
    faces: list[tuple[int, int, int]] = [(a, b, c) for a, b, c in f]
    for _ in range(subdivisions):
        mid: dict[tuple[int, int], int] = {}

        new: list[tuple[int, int, int]] = []
        for a, b, c in faces:
            ab, bc, ca = (_middle(verts, mid, i, j) for i, j in ((a, b), (b, c), (c, a)))
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new
    vv, ff = np.array(verts), np.array(faces)
    tri = vv[ff]
    outward = np.einsum(
        "ij,ij->i", np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), tri[:, 0]
    )
    ff[outward < 0] = ff[outward < 0][:, ::-1]
    vv.setflags(write=False)
    ff.setflags(write=False)
    return vv, ff


def ellipsoid(centre: ArrayLike, radii: ArrayLike, subdivisions: int = 1) -> Geometry:
    """(vertices, normals, faces) of an axis-aligned ellipsoid (an icosphere scaled)."""
    unit, faces = _icosphere(subdivisions)
    radii = np.asarray(radii, float)
    n = unit / radii
    return np.asarray(centre) + unit * radii, n / np.linalg.norm(n, axis=1, keepdims=True), faces


def cylinder(a: ArrayLike, b: ArrayLike, radius: float, sides: int = 8) -> Geometry:
    """(vertices, normals, faces) of a capped cylinder from ``a`` to ``b``."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    axis = b - a
    length = float(np.linalg.norm(axis))
    k = axis / length
    helper = np.array([0.0, 0.0, 1.0]) if abs(k[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(k, helper)
    x /= np.linalg.norm(x)
    y = np.cross(k, x)
    ang = 2 * np.pi * np.arange(sides) / sides
    ring = np.cos(ang)[:, None] * x + np.sin(ang)[:, None] * y  # (sides, 3) unit
    side_v = np.concatenate([a + radius * ring, b + radius * ring])
    side_n = np.concatenate([ring, ring])
    i = np.arange(sides)
    j = (i + 1) % sides
    # outward, counter-clockwise seen from outside: (a_i, a_j, b_j), (a_i, b_j, b_i)
    side_f = np.concatenate(
        [np.stack([i, j, sides + j], -1), np.stack([i, sides + j, sides + i], -1)]
    )
    caps_v = np.concatenate([a + radius * ring, b + radius * ring, [a, b]])
    caps_n = np.concatenate([np.tile(-k, (sides, 1)), np.tile(k, (sides, 1)), [-k, k]])
    c0, c1 = 2 * sides, 2 * sides + 1
    cap_f = np.concatenate(
        [
            np.stack([np.full(sides, c0), j, i], -1),
            np.stack([np.full(sides, c1), sides + i, sides + j], -1),
        ]
    )
    verts = np.concatenate([side_v, caps_v])
    norms = np.concatenate([side_n, caps_n])
    faces = np.concatenate([side_f, cap_f + len(side_v)])
    return verts, norms, faces
