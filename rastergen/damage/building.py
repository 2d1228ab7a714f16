"""Damage of a building's components from its structural response (stage ``damage``).

Walls, columns and beams are damaged; slabs (seen from below only), openings,
balconies and parapets are not (the paper damages the structural and infill
components). Each component draws its damage state from the fragility curves at its
drift, its Table 4 parameters, and its masks from its FE fields at that drift, all from
its own seed stream (``<root>:building/<i>/damage/<component name>``), so adding a
component or a draw elsewhere never changes another component's damage.

* A wall's drift is the in-plane drift of its story (x for the south and north
  facades, y for east and west); its fields are its wall type's infill fields; it has
  one sheet, its panel frame (the exterior face), and no steel (masonry).
* A column's drift is the larger of its story's two; a beam's is its story's in its
  own direction. Their fields come from the walls they confine
  (``rastergen.damage.members``), on every face (chart) of the member; spalls can
  expose their bars.

Masks are per sheet at the component's texture resolution: a sheet is one chart of
the component's atlas, ``(rows, cols)`` = its texel size, row 0 at the top of the chart
(its largest ``b``); ``atlas_layer`` places them into the atlas (row = ``v`` texel).
The principal sheet (the panel frame's chart) comes first.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from rastergen import progress as progress_
from rastergen.damage.fragility import DamageParameters, sample_parameters, sample_state
from rastergen.damage.masks import Masks, blur_sigma, resample, sheet_masks
from rastergen.damage.members import (
    chart_shape,
    chart_steel,
    member_drift,
    member_fields,
    member_section,
    sheet_fields,
)
from rastergen.geometry import Building, Component
from rastergen.labels import ComponentClass
from rastergen.seeding import Seeds
from rastergen.spec.building import Facade
from rastergen.spec.damage import DamageOptions
from rastergen.structure.components import WallType

C = ComponentClass
BLUR_PER_ELEMENT = 0.5  # crack-pipeline blur per FE element size: smooths the element blocks


@dataclass(frozen=True)
class Sheet:
    chart: str  # the atlas chart it covers
    offset: tuple[int, int]  # atlas texel of the chart's (0, 0) corner
    masks: Masks


@dataclass(frozen=True)
class ComponentDamage:
    name: str
    cls: str
    story: int
    drift: float
    params: DamageParameters
    sheets: tuple[Sheet, ...]  # the principal sheet first

    @property
    def masks(self) -> Masks:
        """The masks of the principal face (a wall's exterior face)."""
        return self.sheets[0].masks

    def share(self, layer: str) -> float:
        """Share of the component's texels in mask ``layer`` (crack, spall, rebar)."""
        total = sum(s.masks.crack.size for s in self.sheets)
        return sum(int(getattr(s.masks, layer).sum()) for s in self.sheets) / max(total, 1)

    def row(self) -> dict:
        p = self.params
        return {
            "component": self.name,
            "class": self.cls,
            "story": self.story,
            "drift": round(self.drift, 7),
            "damage_state": p.state,
            "crack_width_mm": round(p.crack_width_mm, 4),
            "crack_length_ratio": round(p.crack_length_ratio, 4),
            "crack_count": p.crack_count,
            "spall_radius_ratio": round(p.spall_radius_ratio, 5),
            "spall_area_ratio": round(p.spall_area_ratio, 5),
            "exposed_rebar": p.exposed_rebar,
            "crack_share": round(self.share("crack"), 6),
            "spall_share": round(self.share("spall"), 6),
            "rebar_share": round(self.share("rebar"), 6),
        }


def wall_drift(peak_drift: dict[str, list[float]], facade: Facade, story: int) -> float:
    direction = "x" if facade in ("south", "north") else "y"
    return float(peak_drift[direction][story - 1])


def _principal_first(comp: Component) -> list[int]:
    first = next(i for i, c in enumerate(comp.charts) if c.name == comp.panel.chart)
    return [first] + [i for i in range(len(comp.charts)) if i != first]


def material(
    shape: tuple[int, int], texel_m: float, opening: tuple[float, float, float, float] | None
) -> np.ndarray:
    """(rows, cols) bool: texels of a wall's panel frame outside its opening (``a0, b0,
    a1, b1`` in metres), by texel centre."""
    valid = np.ones(shape, bool)
    if opening is None:
        return valid
    a0, b0, a1, b1 = opening
    a = (np.arange(shape[1]) + 0.5) * texel_m
    b = (shape[0] - np.arange(shape[0]) - 0.5) * texel_m
    valid[np.ix_((b > b0) & (b < b1), (a > a0) & (a < a1))] = False
    return valid


def _parallel(
    fn: Callable[[Component], ComponentDamage],
    items: list[Component],
    workers: int,
    bar: progress_.Task | None = None,
) -> list[ComponentDamage]:
    """``fn`` over ``items`` on ``workers`` threads, results in order, each one counted
    on ``bar``. The mask work is OpenCV and numpy on large arrays, which release the GIL;
    every component has its own random stream, so the result does not depend on the
    schedule."""

    def counted(x: Component) -> ComponentDamage:
        out = fn(x)
        if bar is not None:
            bar.update()
        return out

    if workers <= 1 or len(items) <= 1:
        return [counted(x) for x in items]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(counted, items))


def _draw(
    seeds: Seeds, opts: DamageOptions, comp: Component, drift: float
) -> tuple[np.random.Generator, DamageParameters]:
    """The component's own stream, after drawing its state and parameters from it."""
    rng = seeds.child("damage", comp.name).rng()
    state = sample_state(opts.fragility, drift, rng)
    return rng, sample_parameters(opts, state, rng)


def component_states(
    building: Building, peak_drift: dict[str, list[float]], opts: DamageOptions, seeds: Seeds
) -> dict[str, int]:
    """The damage state of every wall, column and beam at ``peak_drift``: the first draw
    of each component's own stream, so exactly the states ``damage_building`` gives,
    without their masks (what a damage-mix target needs to try an intensity)."""
    out = {}
    for comp in building.of_class(C.WALL):
        assert comp.facade is not None, comp.name
        drift = wall_drift(peak_drift, comp.facade, comp.story)
        out[comp.name] = sample_state(opts.fragility, drift, seeds.child("damage", comp.name).rng())
    for comp in building.of_class(C.COLUMN) + building.of_class(C.BEAM):
        drift = member_drift(peak_drift, comp)
        out[comp.name] = sample_state(opts.fragility, drift, seeds.child("damage", comp.name).rng())
    return out


def damage_walls(
    building: Building,
    peak_drift: dict[str, list[float]],
    wall_types: list[WallType],
    opts: DamageOptions,
    seeds: Seeds,
    workers: int = 2,
    bar: progress_.Task | None = None,
) -> list[ComponentDamage]:
    """Damage of every wall of ``building`` (see module docstring), each one counted on
    ``bar``."""
    type_of = {w: t for t in wall_types for w in t.walls}
    brick_mm = building.spec.infill.brick.width * 1000
    depth_mm = min(brick_mm, building.spec.infill.thickness * 500)

    def one(comp: Component) -> ComponentDamage:
        wall_type = type_of[comp.name]
        assert comp.facade is not None, comp.name  # every wall lies in a facade
        drift = wall_drift(peak_drift, comp.facade, comp.story)
        rng, params = _draw(seeds, opts, comp, drift)
        chart = comp.charts[_principal_first(comp)[0]]
        shape = chart_shape(chart, comp.texel_mm / 1000)
        d_plus, d_minus, eps_p = wall_type.fields.at_drift(drift)
        fields = (resample(d_plus, shape), resample(d_minus, shape), resample(eps_p, shape))
        blur = blur_sigma(BLUR_PER_ELEMENT * wall_type.panel.mesh_m * 1000, comp.texel_mm)
        valid = material(shape, comp.texel_mm / 1000, wall_type.panel.opening)
        masks = sheet_masks(
            [fields], params, comp.texel_mm, rng, shape, depth_mm, blur, valid=[valid]
        )[0]
        sheet = Sheet(chart.name, chart.offset, masks)
        return ComponentDamage(comp.name, comp.cls.key, comp.story, drift, params, (sheet,))

    return _parallel(one, building.of_class(C.WALL), workers, bar)


def damage_members(
    building: Building,
    peak_drift: dict[str, list[float]],
    wall_types: list[WallType],
    opts: DamageOptions,
    seeds: Seeds,
    workers: int = 2,
    bar: progress_.Task | None = None,
) -> list[ComponentDamage]:
    """Damage of every column and beam of ``building`` (see module docstring), each one
    counted on ``bar``."""
    fields_of = member_fields(building, wall_types)
    cover_mm = building.spec.cover * 1000

    def one(comp: Component) -> ComponentDamage:
        drift = member_drift(peak_drift, comp)
        rng, params = _draw(seeds, opts, comp, drift)
        fields = fields_of[comp.name]
        order = _principal_first(comp)
        charts = [comp.charts[i] for i in order]
        texel_m = comp.texel_mm / 1000
        sampled = sheet_fields(comp, fields, drift)
        sampled = [sampled[i] for i in order]
        section = member_section(building, comp)
        shapes = [chart_shape(c, texel_m) for c in charts]
        steel = [chart_steel(section, c, s, texel_m) for c, s in zip(charts, shapes, strict=True)]
        mesh_m = fields[0].mesh_m if fields else 0.1
        masks = sheet_masks(
            sampled,
            params,
            comp.texel_mm,
            rng,
            shapes[0],
            cover_mm,
            blur_sigma(BLUR_PER_ELEMENT * mesh_m * 1000, comp.texel_mm),
            steel=steel,
            cover_mm=cover_mm,
        )
        sheets = tuple(Sheet(c.name, c.offset, m) for c, m in zip(charts, masks, strict=True))
        return ComponentDamage(comp.name, comp.cls.key, comp.story, drift, params, sheets)

    return _parallel(one, building.of_class(C.COLUMN) + building.of_class(C.BEAM), workers, bar)


def damage_building(
    building: Building,
    peak_drift: dict[str, list[float]],
    wall_types: list[WallType],
    opts: DamageOptions,
    seeds: Seeds,
    workers: int = 2,
    progress: bool | None = None,
) -> list[ComponentDamage]:
    """Walls, then columns and beams; ``progress``: see ``rastergen.progress``."""
    n = sum(len(building.of_class(c)) for c in (C.WALL, C.COLUMN, C.BEAM))
    with progress_.task(f"{building.spec.name}: damage", n, "component", enabled=progress) as bar:
        walls = damage_walls(building, peak_drift, wall_types, opts, seeds, workers, bar)
        return walls + damage_members(building, peak_drift, wall_types, opts, seeds, workers, bar)


def atlas_layer(comp: Component, damage: ComponentDamage, layer: str) -> np.ndarray:
    """(atlas rows, atlas cols) array of mask ``layer`` (a ``Masks`` field) over the
    component's texture atlas: each sheet at its chart's offset, flipped so that atlas
    row = ``v`` texel (the glTF UV convention of ``rastergen.geometry``)."""
    w, h = comp.atlas_size
    first = getattr(damage.sheets[0].masks, layer)
    out = np.zeros((h, w), first.dtype)
    for s in damage.sheets:
        img = getattr(s.masks, layer)[::-1]
        x, y = s.offset
        out[y : y + img.shape[0], x : x + img.shape[1]] = img
    return out


def principal_fields(
    building: Building, wall_types: list[WallType], damage: ComponentDamage
) -> tuple[np.ndarray, np.ndarray]:
    """(plastic strain, compression damage) on the principal sheet of a damaged component
    at its drift, as its masks saw them (before blurring)."""
    comp = next(c for c in building.components if c.name == damage.name)
    if comp.cls == C.WALL:
        wall_type = next(t for t in wall_types if comp.name in t.walls)
        shape = damage.masks.shape
        _, compression, plastic = wall_type.fields.at_drift(damage.drift)
        return resample(plastic, shape), resample(compression, shape)
    fields = member_fields(building, wall_types)[comp.name]
    first = _principal_first(comp)[0]
    sampled = sheet_fields(comp, fields, damage.drift)[first]
    return sampled[2], sampled[1]


def damage_table(damage: list[ComponentDamage]) -> list[dict]:
    return [d.row() for d in damage]


def state_counts(damage: list[ComponentDamage]) -> np.ndarray:
    """(4,) number of components in DS0..DS3."""
    return np.bincount([d.params.state for d in damage], minlength=4)
