"""Procedural RC building geometry: a ``BuildingSpec`` becomes a ``Building`` of components.

Layout conventions are those of ``rastergen.spec.building``. Components touch
but never overlap: columns stop at the slab soffit, beams span between column
faces, walls sit between column faces, on the slab below and under the beam
above; a window frame sits inside its opening, the pane inside its frame.

Panel frames (``Component.panel``), by class:

* wall: the exterior face, origin at its bottom-left corner seen from outside,
  ``u`` along the facade to the right, ``v`` up; an FE model of the panel uses
  the same coordinates, so a point of the FE mesh lands on the same texel.
* window pane, window frame, door: their exterior face, in the same orientation.
* column: the face looking along -y; beam along x: the face looking along -y;
  beam along y: the face looking along +x; slab and balcony: the top face;
  parapet: its face looking away from the building; railing: the outward face of
  its front rail (the whole front wall for a solid railing).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, replace
from typing import TypedDict, Unpack

import numpy as np

from rastergen.geometry.conform import conform
from rastergen.geometry.mesh import (
    Chart,
    MeshBuilder,
    MeshData,
    PanelFrame,
    Rect,
    Vector,
    cross3,
    rect_minus_hole,
)
from rastergen.labels import ComponentClass
from rastergen.spec.building import FACADES, Balcony, BuildingSpec, Facade, Opening

C = ComponentClass


class _Place(TypedDict):
    """Where a component sits: the ``Component`` fields besides its class and name."""

    story: int
    grid: tuple[int, int]
    axis: str | None
    facade: Facade | None
    bay: int | None


@dataclass(frozen=True)
class Component:
    """One building component: a UV-mapped mesh with its identity and its panel frame."""

    instance_id: int  # unique in the building, >= 1 (0 = not a component)
    cls: ComponentClass
    name: str  # e.g. "wall/south/s2/b1"
    story: int  # 1 = ground story; members at the top of story s belong to story s
    grid: tuple[int, int]  # grid node (ix, iy) where the component starts
    axis: str | None  # "x", "y" (horizontal members), "z" (columns) or None
    facade: Facade | None
    bay: int | None  # bay index along the facade, or along the member's axis
    mesh: MeshData
    charts: tuple[Chart, ...]
    atlas_size: tuple[int, int]  # texture atlas (width, height) in texels
    texel_mm: float
    panel: PanelFrame
    parent: int | None = None  # instance id of the wall an opening element sits in

    @property
    def triangle_count(self) -> int:
        return len(self.mesh.faces)

    def metadata(self) -> dict:
        """Plain data describing the component (written into glTF extras)."""
        p = self.panel
        return {
            "instance_id": self.instance_id,
            "class": self.cls.key,
            "class_id": int(self.cls),
            "name": self.name,
            "story": self.story,
            "grid": list(self.grid),
            "axis": self.axis,
            "facade": self.facade,
            "bay": self.bay,
            "parent": self.parent,
            "texel_mm": self.texel_mm,
            "atlas_size": list(self.atlas_size),
            "panel": {
                "chart": p.chart,
                "origin": [round(x, 9) for x in p.origin],
                "u": list(p.u),
                "v": list(p.v),
                "width": round(p.width, 9),
                "height": round(p.height, 9),
            },
        }


@dataclass(frozen=True)
class Building:
    spec: BuildingSpec
    components: tuple[Component, ...]
    texel_mm: float

    def of_class(self, cls: ComponentClass) -> list[Component]:
        return [c for c in self.components if c.cls == cls]

    def counts(self) -> dict[str, int]:
        counts = Counter(c.cls.key for c in self.components)
        return {cls.key: counts.get(cls.key, 0) for cls in ComponentClass if cls != C.NONE}

    @property
    def triangle_count(self) -> int:
        return sum(c.triangle_count for c in self.components)

    def bounds(self) -> np.ndarray:
        """(2, 3) float64: min and max corner of all components (m)."""
        pts = np.concatenate([c.mesh.vertices for c in self.components])
        return np.stack([pts.min(axis=0), pts.max(axis=0)])


# -- facade frames ----------------------------------------------------------------

_U = {"south": (1, 0, 0), "east": (0, 1, 0), "north": (-1, 0, 0), "west": (0, -1, 0)}
_N = {"south": (0, -1, 0), "east": (1, 0, 0), "north": (0, 1, 0), "west": (-1, 0, 0)}
_Z = np.array([0.0, 0.0, 1.0])


class _Layout:
    """Plan coordinates of a spec, and the facade frames built on them."""

    def __init__(self, spec: BuildingSpec) -> None:
        self.spec = spec
        self.x, self.y, self.z = spec.x_lines, spec.y_lines, spec.levels
        cx, cy = spec.column.width_x, spec.column.width_y
        self.outer = np.array([[-cx / 2, -cy / 2], [self.x[-1] + cx / 2, self.y[-1] + cy / 2]])

    def facade_line(self, facade: Facade) -> tuple[np.ndarray, float]:
        """Grid coordinates along the facade (seen from outside, left to right) and the
        world coordinate of its grid line across the facade."""
        x, y = self.x, self.y
        return {
            "south": (x, y[0]),
            "north": (x[-1] - x[::-1], y[-1]),
            "east": (y, x[-1]),
            "west": (y[-1] - y[::-1], x[0]),
        }[facade]

    def point(self, facade: Facade, along: float, out: float, z: float) -> np.ndarray:
        """World point ``along`` metres right of the facade's first grid line (seen from
        outside), ``out`` metres outward of its grid line, at height z."""
        _, across = self.facade_line(facade)
        start = {
            "south": (self.x[0], across),
            "north": (self.x[-1], across),
            "east": (across, self.y[0]),
            "west": (across, self.y[-1]),
        }[facade]
        p = np.array([start[0], start[1], z], float)
        return p + along * np.asarray(_U[facade], float) + out * np.asarray(_N[facade], float)

    def grid_bay(self, facade: Facade, k: int) -> int:
        """Grid-order bay index of the k-th bay seen from outside, left to right."""
        n = self.spec.facade_bays(facade)
        return k if facade in ("south", "east") else n - 1 - k

    def face_offset(self, facade: Facade) -> float:
        """Distance from the facade's grid line to the outer face of its columns."""
        c = self.spec.column
        return c.width_y / 2 if facade in ("south", "north") else c.width_x / 2


class _Assembler:
    def __init__(self, spec: BuildingSpec, texel_mm: float) -> None:
        self.spec, self.texel_mm = spec, texel_mm
        self.layout = _Layout(spec)
        self.components: list[Component] = []

    def add(
        self,
        builder: MeshBuilder,
        facing: Vector | None = None,
        *,
        cls: ComponentClass,
        name: str,
        parent: int | None = None,
        **place: Unpack[_Place],
    ) -> Component:
        """Build the mesh and record the component; its panel frame is its first chart,
        or the first chart whose outward normal is ``facing``."""
        mesh, charts, atlas = builder.build()
        chart = charts[0]
        if facing is not None:
            chart = next(c for c in charts if np.allclose(c.normal, facing))
        panel = PanelFrame(chart.name, chart.origin, chart.u, chart.v, *chart.size)
        comp = Component(
            instance_id=len(self.components) + 1,
            mesh=mesh,
            charts=charts,
            atlas_size=atlas,
            texel_mm=self.texel_mm,
            panel=panel,
            cls=cls,
            name=name,
            parent=parent,
            **place,
        )
        self.components.append(comp)
        return comp

    def builder(self) -> MeshBuilder:
        return MeshBuilder(texel_m=self.texel_mm / 1000.0)

    # -- frame members -----------------------------------------------------------------
    def columns(self) -> None:
        s, (x, y, z) = self.spec, (self.layout.x, self.layout.y, self.layout.z)
        hx, hy = s.column.width_x / 2, s.column.width_y / 2
        for story in range(1, s.stories + 1):
            top = z[story] - s.slab_thickness
            for j in range(len(y)):
                for i in range(len(x)):
                    b = self.builder()
                    b.box("", (x[i] - hx, y[j] - hy, z[story - 1]), (x[i] + hx, y[j] + hy, top))
                    self.add(
                        b,
                        cls=C.COLUMN,
                        name=f"column/s{story}/x{i}y{j}",
                        story=story,
                        grid=(i, j),
                        axis="z",
                        facade=None,
                        bay=None,
                    )

    def beams(self) -> None:
        s, (x, y, z) = self.spec, (self.layout.x, self.layout.y, self.layout.z)
        hx, hy, hb = s.column.width_x / 2, s.column.width_y / 2, s.beam.width / 2
        for story in range(1, s.stories + 1):
            z0, z1 = z[story] - s.beam.depth, z[story] - s.slab_thickness
            for j in range(len(y)):
                for i in range(len(x) - 1):
                    b = self.builder()
                    b.box("", (x[i] + hx, y[j] - hb, z0), (x[i + 1] - hx, y[j] + hb, z1))
                    self.add(
                        b,
                        cls=C.BEAM,
                        name=f"beam/s{story}/x{i}y{j}/x",
                        story=story,
                        grid=(i, j),
                        axis="x",
                        facade=None,
                        bay=i,
                    )
            for i in range(len(x)):
                for j in range(len(y) - 1):
                    b = self.builder()
                    length = (y[j + 1] - hy) - (y[j] + hy)
                    # front face looks along +x: u = +y, v = +z, extruded along -x
                    b.extrude(
                        "",
                        (x[i] + hb, y[j] + hy, z0),
                        (0, 1, 0),
                        (0, 0, 1),
                        [(0.0, 0.0, length, z1 - z0)],
                        2 * hb,
                    )
                    self.add(
                        b,
                        cls=C.BEAM,
                        name=f"beam/s{story}/x{i}y{j}/y",
                        story=story,
                        grid=(i, j),
                        axis="y",
                        facade=None,
                        bay=j,
                    )

    def slabs(self) -> None:
        s, (lo, hi), z = self.spec, self.layout.outer, self.layout.z
        for story in range(1, s.stories + 1):
            b = self.builder()
            # front face is the top: u = +x, v = +y, extruded downwards
            size = hi - lo
            b.extrude(
                "",
                (lo[0], lo[1], z[story]),
                (1, 0, 0),
                (0, 1, 0),
                [(0.0, 0.0, size[0], size[1])],
                s.slab_thickness,
            )
            self.add(
                b,
                cls=C.SLAB,
                name=f"slab/s{story}",
                story=story,
                grid=(0, 0),
                axis=None,
                facade=None,
                bay=None,
            )

    # -- infill walls and their openings -----------------------------------------------
    def walls(self) -> None:
        for facade in FACADES:
            for story in range(1, self.spec.stories + 1):
                for k in range(self.spec.facade_bays(facade)):
                    self.wall(facade, story, k)

    def wall(self, facade: Facade, story: int, k: int) -> None:
        s, lay = self.spec, self.layout
        bay = lay.grid_bay(facade, k)
        along, _ = lay.facade_line(facade)
        half_col = s.column_width_along(facade) / 2
        width, height = s.clear_span(facade, bay), s.clear_height(story)
        t = s.infill.thickness
        base = lay.point(facade, along[k] + half_col, t / 2, lay.z[story - 1])
        u, v = np.asarray(_U[facade], float), _Z
        _, opening = s.opening_at(facade, story, bay)
        hole = _opening_rect(opening, width)
        b = self.builder()
        b.extrude("", base, u, v, rect_minus_hole((0.0, 0.0, width, height), hole), t)
        ident: _Place = {
            "story": story,
            "grid": _grid_of(facade, bay, s),
            "axis": _axis_of(facade),
            "facade": facade,
            "bay": bay,
        }
        wall = self.add(b, cls=C.WALL, name=f"wall/{facade}/s{story}/b{bay}", **ident)
        if hole is not None:
            self.opening(opening, hole, base, u, v, wall, ident)

    def opening(
        self,
        op: Opening,
        hole: Rect,
        base: np.ndarray,
        u: np.ndarray,
        v: np.ndarray,
        wall: Component,
        ident: _Place,
    ) -> None:
        s, n = self.spec, cross3(u, v)
        t, w = s.infill.thickness, s.windows
        tag = wall.name.removeprefix("wall/")
        if op.kind == "door":
            b = self.builder()
            b.extrude("", base - (t - w.door_thickness) / 2 * n, u, v, [hole], w.door_thickness)
            self.add(b, cls=C.DOOR, name=f"door/{tag}", parent=wall.instance_id, **ident)
            return
        fw = w.frame_width
        inner = (hole[0] + fw, hole[1] + fw, hole[2] - fw, hole[3] - fw)
        b = self.builder()
        b.extrude(
            "",
            base - (t - w.frame_depth) / 2 * n,
            u,
            v,
            rect_minus_hole(hole, inner),
            w.frame_depth,
        )
        self.add(
            b, cls=C.WINDOW_FRAME, name=f"window_frame/{tag}", parent=wall.instance_id, **ident
        )
        b = self.builder()
        b.extrude("", base - (t - w.glass_thickness) / 2 * n, u, v, [inner], w.glass_thickness)
        self.add(b, cls=C.WINDOW_PANE, name=f"window_pane/{tag}", parent=wall.instance_id, **ident)

    # -- balconies and parapets -------------------------------------------------------
    def balconies(self) -> None:
        for bal in self.spec.balconies:
            for story in sorted(set(bal.stories)):
                for bay in self.spec.balcony_bays(bal):
                    self.balcony(bal, story, bay)

    def balcony(self, bal: Balcony, story: int, bay: int) -> None:
        lay, facade = self.layout, bal.facade
        k = lay.grid_bay(facade, bay)  # position seen from outside
        along, _ = lay.facade_line(facade)
        a0, a1 = along[k], along[k + 1]
        face = lay.face_offset(facade)
        ztop = lay.z[story - 1]
        u, v = np.asarray(_U[facade], float), _Z
        ident: _Place = {
            "story": story,
            "grid": _grid_of(facade, bay, self.spec),
            "axis": _axis_of(facade),
            "facade": facade,
            "bay": bay,
        }
        b = self.builder()
        # front face = the top (u along the facade, v inward from the outer edge: u x v = +z)
        inward = -np.asarray(_N[facade], float)
        b.extrude(
            "",
            lay.point(facade, a0, face + bal.depth, ztop),
            u,
            inward,
            [(0.0, 0.0, a1 - a0, bal.depth)],
            bal.thickness,
        )
        slab = self.add(b, cls=C.BALCONY, name=f"balcony/{facade}/s{story}/b{bay}", **ident)
        b = self.builder()
        _railing(b, lay.point(facade, a0, face + bal.depth, ztop), u, v, a1 - a0, bal)
        self.add(
            b,
            facing=_N[facade],
            cls=C.RAILING,
            name=f"railing/{facade}/s{story}/b{bay}",
            parent=slab.instance_id,
            **ident,
        )

    def parapets(self) -> None:
        s, p = self.spec, self.spec.parapet
        if not p.enabled:
            return
        (x0, y0), (x1, y1) = self.layout.outer
        z0, z1, t = self.layout.z[-1], self.layout.z[-1] + p.height, p.thickness
        boxes = {
            "south": ((x0, y0, z0), (x1, y0 + t, z1)),
            "north": ((x0, y1 - t, z0), (x1, y1, z1)),
            "west": ((x0, y0 + t, z0), (x0 + t, y1 - t, z1)),
            "east": ((x1 - t, y0 + t, z0), (x1, y1 - t, z1)),
        }
        for facade in FACADES:
            lo, hi = boxes[facade]
            b = self.builder()
            b.box("", lo, hi)
            self.add(
                b,
                facing=_N[facade],
                cls=C.PARAPET,
                name=f"parapet/{facade}",
                story=s.stories,
                grid=(0, 0),
                axis=_axis_of(facade),
                facade=facade,
                bay=None,
            )


def _railing(
    b: MeshBuilder,
    front_left: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    length: float,
    bal: Balcony,
) -> None:
    """Railing along the balcony's front edge and both sides, on top of the slab.

    ``front_left`` is the outer front corner at the left end (seen from outside);
    the railing is built in the facade frame: ``u`` along, ``v`` up, ``n`` outward.
    """
    r, n = bal.railing, cross3(u, v)
    inward = -n
    depth = bal.depth
    if r.kind == "solid":
        t = r.thickness
        pieces = [(0.0, length, 0.0, t), (0.0, t, t, depth), (length - t, length, t, depth)]
        for a0, a1, d0, d1 in pieces:
            _facade_box(b, front_left, u, v, inward, (a0, a1), (d0, d1), (0.0, r.height))
        return
    t, bar = r.thickness, r.bar_size
    rail_z = (r.height - t, r.height)
    # top rails: front, left side, right side
    for a_span, d_span in (
        ((0.0, length), (0.0, t)),
        ((0.0, t), (t, depth)),
        ((length - t, length), (t, depth)),
    ):
        _facade_box(b, front_left, u, v, inward, a_span, d_span, rail_z)
    # bars under the rails, centred on the rail line
    c = (t - bar) / 2
    for a in _bar_positions(length - t, r.bar_spacing):
        _facade_box(
            b, front_left, u, v, inward, (a + c, a + c + bar), (c, c + bar), (0.0, rail_z[0])
        )
    for a_side in (0.0, length - t):
        for d in _bar_positions(depth - t, r.bar_spacing)[1:]:
            _facade_box(
                b,
                front_left,
                u,
                v,
                inward,
                (a_side + c, a_side + c + bar),
                (d + c, d + c + bar),
                (0.0, rail_z[0]),
            )


def _bar_positions(span: float, spacing: float) -> list[float]:
    n = max(1, int(np.floor(span / spacing + 1e-9)))
    return [span * i / n for i in range(n + 1)]


def _facade_box(
    b: MeshBuilder,
    corner: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    inward: np.ndarray,
    a: tuple[float, float],
    d: tuple[float, float],
    h: tuple[float, float],
) -> None:
    """A box spanning ``a`` along u, ``d`` along ``inward`` and ``h`` along v from ``corner``."""
    lo = corner + a[0] * u + d[0] * inward + h[0] * v
    hi = corner + a[1] * u + d[1] * inward + h[1] * v
    b.box("", np.minimum(lo, hi), np.maximum(lo, hi))


def _opening_rect(op: Opening, panel_width: float) -> tuple[float, float, float, float] | None:
    if op.kind == "none":
        return None
    centre = panel_width / 2 + op.offset
    return (centre - op.width / 2, op.sill, centre + op.width / 2, op.sill + op.height)


def _axis_of(facade: Facade) -> str:
    return "x" if facade in ("south", "north") else "y"


def _grid_of(facade: Facade, bay: int, spec: BuildingSpec) -> tuple[int, int]:
    """Grid node at the start (lower grid index) of a facade bay."""
    return {
        "south": (bay, 0),
        "north": (bay, spec.bays_y),
        "west": (0, bay),
        "east": (spec.bays_x, bay),
    }[facade]


def build_building(spec: BuildingSpec, texel_mm: float = 2.0) -> Building:
    """The building's components, in a fixed order (ids are stable for a given spec)."""
    asm = _Assembler(spec, texel_mm)
    asm.columns()
    asm.beams()
    asm.slabs()
    asm.walls()
    asm.balconies()
    asm.parapets()
    # abutting faces share their edges' end points (no T-junctions, no depth ties)
    meshes = conform([c.mesh for c in asm.components])
    components = tuple(replace(c, mesh=m) for c, m in zip(asm.components, meshes, strict=True))
    return Building(spec=spec, components=components, texel_mm=texel_mm)
