"""Component meshes built from extruded unions of rectangles, with charted UVs.

Every rastergen component is a union of rectangles in a plane, extruded along
the plane's normal (a box, a wall panel with an opening cut out, a window frame
ring). Each planar face becomes one *chart*: a rectangle in the face's own frame
(``u``, ``v`` unit axes with ``u x v`` the outward normal, as seen from outside)
placed in the component's texture atlas. UVs are

    uv = (chart offset in texels + local coordinate in metres / texel size) / atlas size

so the texel density is exactly the same on every face of every component, and
any texel maps back to a known world point (``Chart.world_point``).
UVs follow the OpenGL convention: origin at the bottom-left of the atlas, v up.
"""

from __future__ import annotations

import itertools
import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rastergen.tolerances import ATLAS_GUTTER_TEXELS

Rect = tuple[float, float, float, float]  # a0, b0, a1, b1 in a face's local coordinates (m)
#: a 3-vector or point: a (3,) float array or three numbers
Vector = np.ndarray | Sequence[float]


def cross3(a: Vector, b: Vector) -> np.ndarray:
    """Cross product of two 3-vectors (``np.cross`` costs ~30x more for single vectors)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]], float
    )


@dataclass(frozen=True)
class Chart:
    """One planar face of a component, mapped into the component's texture atlas."""

    name: str
    origin: tuple[float, float, float]  # world point at local (0, 0)
    u: tuple[float, float, float]  # unit axis of local a
    v: tuple[float, float, float]  # unit axis of local b
    size: tuple[float, float]  # local extent (m): a in [0, w], b in [0, h]
    offset: tuple[int, int]  # atlas position of local (0, 0), texels

    @property
    def normal(self) -> np.ndarray:
        return cross3(self.u, self.v)

    def world_point(self, a: float, b: float) -> np.ndarray:
        return np.asarray(self.origin) + a * np.asarray(self.u) + b * np.asarray(self.v)


@dataclass(frozen=True)
class PanelFrame:
    """The 2D frame of a component's principal face: where FE fields and damage live.

    A point ``(a, b)`` with ``0 <= a <= width``, ``0 <= b <= height`` (metres) sits at
    ``origin + a*u + b*v`` in the world and at atlas texel ``chart.offset + (a, b) / texel``.
    """

    chart: str  # name of the chart that carries this frame
    origin: tuple[float, float, float]
    u: tuple[float, float, float]
    v: tuple[float, float, float]
    width: float
    height: float


@dataclass(frozen=True)
class MeshData:
    """Triangle mesh with per-vertex normals and UVs, and each triangle's chart index."""

    vertices: np.ndarray  # (V, 3) float64, metres, world Z up
    normals: np.ndarray  # (V, 3) float32, unit
    uvs: np.ndarray  # (V, 2) float32, in [0, 1]
    faces: np.ndarray  # (F, 3) int32, counter-clockwise seen from outside
    face_chart: np.ndarray  # (F,) int32, index into the component's charts
    face_body: np.ndarray  # (F,) int32, which closed solid (extrusion) a triangle bounds


@dataclass
class _Face:
    name: str
    base: np.ndarray
    u: np.ndarray
    v: np.ndarray
    rects: list[Rect]
    body: int


@dataclass
class MeshBuilder:
    """Collects planar faces, packs their charts and emits one ``MeshData``."""

    texel_m: float
    faces: list[_Face] = field(default_factory=list)
    body: int = -1  # index of the extrusion being added; each is one closed solid

    def add_face(self, name: str, base: Vector, u: Vector, v: Vector, rects: list[Rect]) -> None:
        rects = [r for r in rects if r[2] - r[0] > 1e-12 and r[3] - r[1] > 1e-12]
        if rects:
            self.faces.append(
                _Face(
                    name,
                    np.asarray(base, float),
                    np.asarray(u, float),
                    np.asarray(v, float),
                    rects,
                    max(self.body, 0),
                )
            )

    def extrude(
        self, name: str, base: Vector, u: Vector, v: Vector, rects: list[Rect], depth: float
    ) -> None:
        """The solid ``{base + a u + b v - c n}`` over the rects, ``0 <= c <= depth``, n = u x v.

        Faces are split on the grid of all rect corners so that every edge is shared by
        exactly two triangles: each extrusion is a closed, watertight body.
        """
        base, u, v = (np.asarray(x, float) for x in (base, u, v))
        n = cross3(u, v)
        a_cuts = sorted({x for r in rects for x in (r[0], r[2])})
        b_cuts = sorted({x for r in rects for x in (r[1], r[3])})
        cells = _grid_cells(rects, a_cuts, b_cuts)
        self.body += 1
        self.add_face(f"{name}front", base, u, v, cells)
        self.add_face(
            f"{name}back", base - depth * n, -u, v, [(-a1, b0, -a0, b1) for a0, b0, a1, b1 in cells]
        )
        for k, (line, lo, hi, side) in enumerate(boundary_segments(rects)):
            sign = 1.0 if side[0] == "+" else -1.0
            if side[1] == "a":  # an edge at a = line, running along b; (-n) x v = +u
                pieces = _cut(lo, hi, b_cuts)
                rects_side = [
                    (0.0, p0, depth, p1) if sign > 0 else (-depth, p0, 0.0, p1) for p0, p1 in pieces
                ]
                self.add_face(f"{name}side{k}", base + line * u, -sign * n, v, rects_side)
            else:  # an edge at b = line, running along a; u x (-n) = +v
                pieces = _cut(lo, hi, a_cuts)
                rects_side = [
                    (p0, 0.0, p1, depth) if sign > 0 else (p0, -depth, p1, 0.0) for p0, p1 in pieces
                ]
                self.add_face(f"{name}side{k}", base + line * v, u, -sign * n, rects_side)

    def box(self, name: str, lo: Vector, hi: Vector) -> None:
        """An axis-aligned box; its front face looks along -y, u = +x, v = +z."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        size = hi - lo
        self.extrude(name, lo, (1, 0, 0), (0, 0, 1), [(0.0, 0.0, size[0], size[2])], size[1])

    def build(self) -> tuple[MeshData, tuple[Chart, ...], tuple[int, int]]:
        """Pack charts and emit the mesh; returns (mesh, charts, atlas size in texels)."""
        local = [_normalise(f) for f in self.faces]
        sizes = [
            (texel_count(w, self.texel_m), texel_count(h, self.texel_m)) for _, _, (w, h) in local
        ]
        offsets, atlas = pack_charts(sizes)
        charts: list[Chart] = []
        per_rect: list[tuple[float, ...]] = []  # per rect: chart index, body, a0, b0, a1, b1
        for ci, (face, (origin, rects, size), off) in enumerate(
            zip(self.faces, local, offsets, strict=True)
        ):
            charts.append(Chart(face.name, tuple(origin), tuple(face.u), tuple(face.v), size, off))
            per_rect.extend((ci, face.body, *r) for r in rects)
        rect = np.asarray(per_rect, np.float64)
        chart_of = rect[:, 0].astype(np.int32)
        origin = np.asarray([c.origin for c in charts])[chart_of]
        u = np.asarray([c.u for c in charts])[chart_of]
        v = np.asarray([c.v for c in charts])[chart_of]
        offset = np.asarray([c.offset for c in charts], float)[chart_of]
        # corners (a0,b0) (a1,b0) (a1,b1) (a0,b1): counter-clockwise about u x v
        a = rect[:, [2, 4, 4, 2]]
        b = rect[:, [3, 3, 5, 5]]
        verts = origin[:, None] + a[..., None] * u[:, None] + b[..., None] * v[:, None]
        normal = np.cross(u, v)
        uv = (offset[:, None] + np.stack([a, b], -1) / self.texel_m) / np.asarray(atlas, float)
        first = 4 * np.arange(len(rect), dtype=np.int32)[:, None]
        quads = first + np.array([[0, 1, 2], [0, 2, 3]], np.int32).reshape(1, 6)
        mesh = MeshData(
            vertices=verts.reshape(-1, 3),
            normals=np.repeat(normal, 4, axis=0).astype(np.float32),
            uvs=uv.reshape(-1, 2).astype(np.float32),
            faces=quads.reshape(-1, 3),
            face_chart=np.repeat(chart_of, 2),
            face_body=np.repeat(rect[:, 1].astype(np.int32), 2),
        )
        return mesh, tuple(charts), atlas


def texel_count(length_m: float, texel_m: float) -> int:
    """Texels along a chart side of ``length_m`` (the atlas rounds every chart up)."""
    return max(1, math.ceil(length_m / texel_m - 1e-6))


def _normalise(face: _Face) -> tuple[np.ndarray, list[Rect], tuple[float, float]]:
    """Shift a face's rects so their bounding box starts at (0, 0); returns origin, rects, size."""
    a_min = min(r[0] for r in face.rects)
    b_min = min(r[1] for r in face.rects)
    rects = [(a0 - a_min, b0 - b_min, a1 - a_min, b1 - b_min) for a0, b0, a1, b1 in face.rects]
    size = (max(r[2] for r in rects), max(r[3] for r in rects))
    return face.base + a_min * face.u + b_min * face.v, rects, size


def pack_charts(sizes: list[tuple[int, int]]) -> tuple[list[tuple[int, int]], tuple[int, int]]:
    """Deterministic shelf packing with a gutter; returns offsets and atlas (width, height)."""
    g = ATLAS_GUTTER_TEXELS
    order = sorted(range(len(sizes)), key=lambda i: (-sizes[i][1], -sizes[i][0], i))
    area = sum((w + g) * (h + g) for w, h in sizes)
    width = max(max(w for w, _ in sizes) + 2 * g, math.ceil(math.sqrt(area) * 1.15))
    offsets: list[tuple[int, int]] = [(0, 0)] * len(sizes)
    x = y = g
    shelf = 0
    for i in order:
        w, h = sizes[i]
        if x + w + g > width:
            x, y = g, y + shelf + g
            shelf = 0
        offsets[i] = (x, y)
        x += w + g
        shelf = max(shelf, h)
    return offsets, (width, y + shelf + g)


def boundary_segments(rects: list[Rect]) -> list[tuple[float, float, float, str]]:
    """Boundary of a union of non-overlapping axis-aligned rects.

    Returns ``(line, lo, hi, side)``: for side ``+a``/``-a`` an edge at ``a = line``
    spanning ``b`` in [lo, hi] whose outward normal is +a/-a; likewise ``+b``/``-b``.
    Edges shared by two rects cancel.
    """
    edges: dict[tuple[str, float], dict[int, list[tuple[float, float]]]] = defaultdict(
        lambda: {1: [], -1: []}
    )
    key = lambda x: round(x, 9)  # noqa: E731 - coordinates are sums of metre values
    for a0, b0, a1, b1 in rects:
        edges[("a", key(a0))][-1].append((b0, b1))
        edges[("a", key(a1))][1].append((b0, b1))
        edges[("b", key(b0))][-1].append((a0, a1))
        edges[("b", key(b1))][1].append((a0, a1))
    out = []
    for (axis, line), by_side in sorted(edges.items()):
        for sign in (1, -1):
            for lo, hi in _subtract(by_side[sign], by_side[-sign]):
                out.append((line, lo, hi, f"{'+' if sign > 0 else '-'}{axis}"))
    return out


def _grid_cells(rects: list[Rect], a_cuts: list[float], b_cuts: list[float]) -> list[Rect]:
    cells = []
    for a0, b0, a1, b1 in rects:
        for p0, p1 in _cut(a0, a1, a_cuts):
            for q0, q1 in _cut(b0, b1, b_cuts):
                cells.append((p0, q0, p1, q1))
    return cells


def _cut(lo: float, hi: float, cuts: list[float]) -> list[tuple[float, float]]:
    """[lo, hi] split at every cut strictly inside it."""
    points = [lo, *(c for c in cuts if lo + 1e-12 < c < hi - 1e-12), hi]
    return list(itertools.pairwise(points))


def _subtract(
    keep: list[tuple[float, float]], remove: list[tuple[float, float]]
) -> list[tuple[float, float]]:
    pieces = sorted(keep)
    for r0, r1 in sorted(remove):
        nxt = []
        for p0, p1 in pieces:
            if r1 <= p0 + 1e-12 or r0 >= p1 - 1e-12:
                nxt.append((p0, p1))
                continue
            if r0 > p0 + 1e-12:
                nxt.append((p0, r0))
            if r1 < p1 - 1e-12:
                nxt.append((r1, p1))
        pieces = nxt
    return [(a, b) for a, b in pieces if b - a > 1e-12]


def rect_minus_hole(outer: Rect, hole: Rect | None) -> list[Rect]:
    """A rectangle with a rectangular hole (which may touch its edges) as disjoint rects."""
    if hole is None:
        return [outer]
    oa0, ob0, oa1, ob1 = outer
    ha0, hb0, ha1, hb1 = hole
    return [
        r
        for r in (
            (oa0, ob0, oa1, hb0),  # below the hole
            (oa0, hb1, oa1, ob1),  # above the hole
            (oa0, hb0, ha0, hb1),  # left of it
            (ha1, hb0, oa1, hb1),  # right of it
        )
        if r[2] - r[0] > 1e-12 and r[3] - r[1] > 1e-12
    ]
