"""The procedural city around the inspected building ("QuakeCity", paper 3.5 and 4.1).

The inspected building stands alone on the centre block of a street grid, so that no
context stands between a facade and the street in front of it. Roads lie
``curb_height`` below the sidewalks, the lots and the building's ground floor (z = 0);
the ground is one partition of the plane into cells (ground, road, sidewalk) with curb
faces where a road cell meets another cell, out to ``ground_radius``. The blocks
around carry neighbours whose street and courtyard walls have real window openings
(glass recessed behind reveals, projecting sills; party walls are blank) under a roof
slab that overhangs as a cornice; the sidewalks of those blocks carry trees (a tapered
trunk, branches, a crown of irregular leafy lobes), light poles and the cables between
them; the parking lanes carry cars (a body with bonnet and boot, a glass cabin under
a roof, four tyres). Objects stay cheap: tens of triangles per window, a few hundred
per tree or car. Every object gets its own instance id from ``FIRST_INSTANCE_ID`` up; the
meshes of one kind share one ``Material`` so that the renderer draws them in one call.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import count, pairwise

import cv2
import numpy as np

from rastergen.core.colour import hex_to_linear_rgba
from rastergen.core.primitives import box, cylinder, ellipsoid, tube
from rastergen.core.scene import Material, SceneMesh
from rastergen.labels import SceneClass
from rastergen.spec.city import CitySpec

FIRST_INSTANCE_ID = 30000  # the building's components use small ids
CLEARANCE = 1.0  # m kept free around the inspected building's box
MARKING_LIFT = 0.01  # m; lane markings above the road (5 mm z-fights beyond ~100 m)
_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True, eq=False)
class City:
    """The context meshes and the (N, 2, 3) min/max boxes of its solid objects."""

    meshes: tuple[SceneMesh, ...]
    obstacles: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 3)))

    def blocked(self, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """(P,) bool: which of the (P, 3) points lie inside an obstacle grown by ``margin``."""
        p = np.asarray(points, float).reshape(-1, 1, 3)
        lo, hi = self.obstacles[None, :, 0] - margin, self.obstacles[None, :, 1] + margin
        return np.any(np.all((p >= lo) & (p <= hi), axis=2), axis=1)


# -- geometry --------------------------------------------------------------------------
@dataclass
class _Geo:
    """Triangles gathered for one mesh: (V, 3) vertices and normals, (V, 2) uvs, (F, 3)."""

    v: list[np.ndarray] = field(default_factory=list)
    n: list[np.ndarray] = field(default_factory=list)
    uv: list[np.ndarray] = field(default_factory=list)
    f: list[np.ndarray] = field(default_factory=list)
    size: int = 0

    def add(self, v, n, f, uv=None) -> None:
        self.v.append(np.asarray(v, float))
        self.n.append(np.asarray(n, float))
        self.uv.append(np.zeros((len(v), 2)) if uv is None else np.asarray(uv, float))
        self.f.append(np.asarray(f, np.int64) + self.size)
        self.size += len(v)

    def mesh(self, name: str, material: Material, scene_class: SceneClass, iid: int, shadow):
        return SceneMesh(
            name=name,
            vertices=np.concatenate(self.v).astype(np.float32),
            normals=np.concatenate(self.n).astype(np.float32),
            uvs=np.concatenate(self.uv).astype(np.float32),
            faces=np.concatenate(self.f).astype(np.uint32),
            material=material,
            instance_id=iid,
            casts_shadow=bool(shadow),
            scene_class=int(scene_class),
        )


def _quad(corners: np.ndarray, normal) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A quad from 4 corners counter-clockwise seen from the side ``normal`` points to."""
    return corners, np.tile(np.asarray(normal, float), (4, 1)), np.array([[0, 1, 2], [0, 2, 3]])


def _up(h: float) -> np.ndarray:
    return np.array([0.0, 0.0, h])


def _overlaps(lo, hi, boxes: np.ndarray) -> bool:
    if len(boxes) == 0:
        return False
    return bool(np.any(np.all((boxes[:, 0] < hi) & (boxes[:, 1] > lo), axis=1)))


def _facing(corners, normal) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A planar convex polygon (K, 3) as a fan wound to face ``normal``."""
    corners, normal = np.asarray(corners, float), np.asarray(normal, float)
    fan = np.stack([np.zeros(len(corners) - 2, int), np.arange(1, len(corners) - 1)], 1)
    faces = np.concatenate([fan, fan[:, 1:] + 1], 1)
    e = np.cross(corners[1] - corners[0], corners[2] - corners[0])
    if float(e @ normal) < 0:
        faces = faces[:, ::-1]
    return corners, np.tile(normal / np.linalg.norm(normal), (len(corners), 1)), faces


def _convex(points: np.ndarray, polygons: list[list[int]]) -> tuple[np.ndarray, ...]:
    """A closed convex solid from its (P, 3) corners and the corner lists of its planar
    faces: flat-shaded, every face wound outward (away from the centroid)."""
    points = np.asarray(points, float)
    centre = points.mean(axis=0)
    vs, ns, fs, size = [], [], [], 0
    for poly in polygons:
        c = points[poly]
        normal = np.cross(c[1] - c[0], c[2] - c[0])
        if float(normal @ (c.mean(axis=0) - centre)) < 0:
            normal = -normal
        v, n, f = _facing(c, normal)
        vs.append(v)
        ns.append(n)
        fs.append(f + size)
        size += len(v)
    return np.concatenate(vs), np.concatenate(ns), np.concatenate(fs)


def _prism(profile: np.ndarray, across: np.ndarray, width: float) -> tuple[np.ndarray, ...]:
    """A convex (K, 3) profile polygon extruded by ``width`` along ``across`` (centred)."""
    k = len(profile)
    pts = np.concatenate([profile - across * width / 2, profile + across * width / 2])
    sides = [[i, (i + 1) % k, k + (i + 1) % k, k + i] for i in range(k)]
    return _convex(pts, [list(range(k)), list(range(k, 2 * k)), *sides])


def _frustum(a, b, r0: float, r1: float, sides: int) -> tuple[np.ndarray, ...]:
    """A capped cone frustum from ``a`` (radius ``r0``) to ``b`` (radius ``r1``), smooth
    sides (normals tilted by the taper), flat caps."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    k = (b - a) / np.linalg.norm(b - a)
    helper = _UP if abs(k[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(k, helper)
    x /= np.linalg.norm(x)
    y = np.cross(k, x)
    ang = 2 * np.pi * np.arange(sides) / sides
    ring = np.cos(ang)[:, None] * x + np.sin(ang)[:, None] * y
    slope = (r0 - r1) / np.linalg.norm(b - a)
    side_n = ring + slope * k
    side_n /= np.linalg.norm(side_n, axis=1, keepdims=True)
    i = np.arange(sides)
    j = (i + 1) % sides
    v = np.concatenate([a + r0 * ring, b + r1 * ring, a + r0 * ring, b + r1 * ring])
    n = np.concatenate([side_n, side_n, np.tile(-k, (sides, 1)), np.tile(k, (sides, 1))])
    s2, s3 = 2 * sides, 3 * sides
    fan = np.arange(1, sides - 1)
    f = np.concatenate(
        [
            np.stack([i, j, sides + j], -1),
            np.stack([i, sides + j, sides + i], -1),
            np.stack([s2 + 0 * fan, s2 + fan + 1, s2 + fan], -1),
            np.stack([s3 + 0 * fan, s3 + fan, s3 + fan + 1], -1),
        ]
    )
    return v, n, f


def _lobe(centre, radius: float, squash: float, rng: np.random.Generator):
    """One leafy lobe of a crown: an icosphere (80 faces) with its corners pushed in and
    out at random, smooth area-weighted normals; (V, 3), (V, 3), (F, 3)."""
    v, _, f = ellipsoid((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    bump = 1.0 + rng.uniform(-0.16, 0.16, len(v))
    v = v * bump[:, None] * np.array([radius, radius, radius * squash]) + np.asarray(centre)
    t = v[f]
    area = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])  # outward, |.| = 2 x area
    n = np.zeros_like(v)
    for c in range(3):
        np.add.at(n, f[:, c], area)
    return v, n / np.linalg.norm(n, axis=1, keepdims=True), f


# -- layout ----------------------------------------------------------------------------
@dataclass(frozen=True)
class _Span:
    """An interval of one plan axis: ``kind`` lot, sidewalk, road or outer."""

    a: float
    b: float
    kind: str
    block: int | None = None  # lots: block index along this axis, 0 the inspected one


def _spans(lo: float, hi: float, centre: float, spec: CitySpec) -> list[_Span]:
    """The partition of one plan axis, from ``centre - radius`` to ``centre + radius``."""
    sw, road = spec.sidewalk_width, spec.street_width
    lot = _Span(lo - spec.setback, hi + spec.setback, "lot", 0)
    spans = [lot]
    left, right = lot.a, lot.b
    for k in range(1, spec.blocks_per_side + 2):
        for kind, width in (("sidewalk", sw), ("road", road), ("sidewalk", sw)):
            spans.insert(0, _Span(left - width, left, kind))
            spans.append(_Span(right, right + width, kind))
            left, right = left - width, right + width
        if k <= spec.blocks_per_side:
            spans.insert(0, _Span(left - spec.block_size, left, "lot", -k))
            spans.append(_Span(right, right + spec.block_size, "lot", k))
            left, right = left - spec.block_size, right + spec.block_size
    left, right = spans[0].a, spans[-1].b
    radius = max(spec.ground_radius, centre - left + 30.0, right - centre + 30.0)
    return [_Span(centre - radius, left, "outer"), *spans, _Span(right, centre + radius, "outer")]


def _cell_kind(sx: _Span, sy: _Span) -> str:
    kinds = {sx.kind, sy.kind}
    for k in ("road", "sidewalk"):
        if k in kinds:
            return k
    return "lot" if kinds == {"lot"} else "outer"


def _ground_meshes(xs, ys, spec, mats, ids) -> list[SceneMesh]:
    """Ground (lots and beyond), road and sidewalk cells, and the curb faces."""
    geo = {k: _Geo() for k in ("ground", "road", "sidewalk", "curb")}
    c = spec.curb_height
    kinds = [[_cell_kind(sx, sy) for sy in ys] for sx in xs]
    for i, sx in enumerate(xs):
        for j, sy in enumerate(ys):
            kind = kinds[i][j]
            z = -c if kind == "road" else 0.0
            corners = np.array([[sx.a, sy.a, z], [sx.b, sy.a, z], [sx.b, sy.b, z], [sx.a, sy.b, z]])
            v, n, f = _quad(corners, _UP)
            target = {"lot": "ground", "outer": "ground"}.get(kind, kind)
            geo[target].add(v, n, f, corners[:, :2] / 10.0)  # 10 m per UV unit
            if kind == "road":
                _curbs(geo["curb"], kinds, xs, ys, i, j, c)
    out = []
    for name, cls in (
        ("ground", SceneClass.GROUND),
        ("road", SceneClass.ROAD),
        ("sidewalk", SceneClass.SIDEWALK),
        ("curb", SceneClass.CURB),
    ):
        if geo[name].size:
            out.append(geo[name].mesh(f"city_{name}", mats[name], cls, next(ids), False))
    return out


def _curbs(geo: _Geo, kinds, xs, ys, i: int, j: int, c: float) -> None:
    """Curb faces around road cell (i, j) where it meets a raised cell, facing the road."""
    sx, sy = xs[i], ys[j]
    edges = (  # (neighbour, edge start, edge end, normal into the road)
        ((i - 1, j), (sx.a, sy.b), (sx.a, sy.a), (1, 0, 0)),
        ((i + 1, j), (sx.b, sy.a), (sx.b, sy.b), (-1, 0, 0)),
        ((i, j - 1), (sx.a, sy.a), (sx.b, sy.a), (0, 1, 0)),
        ((i, j + 1), (sx.b, sy.b), (sx.a, sy.b), (0, -1, 0)),
    )
    for (ni, nj), p, q, normal in edges:
        if not (0 <= ni < len(xs) and 0 <= nj < len(ys)) or kinds[ni][nj] == "road":
            continue
        # seen from the road: p -> q runs left to right, so (p, q, q up, p up) is CCW
        corners = np.array([[*q, -c], [*p, -c], [*p, 0.0], [*q, 0.0]])
        geo.add(*_quad(corners, normal))


def _markings(xs, ys, spec, mat, iid) -> SceneMesh | None:
    """Dashed centre lines of every road, stopping short of the crossings."""
    geo, z, half = _Geo(), -spec.curb_height + MARKING_LIFT, 0.06
    dash, gap = 3.0, 5.0
    for along, across in ((xs, ys), (ys, xs)):  # roads that are spans of ``across``
        crossings = [(s.a - 1.0, s.b + 1.0) for s in along if s.kind == "road"]
        for road in (s for s in across if s.kind == "road"):
            mid = (road.a + road.b) / 2
            start = along[0].a + 0.5
            while start + dash < along[-1].b:
                a, b = start, start + dash
                start += dash + gap
                if any(a < hi and b > lo for lo, hi in crossings):
                    continue
                if across is xs:  # a road along y at x = mid
                    quad = [[mid - half, a, z], [mid + half, a, z], [mid + half, b, z]]
                    quad.append([mid - half, b, z])
                else:
                    quad = [[a, mid - half, z], [b, mid - half, z], [b, mid + half, z]]
                    quad.append([a, mid + half, z])
                geo.add(*_quad(np.array(quad), _UP))
    if not geo.size:
        return None
    return geo.mesh("city_lane_markings", mat, SceneClass.ROAD_MARKING, iid, False)


@dataclass(frozen=True)
class _Strip:
    """A sidewalk along one side of a block: curb line from ``start`` along ``along``;
    ``inward`` points from the curb into the sidewalk."""

    start: np.ndarray
    along: np.ndarray
    inward: np.ndarray
    length: float
    inspected: bool  # a sidewalk of the inspected building's block

    def at(self, s: float, offset: float) -> np.ndarray:
        return self.start + s * self.along + offset * self.inward


def _blocks(xs, ys):
    """Yield (x span, y span) of every lot cell that is a block."""
    for sx in xs:
        for sy in ys:
            if sx.kind == "lot" and sy.kind == "lot":
                yield sx, sy


def _strips(xs, ys, sw: float) -> list[_Strip]:
    out = []
    for sx, sy in _blocks(xs, ys):
        own = sx.block == 0 and sy.block == 0
        for along, inward, p0, length in (
            ((1, 0), (0, 1), (sx.a, sy.a - sw), sx.b - sx.a),  # south side
            ((-1, 0), (0, -1), (sx.b, sy.b + sw), sx.b - sx.a),  # north side
            ((0, -1), (1, 0), (sx.a - sw, sy.b), sy.b - sy.a),  # west side
            ((0, 1), (-1, 0), (sx.b + sw, sy.a), sy.b - sy.a),  # east side
        ):
            p = np.array([*p0, 0.0])
            out.append(_Strip(p, np.array([*along, 0.0]), np.array([*inward, 0.0]), length, own))
    return out


# -- materials -------------------------------------------------------------------------
def _wall_tile(rng: np.random.Generator) -> np.ndarray:
    """(64, 64, 3) uint8 sRGB: one bay of one story of a neighbour's wall (the windows
    are geometry): light render with a faint mottle, and a floor band at the slab line
    (the bottom rows, v = 0); multiplied by the facade colour. Row 0 is the top (v = 1)."""
    mottle = cv2.resize(rng.normal(0.0, 1.0, (6, 6)), (64, 64), interpolation=cv2.INTER_CUBIC)
    img = np.clip(236 + 3 * mottle, 0, 255)[..., None].repeat(3, axis=2)
    img[58:64] = 212  # floor band
    img[57:58] = 196  # its shadow line
    return img.astype(np.uint8)


def _window_tile() -> np.ndarray:
    """(64, 64, 3) uint8 sRGB: a window seen in its opening, frame, transom and glass;
    mapped once over every opening of a neighbour. Row 0 is the top (v = 1)."""
    img = np.full((64, 64, 3), 205, np.uint8)  # frame
    img[4:60, 4:60] = (48, 56, 66)  # glass
    img[22:25, 4:60] = 205  # transom
    img[25:60, 30:34] = 205  # mullion
    return img


def _leaf_tile(rng: np.random.Generator) -> np.ndarray:
    """(64, 64, 3) uint8 sRGB: clusters of leaves, light and dark, and gaps of shade
    between them; multiplied by the crown colour, about 1 m per repeat."""
    clumps = np.kron(rng.random((16, 16)), np.ones((4, 4)))
    leaves = rng.random((64, 64))
    tone = 0.55 * clumps + 0.45 * leaves
    value = np.where(tone < 0.32, 95, 150 + 105 * tone)  # gaps read as shade
    tint = np.stack([value * 0.96, value, value * 0.9], axis=2)
    return np.clip(tint, 0, 255).astype(np.uint8)


def _materials(spec: CitySpec, rng: np.random.Generator) -> dict:
    lin = hex_to_linear_rgba
    wall = _wall_tile(rng)
    return {
        "ground": Material("city_ground", lin(spec.ground_colour), 0.95),
        "road": Material("city_asphalt", lin(spec.road_colour), 0.9),
        "marking": Material("city_marking", lin(spec.marking_colour), 0.7),
        "sidewalk": Material("city_sidewalk", lin(spec.sidewalk_colour), 0.85),
        "curb": Material("city_curb", lin(spec.curb_colour), 0.85),
        "facades": [
            Material(f"city_facade_{k}", lin(c), 0.9, base_color_map=wall)
            for k, c in enumerate(spec.neighbour_colours)
        ],
        "windows": Material(
            "city_windows", (1.0, 1.0, 1.0, 1.0), 0.25, base_color_map=_window_tile()
        ),
        "roof": Material("city_roof", lin(spec.roof_colour), 0.9),
        "trunk": Material("city_trunk", lin(spec.trunk_colour), 0.9),
        "crown": Material(
            "city_crown", lin(spec.crown_colour), 0.85, base_color_map=_leaf_tile(rng)
        ),
        "pole": Material("city_pole", lin(spec.pole_colour), 0.5, 0.8),
        "cable": Material("city_cable", lin(spec.cable_colour), 0.6),
        "cars": [
            Material(f"city_car_{k}", lin(c), 0.35, 0.3) for k, c in enumerate(spec.car_colours)
        ],
        "car_glass": Material("city_car_glass", (0.015, 0.018, 0.022, 1.0), 0.08),
        "tyre": Material("city_car_tyre", (0.025, 0.025, 0.027, 1.0), 0.85),
    }


# -- objects ---------------------------------------------------------------------------
class _Builder:
    """Collects meshes and obstacle boxes; rejects objects that would collide."""

    def __init__(self, bounds: np.ndarray, spec: CitySpec, mats: dict) -> None:
        self.spec, self.mats = spec, mats
        self.keep_out = np.stack([bounds[0] - CLEARANCE, bounds[1] + CLEARANCE])
        self.centre = bounds.mean(axis=0)
        self.ids = count(FIRST_INSTANCE_ID)
        self.meshes: list[SceneMesh] = []
        self.boxes: list[np.ndarray] = []

    def free(self, boxes: list[tuple[np.ndarray, np.ndarray]]) -> bool:
        held = np.array(self.boxes).reshape(-1, 2, 3)
        return not any(
            _overlaps(lo, hi, self.keep_out[None]) or _overlaps(lo, hi, held) for lo, hi in boxes
        )

    def shadow(self, lo, hi) -> bool:
        d = np.maximum(np.maximum(lo[:2] - self.centre[:2], self.centre[:2] - hi[:2]), 0)
        return float(np.linalg.norm(d)) <= self.spec.shadow_radius

    def place(self, name: str, parts: list, boxes: list, cls: SceneClass) -> bool:
        """Add one object: ``parts`` are (geo, material); ``boxes`` its (lo, hi) boxes."""
        if not self.free(boxes):
            return False
        lo = np.min([b[0] for b in boxes], axis=0)
        hi = np.max([b[1] for b in boxes], axis=0)
        iid, shadow = next(self.ids), self.shadow(lo, hi)
        for k, (geo, mat) in enumerate(parts):
            self.meshes.append(geo.mesh(f"{name}_{iid}_{k}", mat, cls, iid, shadow))
        self.boxes += [np.stack([np.asarray(b[0], float), np.asarray(b[1], float)]) for b in boxes]
        return True


REVEAL = 0.14  # m: windows of the neighbours sit this far behind their facade
SILL = (0.06, 0.05, 0.05)  # m: a sill's projection, thickness and overhang at each end
SILL_STEP = 0.01  # m: a sill's top below the window's reveal
EAVE = (0.18, 0.3)  # m: the roof slab's overhang and thickness (it reads as a cornice)


@dataclass(frozen=True)
class _Openings:
    """A neighbour's windows, as fractions of a bay (width) and of a story (height, sill)."""

    width: float
    height: float
    sill: float


def _facade(
    walls: _Geo, glass: _Geo, p0, t, out, length, stories, story_h, bay, win: _Openings | None
) -> None:
    """One facade from ``p0`` (bottom left seen from outside) along ``t``, facing ``out``:
    a wall with a recessed window per bay and story (reveals, glass at the back, a sill
    projecting below), or a blank wall with ``win`` None; facade UVs: bays along u
    (offset by 1), stories along v."""
    bays = max(1, round(length / bay))
    bw = length / bays

    def at(x, y, z):
        return p0 + np.multiply.outer(x, t) + np.multiply.outer(y, out) + np.multiply.outer(z, _UP)

    def wall(x0, x1, z0, z1, y=0.0, normal=out, uv=None):
        corners = at(np.array([x0, x1, x1, x0]), y, np.array([z0, z0, z1, z1]))
        if uv is None:
            uv = np.stack(
                [1 + np.array([x0, x1, x1, x0]) / bw, np.array([z0, z0, z1, z1]) / story_h], 1
            )
        walls.add(*_facing(corners, normal), uv)

    if win is None:  # a party wall
        wall(0.0, length, 0.0, stories * story_h)
        return
    ww, wh = win.width * bw, win.height * story_h
    xs = bw * (np.arange(bays) + 0.5)
    lefts, rights = xs - ww / 2, xs + ww / 2
    d, (sp, st, so) = REVEAL, SILL
    for k in range(stories):
        z0 = k * story_h
        zb, zt = z0 + win.sill * story_h, z0 + win.sill * story_h + wh
        wall(0.0, length, z0, zb)
        wall(0.0, length, zt, z0 + story_h)
        edges = [0.0, *np.ravel(np.stack([lefts, rights], 1)).tolist(), length]
        for x0, x1 in zip(edges[0::2], edges[1::2], strict=True):
            wall(x0, x1, zb, zt)
        for xl, xr in zip(lefts, rights, strict=True):
            rim = np.array([[1 + xl / bw, zb / story_h]] * 4)  # reveals: the wall's colour
            # glass at the back, the four reveals between it and the facade
            corners = at(np.array([xl, xr, xr, xl]), -d, np.array([zb, zb, zt, zt]))
            glass.add(*_facing(corners, out), np.array([[0, 0], [1, 0], [1, 1], [0, 1]]))
            for x, normal in ((xl, t), (xr, -t)):
                corners = at(np.full(4, x), np.array([0, -d, -d, 0]), np.array([zb, zb, zt, zt]))
                walls.add(*_facing(corners, normal), rim)
            for z, normal in ((zb, _UP), (zt, -_UP)):
                corners = at(np.array([xl, xr, xr, xl]), np.array([0, 0, -d, -d]), np.full(4, z))
                walls.add(*_facing(corners, normal), rim)
            # the sill: top, front, underside and both ends, in the floor band's colour
            band = np.array([[1 + xl / bw, 0.02]] * 4)
            x0, x1 = xl - so, xr + so
            # a drip step below the reveal's floor: coplanar with it, the sill's top would
            # meet it along the facade in a T-junction, where both cover a pixel (a tie)
            zs_ = zb - SILL_STEP
            for ys, zs, normal in (
                ((0, 0, sp, sp), (zs_, zs_, zs_, zs_), _UP),
                ((sp, sp, sp, sp), (zs_ - st, zs_ - st, zs_, zs_), out),
                ((0, 0, sp, sp), (zs_ - st,) * 4, -_UP),
            ):
                corners = at(np.array([x0, x1, x1, x0]), np.array(ys), np.array(zs))
                walls.add(*_facing(corners, normal), band)
            for x, normal in ((x0, -t), (x1, t)):
                corners = at(
                    np.full(4, x),
                    np.array([0, sp, sp, 0]),
                    np.array([zs_ - st, zs_ - st, zs_, zs_]),
                )
                walls.add(*_facing(corners, normal), band)


def _neighbour_geo(
    lo, hi, story_h: float, bay: float, win: _Openings, party: tuple[bool, ...] = (False,) * 4
) -> tuple[_Geo, ...]:
    """Walls (with recessed windows and sills; blank where ``party`` says the south, east,
    north or west wall faces the next house of the block), their glass, and the roof
    slab whose overhang reads as a cornice."""
    walls, glass, roof = _Geo(), _Geo(), _Geo()
    stories = max(1, round((hi[2] - lo[2]) / story_h))
    (x0, y0, _), (x1, y1, _) = lo, hi
    for blank, (p0, t, out, length) in zip(
        party,
        (  # seen from outside, left to right
            ((x0, y0), (1, 0), (0, -1), x1 - x0),
            ((x1, y0), (0, 1), (1, 0), y1 - y0),
            ((x1, y1), (-1, 0), (0, 1), x1 - x0),
            ((x0, y1), (0, -1), (-1, 0), y1 - y0),
        ),
        strict=True,
    ):
        p, tt, oo = np.array([*p0, lo[2]]), np.array([*t, 0.0]), np.array([*out, 0.0])
        face = None if blank else win
        _facade(walls, glass, p, tt, oo, float(length), stories, story_h, bay, face)
    ov, th = EAVE
    roof.add(*box(lo + np.array([-ov, -ov, hi[2] - lo[2]]), hi + np.array([ov, ov, th])))
    return walls, glass, roof


def _neighbours(b: _Builder, xs, ys, rng: np.random.Generator) -> None:
    spec = b.spec
    for sx, sy in _blocks(xs, ys):
        if sx.block == 0 and sy.block == 0:
            continue
        nx = max(1, round((sx.b - sx.a) / spec.parcel_size))
        ny = max(1, round((sy.b - sy.a) / spec.parcel_size))
        px, py = (sx.b - sx.a) / nx, (sy.b - sy.a) / ny
        inner = {(p, q) for p in range(1, nx - 1) for q in range(1, ny - 1)}
        for p in range(nx):
            for q in range(ny):
                if (p, q) in inner:
                    continue  # inside the block: never seen
                # a wall facing the next parcel along the block's edge is a party wall
                party = tuple(
                    0 <= p + dp < nx and 0 <= q + dq < ny and (p + dp, q + dq) not in inner
                    for dp, dq in ((0, -1), (1, 0), (0, 1), (-1, 0))
                )
                if rng.random() >= spec.neighbour_probability:
                    continue
                gap = rng.uniform(spec.neighbour_gap[0], spec.neighbour_gap[1], size=4)
                stories = int(
                    rng.integers(spec.neighbour_stories[0], spec.neighbour_stories[1] + 1)
                )
                lo_h, hi_h = spec.neighbour_story_height
                story_h = float(rng.uniform(lo_h, hi_h))
                colour = int(rng.integers(len(b.mats["facades"])))
                w, h = rng.uniform(0.3, 0.55), rng.uniform(0.38, 0.5)
                win = _Openings(float(w), float(h), float(rng.uniform(0.28, 0.92 - h)))
                lo = np.array([sx.a + p * px + gap[0], sy.a + q * py + gap[1], 0.0])
                hi = np.array([sx.a + (p + 1) * px - gap[2], sy.a + (q + 1) * py - gap[3], 0.0])
                hi[2] = stories * story_h
                walls, glass, roof = _neighbour_geo(
                    lo, hi, story_h, spec.neighbour_bay_width, win, party
                )
                parts = [
                    (walls, b.mats["facades"][colour]),
                    (glass, b.mats["windows"]),
                    (roof, b.mats["roof"]),
                ]
                ov, th = EAVE
                whole = (lo - [ov, ov, 0.0], hi + np.array([ov, ov, th]))
                b.place("neighbour", parts, [whole], SceneClass.NEIGHBOUR)


def _tree(b: _Builder, base: np.ndarray, rng: np.random.Generator) -> None:
    """A street tree: a tapered trunk forking into two or three branches, and a crown of
    three or four overlapping, irregular leafy lobes around the branch tips."""
    height = float(rng.uniform(b.spec.tree_height[0], b.spec.tree_height[1]))
    trunk_h = max(1.8, 0.35 * height)
    r_trunk = float(rng.uniform(0.1, 0.17))
    r_xy = float(np.clip(rng.uniform(0.3, 0.45) * height, 1.0, 3.0))
    bottom = trunk_h + 0.2
    r_z = (height - bottom) / 2
    centre = base + _up(bottom + r_z)
    trunk, crown = _Geo(), _Geo()
    fork = base + _up(trunk_h)
    trunk.add(*_frustum(base, fork + _up(0.15), r_trunk, 0.75 * r_trunk, 6))
    lobes = [(centre + _up(0.15 * r_z), 0.75 * r_xy)]
    n_branch = int(rng.integers(2, 4))
    turn = float(rng.uniform(0, 2 * np.pi))
    for k in range(n_branch):
        ang = turn + 2 * np.pi * (k + rng.uniform(-0.15, 0.15)) / n_branch
        reach = rng.uniform(0.35, 0.55) * r_xy
        tip = centre + np.array(
            [reach * np.cos(ang), reach * np.sin(ang), rng.uniform(-0.3, 0.2) * r_z]
        )
        trunk.add(*_frustum(fork, tip, 0.6 * r_trunk, 0.3 * r_trunk, 5))
        lobes.append((tip, float(rng.uniform(0.5, 0.65) * r_xy)))
    for c, r in lobes:
        v, n, f = _lobe(c, r, float(np.clip(r_z / r_xy, 0.6, 1.0)), rng)
        crown.add(v, n, f, np.stack([v[:, 0] + 0.5 * v[:, 1], v[:, 2] - 0.5 * v[:, 1]], 1))
    # the hexagonal trunk lies inside its circle's square; the crown's box holds the
    # branches (their tips are lobe centres)
    leaves = np.concatenate(crown.v)
    boxes = [
        (base - [r_trunk, r_trunk, 0.0], base + np.array([r_trunk, r_trunk, trunk_h + 0.15])),
        (leaves.min(axis=0), leaves.max(axis=0)),
    ]
    parts = [(trunk, b.mats["trunk"]), (crown, b.mats["crown"])]
    b.place("tree", parts, boxes, SceneClass.TREE)


def _pole(b: _Builder, strip: _Strip, s: float) -> np.ndarray | None:
    """A light pole with an arm over the road; returns its top (cables hang there)."""
    h, r = b.spec.pole_height, 0.08
    base = strip.at(s, 0.5)
    geo = _Geo()
    geo.add(*cylinder(base, base + _up(h), r, sides=8))
    out = -strip.inward * 1.8  # the arm reaches over the road
    corners = np.stack([base + _up(h - 0.12), base + out + _up(h)])
    arm = (corners.min(0) - 0.04, corners.max(0) + 0.04)
    lamp = base + out
    head = (lamp + np.array([-0.25, -0.25, h - 0.15]), lamp + np.array([0.25, 0.25, h + 0.05]))
    for lo, hi in (arm, head):
        geo.add(*box(lo, hi))
    shaft = (base - [r, r, 0.0], base + np.array([r, r, h]))
    if b.place("pole", [(geo, b.mats["pole"])], [shaft, arm, head], SceneClass.POLE):
        return base + _up(h)
    return None


def _cable(b: _Builder, p: np.ndarray, q: np.ndarray, segments: int = 8) -> None:
    """Two sagging wires from pole top ``p`` to ``q`` as thin triangular prisms."""
    geo = _Geo()
    for drop in (0.3, 0.8):
        t = np.linspace(0.0, 1.0, segments + 1)[:, None]
        pts = p + t * (q - p) - [0.0, 0.0, drop]
        pts[:, 2] -= 4 * b.spec.cable_sag * (t * (1 - t))[:, 0]
        geo.add(*tube(pts, 0.012))
    pts = np.concatenate(geo.v)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    iid = next(b.ids)
    b.meshes.append(
        geo.mesh(f"cable_{iid}", b.mats["cable"], SceneClass.CABLE, iid, b.shadow(lo, hi))
    )


def _car(b: _Builder, strip: _Strip, s: float, rng: np.random.Generator) -> None:
    """A parked car in the parking lane next to the curb, body along the curb: a lower
    body with sloped bonnet and boot, a tapered glass cabin under a roof in the body
    colour, four tyres; either way round."""
    z0 = -b.spec.curb_height
    centre = strip.at(s, -1.1) + _up(z0)
    length, width = float(rng.uniform(3.8, 4.6)), float(rng.uniform(1.65, 1.85))
    roof_h = float(rng.uniform(1.38, 1.55))
    d = strip.along * (1.0 if rng.random() < 0.5 else -1.0)  # the front
    m = np.cross(_UP, d)

    def at(x, y, z) -> np.ndarray:  # car frame: x forward, y left, z up
        return (
            centre + np.multiply.outer(x, d) + np.multiply.outer(y, m) + np.multiply.outer(z, _UP)
        )

    h, L = length / 2, length
    body_geo, glass, tyres = _Geo(), _Geo(), _Geo()
    side = [
        (-h, 0.3),
        (h, 0.3),
        (h, 0.62),
        (h - 0.12, 0.8),
        (0.17 * L, 0.92),
        (-0.33 * L, 0.95),
        (-h + 0.05, 0.88),
        (-h, 0.7),
    ]  # bonnet in front, boot behind: convex
    profile = at(np.array([p[0] for p in side]), 0.0, np.array([p[1] for p in side]))
    body_geo.add(*_prism(profile, m, width))
    # the cabin: glass all round, narrower and shorter at the roof
    zb, zt, wb, wt = 0.9, roof_h - 0.04, width * 0.9, width * 0.76
    xb, xt = (-0.34 * L, 0.2 * L), (-0.24 * L, 0.0)
    cabin = np.concatenate(
        [
            at(
                np.array([xb[0], xb[1], xb[1], xb[0]]),
                np.array([-wb, -wb, wb, wb]) / 2,
                np.full(4, zb),
            ),
            at(
                np.array([xt[0], xt[1], xt[1], xt[0]]),
                np.array([-wt, -wt, wt, wt]) / 2,
                np.full(4, zt),
            ),
        ]
    )
    glass.add(
        *_convex(
            cabin,
            [[0, 1, 2, 3], [4, 5, 6, 7], [0, 1, 5, 4], [1, 2, 6, 5], [2, 3, 7, 6], [3, 0, 4, 7]],
        )
    )
    top = (xt[0] - 0.04, xt[1] + 0.04)
    corners = at(
        np.array([top[0], top[1]]),
        np.array([-wt / 2 - 0.03, wt / 2 + 0.03]),
        np.array([zt - 0.02, roof_h]),
    )
    body_geo.add(*box(corners.min(axis=0), corners.max(axis=0)))
    r = 0.31
    zc = r * np.cos(np.pi / 10)  # a decagon's lowest edge on the road
    for x in (-0.31 * L, 0.31 * L):
        for sgn in (-1.0, 1.0):
            inner = at(x, sgn * (width / 2 - 0.22), zc)
            outer = at(x, sgn * (width / 2 + 0.005), zc)
            tyres.add(*cylinder(inner, outer, r, sides=10))
    pts = np.concatenate([*body_geo.v, *tyres.v])
    parts = [
        (body_geo, b.mats["cars"][int(rng.integers(len(b.mats["cars"])))]),
        (glass, b.mats["car_glass"]),
        (tyres, b.mats["tyre"]),
    ]
    b.place("car", parts, [(pts.min(axis=0), pts.max(axis=0))], SceneClass.VEHICLE)


def _street_furniture(b: _Builder, strips: list[_Strip], rng: np.random.Generator) -> None:
    spec = b.spec
    for strip in strips:
        if strip.inspected:
            continue  # nothing between the inspected building and its street
        n = int((strip.length - 2.0) // spec.pole_spacing) + 1
        first = (strip.length - (n - 1) * spec.pole_spacing) / 2
        poles = [first + k * spec.pole_spacing for k in range(n)]
        tops = [_pole(b, strip, s) for s in poles]
        if spec.cables:
            for p, q in pairwise(tops):
                if p is not None and q is not None:
                    _cable(b, p, q)
        offset = min(1.2, spec.sidewalk_width / 2)
        s = spec.tree_spacing / 2
        while s < strip.length - 1.0:
            if min(abs(s - x) for x in poles) > 2.0 and rng.random() < spec.tree_probability:
                _tree(b, strip.at(s, offset), rng)
            s += spec.tree_spacing


def _parked_cars(b: _Builder, strips: list[_Strip], rng: np.random.Generator) -> None:
    if b.spec.street_width < 5.0:
        return  # no room for a parking lane
    for strip in strips:
        s = 3.0
        while s < strip.length - 3.0:
            if rng.random() < b.spec.car_probability:
                _car(b, strip, s, rng)
            s += b.spec.car_spacing


def city(bounds: np.ndarray, spec: CitySpec, rng: np.random.Generator) -> City:
    """The city context around a building whose (2, 3) min/max box is ``bounds``
    (standing on z = 0). It replaces the plain ground plane; with ``spec.enabled`` False
    it is empty and the caller keeps its ground plane. Same spec and rng state, same
    arrays."""
    if not spec.enabled:
        return City(())
    bounds = np.asarray(bounds, float)
    centre = bounds.mean(axis=0)
    xs = _spans(bounds[0, 0], bounds[1, 0], centre[0], spec)
    ys = _spans(bounds[0, 1], bounds[1, 1], centre[1], spec)
    mats = _materials(spec, rng)
    b = _Builder(bounds, spec, mats)
    b.meshes += _ground_meshes(xs, ys, spec, mats, b.ids)
    marks = _markings(xs, ys, spec, mats["marking"], next(b.ids))
    if marks is not None:
        b.meshes.append(marks)
    strips = _strips(xs, ys, spec.sidewalk_width)
    _neighbours(b, xs, ys, rng)
    _street_furniture(b, strips, rng)
    _parked_cars(b, strips, rng)
    return City(tuple(b.meshes), np.array(b.boxes, float).reshape(-1, 2, 3))
