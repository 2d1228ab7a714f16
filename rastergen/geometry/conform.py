"""No T-junctions between components: split triangle edges where other vertices lie.

Components touch without sharing vertices: a perimeter column's outer face is flush
with the slab's edge face above it, and the slab's long bottom edge passes the
column's top corners. Two coplanar faces meeting along an edge that one of them
splits (a T-junction) do not rasterize as one surface: GL's fill rule gives every
pixel centre on a shared edge to exactly one of two triangles only when the edge has
the same two end points in both. Along a T-junction a pixel centre can be covered by
both coplanar faces at exactly equal depth, and the draw order then decides its label
(the depth-tie detector of ``tests/render/test_ties.py`` found such pixels where the
first story's columns meet the slab).

``conform`` inserts into every axis-aligned triangle edge the building vertices that
lie strictly inside it, at their exact positions, so that abutting faces share their
edges' end points. A split triangle becomes a fan around its centroid (its UVs and
normal are affine over the face, so interpolating them is exact); charts and bodies
are kept per triangle, so atlases, damage masks and watertight bodies are unchanged.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from collections import defaultdict
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from rastergen.geometry.mesh import MeshData

#: Vertices closer than this (m) along an edge's line count as on it; far below any
#: modelled dimension, far above the rounding of sums of metre values.
ON_LINE_M = 1e-7

_Line = tuple[int, int, int]  # varying axis, the two other coordinates in ON_LINE_M units


def _key(x: float) -> int:
    return round(x / ON_LINE_M)


class _Lines:
    """Every vertex, indexed by the three axis-aligned lines through it."""

    def __init__(self, points: NDArray[np.float64]) -> None:
        keys = np.round(points / ON_LINE_M).astype(np.int64)
        unique, first = np.unique(keys, axis=0, return_index=True)
        by_line: dict[_Line, list[tuple[float, int]]] = defaultdict(list)
        self.points = points[first].astype(np.float64)  # exact positions, one per key
        for i, p in enumerate(unique):
            for a in range(3):
                b, c = (a + 1) % 3, (a + 2) % 3
                by_line[(a, int(p[b]), int(p[c]))].append((self.points[i, a], i))
        self.lines = {k: sorted(v) for k, v in by_line.items()}
        self.coords = {k: [t for t, _ in v] for k, v in self.lines.items()}

    def inside(self, p: NDArray[np.float64], q: NDArray[np.float64]) -> list[int]:
        """Indices of the vertices strictly inside the axis-aligned segment p -> q, in
        order from p (none when the segment is not axis-aligned)."""
        d = np.abs(q - p)
        axes = np.nonzero(d > ON_LINE_M)[0]
        if len(axes) != 1:
            return []
        a = int(axes[0])
        b, c = (a + 1) % 3, (a + 2) % 3
        line = (a, _key(p[b]), _key(p[c]))
        if line not in self.lines:
            return []
        lo, hi = sorted((p[a], q[a]))
        ts = self.coords[line]
        found = self.lines[line][bisect_right(ts, lo + ON_LINE_M) : bisect_left(ts, hi - ON_LINE_M)]
        out = [i for _, i in found]
        return out if p[a] < q[a] else out[::-1]


def conform(meshes: list[MeshData]) -> list[MeshData]:
    """The meshes with every axis-aligned triangle edge split at the vertices (of any
    of the meshes) that lie strictly inside it."""
    lines = _Lines(np.concatenate([m.vertices for m in meshes]))
    return [_split(m, lines) for m in meshes]


def _split(mesh: MeshData, lines: _Lines) -> MeshData:
    v, faces = mesh.vertices, mesh.faces
    inserts = []
    for f in faces:
        edges = [lines.inside(v[f[k]], v[f[(k + 1) % 3]]) for k in range(3)]
        inserts.append(edges)
    if not any(any(e) for e in inserts):
        return mesh
    verts, normals, uvs = [v], [mesh.normals], [mesh.uvs]
    new_faces, charts, bodies = [], [], []
    count = len(v)
    for t, (f, edges) in enumerate(zip(faces, inserts, strict=True)):
        if not any(edges):
            new_faces.append(f)
            charts.append(mesh.face_chart[t])
            bodies.append(mesh.face_body[t])
            continue
        corner = v[f].astype(np.float64)
        corner_uv = mesh.uvs[f].astype(np.float64)
        ring_p, ring_uv = [], []
        for k in range(3):
            p, q = corner[k], corner[(k + 1) % 3]
            ring_p.append(p)
            ring_uv.append(corner_uv[k])
            length = float(np.linalg.norm(q - p))
            for i in edges[k]:
                x = lines.points[i]
                s = float(np.linalg.norm(x - p)) / length
                ring_p.append(x)
                ring_uv.append(corner_uv[k] + s * (corner_uv[(k + 1) % 3] - corner_uv[k]))
        centre = corner.mean(axis=0)
        centre_uv = corner_uv.mean(axis=0)
        pts = np.array([centre, *ring_p])
        uv = np.array([centre_uv, *ring_uv])
        n = len(ring_p)
        verts.append(pts)
        uvs.append(uv.astype(np.float32))
        normals.append(np.repeat(mesh.normals[f[0]][None], n + 1, axis=0))
        ring = count + 1 + np.arange(n)
        new_faces.extend(np.stack([np.full(n, count), ring, np.roll(ring, -1)], axis=1))
        charts.extend([mesh.face_chart[t]] * n)
        bodies.extend([mesh.face_body[t]] * n)
        count += n + 1
    return replace(
        mesh,
        vertices=np.concatenate(verts),
        normals=np.concatenate(normals).astype(np.float32),
        uvs=np.concatenate(uvs).astype(np.float32),
        faces=np.asarray(new_faces, np.int32).reshape(-1, 3),
        face_chart=np.asarray(charts, np.int32),
        face_body=np.asarray(bodies, np.int32),
    )
