"""``BuildingSpec``: the one typed description that drives both the mesh and the FE model.

Conventions (DESIGN.md): metres, world Z up, plan origin at grid line (0, 0) at
ground level; ``x`` runs along ``bays_x``, ``y`` along ``bays_y``. Stories are
numbered from 1 (the ground story). Facades are named by their outward normal:
``south`` (-y), ``east`` (+x), ``north`` (+y), ``west`` (-x). Bays along a facade
are numbered by grid order (bay ``i`` lies between grid lines ``i`` and ``i+1``).

Vertical layout of story ``s`` (``z_s`` = top of the slab at level ``s``, ``z_0 = 0``):
columns run from ``z_{s-1}`` to the slab soffit ``z_s - slab_thickness``; beams from
``z_s - beam.depth`` (``depth`` is the total depth, slab included) to the slab
soffit; infill walls from ``z_{s-1}`` to the beam soffit ``z_s - beam.depth``.
Infill walls fill the perimeter frames only; interior frames are bare.
"""

from __future__ import annotations

from functools import cached_property
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from rastergen.tolerances import MIN_CLEAR_HEIGHT, MIN_PIER

Facade = Literal["south", "east", "north", "west"]
FACADES: tuple[Facade, ...] = ("south", "east", "north", "west")

Metres = Annotated[float, Field(gt=0, allow_inf_nan=False)]
Colour = Annotated[str, Field(pattern=r"^#[0-9a-fA-F]{6}$", description="sRGB colour '#rrggbb'")]


class SpecModel(BaseModel):
    """Base of every spec model: strict types, unknown keys rejected, immutable."""

    model_config = ConfigDict(strict=True, extra="forbid", frozen=True)


class FieldProblem(ValueError):
    """A cross-field check failed; ``path`` is relative to the model that raised it."""

    def __init__(self, path: str, message: str) -> None:
        self.path = path
        self.message = message
        super().__init__(f"{path}: {message}")


class ColumnSection(SpecModel):
    width_x: Metres = Field(0.35, le=2.0, description="section width along x (m)")
    width_y: Metres = Field(0.35, le=2.0, description="section width along y (m)")


class BeamSection(SpecModel):
    width: Metres = Field(0.25, le=2.0, description="web width (m)")
    depth: Metres = Field(0.45, le=2.0, description="total depth, slab included (m)")


class Brick(SpecModel):
    length: Metres = Field(0.24, le=0.6, description="brick length (m)")
    height: Metres = Field(0.06, le=0.3, description="brick height (m)")
    width: Metres = Field(0.12, le=0.4, description="brick width, through the wall (m)")
    mortar: Metres = Field(0.01, le=0.05, description="mortar joint thickness (m)")


class Infill(SpecModel):
    thickness: Metres = Field(0.15, le=0.6, description="wall thickness including plaster (m)")
    brick: Brick = Brick()


class Opening(SpecModel):
    """An opening in one infill panel, placed in the panel as seen from outside."""

    kind: Literal["window", "door", "none"] = "window"
    width: Metres = Field(1.2, le=20.0, description="clear width (m)")
    height: Metres = Field(1.2, le=10.0, description="clear height (m)")
    sill: float = Field(
        0.9, ge=0, le=10.0, description="bottom edge above the floor (m); 0 for doors"
    )
    offset: float = Field(
        0.0, ge=-10.0, le=10.0, description="centre offset from the panel centre (m)"
    )


class PlacedOpening(Opening):
    """An opening for one (story, bay) of a facade, overriding the facade's rule."""

    story: int = Field(ge=1, description="story number, 1 = ground story")
    bay: int = Field(ge=0, description="bay index along the facade, in grid order")


class FacadeOpenings(SpecModel):
    typical: Opening = Opening()
    ground: Opening | None = Field(None, description="opening of the ground story, if different")
    overrides: list[PlacedOpening] = Field(default_factory=list)


class Openings(SpecModel):
    south: FacadeOpenings = FacadeOpenings()
    east: FacadeOpenings = FacadeOpenings()
    north: FacadeOpenings = FacadeOpenings()
    west: FacadeOpenings = FacadeOpenings()


class WindowStyle(SpecModel):
    frame_width: Metres = Field(0.05, le=0.3, description="frame profile width in the opening (m)")
    frame_depth: Metres = Field(
        0.06, le=0.3, description="frame profile depth through the wall (m)"
    )
    glass_thickness: Metres = Field(0.006, le=0.05, description="pane thickness (m)")
    door_thickness: Metres = Field(0.045, le=0.2, description="door leaf thickness (m)")


class Railing(SpecModel):
    kind: Literal["solid", "bars"] = "bars"
    height: Metres = Field(1.0, le=2.0, description="height above the balcony slab (m)")
    thickness: Metres = Field(0.05, le=0.3, description="solid wall or top-rail thickness (m)")
    bar_spacing: Metres = Field(0.15, le=1.0, description="centre spacing of bars (m)")
    bar_size: Metres = Field(0.02, le=0.1, description="square bar size (m)")


class Balcony(SpecModel):
    facade: Facade
    stories: list[Annotated[int, Field(ge=2)]] = Field(
        min_length=1, description="stories whose floor the balcony extends (2 = first floor)"
    )
    bays: list[Annotated[int, Field(ge=0)]] | None = Field(
        None, description="bays along the facade; null = every bay"
    )
    depth: Metres = Field(1.2, le=3.0, description="cantilever depth from the facade (m)")
    thickness: Metres = Field(0.12, le=0.4, description="slab thickness (m)")
    railing: Railing = Railing()


class Parapet(SpecModel):
    enabled: bool = True
    height: Metres = Field(0.9, le=3.0, description="height above the roof slab (m)")
    thickness: Metres = Field(0.15, le=0.6, description="wall thickness (m)")


class Concrete(SpecModel):
    """Confined concrete after the paper's Table 2 (compression as positive magnitudes)."""

    fc_mpa: float = Field(41.36, gt=0, le=200, description="peak compressive strength f'c (MPa)")
    fcu_mpa: float = Field(34.4, gt=0, le=200, description="crushing strength f'cu (MPa)")
    eps_c0: float = Field(0.004, gt=0, le=0.05, description="strain at f'c")
    eps_cu: float = Field(0.015, gt=0, le=0.1, description="strain at f'cu")
    unit_weight_kn_m3: float = Field(24.0, gt=0, le=40, description="unit weight (kN/m^3)")

    @model_validator(mode="after")
    def _ordered(self) -> Concrete:
        if self.eps_cu <= self.eps_c0:
            raise FieldProblem(
                "eps_cu", f"{self.eps_cu} must exceed eps_c0 = {self.eps_c0} (crushing after peak)"
            )
        return self


class Steel(SpecModel):
    fy_mpa: float = Field(420.0, gt=0, le=2000, description="yield strength f_y (MPa)")
    es_mpa: float = Field(200000.0, gt=0, le=300000, description="Young's modulus (MPa)")


class Finish(SpecModel):
    """Colours of the finish layers; materials perturb them per component."""

    paint: Colour = "#d8c8a8"
    plaster: Colour = "#c9c2b5"
    frame_paint: Colour | None = Field(None, description="paint on columns/beams; null = bare")
    concrete: Colour = "#a19d96"
    brick: Colour = "#a4553a"
    mortar: Colour = Field("#8c877e", description="cement mortar of the infill's joints")
    window_frame: Colour = "#3c3c3c"
    door: Colour = "#5a3b22"


class Fixtures(SpecModel):
    """What else is on the facades, labelled as what it is and never as damage: the
    edges that crack detectors mistake for cracks (hard negatives). Downpipes and
    facade cables are meshes (scene classes ``fixture`` and ``cable``); formwork
    joints, tie holes, sealant joints and rain-wash stains live in the textures only."""

    downpipes: int = Field(2, ge=0, le=8, description="downpipes from the roof to the ground")
    downpipe_diameter: float = Field(0.1, ge=0.04, le=0.25, description="pipe diameter (m)")
    downpipe_colour: Colour = "#8a8d8f"
    cables: int = Field(
        2, ge=0, le=8, description="facade cable runs, each along one slab edge of a facade"
    )
    cable_diameter: float = Field(0.012, ge=0.004, le=0.05, description="cable diameter (m)")
    cable_clip_spacing: float = Field(
        0.5, ge=0.2, le=2.0, description="distance between the clips that hold a cable (m)"
    )
    cable_sag: float = Field(
        0.012, ge=0.0, le=0.1, description="a cable's sag between two clips (m)"
    )
    cable_colour: Colour = "#202020"
    formwork: bool = Field(
        True, description="formwork panel joints and tie holes on concrete members"
    )
    formwork_panel: list[Annotated[float, Field(ge=0.2, le=6.0)]] = Field(
        [0.6, 1.2],
        min_length=2,
        max_length=2,
        description="formwork panel width (across a member) and height (along it) (m)",
    )
    sealant_joints: bool = Field(
        True, description="vertical sealant joints where an infill panel meets its columns"
    )
    rain_stains: float = Field(
        1.0,
        ge=0.0,
        le=2.0,
        description="strength of rain-wash stains below sills and window corners and down "
        "from the roof edge (0: none)",
    )


def _running_sum(values: list[float]) -> np.ndarray:
    out = np.concatenate([[0.0], np.cumsum(values)])
    out.setflags(write=False)
    return out


_LISTS = {"story_heights": "stories", "bay_widths_x": "bays_x", "bay_widths_y": "bays_y"}


class BuildingSpec(SpecModel):
    """A concrete RC frame building with masonry infill (the paper's section 3.1)."""

    name: str = Field("building", min_length=1, max_length=80, pattern=r"^[A-Za-z0-9_.-]+$")
    stories: int = Field(4, ge=1, le=30)
    story_heights: list[Metres] = Field([3.0], description="one per story, or one for all (m)")
    bays_x: int = Field(3, ge=1, le=20)
    bay_widths_x: list[Metres] = Field([4.0], description="one per bay along x, or one for all (m)")
    bays_y: int = Field(3, ge=1, le=20)
    bay_widths_y: list[Metres] = Field([4.0], description="one per bay along y, or one for all (m)")
    column: ColumnSection = ColumnSection()
    beam: BeamSection = BeamSection()
    slab_thickness: Metres = Field(0.12, le=0.5)
    infill: Infill = Infill()
    openings: Openings = Openings()
    windows: WindowStyle = WindowStyle()
    balconies: list[Balcony] = Field(default_factory=list)
    parapet: Parapet = Parapet()
    concrete: Concrete = Concrete()
    steel: Steel = Steel()
    cover: Metres = Field(0.04, le=0.2, description="concrete cover to the bars (m)")
    finish: Finish = Finish()
    fixtures: Fixtures = Fixtures()

    @model_validator(mode="before")
    @classmethod
    def _expand_scalars(cls, data: Any) -> Any:
        """A single value for story heights or bay widths stands for every story or bay."""
        if not isinstance(data, dict):
            return data
        data = dict(data)
        for field, count in _LISTS.items():
            default = cls.model_fields[count].default
            n = data.get(count, default)
            n = n if isinstance(n, int) and not isinstance(n, bool) and n >= 1 else 1
            value = data.get(field, cls.model_fields[field].default)
            if isinstance(value, int | float) and not isinstance(value, bool):
                data[field] = [value] * n
            elif isinstance(value, list) and len(value) == 1:
                data[field] = value * n
        return data

    # -- derived layout (read-only arrays) ---------------------------------------------
    @cached_property
    def x_lines(self) -> np.ndarray:
        """Grid line x coordinates, (bays_x + 1,) float64."""
        return _running_sum(self.bay_widths_x)

    @cached_property
    def y_lines(self) -> np.ndarray:
        """Grid line y coordinates, (bays_y + 1,) float64."""
        return _running_sum(self.bay_widths_y)

    @cached_property
    def levels(self) -> np.ndarray:
        """``z_s`` for s = 0..stories: top of slab at each level, (stories + 1,) float64."""
        return _running_sum(self.story_heights)

    def facade_bays(self, facade: Facade) -> int:
        return self.bays_x if facade in ("south", "north") else self.bays_y

    def bay_width(self, facade: Facade, bay: int) -> float:
        return (self.bay_widths_x if facade in ("south", "north") else self.bay_widths_y)[bay]

    def column_width_along(self, facade: Facade) -> float:
        return self.column.width_x if facade in ("south", "north") else self.column.width_y

    def clear_span(self, facade: Facade, bay: int) -> float:
        """Clear width of an infill panel between column faces (m)."""
        return self.bay_width(facade, bay) - self.column_width_along(facade)

    def clear_height(self, story: int) -> float:
        """Clear height of an infill panel, floor to beam soffit (m)."""
        return self.story_heights[story - 1] - self.beam.depth

    def opening_at(self, facade: Facade, story: int, bay: int) -> tuple[str, Opening]:
        """The opening of one panel and the config path it came from."""
        rule = getattr(self.openings, facade)
        base = f"openings.{facade}"
        for k, placed in enumerate(rule.overrides):
            if placed.story == story and placed.bay == bay:
                return f"{base}.overrides.{k}", placed
        if story == 1 and rule.ground is not None:
            return f"{base}.ground", rule.ground
        return f"{base}.typical", rule.typical

    def balcony_bays(self, balcony: Balcony) -> list[int]:
        n = self.facade_bays(balcony.facade)
        return list(range(n)) if balcony.bays is None else sorted(set(balcony.bays))

    # -- cross-field checks ------------------------------------------------------------
    @model_validator(mode="after")
    def _check_layout(self) -> BuildingSpec:
        for check in (_check_counts, _check_sections, _check_openings, _check_balconies):
            check(self)
        return self


def _check_counts(spec: BuildingSpec) -> None:
    for field, count in _LISTS.items():
        n, given = getattr(spec, count), len(getattr(spec, field))
        if given != n:
            raise FieldProblem(field, f"lists {given} values for {count} = {n}; give {n} or one")
    for name, value in (("bay_widths_x", spec.bay_widths_x), ("bay_widths_y", spec.bay_widths_y)):
        if max(value) > 30.0:
            raise FieldProblem(name, f"{max(value)} m; allowed: bays up to 30 m")
    for h in spec.story_heights:
        if h > 10.0:
            raise FieldProblem("story_heights", f"{h} m; allowed: stories up to 10 m")


def _check_sections(spec: BuildingSpec) -> None:
    col, beam = spec.column, spec.beam
    along = (("x", col.width_x, spec.bay_widths_x), ("y", col.width_y, spec.bay_widths_y))
    for axis, width, bays in along:
        if width >= min(bays) - 2 * MIN_PIER:
            raise FieldProblem(
                f"column.width_{axis}",
                f"{width} m leaves no panel in the narrowest {axis} bay ({min(bays)} m); "
                f"allowed: < {min(bays) - 2 * MIN_PIER:.3f} m",
            )
    narrow_col = min(col.width_x, col.width_y)
    if beam.width > narrow_col:
        raise FieldProblem(
            "beam.width", f"{beam.width} m is wider than the columns; allowed: <= {narrow_col} m"
        )
    if beam.depth <= spec.slab_thickness:
        raise FieldProblem(
            "beam.depth",
            f"{beam.depth} m does not reach below the slab ({spec.slab_thickness} m); "
            f"allowed: depth > slab_thickness",
        )
    if spec.infill.thickness > narrow_col:
        raise FieldProblem(
            "infill.thickness",
            f"{spec.infill.thickness} m is thicker than the columns; allowed: <= {narrow_col} m",
        )
    for s in range(1, spec.stories + 1):
        if spec.clear_height(s) < MIN_CLEAR_HEIGHT:
            raise FieldProblem(
                "story_heights",
                f"story {s} is {spec.story_heights[s - 1]} m high, leaving "
                f"{spec.clear_height(s):.3f} m"
                f" below a {beam.depth} m beam; allowed: >= {beam.depth + MIN_CLEAR_HEIGHT:.3f} m",
            )
    win, wall = spec.windows, spec.infill.thickness
    for name in ("frame_depth", "door_thickness"):
        if getattr(win, name) > wall:
            raise FieldProblem(
                f"windows.{name}",
                f"{getattr(win, name)} m; allowed: <= infill.thickness ({wall} m)",
            )
    smallest = min(col.width_x, col.width_y, beam.width, beam.depth)
    if spec.cover >= smallest / 2:
        raise FieldProblem(
            "cover",
            f"{spec.cover} m is at least half the smallest section dimension ({smallest} m); "
            f"allowed: cover < {smallest / 2} m",
        )


def _check_openings(spec: BuildingSpec) -> None:
    for facade in FACADES:
        rule = getattr(spec.openings, facade)
        for k, placed in enumerate(rule.overrides):
            path = f"openings.{facade}.overrides.{k}"
            if placed.story > spec.stories:
                raise FieldProblem(f"{path}.story", f"{placed.story}; allowed: 1..{spec.stories}")
            if placed.bay >= spec.facade_bays(facade):
                allowed = spec.facade_bays(facade) - 1
                raise FieldProblem(f"{path}.bay", f"{placed.bay}; allowed: 0..{allowed}")
        for story in range(1, spec.stories + 1):
            for bay in range(spec.facade_bays(facade)):
                path, opening = spec.opening_at(facade, story, bay)
                _check_opening_fits(spec, facade, story, bay, path, opening)


def _check_opening_fits(
    spec: BuildingSpec, facade: Facade, story: int, bay: int, path: str, op: Opening
) -> None:
    if op.kind == "none":
        return
    where = f"bay {bay} of the {facade} facade, story {story}"
    span, clear_h = spec.clear_span(facade, bay), spec.clear_height(story)
    max_width = span - 2 * MIN_PIER
    if op.width > max_width:
        raise FieldProblem(
            f"{path}.width",
            f"{op.width} m is too wide for {where}: its clear span is {span:.3f} m and each pier "
            f"needs {MIN_PIER} m; allowed: width <= {max_width:.3f} m",
        )
    free = (max_width - op.width) / 2
    if abs(op.offset) > free + 1e-9:
        raise FieldProblem(
            f"{path}.offset",
            f"{op.offset} m pushes the {op.kind} out of {where}; allowed: |offset| <= {free:.3f} m",
        )
    if op.kind == "window" and op.width <= 2 * spec.windows.frame_width:
        raise FieldProblem(
            f"{path}.width",
            f"{op.width} m leaves no glass inside frames of {spec.windows.frame_width} m; "
            f"allowed: width > {2 * spec.windows.frame_width} m",
        )
    if op.kind == "door" and op.sill != 0:
        raise FieldProblem(f"{path}.sill", f"{op.sill} m; doors start at the floor: allowed: 0")
    if op.sill + op.height > clear_h + 1e-9:
        field = "height" if op.sill == 0 else "sill"
        raise FieldProblem(
            f"{path}.{field}",
            f"sill {op.sill} m + height {op.height} m puts the head above the clear height "
            f"{clear_h:.3f} m of {where}; allowed: sill + height <= {clear_h:.3f} m",
        )


def _check_balconies(spec: BuildingSpec) -> None:
    for k, bal in enumerate(spec.balconies):
        path = f"balconies.{k}"
        for s in bal.stories:
            if s > spec.stories:
                raise FieldProblem(f"{path}.stories", f"{s}; allowed: 2..{spec.stories}")
        n = spec.facade_bays(bal.facade)
        for b in bal.bays or []:
            if b >= n:
                raise FieldProblem(
                    f"{path}.bays", f"{b}; the {bal.facade} facade has bays 0..{n - 1}"
                )
        if bal.railing.kind == "bars" and bal.railing.bar_size >= bal.railing.bar_spacing:
            raise FieldProblem(
                f"{path}.railing.bar_size",
                f"{bal.railing.bar_size} m; bars must be thinner than their spacing "
                f"({bal.railing.bar_spacing} m)",
            )
        if bal.railing.thickness * 2 >= min(
            spec.bay_width(bal.facade, b) for b in spec.balcony_bays(bal)
        ):
            raise FieldProblem(
                f"{path}.railing.thickness", f"{bal.railing.thickness} m is too thick"
            )
    thickest = max((b.thickness for b in spec.balconies), default=0.0)
    for k, bal in enumerate(spec.balconies):
        for s in bal.stories:
            room = spec.story_heights[s - 1] - thickest
            if bal.railing.height >= room:
                raise FieldProblem(
                    f"balconies.{k}.railing.height",
                    f"{bal.railing.height} m reaches the balcony slab above on story {s}; "
                    f"allowed: < {room:.3f} m",
                )
    seen: dict[tuple[str, int, int], int] = {}
    for k, bal in enumerate(spec.balconies):
        for s in bal.stories:
            for b in spec.balcony_bays(bal):
                key = (bal.facade, s, b)
                if key in seen:
                    raise FieldProblem(
                        f"balconies.{k}",
                        f"repeats the balcony of balconies.{seen[key]} on the {bal.facade} facade, "
                        f"story {s}, bay {b}",
                    )
                seen[key] = k
