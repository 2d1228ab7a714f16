"""What the raster backend uploads for a scene, computed on the CPU: ``plan_upload``.

An ``UploadPlan`` is plain arrays and small records: the interleaved vertex buffer,
the index buffer, the textures with their full mip chains, and the draw groups that
say which run of the index buffer is drawn with which textures and program variant.
The renderer turns a plan into GL objects without computing anything (no mipmap
generation on the GL), and ``rastergen.store`` keeps plans on disk, so a prepared
scene opens by uploading its stored plan as it is. Cold and warm opens go through the
same plan, so they render the same bits.

Texture pages (``rastergen.render.pages``): the maps of every mesh whose maps share one
size and whose UVs stay in [0, 1] are packed into shared pages, those meshes' UVs
remapped into their rectangle, and everything that shares a page and a program
variant is drawn in one call.

Mip chains (``mip_chain``): each level is the 2x2 box average of the one above (area
weights where a side is odd), down to 1x1, as GL's ``glGenerateMipmap`` specifies; the
sRGB base map is averaged in linear light (16-bit linear intermediates), the surface
map (normal xy, roughness, metal) as stored. The damage labels in the base map's alpha
are fetched at level 0 with ``texelFetch``; their coarser levels are never read.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from rastergen.constants import (
    CRACK_FAR,
    CRACK_WIDTH_STEPS,
    DAMAGE_ID,
    SPALL_ID_BITS,
    SPALL_STEPS,
    SPALL_ZERO,
)
from rastergen.core.scene import SceneMesh
from rastergen.render.pages import pack, paste

#: bump when a plan's layout or content changes (vertex layout, page packing, mips)
# 2: page groups marked, AO maps (rastergen.render.bake); 3: spall field, rooms;
# 4: the AO atlas UVs of the meshes off the pages; 5: levels of detail (LodTable)
UPLOAD_REVISION = 5
#: page side in texels (llvmpipe allows 16384: 1 GiB per RGBA page)
PAGE_LIMIT = 8192
#: floats per vertex: position 3, normal 3, uv 2, tangent 4, ids 4 (uint32 bits), crack 2,
#: room 6 (a window pane's point in its room, metres, the room's width, height and depth,
#: and its cell id: SceneMesh.room), AO atlas uv 2 (meshes off the texture pages: their
#: point in the AO atlas that ``rastergen.render.bake`` lays out; zero before the bake)
VERTEX_FLOATS = 26
#: the same interleaved layout as GL attributes (104 bytes), one for every program that
#: reads the plan's buffer: attribute, format, bytes (a program skips what it does not
#: read as padding)
VERTEX_LAYOUT = (
    ("in_position", "3f", 12),
    ("in_normal", "3f", 12),
    ("in_uv", "2f", 8),
    ("in_tangent", "4f", 16),
    ("in_ids", "4u", 16),
    ("in_crack", "2f", 8),  # crack half width and offset range, texels (CrackMap)
    ("in_room", "4f", 16),  # a pane's point in its room and the room's size (SceneMesh.room)
    ("in_room_cell", "2f", 8),  # the room's depth and its cell id
    ("in_ao_uv", "2f", 8),  # the AO atlas of the meshes off the pages (rastergen.render.bake)
)
assert sum(size for _, _, size in VERTEX_LAYOUT) == 4 * VERTEX_FLOATS


def vertex_format(attributes) -> tuple[str, ...]:
    """moderngl's buffer format and attribute names for a program whose attributes are
    ``attributes`` (``name in program``): ``VERTEX_LAYOUT``, what it does not read
    skipped as padding."""
    fmt = [f if name in attributes else f"{size}x" for name, f, size in VERTEX_LAYOUT]
    return (" ".join(fmt), *(name for name, _, _ in VERTEX_LAYOUT if name in attributes))


# page fill where a map is absent: white base, flat normal, factor-1 roughness and metal
MAP_FILL = {"base": 255, "normal": 128, "mr": 255, "crack": CRACK_FAR}


@dataclass(frozen=True, eq=False)
class TextureData:
    """One texture: ``kind`` "base" (sRGB RGBA8: colour, damage labels in alpha),
    "surface" (RGBA8: normal x and y, roughness, metal), "crack" (RGB8: offsets,
    width factor; nearest, one level) or "ao" (RG8: ambient occlusion, sky visibility;
    ``rastergen.render.bake``); ``levels`` in GL orientation (row 0 at v = 0), level 0 first."""

    kind: str
    levels: tuple[np.ndarray, ...]

    @property
    def size(self) -> tuple[int, int]:
        return self.levels[0].shape[1], self.levels[0].shape[0]

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in self.levels)


@dataclass(frozen=True)
class DrawGroup:
    """A run of the index buffer drawn in one call: same textures and program variant.
    Textures are indices into ``UploadPlan.textures``."""

    first: int
    count: int
    base_color: tuple[float, float, float, float]
    roughness: float
    metallic: float
    base: int | None
    surface: int | None
    normals: bool  # the surface map carries normals (NORMAL_MAP)
    damage: int | None  # the texture whose alpha holds the damage labels
    crack: int | None
    casts_shadow: bool
    cut: bool = False  # spall and rebar texels are holes (SceneMesh.cut)
    inside: bool = False  # labelled spall (or rebar) all over (SceneMesh.inside_spall)
    page: bool = False  # drawn from a texture page (its UVs are the page's)
    ao: int | None = None  # its page's ambient-occlusion map (rastergen.render.bake)
    ao_atlas: bool = False  # ``ao`` lies over the vertices' AO atlas UVs, not the page's
    ground_ao: bool = False  # shaded with the ground's AO map (UploadPlan.ground_ao)
    window: bool = False  # window panes with rooms behind (SceneMesh.room: WINDOW variant)


@dataclass(frozen=True)
class MapRect:
    """Where a mesh's map lies: texture index and its rectangle (GL orientation)."""

    texture: int
    x: int
    y: int
    width: int
    height: int

    def view(self, plan: UploadPlan) -> np.ndarray:
        a = plan.textures[self.texture].levels[0]
        return a[self.y : self.y + self.height, self.x : self.x + self.width]


@dataclass(frozen=True)
class MapSources:
    """Per mesh: where its base, surface and crack maps went (None: it has none)."""

    base: MapRect | None = None
    surface: MapRect | None = None
    crack: MapRect | None = None


@dataclass(frozen=True, eq=False)
class LodTable:
    """The levels of detail in a plan (``SceneMesh.coarser``), one row per level of a
    mesh that has coarser levels: a frame draws, of each such mesh, the one level that
    its camera asks for (``rastergen.render.cull.lod_rows``). Level 0 is the mesh's
    own run inside its draw group; the coarser levels' runs lie after every group's, in
    no group, and are drawn with the group of their level 0 (its maps and variant), so
    the passes that draw whole groups (the shadow map, the AO bake, the environment
    capture) see level 0 alone."""

    group: np.ndarray  # (L,) int64: the draw group whose maps and variant it uses
    first: np.ndarray  # (L,) int64: its first index
    count: np.ndarray  # (L,) int64: its number of indices
    mesh: np.ndarray  # (L,) int64: the mesh (scene order): its levels switch together
    level: np.ndarray  # (L,) int64: 0 the mesh's own geometry, then coarser
    below: np.ndarray  # (L,) float64: drawn under this many pixels a metre (level 0: inf)
    lo: np.ndarray  # (L, 3) float64: the mesh's bounding box (level 0's)
    hi: np.ndarray  # (L, 3) float64

    def __len__(self) -> int:
        return len(self.first)


@dataclass(frozen=True, eq=False)
class UploadPlan:
    vertices: np.ndarray  # (N, VERTEX_FLOATS) float32
    indices: np.ndarray  # (3 F,) uint32
    textures: tuple[TextureData, ...]
    groups: tuple[DrawGroup, ...]
    sources: tuple[MapSources, ...]  # one per mesh of the scene, in scene order
    bounds: np.ndarray  # (2, 3) of every mesh
    caster_bounds: np.ndarray | None  # (2, 3) of the shadow casters
    page_limit: int = PAGE_LIMIT
    # the ground's AO map (a texture index) over the world rectangle (x0, y0, x1, y1)
    ground_ao: int | None = None
    ground_rect: tuple[float, float, float, float] | None = None
    lods: LodTable | None = None  # the meshes' coarser levels (None: there are none)

    @property
    def texture_bytes(self) -> int:
        return sum(t.nbytes for t in self.textures)

    @property
    def largest_texture(self) -> int:
        return max((max(t.size) for t in self.textures), default=0)


# -- mip chains ------------------------------------------------------------------------
def _srgb_lut() -> tuple[np.ndarray, np.ndarray]:
    c = np.arange(256) / 255.0
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    to_lin = np.round(lin * 65535).astype(np.uint16)
    x = np.arange(65536) / 65535.0
    s = np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)
    to_srgb = np.clip(np.round(s * 255), 0, 255).astype(np.uint8)
    return to_lin, to_srgb


_TO_LINEAR, _TO_SRGB = _srgb_lut()


def _half(image: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    size = (max(1, w // 2), max(1, h // 2))
    out = cv2.resize(image, size, interpolation=cv2.INTER_AREA)
    return out.reshape(size[1], size[0], *image.shape[2:])


def mip_chain(level0: np.ndarray, srgb: bool) -> tuple[np.ndarray, ...]:
    """``level0`` (H, W, C) uint8 and its mip levels down to 1x1. With ``srgb`` the
    colour channels are averaged in linear light and the last channel (alpha) as is."""
    levels = [np.ascontiguousarray(level0)]
    if srgb:
        current = cv2.LUT(level0, _TO_LINEAR)  # parallel; numpy's take is 5x slower
        current[..., 3] = level0[..., 3]
        current[..., 3] *= 257
    else:
        current = level0
    while current.shape[0] > 1 or current.shape[1] > 1:
        current = _half(current)
        if srgb:
            out = np.take(_TO_SRGB, current)  # type: ignore[arg-type]
            out[..., 3] = (current[..., 3].astype(np.uint32) + 128) // 257
            levels.append(out)
        else:
            levels.append(current)
    return tuple(levels)


# -- the meshes' maps in upload layout ---------------------------------------------------
def mesh_maps(m: SceneMesh) -> dict[str, np.ndarray]:
    """A mesh's maps as GL images (row 0 at v = 0) in upload layout: base RGBA8 (sRGB);
    one "surface" RGBA8 map of the normal's x and y (the shader rebuilds z) with
    roughness and metal (glTF's G and B), so that shading samples two maps, not three
    (a metallic-roughness map of another size than the normal map is resized to it).
    The damage labels ride in the base map's alpha (0 where there is no damage map;
    base colour alpha is not used for shading): the label pass fetches them at level 0
    with ``texelFetch``, exact, and they cost no texture of their own. A mesh with a
    damage map and no base map gets a white base map (factor 1 after sRGB decoding)."""
    mat, out = m.material, {}
    damage = m.damage_map
    if mat.base_color_map is not None or damage is not None:
        if mat.base_color_map is not None:
            rgb = mat.base_color_map[::-1, :, :3]
        else:
            assert damage is not None  # no base map: the damage map asks for one
            rgb = np.full((*damage.shape, 3), 255, np.uint8)
        a = np.zeros((*rgb.shape[:2], 4), np.uint8)
        a[..., :3] = rgb
        if damage is not None:
            a[..., 3] = damage_alpha(damage, m.spall_field)[::-1]
        out["base"] = a
    normal, mr = mat.normal_map, mat.metallic_roughness_map
    if normal is not None or mr is not None:
        sized = normal if normal is not None else mr
        assert sized is not None
        shape = sized.shape[:2]
        surface = np.zeros((*shape, 4), np.uint8)
        surface[..., :2] = normal[::-1, :, :2] if normal is not None else MAP_FILL["normal"]
        if mr is not None and mr.shape[:2] != shape:
            mr = cv2.resize(mr, (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR)
        surface[..., 2:] = mr[::-1, :, 1:3] if mr is not None else MAP_FILL["mr"]
        out["surface"] = surface
    if m.crack_map is not None:  # the vectors keep their (+u, +v) components
        out["crack"] = m.crack_map.offsets[::-1]
    return {k: np.ascontiguousarray(v, np.uint8) for k, v in out.items()}


def damage_alpha(damage: np.ndarray, field: np.ndarray | None) -> np.ndarray:
    """(H, W) uint8 base-map alpha of a damage map and its spall field (``SceneMesh``):
    the DAMAGE id in the low ``SPALL_ID_BITS`` bits, the field above them
    (``rastergen.constants``). Without a field a hole's edge runs between its texels'
    centres: spall and rebar texels store ``SPALL_ZERO + SPALL_STEPS``, the others
    ``SPALL_ZERO - SPALL_STEPS``."""
    if int(damage.max(initial=0)) >> SPALL_ID_BITS:
        raise ValueError(f"damage ids above {2**SPALL_ID_BITS - 1}: no room for the field")
    if field is None:
        hole = (damage == DAMAGE_ID["spall"]) | (damage == DAMAGE_ID["rebar"])
        field = np.where(hole, SPALL_ZERO + SPALL_STEPS, SPALL_ZERO - SPALL_STEPS)
    return (damage.astype(np.uint8) | (field.astype(np.uint8) << SPALL_ID_BITS)).astype(np.uint8)


def damage_of_alpha(alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(damage ids, spall field) of a base-map alpha (``damage_alpha``'s inverse)."""
    return alpha & (2**SPALL_ID_BITS - 1), alpha >> SPALL_ID_BITS


def _packable(m: SceneMesh) -> tuple[int, int] | None:
    """(width, height) of a mesh's maps if they can go on a page: the material has a
    map, every map has one size and the UVs do not wrap."""
    mat = m.material
    maps = [mat.base_color_map, mat.normal_map, mat.metallic_roughness_map]
    if all(a is None for a in maps):
        return None
    crack = m.crack_map.offsets if m.crack_map is not None else None
    shapes = {a.shape[:2] for a in (*maps, m.damage_map, m.spall_field, crack) if a is not None}
    if len(shapes) != 1 or len(m.uvs) == 0:
        return None
    if m.uvs.min() < -1e-4 or m.uvs.max() > 1 + 1e-4:
        return None
    h, w = shapes.pop()
    return w, h


def tangents(vertices: np.ndarray, uvs: np.ndarray, faces: np.ndarray, normals) -> np.ndarray:
    """(V, 4) float32 tangents (xyz, handedness w) from UV gradients, per triangle corner."""
    v = vertices[faces].astype(np.float64)
    t = uvs[faces].astype(np.float64)
    e1, e2 = v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]
    d1, d2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    det = np.where(np.abs(det) < 1e-20, 1e-20, det)
    tan = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) / det[:, None]
    bit = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) / det[:, None]
    out = np.zeros((len(vertices), 4))
    for k in range(3):  # accumulate onto the corners' vertices
        np.add.at(out[:, :3], faces[:, k], tan)
    n = normals.astype(np.float64)
    out[:, :3] -= n * np.sum(out[:, :3] * n, axis=1, keepdims=True)
    out[:, :3] /= np.maximum(np.linalg.norm(out[:, :3], axis=1, keepdims=True), 1e-12)
    hand = np.zeros(len(vertices))
    np.add.at(hand, faces[:, 0], np.sum(np.cross(n[faces[:, 0]], tan) * bit, axis=1))
    out[:, 3] = np.where(hand < 0, -1.0, 1.0)
    return out.astype(np.float32)


# -- the plan ------------------------------------------------------------------------------
class _Textures:
    """The plan's textures as they are made (indices into one list)."""

    def __init__(self) -> None:
        self.items: list[TextureData] = []

    def add(self, kind: str, level0: np.ndarray) -> int:
        if kind == "crack":
            levels: tuple[np.ndarray, ...] = (np.ascontiguousarray(level0, np.uint8),)
        else:
            levels = mip_chain(level0, srgb=kind == "base")
        self.items.append(TextureData(kind, levels))
        return len(self.items) - 1


def plan_upload(
    meshes: tuple[SceneMesh, ...], pack_pages: bool = True, page_limit: int = PAGE_LIMIT
) -> UploadPlan:
    """The vertex and index buffers, textures (with mip chains) and draw groups of
    ``meshes``; ``pack_pages`` off gives every material its own textures."""
    # texture pages: one slot per (material, damage map) of the packable meshes (a
    # face and its spall relief share one; the face's crack map goes with it)
    slot_of: dict[tuple[int, int], int] = {}
    slots: list[SceneMesh] = []
    sizes: list[tuple[int, int]] = []
    mesh_slot: list[int | None] = []
    for m in meshes:
        size = _packable(m) if pack_pages else None
        key, slot = (id(m.material), id(m.damage_map)), None
        if size is not None:
            if key not in slot_of:
                slot_of[key] = len(slots)
                slots.append(m)
                sizes.append(size)
            slot = slot_of[key]
            held = slots[slot].crack_map
            if m.crack_map is not None and held is None:
                slots[slot] = m
            elif m.crack_map is not None and held is not m.crack_map:
                slot = None  # another crack map over the same maps: its own textures
        mesh_slot.append(slot)
    page_sizes, places = pack(sizes, page_limit)
    mesh_slot = [None if s is None or places[s] is None else s for s in mesh_slot]
    tex = _Textures()
    pages = _pages(tex, page_sizes, slots, places)
    page_normals = [False] * len(page_sizes)
    page_damage = [False] * len(page_sizes)
    for m, p in zip(slots, places, strict=True):
        if p is not None:
            page_normals[p.page] |= m.material.normal_map is not None
            page_damage[p.page] |= m.damage_map is not None
    # one draw per run of meshes with equal keys. The keys order the draws, and so
    # decide any depth tie: they hold the order in which the scene first shows each
    # material or map, never a memory address (which differs from process to process)
    own_tex: dict[tuple[int, int], dict[str, int]] = {}
    crack_tex: dict[int, int] = {}
    seen: dict[int, int] = {}

    def rank(obj: object) -> int:
        return seen.setdefault(id(obj), len(seen)) if obj is not None else -1

    # (draw order key, its (cut, inside, casts, window) flags, mesh index)
    keyed: list[tuple[tuple[object, ...], tuple[bool, ...], int]] = []
    for i, m in enumerate(meshes):
        has = m.damage_map is not None
        flags = (
            m.crack_map is not None,
            m.cut and has,
            m.inside_spall and has,
            m.casts_shadow,
            m.room is not None,
        )
        s = mesh_slot[i]
        if s is None:
            maps = (rank(m.material), rank(m.damage_map), rank(m.crack_map))
            keyed.append((("own", *maps, *flags), flags[1:], i))
        else:
            uniforms = (*m.material.base_color, m.material.roughness, m.material.metallic)
            keyed.append((("page", places[s].page, *uniforms, *flags), flags[1:], i))
    keyed.sort(key=lambda k: k[0])
    sources: list[MapSources] = [MapSources()] * len(meshes)
    groups: list[DrawGroup] = []
    # levels of detail: (group, first, count, mesh, level, below) rows; meshes to add
    lod_rows: list[tuple[int, int, int, int, int, float]] = []
    coarse: list[tuple[int, int, int | None]] = []
    verts, idx, base, first, last = [], [], 0, 0, None
    for order, (cut, inside, casts, window), i in keyed:
        m, s = meshes[i], mesh_slot[i]
        n = len(m.vertices)
        uvs = m.uvs
        normals = m.material.normal_map is not None
        if s is None:
            # the base map carries the damage labels: one set per (material, map)
            own = (id(m.material), id(m.damage_map))
            if own not in own_tex:
                own_maps = mesh_maps(m)
                own_tex[own] = {
                    k: tex.add(k, own_maps[k]) for k in ("base", "surface") if k in own_maps
                }
            textures = own_tex[own]
            crack = None
            if m.crack_map is not None:
                if id(m.crack_map) not in crack_tex:
                    # the vectors keep their (+u, +v) components; rows as GL's
                    crack_tex[id(m.crack_map)] = tex.add("crack", m.crack_map.offsets[::-1])
                crack = crack_tex[id(m.crack_map)]
            damage = textures.get("base") if m.damage_map is not None else None
            rects = {
                k: MapRect(t, 0, 0, *tex.items[t].size)
                for k, t in (*textures.items(), ("crack", crack))
                if t is not None
            }
        else:
            p = places[s]
            page = pages[p.page]
            textures = {k: v for k, v in page.items() if k in ("base", "surface")}
            damage = textures["base"] if page_damage[p.page] else None
            # the page's crack field only for a mesh with cracks: the others (a face's
            # relief, panes and frames beside a cracked wall) would run the CRACK
            # variant's fetches for nothing (their in_crack is 0: no crack anywhere)
            crack = page.get("crack") if m.crack_map is not None else None
            uvs = p.remap(m.uvs, tex.items[textures["base"]].size)
            normals = page_normals[p.page]
            rects = {k: MapRect(page[k], p.x, p.y, p.width, p.height) for k in page}
        mat = m.material
        sources[i] = MapSources(
            rects.get("base")
            if mat.base_color_map is not None or m.damage_map is not None
            else None,
            rects.get("surface")
            if mat.normal_map is not None or mat.metallic_roughness_map is not None
            else None,
            rects.get("crack") if m.crack_map is not None else None,
        )
        verts.append(_vertex_block(m, m.vertices, m.normals, m.uvs, uvs, m.faces))
        idx.append((m.faces.astype(np.uint32) + base).ravel())
        if order == last:
            groups[-1] = replace(groups[-1], count=groups[-1].count + m.faces.size)
        else:
            groups.append(
                DrawGroup(
                    first,
                    m.faces.size,
                    tuple(float(c) for c in mat.base_color),  # type: ignore[arg-type]
                    float(mat.roughness),
                    float(mat.metallic),
                    textures.get("base"),
                    textures.get("surface"),
                    normals,
                    damage,
                    crack,
                    casts,
                    cut,
                    inside,
                    page=s is not None,
                    window=window,
                )
            )
        last = order
        if m.coarser:  # levels of detail
            lod_rows.append((len(groups) - 1, first, m.faces.size, i, 0, np.inf))
            coarse.append((len(groups) - 1, i, s))
        base, first = base + n, first + m.faces.size
    # the coarser levels after every group's run, drawn with their level 0's group
    for group, i, s in coarse:
        m = meshes[i]
        for level, lod in enumerate(m.coarser, start=1):
            uvs = (
                lod.uvs
                if s is None
                else places[s].remap(lod.uvs, tex.items[pages[places[s].page]["base"]].size)
            )
            verts.append(_vertex_block(m, lod.vertices, lod.normals, lod.uvs, uvs, lod.faces))
            idx.append((lod.faces.astype(np.uint32) + base).ravel())
            lod_rows.append((group, first, lod.faces.size, i, level, float(lod.below_px_per_m)))
            base, first = base + len(lod.vertices), first + lod.faces.size
    bounds = np.stack([np.stack([m.vertices.min(0), m.vertices.max(0)]) for m in meshes])
    casters = [k for k, m in enumerate(meshes) if m.casts_shadow]
    cb = bounds[casters] if casters else None
    return UploadPlan(
        np.concatenate(verts),
        np.concatenate(idx),
        tuple(tex.items),
        tuple(groups),
        tuple(sources),
        np.stack([bounds[:, 0].min(0), bounds[:, 1].max(0)]).astype(np.float64),
        np.stack([cb[:, 0].min(0), cb[:, 1].max(0)]) if cb is not None else None,
        page_limit,
        lods=_lod_table(lod_rows, bounds) if lod_rows else None,
    )


def _lod_table(rows, bounds: np.ndarray) -> LodTable:
    group, first, count, mesh, level, below = (np.array(c) for c in zip(*rows, strict=True))
    box = bounds[mesh].astype(np.float64)
    return LodTable(
        group.astype(np.int64),
        first.astype(np.int64),
        count.astype(np.int64),
        mesh.astype(np.int64),
        level.astype(np.int64),
        below.astype(np.float64),
        box[:, 0],
        box[:, 1],
    )


def _vertex_block(m: SceneMesh, vertices, normals, own_uvs, uvs, faces) -> np.ndarray:
    """(V, VERTEX_FLOATS) float32: the interleaved vertices of ``m``'s geometry
    ``vertices``, ``normals``, ``faces`` (its own geometry or a coarser level's), with
    ``uvs`` as drawn (remapped into a page) and tangents from ``own_uvs``."""
    n = len(vertices)
    labels = [m.component_class, m.instance_id, m.damage_state, m.scene_class]
    ids = np.tile(np.array(labels, np.uint32), (n, 1))
    block = np.zeros((n, VERTEX_FLOATS), np.float32)
    block[:, 0:3], block[:, 3:6], block[:, 6:8] = vertices, normals, uvs
    block[:, 8:12] = tangents(vertices, own_uvs, faces, normals)
    block[:, 12:16] = ids.view(np.float32)
    if m.crack_map is not None:
        block[:, 16:18] = m.crack_map.half_width, m.crack_map.range
    if m.room is not None:
        block[:, 18:20] = m.room.coordinates(vertices)
        block[:, 20:24] = m.room.width, m.room.height, m.room.depth, m.room.cell
    return block


def _filled(shape: tuple[int, int], texel: tuple[int, ...]) -> np.ndarray:
    value = np.frombuffer(bytes(texel), np.uint32)[0]
    return np.full(shape, value, np.uint32).view(np.uint8).reshape(*shape, 4)


def _pages(tex: _Textures, sizes, slots: list[SceneMesh], places) -> list[dict[str, int]]:
    """Fill the texture pages (``rastergen.render.pages``) and add them to ``tex``."""
    out = []
    for k, (w, h) in enumerate(sizes):
        here = [(m, p) for m, p in zip(slots, places, strict=True) if p and p.page == k]
        # filled a texel (4 bytes) at a time: white and no damage; flat normal, factor-1
        # roughness and metal
        base = _filled((h, w), (MAP_FILL["base"],) * 3 + (0,))
        surface = _filled((h, w), (MAP_FILL["normal"],) * 2 + (MAP_FILL["mr"],) * 2)
        arrays = {"base": base, "surface": surface}
        if any(m.crack_map is not None for m, _ in here):
            # no crack near: offsets at + range, width factor 1
            arrays["crack"] = np.full((h, w, 3), MAP_FILL["crack"], np.uint8)
            arrays["crack"][..., 2] = CRACK_WIDTH_STEPS
        for m, p in here:
            for name, image in mesh_maps(m).items():
                paste(arrays[name], p, image)
        out.append({n: tex.add(n, a) for n, a in arrays.items()})
    return out
