"""The procedural city around the inspected building ("QuakeCity", paper 3.5 and 4.1).

The inspected building stands alone on the centre block of a street grid, so that no
context stands between a facade and the street in front of it. Roads lie
``curb_height`` below the sidewalks, the lots and the building's ground floor (z = 0);
the ground is one partition of the plane into cells (ground, road, sidewalk) with curb
faces where a road cell meets another cell, out to ``ground_radius``. The blocks
around carry box-shaped neighbours with a tiled window texture; the sidewalks of those
blocks carry trees, light poles and the cables between them; the parking lanes carry
cars. Every object gets its own instance id from ``FIRST_INSTANCE_ID`` up; the
meshes of one kind share one ``Material`` so that the renderer draws them in one call.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import count, pairwise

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
def _window_tile() -> np.ndarray:
    """(64, 64, 3) uint8 sRGB: one bay of one story, a window in a light wall; multiplied
    by the facade colour. Row 0 is the top (v = 1)."""
    img = np.full((64, 64, 3), 240, np.uint8)
    img[12:46, 14:50] = 205  # frame
    img[14:44, 16:48] = (48, 56, 66)  # glass
    img[31:32, 16:48] = 205  # transom
    img[45:48, 12:52] = 225  # sill
    return img


def _materials(spec: CitySpec) -> dict:
    lin = hex_to_linear_rgba
    tile = _window_tile()
    return {
        "ground": Material("city_ground", lin(spec.ground_colour), 0.95),
        "road": Material("city_asphalt", lin(spec.road_colour), 0.9),
        "marking": Material("city_marking", lin(spec.marking_colour), 0.7),
        "sidewalk": Material("city_sidewalk", lin(spec.sidewalk_colour), 0.85),
        "curb": Material("city_curb", lin(spec.curb_colour), 0.85),
        "facades": [
            Material(f"city_facade_{k}", lin(c), 0.9, base_color_map=tile)
            for k, c in enumerate(spec.neighbour_colours)
        ],
        "roof": Material("city_roof", lin(spec.roof_colour), 0.9),
        "trunk": Material("city_trunk", lin(spec.trunk_colour), 0.9),
        "crown": Material("city_crown", lin(spec.crown_colour), 0.85),
        "pole": Material("city_pole", lin(spec.pole_colour), 0.5, 0.8),
        "cable": Material("city_cable", lin(spec.cable_colour), 0.6),
        "cars": [
            Material(f"city_car_{k}", lin(c), 0.35, 0.3) for k, c in enumerate(spec.car_colours)
        ],
        "car_dark": Material("city_car_glass_tyres", (0.02, 0.022, 0.025, 1.0), 0.3),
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


def _neighbour_geo(lo, hi, story_h: float, bay: float) -> tuple[_Geo, _Geo]:
    """Walls with facade UVs (bays along u, offset by 1 so that they never fit a texture
    page; stories along v) and the roof."""
    v, n, f = box(lo, hi)
    walls, roof = _Geo(), _Geo()
    for q in range(6):
        sl = slice(4 * q, 4 * q + 4)
        normal = n[4 * q]
        if normal[2] != 0:
            roof.add(v[sl], n[sl], f[2 * q : 2 * q + 2] - 4 * q)
            continue
        t = np.array([-normal[1], normal[0], 0.0])  # to the right, seen from outside
        along = v[sl] @ t
        length = float(along.max() - along.min())
        bays = max(1, round(length / bay))
        uv = np.stack([1.0 + (along - along.min()) / length * bays, v[sl, 2] / story_h], 1)
        walls.add(v[sl], n[sl], f[2 * q : 2 * q + 2] - 4 * q, uv)
    return walls, roof


def _neighbours(b: _Builder, xs, ys, rng: np.random.Generator) -> None:
    spec = b.spec
    for sx, sy in _blocks(xs, ys):
        if sx.block == 0 and sy.block == 0:
            continue
        nx = max(1, round((sx.b - sx.a) / spec.parcel_size))
        ny = max(1, round((sy.b - sy.a) / spec.parcel_size))
        px, py = (sx.b - sx.a) / nx, (sy.b - sy.a) / ny
        for p in range(nx):
            for q in range(ny):
                if 0 < p < nx - 1 and 0 < q < ny - 1:
                    continue  # inside the block: never seen
                if rng.random() >= spec.neighbour_probability:
                    continue
                gap = rng.uniform(spec.neighbour_gap[0], spec.neighbour_gap[1], size=4)
                stories = int(
                    rng.integers(spec.neighbour_stories[0], spec.neighbour_stories[1] + 1)
                )
                lo_h, hi_h = spec.neighbour_story_height
                story_h = float(rng.uniform(lo_h, hi_h))
                colour = int(rng.integers(len(b.mats["facades"])))
                lo = np.array([sx.a + p * px + gap[0], sy.a + q * py + gap[1], 0.0])
                hi = np.array([sx.a + (p + 1) * px - gap[2], sy.a + (q + 1) * py - gap[3], 0.0])
                hi[2] = stories * story_h
                walls, roof = _neighbour_geo(lo, hi, story_h, spec.neighbour_bay_width)
                parts = [(walls, b.mats["facades"][colour]), (roof, b.mats["roof"])]
                b.place("neighbour", parts, [(lo, hi)], SceneClass.NEIGHBOUR)


def _tree(b: _Builder, base: np.ndarray, rng: np.random.Generator) -> None:
    height = float(rng.uniform(b.spec.tree_height[0], b.spec.tree_height[1]))
    trunk_h = max(2.0, 0.4 * height)
    r_trunk = float(rng.uniform(0.1, 0.17))
    r_xy = float(np.clip(rng.uniform(0.3, 0.45) * height, 1.0, 3.0))
    bottom = trunk_h - 0.4
    r_z = (height - bottom) / 2
    centre = base + _up(bottom + r_z)
    trunk, crown = _Geo(), _Geo()
    trunk.add(*cylinder(base, base + _up(trunk_h), r_trunk, sides=6))
    crown.add(*ellipsoid(centre, (r_xy, r_xy, r_z)))
    # the hexagonal trunk lies inside its circle's square
    boxes = [
        (base - [r_trunk, r_trunk, 0.0], base + np.array([r_trunk, r_trunk, trunk_h])),
        (centre - np.array([r_xy, r_xy, r_z]), centre + np.array([r_xy, r_xy, r_z])),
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
    """A parked car in the parking lane next to the curb, body along the curb."""
    z0 = -b.spec.curb_height
    centre = strip.at(s, -1.1) + _up(z0)
    length, width = float(rng.uniform(3.8, 4.6)), float(rng.uniform(1.65, 1.85))
    d, m = np.abs(strip.along), np.abs(strip.inward)

    def part(a0: float, a1: float, w: float, z_lo: float, z_hi: float, shift: float = 0.0):
        p0 = centre + d * a0 - m * w / 2 + shift * strip.inward
        p1 = centre + d * a1 + m * w / 2 + shift * strip.inward
        lo, hi = np.minimum(p0, p1), np.maximum(p0, p1)
        return lo + _up(z_lo), hi + _up(z_hi)

    body_geo, dark = _Geo(), _Geo()
    body = part(-length / 2, length / 2, width, 0.3, 1.0)
    body_geo.add(*box(*body))
    dark.add(*box(*part(-length * 0.3, length * 0.22, width * 0.86, 1.0, 1.45)))
    for a in (-length * 0.33, length * 0.33):
        for side in (-1, 1):
            dark.add(*box(*part(a - 0.3, a + 0.3, 0.22, 0.0, 0.62, side * (width / 2 - 0.13))))
    whole = (body[0] - [0, 0, 0.3], body[1] + [0, 0, 0.45])
    parts = [
        (body_geo, b.mats["cars"][int(rng.integers(len(b.mats["cars"])))]),
        (dark, b.mats["car_dark"]),
    ]
    b.place("car", parts, [whole], SceneClass.VEHICLE)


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
    mats = _materials(spec)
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
