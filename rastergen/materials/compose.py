"""Layered, damaged materials per component, and label textures from the same masks.

Per building (its own stream ``<root>:building/<i>/materials``) the finish colours of
the spec are perturbed once (``Look``): paint, plaster, concrete, brick, mortar; brick
size and joint are the spec's. Per component (``.../materials/<component>``) the
colours are perturbed again (a few per cent) and every layer draws its own noise.

Layers, outermost first (``rastergen.materials.textures``):

* walls: paint (with dirt) over plaster over brick masonry;
* columns and beams: paint over concrete when the spec gives ``finish.frame_paint``,
  else bare concrete, with dirt;
* slabs, balconies and parapets: concrete (parapets: painted like the walls);
* window panes: dark glass with a dirt haze; frames: painted, satin; doors: wood
  grain; railings: painted steel with rust breaking through (solid ones: painted concrete).

Damage decides the visible layer texel by texel, from the component's atlas masks
(``rastergen.damage``): a spall removes finish and plaster and shows the core's
fracture surface (brick with its mortar joints in the spec's mortar colour, or
concrete; darker and rougher, and darker with depth), sunk by the spall-depth map,
inside a rim where only the finish broke off (``Masks.spall_rim``: raw plaster or
concrete, lighter, at a shallow ledge, its outer edge a thin dark line); exposed rebar
shows rust-coloured steel at the steel's depth. The damage label texture is built from
the same masks (rebar over spall), so a texel the label calls spall is exactly a texel
drawn as spall, and a texel it calls nothing keeps the undamaged colour, height and
normal. The spalls' outline below a texel (``Masks.spall_field``, a signed distance
field) goes with the damage map (``SceneMesh.spall_field``, coded by ``spall_code``):
every pass cuts the holes where its bilinear interpolation says inside, and at a texel
centre that is the texel's label. Normals come from the height map (central
differences in millimetres); inside spalls the fracture surface tilts them further by
a random amount (a broken surface is rough at every scale).

Cracks are narrower than a texel (Table 4's W is 1 to 5 mm; textures are 5 mm), so
they are not painted into the maps: the crack mask becomes a vector distance field to
the cracks' centre lines (``rastergen.materials.cracks``) that the label pass and the
image shader test the same way at any point, so a crack keeps its width in
millimetres in the image and in the labels at any texel size.

All maps are at the component's atlas resolution (the building's ``texel_mm``),
uploaded with mipmaps.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

import cv2
import numpy as np

from rastergen import progress as progress_
from rastergen.constants import SPALL_ID_BITS, SPALL_STEPS, SPALL_ZERO
from rastergen.core.colour import linear_to_srgb8
from rastergen.core.scene import CrackMap, Material, SceneMesh
from rastergen.damage.building import ComponentDamage, atlas_layer
from rastergen.damage.masks import Masks
from rastergen.geometry import Building, Component, component_mesh
from rastergen.geometry.scene_mesh import window_rooms
from rastergen.labels import DAMAGE, ComponentClass
from rastergen.materials import textures as tx
from rastergen.materials.cracks import crack_map
from rastergen.materials.relief import rebar_geometry, relief_levels
from rastergen.seeding import Seeds

C = ComponentClass
# texture texel = atlas texel x this
COARSEN = {
    C.SLAB: 4,
    C.BALCONY: 2,
    C.PARAPET: 2,
    C.WINDOW_PANE: 2,
    C.WINDOW_FRAME: 2,
    C.DOOR: 2,
    C.RAILING: 2,
}
CRACK, SPALL, REBAR = (DAMAGE.by_name(n).id for n in ("crack", "spall", "rebar"))
# one label map for every rebar cylinder, so that they share a texture and a draw
_REBAR_MAP = np.full((1, 1), REBAR, np.uint8)
_REBAR_MAP.flags.writeable = False


@dataclass(frozen=True)
class Look:
    """A building's material choices (linear RGB)."""

    paint: np.ndarray
    plaster: np.ndarray
    concrete: np.ndarray
    frame_paint: np.ndarray | None
    brick: np.ndarray
    mortar: np.ndarray
    brick_mm: tuple[float, float]
    joint_mm: float
    window_frame: np.ndarray
    door: np.ndarray


def _vary(colour: np.ndarray, rng: np.random.Generator, amount: float) -> np.ndarray:
    return np.clip(colour * (1 + amount * rng.standard_normal(3)), 0, 1).astype(np.float32)


def building_look(building: Building, seeds: Seeds) -> Look:
    f, brick = building.spec.finish, building.spec.infill.brick
    rng = seeds.child("materials").rng()
    frame = tx.hex_linear(f.frame_paint) if f.frame_paint else None
    return Look(
        paint=_vary(tx.hex_linear(f.paint), rng, 0.04),
        plaster=_vary(tx.hex_linear(f.plaster), rng, 0.04),
        concrete=_vary(tx.hex_linear(f.concrete), rng, 0.04),
        frame_paint=None if frame is None else _vary(frame, rng, 0.04),
        brick=_vary(tx.hex_linear(f.brick), rng, 0.08),
        mortar=_vary(tx.hex_linear(f.mortar), rng, 0.05),
        brick_mm=(brick.length * 1000, brick.height * 1000),
        joint_mm=brick.mortar * 1000,
        window_frame=_vary(tx.hex_linear(f.window_frame), rng, 0.04),
        door=_vary(tx.hex_linear(f.door), rng, 0.06),
    )


# components without a damage model: one layer each, from the building's look
OPENINGS = {
    C.WINDOW_PANE: lambda s, look, rng: tx.glass(s, rng),
    C.WINDOW_FRAME: lambda s, look, rng: tx.painted_frame(s, look.window_frame, rng),
    C.DOOR: lambda s, look, rng: tx.wood(s, look.door, rng),
    C.RAILING: lambda s, look, rng: tx.painted_steel(
        s, look.paint if look.frame_paint is None else look.frame_paint, rng
    ),
}


@dataclass(frozen=True)
class ComponentTextures:
    """Final maps of one component in atlas orientation (row = v texel)."""

    layer: tx.Layer
    normal: np.ndarray  # (H, W, 3) float32 unit, tangent space (x along u, y along v)
    damage: np.ndarray  # (H, W) uint8 DAMAGE ids (spall, rebar; cracks are in ``crack``)
    crack: CrackMap | None = None
    # (H, W) uint8 the spalls' outline below a texel, coded as ``SceneMesh.spall_field``
    spall_field: np.ndarray | None = None

    def scene_maps(self) -> dict[str, np.ndarray]:
        """uint8 images for ``rastergen.scene.Material`` (row 0 at the top, v = 1)."""
        base = linear_to_srgb8(self.layer.base)
        normal = np.round((self.normal * 0.5 + 0.5) * 255).astype(np.uint8)
        mr = np.zeros((*self.layer.roughness.shape, 3), np.uint8)
        mr[..., 0] = 255
        mr[..., 1] = np.round(self.layer.roughness * 255).astype(np.uint8)
        mr[..., 2] = np.round(self.layer.metallic * 255).astype(np.uint8)
        out = {
            "base_color_map": base[::-1].copy(),
            "normal_map": normal[::-1].copy(),
            "metallic_roughness_map": mr[::-1].copy(),
            "damage_map": self.damage[::-1].copy(),
        }
        if self.spall_field is not None:
            out["spall_field"] = self.spall_field[::-1].copy()
        return out


def normals_from_height(
    height_mm: np.ndarray, texel_mm: float, tilt: np.ndarray | None = None
) -> np.ndarray:
    """(H, W, 3) unit tangent-space normals of a height field (mm) at ``texel_mm``;
    ``tilt`` (H, W, 2) adds to the slope (fracture roughness)."""
    gy, gx = np.gradient(height_mm.astype(np.float32), texel_mm)  # rows = v, cols = u
    sx, sy = -gx, -gy
    if tilt is not None:
        sx, sy = sx + tilt[..., 0], sy + tilt[..., 1]
    inv = 1.0 / np.sqrt(sx * sx + sy * sy + 1.0)
    return np.stack([sx * inv, sy * inv, inv], -1).astype(np.float32)


def _railing_kind(building: Building, comp: Component) -> str:
    for bal in building.spec.balconies:
        here = bal.facade == comp.facade and comp.story in bal.stories
        if here and (bal.bays is None or comp.bay in bal.bays):
            return bal.railing.kind
    return "bars"


def _bbox(mask: np.ndarray) -> tuple[slice, slice]:
    rows, cols = np.nonzero(mask.any(axis=1))[0], np.nonzero(mask.any(axis=0))[0]
    return slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1)


def _crack_line(masks: Masks) -> np.ndarray:
    """A sheet's crack centre lines, which the damage model always makes for texturing."""
    assert masks.crack_line is not None
    return masks.crack_line


def _angle(n1: np.ndarray, n2: np.ndarray) -> np.ndarray:
    """Angle in degrees between unit normals."""
    return np.degrees(np.arccos(np.clip((n1 * n2).sum(-1), -1, 1)))


def _panel_chart(comp: Component) -> int:
    return next(i for i, c in enumerate(comp.charts) if c.name == comp.panel.chart)


def _streaks(building: Building, comp: Component) -> list[tx.Streak]:
    """Rain-wash stains (mm, on the component's charts), scaled by the spec's
    ``fixtures.rain_stains`` (0 keeps the same draws and stains nothing): below a wall's
    window sill, longer and darker from the sill's ends (water runs off them); on the
    top story's walls and columns and on the parapets, down from the roof edge."""
    spec = building.spec
    k_rain = spec.fixtures.rain_stains
    out: list[tx.Streak] = []
    roof = comp.cls == C.PARAPET or (comp.story == spec.stories and comp.cls in (C.WALL, C.COLUMN))
    if roof:
        for k, c in enumerate(comp.charts):
            if c.v[2] > 0.99:  # an upright face: b runs up to its top edge
                w, h = c.size[0] * 1000, c.size[1] * 1000
                out.append(tx.Streak(k, 0.0, w, h, 900.0, 0.55 * k_rain))
    if comp.cls != C.WALL:
        return out
    assert comp.facade is not None and comp.bay is not None  # a wall fills a facade bay
    _, op = spec.opening_at(comp.facade, comp.story, comp.bay)
    if op.kind != "window":
        return out
    width = spec.clear_span(comp.facade, comp.bay)
    centre = width / 2 + op.offset
    k = _panel_chart(comp)
    a0, a1 = (centre - op.width / 2) * 1000, (centre + op.width / 2) * 1000
    sill = op.sill * 1000
    out.append(tx.Streak(k, a0, a1, sill, 600.0, k_rain))
    for end in (a0, a1):
        out.append(tx.Streak(k, end - 60.0, end + 60.0, sill, 1400.0, 1.4 * k_rain))
    return out


def _hard_negatives(building: Building, comp: Component, s: tx.Surface, finish: tx.Layer):
    """``finish`` with the edges that are not damage (``spec.fixtures``): formwork
    joints and tie holes on formed concrete, sealant joints where a wall meets its
    columns. Base colour, roughness and relief only: never the damage labels."""
    fx = building.spec.fixtures
    if comp.cls == C.WALL and fx.sealant_joints:
        k, width = _panel_chart(comp), comp.panel.width * 1000
        return tx.sealant(s, finish, [(k, 8.0), (k, width - 8.0)])
    if comp.cls in (C.COLUMN, C.BEAM, C.SLAB, C.BALCONY) and fx.formwork:
        axis = {"x": 0, "y": 1, "z": 2}.get(comp.axis or "")
        along_a = np.array([axis is not None and abs(c.u[axis]) > 0.99 for c in comp.charts])
        size = np.array([c.size for c in comp.charts], np.float32) * 1000
        formed = np.array([c.normal[2] < 0.5 for c in comp.charts])  # not a trowelled top
        painted = comp.cls in (C.COLUMN, C.BEAM) and building.spec.finish.frame_paint is not None
        panel = (fx.formwork_panel[0] * 1000, fx.formwork_panel[1] * 1000)
        return tx.formwork(s, finish, panel, along_a, size, formed, painted)
    return finish


#: a spall's look: the finish's broken rim is its raw material (plaster, or concrete)
#: this much lighter than weathered, its outermost texels this dark (the shaded edge of
#: the finish's step); the cavity darkens with depth to this factor at its deepest
RIM_LIGHTER, RIM_EDGE, DEEP_DARK = 1.12, 0.5, 0.6


def _rim(comp: Component, damage: ComponentDamage, spall: np.ndarray) -> np.ndarray:
    """The spalls' rims over the atlas (``Masks.spall_rim``; none where not made)."""
    if any(sh.masks.spall_rim is None for sh in damage.sheets):
        return np.zeros(spall.shape, bool)
    return atlas_layer(comp, damage, "spall_rim")


def _spall_surface(
    hole: tx.Layer, raw: tx.Layer, spall: np.ndarray, rim: np.ndarray, depth: np.ndarray
) -> tx.Layer:
    """The layers of a spall over its bounding box: in the cavity the fracture surface
    ``hole``, darker with depth (the shading a cavity's walls give its floor, beside the
    baked AO, which resolves only a few centimetres); on the rim the raw finish ``raw``
    (plaster under the paint, or the concrete), lighter than weathered, at the rim's
    depth, its outermost texels (next to the intact finish) dark: the edge of the
    finish's step. Heights are ``hole``'s (or ``raw``'s) relief minus the spall depth."""
    deepest = max(float(depth[spall].max()), 1e-3)
    shade = 1 - (1 - DEEP_DARK) * np.clip(depth / deepest, 0, 1)
    base = hole.base * shade[..., None]
    rough, height = hole.roughness, hole.height_mm - depth
    if rim.any():
        edge = rim & ~(cv2.erode(spall.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)
        lit = np.clip(raw.base * RIM_LIGHTER, 0, 1) * np.where(edge, RIM_EDGE, 1)[..., None]
        base = np.where(rim[..., None], lit, base)
        rough = np.where(rim, np.maximum(raw.roughness, 0.92), rough)
        height = np.where(rim, raw.height_mm - depth, height)
    return tx.Layer(base.astype(np.float32), rough, hole.metallic, height)


def spall_code(distance: np.ndarray, hole: np.ndarray) -> np.ndarray:
    """(H, W) uint8 ``SceneMesh.spall_field`` of a signed distance field (texels, positive
    inside) and the texels labelled spall or rebar (``hole``): above ``SPALL_ZERO``
    exactly on them, so that at a texel centre the cut is the label."""
    top = 2 ** (8 - SPALL_ID_BITS) - 1
    code = np.clip(np.round(SPALL_ZERO + distance * SPALL_STEPS), 0, top)
    code = np.where(hole, np.maximum(code, SPALL_ZERO + 1), np.minimum(code, SPALL_ZERO))
    return code.astype(np.uint8)


def component_textures(
    building: Building,
    comp: Component,
    look: Look,
    seeds: Seeds,
    damage: ComponentDamage | None = None,
) -> ComponentTextures:
    """Layered maps of ``comp`` with its damage applied (see the module docstring)."""
    rng = seeds.child("materials", comp.name).rng()
    # damage needs the masks' own resolution; the rest is seen from afar (slabs) or
    # small in frame (balconies, parapets)
    s = tx.surface(comp, 1 if damage is not None else COARSEN.get(comp.cls, 1))
    if comp.cls == C.RAILING and _railing_kind(building, comp) == "solid":
        concrete = tx.concrete(s, _vary(look.concrete, rng, 0.03), rng)
        layer = tx.dirt(s, tx.paint(s, concrete, _vary(look.paint, rng, 0.02), rng), rng)
        return ComponentTextures(
            layer, normals_from_height(layer.height_mm, s.texel_mm), np.zeros(s.shape, np.uint8)
        )
    if comp.cls in OPENINGS:
        layer = OPENINGS[comp.cls](s, look, rng)
        height = layer.height_mm
        return ComponentTextures(
            layer, normals_from_height(height, s.texel_mm), np.zeros(s.shape, np.uint8)
        )
    render: tx.Layer | None = None  # the plaster under a wall's paint
    if comp.cls == C.WALL:
        core = tx.masonry(
            s, _vary(look.brick, rng, 0.04), look.mortar, look.brick_mm, look.joint_mm, rng
        )
        render = tx.plaster(s, _vary(look.plaster, rng, 0.02), rng)
        finish = tx.paint(s, render, _vary(look.paint, rng, 0.02), rng)
    else:
        core = tx.concrete(s, _vary(look.concrete, rng, 0.03), rng)
        colour = look.paint if comp.cls == C.PARAPET else look.frame_paint
        if comp.cls in (C.COLUMN, C.BEAM, C.PARAPET) and colour is not None:
            finish = tx.paint(s, core, _vary(colour, rng, 0.02), rng)
        else:
            finish = core
    finish = _hard_negatives(building, comp, s, finish)
    finish = tx.dirt(s, finish, rng, streaks=_streaks(building, comp))
    labels = np.zeros(s.shape, np.uint8)
    layer = finish
    broken = np.zeros(s.shape, bool)
    cracks = None
    if damage is not None:
        spall = atlas_layer(comp, damage, "spall")
        rebar = atlas_layer(comp, damage, "rebar")
        spall_depth = atlas_layer(comp, damage, "spall_depth_mm")
        layer = tx.Layer(
            layer.base.copy(), layer.roughness.copy(), layer.metallic.copy(), layer.height_mm.copy()
        )
        if spall.any():  # layers of the damage are made over its bounding box only
            w = _bbox(spall)
            sub = tx.crop(s, w)
            hole = _spall_surface(
                tx.fracture(sub, core.crop(w), rng),
                core.crop(w) if render is None else render.crop(w),
                spall[w],
                _rim(comp, damage, spall)[w],
                spall_depth[w],
            )
            layer.paste(w, spall[w], hole)
        if rebar.any():
            w = _bbox(rebar)
            steel = tx.rust(tx.crop(s, w), rng)
            # the steel surface sits just above the spall bottom
            steel = tx.Layer(steel.base, steel.roughness, steel.metallic, -spall_depth[w] * 0.9)
            layer.paste(w, rebar[w], steel)
        labels[spall] = SPALL
        labels[rebar] = REBAR
        broken = spall
        cracks = crack_map(
            [(_crack_line(sh.masks)[::-1], sh.offset) for sh in damage.sheets],
            comp.atlas_size,
            damage.params.crack_width_mm,
            s.texel_mm,
            seeds.child("materials", comp.name, "crack_width").rng(),  # its own stream
        )
    normal = normals_from_height(finish.height_mm, s.texel_mm)
    if broken.any():
        # inside a spall: the damaged relief, tilted by the fracture's roughness;
        # outside it the undamaged normals, so that an unlabelled texel looks undamaged
        tilt = np.zeros((*s.shape, 2), np.float32)
        k = int(broken.sum())
        angle = rng.uniform(0, 2 * np.pi, k)
        size = 0.2 + np.abs(rng.normal(0, 0.35, k))  # slope 0.2 and more: >= 11 degrees
        tilt[broken] = np.stack([np.cos(angle), np.sin(angle)], -1) * size[:, None]
        damaged = normals_from_height(layer.height_mm, s.texel_mm, tilt)
        # where the tilt happens to cancel the damaged relief's slope, tilt the other way
        flat = _angle(damaged, normal) < 2.0
        if flat.any():
            other = normals_from_height(layer.height_mm, s.texel_mm, -tilt)
            damaged = np.where(flat[..., None], other, damaged)
        normal = np.where(broken[..., None], damaged, normal)
    field = None
    if damage is not None and all(sh.masks.spall_field is not None for sh in damage.sheets):
        field = spall_code(atlas_layer(comp, damage, "spall_field"), labels > 0)
    return ComponentTextures(layer, normal, labels, cracks, field)


def textured_meshes(
    building: Building,
    seeds: Seeds,
    damage: list[ComponentDamage] | None = None,
    workers: int = 2,
    progress: bool | None = None,
) -> list[SceneMesh]:
    """The scene meshes of ``building`` with procedural layered materials on every
    component, its damage drawn from ``damage`` and the damage labels from the same masks; spalls
    are holes in their face filled by a relief mesh (``rastergen.materials.relief``);
    every damaged component carries its state (DS + 1) as its damage-state label
    (components without a damage model: 0). ``progress``: see ``rastergen.progress``."""
    look = building_look(building, seeds)
    by_name = {d.name: d for d in damage or []}

    with progress_.task(
        f"{building.spec.name}: textures", len(building.components), "component", enabled=progress
    ) as bar:

        def maps(comp: Component) -> tuple[dict[str, np.ndarray], CrackMap | None]:
            t = component_textures(building, comp, look, seeds, by_name.get(comp.name))
            out = t.scene_maps(), t.crack
            bar.update()
            return out

        with ThreadPoolExecutor(max_workers=workers) as pool:  # numpy / OpenCV release the GIL
            textures = list(pool.map(maps, building.components))
    steel = Material("rebar", (0.19, 0.075, 0.03, 1.0), 0.6, 0.6)  # rusted, partly bare
    meshes, rooms = [], window_rooms(building)
    for comp, (tex, cracks) in zip(building.components, textures, strict=True):
        d = by_name.get(comp.name)
        damage_map = tex.pop("damage_map") if d is not None else None
        tex.pop("damage_map", None)
        field = tex.pop("spall_field", None)
        # glass: the map's roughness scaled to a glossy range (the GLOSSY variant)
        rough = 0.12 if comp.cls == C.WINDOW_PANE else 1.0
        material = Material(comp.name, (1.0, 1.0, 1.0, 1.0), rough, 1.0, **tex)
        state = 0 if d is None else d.params.state + 1
        relief = relief_levels(comp, d) if d is not None else None
        room = rooms.get(comp.instance_id)
        face = replace(
            component_mesh(comp, material, state, damage_map, room),
            crack_map=cracks,
            spall_field=field if damage_map is not None else None,
        )
        if relief is None:
            meshes.append(face)
            continue
        assert d is not None  # relief is only made for a damaged component
        bars = rebar_geometry(building, comp, d) if comp.cls in (C.COLUMN, C.BEAM) else None
        if bars is not None:  # exposed steel as cylinders, labelled rebar all over
            v, n, f = bars
            uv = np.zeros((len(v), 2), np.float32)
            meshes.append(
                replace(
                    face,
                    name=f"{comp.name}/rebar",
                    vertices=v,
                    normals=n,
                    uvs=uv,
                    faces=f,
                    material=steel,
                    damage_map=_REBAR_MAP,
                    crack_map=None,
                    spall_field=None,
                )
            )
        # the spalls are holes in the face, filled from behind by their relief
        meshes.append(replace(face, cut=True))
        (v, n, uv, f), coarser = relief
        # all of the relief is inside a spall: seen through the hole at an angle it shows
        # points whose texel lies outside the spall, still spall
        meshes.append(
            replace(
                face,
                name=f"{comp.name}/relief",
                vertices=v,
                normals=n,
                uvs=uv,
                faces=f,
                crack_map=None,
                inside_spall=True,
                coarser=coarser,  # the raster backend's distant frames
            )
        )
    return meshes
