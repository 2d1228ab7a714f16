"""Per-frame culling of the draw groups' triangles on the CPU: runs of triangles that no
pixel of a frame can show are never sent to the GL.

On llvmpipe the vertex stage (fetch, vertex shader, clipping, back-face culling,
triangle set-up and binning) runs on one thread, before the tiles are shaded, at about
75 ns a triangle and pass: the quickstart's 255,000 triangles cost about 20 ms of each
1080p frame's label pass and as much of its image pass whatever the camera sees. So each
draw group's run of the index buffer is cut into chunks of ``CHUNK_TRIANGLES``
consecutive triangles (in the buffer's order: nothing is reordered), each with its
bounding box and the cone of its triangles' normals, and a frame draws only the chunks
that can show something:

* a chunk whose bounding sphere lies wholly outside one plane of the camera's clip
  volume (GL's: ``-w <= x, y <= w``, ``0 <= z <= w`` in reversed z) is outside the
  image;
* a chunk whose every triangle faces away from the camera's centre, for every point of
  its bounding sphere, is culled by the GL's back-face test anyway (a spall relief on
  the far facade). With axis ``a`` and ``cos`` the least cosine of a normal to it, the
  sphere's centre ``s``, radius ``r`` and ``d = eye - s``, every triangle faces away when
  ``(d.a + r) cos + (|d - (d.a) a| + r) sin < 0`` (the largest ``n . (eye - p)`` over the
  cone and the sphere), tested with a margin.

The same chunks carry the levels of detail (``SceneMesh.coarser``, the plan's
``LodTable``): of each mesh with coarser levels a frame draws one level, the coarsest
whose ``below`` exceeds the camera's pixels a metre at the mesh's nearest point
(``lod_rows``), whether or not it culls; every other pass draws level 0. A spall
relief's 3 cm cells become 6 and 12 cm cells where they would show under 4 pixels wide.

Both tests are conservative: a culled chunk has no triangle that could make a fragment,
so every pass's output is the same bit for bit with and without culling (the draws keep
their order, and within a group the surviving triangles keep theirs). Only the frame
camera's passes (labels and image) cull: the shadow map, the environment capture and the
bakes see from elsewhere and draw everything.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from rastergen.cameras import Camera
    from rastergen.render.upload import LodTable

#: triangles per chunk: smaller chunks cull tighter (narrower cones) but cost more draws
CHUNK_TRIANGLES = 128
#: the back-face test's margin: every triangle must face away by about this much
#: (radians; far above the float error of the GL's own facing test)
FACING_MARGIN = 1e-3
#: the clip test's margin (relative, and metres)
CLIP_MARGIN = 1e-4


@dataclass(frozen=True)
class Chunks:
    """Chunks of the index buffer, in buffer order; every chunk lies in one group."""

    group: np.ndarray  # (C,) int64: the draw group it belongs to
    first: np.ndarray  # (C,) int64: its first index (an offset into the index buffer)
    count: np.ndarray  # (C,) int64: its number of indices (3 a triangle)
    unit: np.ndarray  # (C,) int64: its row of the plan's LodTable (-1: none)
    lo: np.ndarray  # (C, 3) float64: bounding box
    hi: np.ndarray  # (C, 3) float64
    axis: np.ndarray  # (C, 3) float64: unit axis of its normals' cone (0: none)
    cos: np.ndarray  # (C,) float64: least cosine of a normal to the axis (<= 0: no cone)

    def __len__(self) -> int:
        return len(self.first)


def chunk_groups(
    positions: np.ndarray,
    indices: np.ndarray,
    spans: list[tuple[int, int, int, int]],
    size: int = CHUNK_TRIANGLES,
) -> Chunks:
    """The chunks of ``spans`` ((first index, index count, draw group, level-of-detail
    row or -1) each, in buffer order, disjoint) over the triangles ``indices`` of
    ``positions`` ((V, 3)): ``size`` triangles each, none across a span's end."""
    starts, owner, units, ends = [], [], [], []
    for first, count, k, row in spans:
        t0, n = first // 3, count // 3
        s = np.arange(t0, t0 + n, size, dtype=np.int64)
        starts.append(s)
        owner.append(np.full(len(s), k, np.int64))
        units.append(np.full(len(s), row, np.int64))
        ends.append(np.full(len(s), t0 + n, np.int64))
    start = np.concatenate(starts) if starts else np.zeros(0, np.int64)
    group = np.concatenate(owner) if owner else np.zeros(0, np.int64)
    lod = np.concatenate(units) if units else np.zeros(0, np.int64)
    if not len(start):
        z = np.zeros((0, 3))
        return Chunks(group, start, start.copy(), lod, z, z, z, np.zeros(0))
    if np.any(np.diff(start) <= 0):
        raise ValueError("spans: not in buffer order")
    stop = np.minimum(np.r_[start[1:], np.iinfo(np.int64).max], np.concatenate(ends))
    tri = positions[indices.reshape(-1, 3)].astype(np.float64)  # (T, 3, 3)
    # chunks cover the groups, which need not cover the buffer: reduce over every
    # triangle from each chunk's start, then keep the reductions of the chunks' spans
    t_lo, t_hi = tri.min(axis=1), tri.max(axis=1)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(cross, axis=1)
    unit = np.divide(cross, length[:, None], out=np.zeros_like(cross), where=length[:, None] > 0)
    cuts = np.unique(np.r_[start, stop])  # sorted
    cuts = cuts[cuts < len(tri)]
    at = np.searchsorted(cuts, start)  # each chunk's reduction segment
    lo = np.minimum.reduceat(t_lo, cuts)[at]
    hi = np.maximum.reduceat(t_hi, cuts)[at]
    total = np.add.reduceat(unit, cuts)[at]
    norm = np.linalg.norm(total, axis=1)
    axis = np.divide(total, norm[:, None], out=np.zeros_like(total), where=norm[:, None] > 1e-9)
    # the least cosine of a (non-degenerate) normal to its chunk's axis
    t = np.arange(len(tri))
    ci = np.searchsorted(start, t, side="right") - 1
    inside = (ci >= 0) & (t < stop[np.maximum(ci, 0)])
    cosine = np.einsum("ij,ij->i", unit, axis[np.maximum(ci, 0)])
    cosine = np.where(inside & (length > 0), cosine, 1.0)
    least = np.minimum.reduceat(cosine, cuts)[at]
    least = np.where(norm > 1e-9, least, -1.0)
    return Chunks(group, 3 * start, 3 * (stop - start), lod, lo, hi, axis, least)


def visible(chunks: Chunks, clip: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """(C,) bool: the chunks that a camera with world -> clip matrix ``clip`` (GL clip
    space with a [0, 1] depth range, reversed z) and centre ``eye`` may show."""
    if not len(chunks):
        return np.zeros(0, bool)
    clip = np.asarray(clip, np.float64)
    # GL's clip volume as six planes (w + x >= 0, w - x >= 0, ..., z >= 0, w - z >= 0 in
    # a [0, 1] depth range): a chunk whose bounding sphere lies wholly on the outer side
    # of one is outside the image
    w = clip[3]
    planes = np.stack([w + clip[0], w - clip[0], w + clip[1], w - clip[1], clip[2], w - clip[2]])
    length = np.linalg.norm(planes[:, :3], axis=1)
    centre = (chunks.lo + chunks.hi) / 2
    radius = np.linalg.norm(chunks.hi - chunks.lo, axis=1) / 2
    signed = (centre @ planes[:, :3].T + planes[:, 3]) / length  # (C, 6), metres
    outside = np.any(signed < -(radius[:, None] * (1 + CLIP_MARGIN) + CLIP_MARGIN), axis=1)
    d = np.asarray(eye, np.float64) - centre
    along = np.einsum("ij,ij->i", d, chunks.axis)
    across = np.sqrt(np.maximum(np.einsum("ij,ij->i", d, d) - along * along, 0.0))
    sine = np.sqrt(np.maximum(1.0 - chunks.cos * chunks.cos, 0.0))
    facing = (along + radius) * chunks.cos + (across + radius) * sine
    away = (chunks.cos > 0) & (facing < -FACING_MARGIN * (np.linalg.norm(d, axis=1) + radius))
    return ~(outside | away)


def lod_rows(table: LodTable | None, camera: Camera) -> np.ndarray:
    """(L,) bool: the levels of detail ``camera`` draws, one of each mesh's: the
    coarsest whose ``below`` exceeds the camera's pixels a metre at the mesh's nearest
    point (``max(fx, fy) / distance``; level 0 within the mesh's box)."""
    if table is None or not len(table):
        return np.zeros(0, bool)
    eye = np.asarray(camera.center, np.float64)
    gap = np.maximum(np.maximum(table.lo - eye, eye - table.hi), 0.0)
    distance = np.linalg.norm(gap, axis=1)
    focal = float(max(camera.K[0, 0], camera.K[1, 1]))
    with np.errstate(divide="ignore"):
        per_m = np.where(distance > 0, focal / distance, np.inf)
    coarse_enough = per_m < table.below  # level 0's below is inf: always
    chosen = np.zeros(int(table.mesh.max()) + 1, np.int64)
    np.maximum.at(chosen, table.mesh, np.where(coarse_enough, table.level, 0))
    return table.level == chosen[table.mesh]


def runs(chunks: Chunks, shown: np.ndarray, n_groups: int) -> list[list[tuple[int, int]]]:
    """Per group, its (first index, index count) runs of consecutive shown chunks."""
    out: list[list[tuple[int, int]]] = [[] for _ in range(n_groups)]
    if not len(chunks):
        return out
    idx = np.flatnonzero(shown)
    if not len(idx):
        return out
    first, count, group = chunks.first[idx], chunks.count[idx], chunks.group[idx]
    # a run continues while the next shown chunk starts where this one ends, in one group
    joins = (first[1:] == first[:-1] + count[:-1]) & (group[1:] == group[:-1])
    heads = np.flatnonzero(np.r_[True, ~joins])
    tails = np.r_[heads[1:], len(idx)] - 1
    for h, t in zip(heads.tolist(), tails.tolist(), strict=True):
        out[int(group[h])].append((int(first[h]), int(first[t] + count[t] - first[h])))
    return out
