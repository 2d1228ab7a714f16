"""Frame members (columns and beams): their FE fields, bar layout and damage sheets.

FE fields. A perimeter column or beam is part of the local FE model of every infill
wall it confines (``rastergen.structure.panel``: the members' end-region fields,
``PanelFields.members``). Each such region is a ``MemberField``: a field over a rectangle
of the wall's panel frame, a vertical plane in the world. A texel of any face of the
member is projected onto that plane and samples the field there (bilinear, clamped to
the rectangle): a face parallel to the plane sees the in-plane field, a face
perpendicular to it sees the field of the member's edge on its side, carried across the
face (plane stress: the field is uniform through the thickness). Each face takes the
fields of the planes most nearly parallel to it; where two walls frame the same member
in the same plane (a column between two bays) the larger value wins.

Interior members (the frames without infill have no local FE model) borrow the fields
of the nearest perimeter member of the same class, story and axis, translated to their
own position: an approximation, documented, for members an exterior survey never sees.

Bars. The bar layout is the FE model's (``rastergen.structure.sections``): Eq. 4-5's
steel per face as ``bar_row`` bars with centres at the cover from the face, ties of
``tie_diameter`` at the Eq. 6 spacing wrapped outside them. A column carries the bars
of both bending directions (each pair of opposite faces its own row), a beam its top
and bottom rows. Behind a face lie the bars of its own row: a texel is over a bar when
it lies within the bar's radius of its centre line (at least half a texel), and the
steel surface is ``cover - sqrt(r^2 - x^2)`` deep there; ties cross the face
perpendicular to the member axis, their outer surface ``cover - d_b/2 - d_t`` deep.
End faces (a column's top and bottom, a beam's ends) meet other members: no steel is
drawn there.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from rastergen.damage.masks import Steel
from rastergen.geometry import Building, Component
from rastergen.geometry.mesh import Chart, texel_count
from rastergen.labels import ComponentClass
from rastergen.structure.components import WallType
from rastergen.structure.panel import fields_at_drift
from rastergen.structure.sections import bar_row, reinforce, tie_diameter

C = ComponentClass


@dataclass(frozen=True)
class MemberField:
    """FE fields (d+, d-, eps_p) of one member region over ``rect`` = (a0, a1, b0, b1) of
    a wall's panel frame (``origin``, ``u``, ``v``), at the analysed drift levels."""

    origin: np.ndarray  # (3,)
    u: np.ndarray  # (3,) unit
    v: np.ndarray  # (3,) unit
    rect: tuple[float, float, float, float]
    drifts: tuple[float, ...]
    data: np.ndarray  # (levels, 3, ny, nx), row 0 at b1
    mesh_m: float  # FE element size of the panel it came from

    @property
    def normal(self) -> np.ndarray:
        return np.cross(self.u, self.v)

    def moved(self, delta: np.ndarray) -> MemberField:
        return MemberField(
            self.origin + delta, self.u, self.v, self.rect, self.drifts, self.data, self.mesh_m
        )

    def on_chart(
        self, chart: Chart, shape: tuple[int, int], texel_m: float, drift: float
    ) -> np.ndarray:
        """(3, H, W) float32: the fields at ``drift`` sampled at the texel centres of
        ``chart`` (``shape`` texels, row 0 at the chart's top)."""
        fields = fields_at_drift(self.drifts, (self.data,), drift)[0]
        a0, a1, b0, b1 = self.rect
        ny, nx = fields.shape[1:]
        h = shape[0]

        def src(col: float, row: float) -> tuple[float, float]:
            p = chart.world_point((col + 0.5) * texel_m, (h - row - 0.5) * texel_m)
            a, b = np.dot(p - self.origin, self.u), np.dot(p - self.origin, self.v)
            return (a - a0) / (a1 - a0) * nx - 0.5, (b1 - b) / (b1 - b0) * ny - 0.5

        x0, y0 = src(0, 0)
        x1, y1 = src(1, 0)
        x2, y2 = src(0, 1)
        m = np.array([[x1 - x0, x2 - x0, x0], [y1 - y0, y2 - y0, y0]])  # dst -> src
        return np.stack(
            [
                cv2.warpAffine(
                    f,
                    m,
                    (shape[1], shape[0]),
                    flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                    borderMode=cv2.BORDER_REPLICATE,
                )
                for f in fields.astype(np.float32)
            ]
        )


def _bounds(comp: Component) -> np.ndarray:
    v = comp.mesh.vertices
    return np.stack([v.min(axis=0), v.max(axis=0)])


def _centre(comp: Component) -> np.ndarray:
    return _bounds(comp).mean(axis=0)


def member_fields(building: Building, wall_types: list[WallType]) -> dict[str, list[MemberField]]:
    """The FE fields of every column and beam (see the module docstring)."""
    spec = building.spec
    type_of = {w: t for t in wall_types for w in t.walls}
    members = building.of_class(C.COLUMN) + building.of_class(C.BEAM)
    centre = {m.name: _centre(m) for m in members}
    out: dict[str, list[MemberField]] = {m.name: [] for m in members}
    for wall in building.of_class(C.WALL):
        t = type_of.get(wall.name)
        if t is None or not t.fields.drifts:
            continue
        p = wall.panel
        origin, u, v = (np.asarray(x, float) for x in (p.origin, p.u, p.v))
        c, d, W, H = t.panel.column_width, t.panel.beam_depth, p.width, p.height
        regions = {
            "column_left": ((-c, 0.0, 0.0, H + d), C.COLUMN, -c / 2, H / 2),
            "column_right": ((W, W + c, 0.0, H + d), C.COLUMN, W + c / 2, H / 2),
            "beam": ((-c, W + c, H, H + d), C.BEAM, W / 2, H + (d - spec.slab_thickness) / 2),
        }
        axis = "x" if wall.facade in ("south", "north") else "y"
        for name, (rect, cls, a, b) in regions.items():
            point = origin + a * u + b * v
            candidates = [
                m
                for m in members
                if m.cls == cls and m.story == wall.story and (cls == C.COLUMN or m.axis == axis)
            ]
            if not candidates:
                continue
            best = min(candidates, key=lambda m: float(np.linalg.norm(centre[m.name] - point)))
            lo, hi = _bounds(best)
            if not np.all((point >= lo - 0.5) & (point <= hi + 0.5)):
                continue  # no member where the FE model has one: geometry and FE disagree
            out[best.name].append(
                MemberField(
                    origin, u, v, rect, t.fields.drifts, t.fields.members[name], t.panel.mesh_m
                )
            )
    framed = [m for m in members if out[m.name]]
    for m in members:
        if out[m.name]:
            continue
        peers = [
            f for f in framed if f.cls == m.cls and f.story == m.story and f.axis == m.axis
        ] or [f for f in framed if f.cls == m.cls and f.axis == m.axis]
        if not peers:
            continue
        src = min(peers, key=lambda f: float(np.linalg.norm(centre[f.name] - centre[m.name])))
        delta = centre[m.name] - centre[src.name]
        delta[2] = 0.0 if src.story == m.story else delta[2]
        out[m.name] = [f.moved(delta) for f in out[src.name]]
    return out


def member_drift(peak_drift: dict[str, list[float]], comp: Component) -> float:
    """A beam drifts with its story in its own direction; a column with the larger of
    its story's two drifts."""
    s = comp.story - 1
    if comp.cls == C.BEAM:
        assert comp.axis is not None, comp.name  # a beam runs along "x" or "y"
        return float(peak_drift[comp.axis][s])
    return float(max(peak_drift["x"][s], peak_drift["y"][s]))


def chart_shape(chart: Chart, texel_m: float) -> tuple[int, int]:
    """(rows, cols) of a chart's texture, as the atlas holds it."""
    return texel_count(chart.size[1], texel_m), texel_count(chart.size[0], texel_m)


def sheet_fields(
    comp: Component, fields: list[MemberField], drift: float
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(d+, d-, eps_p) on every chart of ``comp`` from the member fields that suit it."""
    texel_m = comp.texel_mm / 1000
    out = []
    for chart in comp.charts:
        shape = chart_shape(chart, texel_m)
        if not fields:
            z = np.zeros(shape, np.float32)
            out.append((z, z, z))
            continue
        n = chart.normal
        score = [abs(float(np.dot(n, f.normal))) for f in fields]
        best = max(score)
        chosen = [f for f, s in zip(fields, score, strict=True) if s >= best - 1e-6]
        sampled = chosen[0].on_chart(chart, shape, texel_m, drift)
        for f in chosen[1:]:
            np.maximum(sampled, f.on_chart(chart, shape, texel_m, drift), out=sampled)
        out.append(tuple(sampled))
    return out


# -- bars ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Section:
    """A member's cross-section in its own frame: ``corner`` + ``p1 e1 + p2 e2 + t axis``
    with p1 in [0, w1], p2 in [0, w2]; bars as (p1, p2, diameter); ties."""

    corner: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    axis: np.ndarray
    w1: float
    w2: float
    length: float
    cover: float
    bars: tuple[tuple[float, float, float], ...]
    tie_diameter: float
    tie_spacing: float


def member_section(building: Building, comp: Component) -> Section:
    """The section and bars of a column or beam (see the module docstring)."""
    s = building.spec
    fc, fy, cover = s.concrete.fc_mpa, s.steel.fy_mpa, s.cover
    lo, hi = _bounds(comp)
    ex, ey, ez = np.eye(3)
    if comp.cls == C.COLUMN:
        e1, e2, axis, w1, w2 = ex, ey, ez, s.column.width_x, s.column.width_y
        corner, length = lo, hi[2] - lo[2]
        designs = [(reinforce(w2, w1, cover, fc, fy), 2), (reinforce(w1, w2, cover, fc, fy), 1)]
    elif comp.cls == C.BEAM:
        along_x = comp.axis == "x"
        e1, axis = (ey, ex) if along_x else (ex, ey)
        e2, w1, w2 = ez, s.beam.width, s.beam.depth  # depth to the slab top, as the FE
        corner = lo.copy()
        length = (hi - lo)[0 if along_x else 1]
        designs = [(reinforce(w2, w1, cover, fc, fy), 2)]
    else:
        raise ValueError(f"{comp.name}: bars only in columns and beams")
    bars: dict[tuple[float, float], float] = {}
    for r, normal in designs:
        across, depth = (w1, w2) if normal == 2 else (w2, w1)
        row = bar_row(r.area_per_face, across, cover)
        for q in row.positions:
            for side in (cover, depth - cover):
                key = (round(float(q), 6), round(side, 6))
                key = key if normal == 2 else key[::-1]
                bars[key] = max(bars.get(key, 0.0), row.diameter)
    return Section(
        corner,
        e1,
        e2,
        axis,
        w1,
        w2,
        float(length),
        cover,
        tuple((p1, p2, d) for (p1, p2), d in sorted(bars.items())),
        max(tie_diameter(r.tie_area) for r, _ in designs),
        min(r.tie_spacing for r, _ in designs),
    )


@dataclass(frozen=True)
class FaceFrame:
    """Section coordinates of a side face's texels: ``lateral`` across the member and
    ``t`` along its axis, each a profile along one side of the chart (``lateral_cols``:
    lateral varies along the columns, t along the rows; else the other way round)."""

    lateral: np.ndarray
    t: np.ndarray
    lateral_cols: bool
    e_face: np.ndarray  # section axis normal to the face
    e_lat: np.ndarray  # section axis across the face
    sign: float  # the face's outward normal along e_face
    face: float  # the face's coordinate along e_face
    own: int  # index of e_face's coordinate in a bar tuple (p1, p2, d)

    def visible_bars(self, section: Section) -> list[tuple[float, float, float]]:
        """(p1, p2, diameter) of the bars of this face's own row (centres at the cover)."""
        return [
            bar
            for bar in section.bars
            if abs((self.face - bar[self.own]) * self.sign - section.cover) <= 1e-4
        ]


def face_frame(
    section: Section, chart: Chart, shape: tuple[int, int], texel_m: float
) -> FaceFrame | None:
    """The section frame of a side face's texels; None for an end face."""
    h, w = shape
    n = np.asarray(chart.normal)
    if abs(float(np.dot(n, section.axis))) > 0.5:
        return None
    u, v = np.asarray(chart.u), np.asarray(chart.v)
    base = np.asarray(chart.origin) - section.corner
    a = (np.arange(w) + 0.5) * texel_m  # along u, per column
    b = (h - np.arange(h) - 0.5) * texel_m  # along v, per row
    if abs(float(np.dot(n, section.e1))) > 0.5:  # a face across p1: its bars at p1 = cover
        e_face, e_lat, own = section.e1, section.e2, 0
    else:
        e_face, e_lat, own = section.e2, section.e1, 1

    def profile(e: np.ndarray) -> tuple[np.ndarray, bool]:
        """A section coordinate along the chart's columns (True) or rows (False)."""
        along_u = abs(float(np.dot(u, e))) > 0.5
        return float(np.dot(base, e)) + (a * np.dot(u, e) if along_u else b * np.dot(v, e)), along_u

    lateral, lat_cols = profile(e_lat)
    t, _ = profile(section.axis)
    sign = float(np.sign(np.dot(n, e_face)))
    return FaceFrame(lateral, t, lat_cols, e_face, e_lat, sign, float(np.dot(base, e_face)), own)


def chart_steel(section: Section, chart: Chart, shape: tuple[int, int], texel_m: float) -> Steel:
    """Where steel lies behind ``chart`` and how deep (see the module docstring). Charts
    of box members are axis-aligned, so every section coordinate varies along one side
    of the chart only: bars are profiles across the member, ties profiles along it."""
    frame = face_frame(section, chart, shape, texel_m)
    if frame is None:  # an end face
        return Steel(np.zeros(shape, bool), np.zeros(shape, np.float32))
    lateral, t, lat_cols, own = frame.lateral, frame.t, frame.lateral_cols, frame.own
    half = texel_m / 2
    on_bar = np.zeros(lateral.shape, bool)
    bar_depth = np.full(lateral.shape, np.inf)
    rows = []
    for bar in frame.visible_bars(section):
        r, q = bar[2] / 2, bar[1 - own]
        dist = np.abs(lateral - q)
        on = dist <= max(r, half)
        bar_depth = np.where(
            on,
            np.minimum(bar_depth, section.cover - np.sqrt(np.clip(r**2 - dist**2, 0, None))),
            bar_depth,
        )
        on_bar |= on
        rows.append((q, r))
    mask = np.zeros(shape, bool)
    depth = np.zeros(shape, np.float32)
    if not rows:
        return Steel(mask, depth)
    d_t, s = section.tie_diameter, section.tie_spacing
    lo = min(q - r for q, r in rows) - d_t
    hi = max(q + r for q, r in rows) + d_t
    d_b = max(2 * r for _, r in rows)
    centres = s / 2 + s * np.arange(int(section.length // s) + 1)
    centres = centres[centres <= section.length]
    near = (
        np.min(np.abs(t[:, None] - centres[None, :]), axis=1)
        if len(centres)
        else np.full(t.shape, np.inf)
    )
    on_tie = near <= max(d_t / 2, half)
    in_hoop = (lateral >= lo) & (lateral <= hi)
    tie_depth = section.cover - d_b / 2 - d_t
    # 2D: lateral along one chart side, the member axis along the other
    lat2 = (lambda x: x[None, :]) if lat_cols else (lambda x: x[:, None])
    ax2 = (lambda x: x[:, None]) if lat_cols else (lambda x: x[None, :])
    tie = ax2(on_tie) & lat2(in_hoop)
    mask = np.broadcast_to(lat2(on_bar), shape) | tie
    depth_m = np.where(tie, np.minimum(lat2(bar_depth), tie_depth), lat2(bar_depth))
    depth = np.where(mask, depth_m, 0).astype(np.float32) * 1000
    return Steel(np.ascontiguousarray(mask), depth)
