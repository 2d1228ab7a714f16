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
lie strictly inside it on a face with the same axis-aligned normal (a coplanar,
same-facing neighbour: where faces meet at an angle, or face opposite ways and one is
culled, their depths differ and nothing ties), at their exact positions, so that
abutting coplanar faces share their edges' end points. A split triangle becomes a fan
around its centroid (its UVs and normal are affine over the face, so interpolating them
is exact); charts and bodies are kept per triangle, so atlases, damage masks and
watertight bodies are unchanged.
The search is vectorised: every vertex is indexed by the three axis-aligned lines
through it, and each edge looks up its own line's vertices by two binary searches.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from rastergen.geometry.mesh import MeshData

#: Vertices closer than this (m) to an edge's line count as on it: far below any
#: modelled dimension, far above the rounding of sums of metre values.
ON_LINE_M = 1e-6
_OFFSET = 1 << 27  # quantised coordinates (|x| < 134 m) made non-negative, 28 bits each
_SHIFT = 1 << 28


def _line_keys(
    q: NDArray[np.int64], axis: NDArray[np.int64], facing: NDArray[np.int64]
) -> NDArray[np.int64]:
    """Key of the line along ``axis`` through quantised points ``q`` (N, 3), on faces
    whose normal is ``facing`` (0..5: -x, +x, -y, +y, -z, +z)."""
    rows = np.arange(len(q))
    b = q[rows, (axis + 1) % 3] + _OFFSET
    c = q[rows, (axis + 2) % 3] + _OFFSET
    return ((axis * 6 + facing) * _SHIFT + b) * _SHIFT + c


def _facing(normals: NDArray[np.floating]) -> NDArray[np.int64]:
    """(N,) 0..5 for unit normals along -x, +x, -y, +y, -z, +z; -1 for any other."""
    n = np.asarray(normals, np.float64)
    axis = np.argmax(np.abs(n), axis=1)
    rows = np.arange(len(n))
    aligned = np.abs(n[rows, axis]) > 1 - 1e-6
    return np.where(aligned, 2 * axis + (n[rows, axis] > 0), -1).astype(np.int64)


class _Lines:
    """Every vertex, indexed by the three axis-aligned lines through it: sorted by line,
    then by the position along it."""

    def __init__(self, points: NDArray[np.float64], normals: NDArray[np.floating]) -> None:
        quant = np.round(points / ON_LINE_M).astype(np.int64)
        if np.abs(quant).max(initial=0) >= _OFFSET:
            raise ValueError("conform: building coordinates beyond 134 m from the origin")
        facing = _facing(normals)
        on_axis = facing >= 0
        both = np.column_stack([quant, facing])[on_axis]
        both, first = np.unique(both, axis=0, return_index=True)
        self.points = points[on_axis][first].astype(np.float64)  # exact, one per key
        quant, facing = both[:, :3], both[:, 3]
        n = len(quant)
        axis = np.repeat(np.arange(3), n)
        vertex = np.tile(np.arange(n), 3)
        keys = _line_keys(quant[vertex], axis, facing[vertex])
        along = quant[vertex, axis]
        order = np.lexsort((along, keys))
        self.keys, inverse = np.unique(keys[order], return_inverse=True)
        # one sortable number per (line, position): the line's rank, then the position
        self.sorted = inverse.astype(np.int64) * _SHIFT + along[order] + _OFFSET
        self.vertex = vertex[order]

    def inside(
        self, p: NDArray[np.float64], q: NDArray[np.float64], facing: NDArray[np.int64]
    ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """For (E, 3) edges p -> q of faces with normal ``facing`` (E,): the [start, end)
        range of ``self.vertex`` holding the vertices of faces with that normal strictly
        inside each (an empty range for edges off the axes)."""
        qp, qq = np.round(p / ON_LINE_M).astype(np.int64), np.round(q / ON_LINE_M).astype(np.int64)
        moves = qp != qq
        aligned = (moves.sum(axis=1) == 1) & (facing >= 0)
        axis = np.argmax(moves, axis=1)
        keys = _line_keys(qp, axis, np.maximum(facing, 0))
        rank = np.clip(np.searchsorted(self.keys, keys), 0, len(self.keys) - 1)
        found = aligned & (self.keys[rank] == keys)
        rows = np.arange(len(p))
        lo = np.minimum(qp[rows, axis], qq[rows, axis]) + _OFFSET
        hi = np.maximum(qp[rows, axis], qq[rows, axis]) + _OFFSET
        start = np.searchsorted(self.sorted, rank * _SHIFT + lo, side="right")
        end = np.searchsorted(self.sorted, rank * _SHIFT + hi, side="left")
        return np.where(found, start, 0), np.where(found, np.maximum(end, start), 0)


def conform(meshes: list[MeshData]) -> list[MeshData]:
    """The meshes with every axis-aligned triangle edge split at the vertices (of any
    of the meshes) of faces facing the same way that lie strictly inside it."""
    lines = _Lines(
        np.concatenate([m.vertices for m in meshes]), np.concatenate([m.normals for m in meshes])
    )
    # every edge of every mesh at once: edge k of triangle t runs from corner k to k + 1
    p = np.concatenate([m.vertices[m.faces].reshape(-1, 3) for m in meshes]).astype(np.float64)
    q = np.concatenate(
        [m.vertices[np.roll(m.faces, -1, axis=1)].reshape(-1, 3) for m in meshes]
    ).astype(np.float64)
    facing = np.concatenate([np.repeat(_facing(m.normals[m.faces[:, 0]]), 3) for m in meshes])
    owner = np.repeat(np.arange(len(meshes)), [3 * len(m.faces) for m in meshes])
    first = np.concatenate([[0], np.cumsum([3 * len(m.faces) for m in meshes])])
    start, end = lines.inside(p, q, facing)
    hit = np.nonzero(end > start)[0]
    # an edge split for its own face is split for every face of the same mesh that
    # shares it too (the other side of a box's edge), so that each body stays watertight
    group = _edge_groups(p, q, owner)
    rows = np.arange(len(p))
    axis = np.argmax(np.abs(q - p), axis=1)
    backwards = q[rows, axis] < p[rows, axis]
    at: dict[int, set[int]] = {}
    axis_of: dict[int, int] = {}  # the axis a split edge runs along
    for e in hit:
        g = int(group[e])
        at.setdefault(g, set()).update(lines.vertex[start[e] : end[e]].tolist())
        axis_of[g] = int(axis[e])
    ordered: dict[int, list[int]] = {}  # each split edge's vertices in order along its axis
    for g, found in at.items():
        a = axis_of[g]
        ordered[g] = sorted(found, key=lambda i: float(lines.points[i, a]))
    inserts: list[dict[tuple[int, int], list[int]]] = [{} for _ in meshes]
    for e in np.nonzero(np.isin(group, list(at)))[0]:
        m, along = int(owner[e]), ordered[int(group[e])]
        inserts[m][divmod(int(e - first[m]), 3)] = along[::-1] if backwards[e] else along
    return [_split(m, ins, lines) if ins else m for m, ins in zip(meshes, inserts, strict=True)]


def _edge_groups(
    p: NDArray[np.float64], q: NDArray[np.float64], owner: NDArray[np.int64]
) -> NDArray[np.int64]:
    """(E,) one id per undirected edge of a mesh: edges p -> q of mesh ``owner`` with
    the same two end points (in either direction) share it."""
    qp, qq = np.round(p / ON_LINE_M).astype(np.int64), np.round(q / ON_LINE_M).astype(np.int64)
    diff = qq - qp
    rows = np.arange(len(p))
    swap = diff[rows, np.argmax(diff != 0, axis=1)] < 0
    lo, hi = np.where(swap[:, None], qq, qp), np.where(swap[:, None], qp, qq)
    keys = np.hstack([owner[:, None], lo, hi])
    return np.unique(keys, axis=0, return_inverse=True)[1].reshape(-1)


def _split(mesh: MeshData, inserts: dict[tuple[int, int], list[int]], lines: _Lines) -> MeshData:
    """``mesh`` with triangle t's edge k split at the vertices ``inserts[(t, k)]`` (in
    order from corner k to corner k + 1): each split triangle becomes a fan around its
    centroid over the ring of its corners and inserted vertices."""
    v, uv, faces = mesh.vertices.astype(np.float64), mesh.uvs.astype(np.float64), mesh.faces
    split = sorted({t for t, _ in inserts})
    # the rings, one entry per corner or inserted vertex: triangle, edge, vertex (-1: corner)
    tri, edge, point, sizes = [], [], [], []
    for t in split:
        size = 0
        for k in range(3):
            ids = inserts.get((t, k), [])
            tri += [t] * (1 + len(ids))
            edge += [k] * (1 + len(ids))
            point += [-1, *ids]
            size += 1 + len(ids)
        sizes.append(size)
    t_, k_, i_ = np.array(tri), np.array(edge), np.array(point)
    a, b = faces[t_, k_], faces[t_, (k_ + 1) % 3]
    corner = i_ < 0
    ring = np.where(corner[:, None], v[a], lines.points[np.maximum(i_, 0)])
    rows = np.arange(len(t_))
    axis = np.argmax(np.abs(v[b] - v[a]), axis=1)
    along = (ring - v[a])[rows, axis] / (v[b] - v[a])[rows, axis]
    ring_uv = uv[a] + np.where(corner, 0.0, along)[:, None] * (uv[b] - uv[a])
    centre, centre_uv = v[faces[split]].mean(axis=1), uv[faces[split]].mean(axis=1)
    # new vertices: the centroids, then the rings; a fan face per ring entry
    n_split, count = len(split), np.array(sizes)
    fan = np.repeat(np.arange(n_split), count)
    starts = np.concatenate([[0], np.cumsum(count)[:-1]])
    local = rows - starts[fan]
    here = len(v) + n_split + rows
    after = len(v) + n_split + starts[fan] + (local + 1) % count[fan]
    fans = np.stack([len(v) + fan, here, after], axis=1)
    keep = np.ones(len(faces), bool)
    keep[split] = False
    split_ = np.array(split)
    return replace(
        mesh,
        vertices=np.concatenate([v, centre, ring]),
        normals=np.concatenate(
            [mesh.normals, mesh.normals[faces[split_, 0]], mesh.normals[faces[t_, 0]]]
        ).astype(np.float32),
        uvs=np.concatenate([uv, centre_uv, ring_uv]).astype(np.float32),
        faces=np.concatenate([faces[keep], fans]).astype(np.int32),
        face_chart=np.concatenate([mesh.face_chart[keep], mesh.face_chart[split_][fan]]).astype(
            np.int32
        ),
        face_body=np.concatenate([mesh.face_body[keep], mesh.face_body[split_][fan]]).astype(
            np.int32
        ),
    )
