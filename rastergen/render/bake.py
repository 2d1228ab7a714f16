"""Ambient occlusion and sky visibility, baked once per prepared scene: ``bake_ambient``.

Screen-space ambient occlusion costs 80-110 ms per 1080p frame on llvmpipe; a bake
costs a texture fetch per pixel. Two kinds of bake target get a map:

* every texture page (``rastergen.render.pages``: the building's components, spall
  reliefs included) gets an AO map over the page's own UV space, one AO texel per
  ``AO_STEP`` x ``AO_STEP`` page texels (4 cm at the damage textures' 5 mm), sampled
  with the page UVs the image pass already has;
* the ground (the ``scene`` classes ground, road, road marking, sidewalk and curb) gets
  one map seen from above, ``GROUND_SIZE`` texels across the ground's extent, sampled
  by world x and y: the contact shadow of the buildings, trees and cars on it.

A texel's four values are the cosine-weighted fraction of its hemisphere that is open
(ambient occlusion: the factor of the light of the occluders, ``1 - AO``), the same over
the part of the hemisphere above the horizon (sky visibility: the glossy sky
reflection's factor), and over that part split in two: the sky's low band, from the
horizon up to ``SKY_LOW_DEG`` (``rastergen.constants``), and the sky above it. The image
pass lights each band by its own irradiance (``core.sky.sh_irradiance_parts``): in a
street the neighbours hide the low sky first, and a clear sky is brightest there, so one
open fraction for the whole sky lit a street's lower walls and pavements with a fifth
more sky than they see (a hemicube gathered at the quickstart's lower south wall).
They come from ``DIRECTIONS`` fixed directions over the sphere (a Fibonacci lattice):
per direction a depth map of the occluders is rendered orthographically along it, as
the sun's shadow map is, and every texel facing it adds ``cos`` x visibility
(``shaders/bake.glsl``); cut spall texels are holes, as in every other pass, so the
cavities' floors see the sky through their openings. The ground classes are not
occluders: the analytic sky's radiance below the horizon stands in for them (a wall
standing on the ground is not darkened by the ground itself). Texels that no
triangle covers (chart gutters) take the mean of their covered neighbours.

* every other mesh (what is not on a page and not ground: neighbours, cars, trees,
  poles, fixtures and rebar, whose own UVs tile their textures) gets a texel of one
  AO atlas laid out by xatlas (``ATLAS_TEXELS_PER_M``, at most ``ATLAS_LIMIT``
  texels across), sampled with the atlas UVs the bake writes into the vertices
  (``VERTEX_FLOATS``' last two). xatlas cuts the meshes into charts and so splits
  their vertices along the seams; every triangle keeps its corners' values and its
  place in the index buffer, so every pass draws the same triangles in the same
  order and the labels stay bit for bit what they were. The atlas has one level: its
  charts would bleed into each other in mip levels.

The image pass multiplies the ambient diffuse light by a multi-bounce form of the
occlusion (Jimenez et al. 2016, "Practical real-time strategies for accurate indirect
occlusion": occluders reflect light of their own albedo) and the sky reflection by
the sky visibility. Nothing in the label passes changes.
"""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import moderngl
import numpy as np
import xatlas

from rastergen.labels import SCENE
from rastergen.render.context import clip_depth_zero_to_one, create_context, damage_texture
from rastergen.render.shaders import load_program, uniform
from rastergen.render.upload import TextureData, UploadPlan, mip_chain, vertex_format

#: page texels per AO texel along each side
AO_STEP = 8
#: texels across the ground map's longer side
GROUND_SIZE = 1024
#: directions over the whole sphere (about half face any one texel): 256 keep the
#: cosine-weighted open fraction within 5 % of closed forms (tests/render/test_bake.py)
DIRECTIONS = 256
#: side of each direction's depth map
DEPTH_SIZE = 1024
#: directions gathered per pass (``shaders/bake.glsl`` spells out this many taps)
BATCH = 8
#: metres of ground mapped beyond what stands on it
GROUND_MARGIN_M = 10.0
#: the AO atlas of the meshes off the pages: texels per metre at most, and the most
#: texels along its side (fewer per metre where the surfaces would need more)
ATLAS_TEXELS_PER_M = 5.0
ATLAS_LIMIT = 2048
#: texels between charts (bilinear lookups stay inside their chart)
ATLAS_PADDING = 2
#: bump when the bake's method or layout changes (prepared scenes are re-made)
BAKE_REVISION = 3  # 2: the AO atlas of the meshes off the pages; 3: the sky's two bands
#: the ``scene`` classes baked as ground, and left out of the occluders
GROUND_CLASSES = tuple(
    SCENE.by_name(n).id for n in ("ground", "road", "road_marking", "sidewalk", "curb")
)


def directions(n: int | None = None) -> np.ndarray:
    """(n, 3) unit vectors spread evenly over the sphere (a Fibonacci lattice; n:
    ``DIRECTIONS``)."""
    n = DIRECTIONS if n is None else n
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = k * math.pi * (3.0 - math.sqrt(5.0))
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], -1)


def _ortho(centre: np.ndarray, d: np.ndarray, radius: float, depth: float) -> np.ndarray:
    """World -> clip space of an orthographic view along ``-d`` from far out along ``d``:
    ``radius`` around ``centre`` across, ``depth`` metres deep (both ways of it)."""
    up = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.99 else np.array([1.0, 0.0, 0.0])
    back = d / np.linalg.norm(d)  # the view looks along -back
    right = np.cross(up, back)
    right /= np.linalg.norm(right)
    top = np.cross(back, right)
    view = np.eye(4)
    view[:3, :3] = np.stack([right, top, back])
    view[:3, 3] = -view[:3, :3] @ centre
    # eye space z: +depth (towards d) maps to clip -1 (near), -depth to +1
    proj = np.diag([1.0 / radius, 1.0 / radius, -1.0 / depth, 1.0])
    return proj @ view


def _group_scene_class(plan: UploadPlan, first: int) -> int:
    """The ``scene`` label of the vertices of a draw group (ids ride in the vertex)."""
    v = int(plan.indices[first])
    return int(plan.vertices[v, 12:16].view(np.uint32)[3])


def _bounds(plan: UploadPlan, group_ids) -> np.ndarray | None:
    """(2, 3) bounds of the vertices of some draw groups (None: no groups)."""
    if not group_ids:
        return None
    ids = np.concatenate(
        [plan.indices[plan.groups[i].first : plan.groups[i].first + plan.groups[i].count]
         for i in group_ids]
    )  # fmt: skip
    xyz = plan.vertices[np.unique(ids), :3].astype(np.float64)
    return np.stack([xyz.min(0), xyz.max(0)])


def _fill_gaps(sums: np.ndarray, covered: np.ndarray, rounds: int = 6) -> np.ndarray:
    """Texels no triangle covered take the mean of their covered neighbours (grown
    outwards ``rounds`` texels; beyond that, open sky)."""
    out, have = sums.copy(), covered.astype(np.float32)
    for _ in range(rounds):
        if have.all():
            break
        w = cv2.blur(have, (3, 3), borderType=cv2.BORDER_CONSTANT)
        s = cv2.blur(out * have[..., None], (3, 3), borderType=cv2.BORDER_CONSTANT)
        grow = (have == 0) & (w > 0)
        out[grow] = s[grow] / w[grow][:, None]
        have = np.where(grow, 1.0, have).astype(np.float32)
    out[have == 0] = 1.0
    return out


class _Baker:
    def __init__(self, ctx: moderngl.Context, plan: UploadPlan) -> None:
        self.ctx, self.plan = ctx, plan
        # surface maps and the occluders' depth maps, each as a pair of programs: cut
        # meshes through the CUT variant (its discard costs the others llvmpipe's early
        # depth test, as in the raster backend)
        self.surface = (
            load_program(ctx, "bake.glsl", defines=("SURFACE",)),
            load_program(ctx, "bake.glsl", defines=("SURFACE", "CUT")),
        )
        self.atlas_surface = (
            load_program(ctx, "bake.glsl", defines=("SURFACE", "ATLAS")),
            load_program(ctx, "bake.glsl", defines=("SURFACE", "ATLAS", "CUT")),
        )
        self.gather = load_program(ctx, "bake.glsl", defines=("GATHER", f"BAKE_BATCH {BATCH}"))
        self.shadow = (
            load_program(ctx, "shadow.glsl"),
            load_program(ctx, "shadow.glsl", defines=("CUT",)),
        )
        self.vbo = ctx.buffer(plan.vertices)
        self.ibo = ctx.buffer(plan.indices)
        self.vaos: dict[int, moderngl.VertexArray] = {}
        quad = np.array([-1, -1, 1, -1, 1, 1, -1, -1, 1, 1, -1, 1], np.float32)
        self.quad_vbo = ctx.buffer(quad)
        self.quad = ctx.vertex_array(self.gather, [(self.quad_vbo, "2f", "in_ndc")])
        self.damage: dict[int, moderngl.Texture] = {}
        self.classes = [_group_scene_class(plan, g.first) for g in plan.groups]
        self.depth, self.depth_fbo = [], []
        for _ in range(BATCH):
            tex = ctx.depth_texture((DEPTH_SIZE, DEPTH_SIZE))
            tex.compare_func = "<="
            tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            tex.repeat_x = tex.repeat_y = False
            self.depth.append(tex)
            self.depth_fbo.append(ctx.framebuffer(depth_attachment=tex))

    def vao(self, prog: moderngl.Program) -> moderngl.VertexArray:
        if prog.glo not in self.vaos:
            self.vaos[prog.glo] = self.ctx.vertex_array(
                prog, [(self.vbo, *vertex_format(prog))], self.ibo
            )
        return self.vaos[prog.glo]

    def damage_texture(self, index: int) -> moderngl.Texture:
        """The damage labels (the base map's alpha) of texture ``index``, R8UI."""
        if index not in self.damage:
            self.damage[index] = damage_texture(self.ctx, self.plan.textures[index].levels[0])
        return self.damage[index]

    def _draw(self, progs: tuple[moderngl.Program, moderngl.Program], group_ids, holes=True):
        """Draw ``group_ids`` with ``progs`` (the plain program, then its CUT variant for
        the cut meshes; ``holes`` off: every mesh whole)."""
        for i in group_ids:
            g = self.plan.groups[i]
            cut = bool(holes and g.cut and g.damage is not None)
            use = progs[cut]
            if cut:
                assert g.damage is not None
                self.damage_texture(g.damage).use(location=0)
                uniform(use, "u_damage").value = 0
            self.vao(use).render(moderngl.TRIANGLES, vertices=g.count, first=g.first)

    def surface_maps(self, size, group_ids, uv_space: bool, world_to_map=None, atlas=False):
        """Float32 textures of world position and normal of ``group_ids`` over a target
        (``atlas``: placed by their AO atlas UVs)."""
        ctx = self.ctx
        pos = ctx.texture(size, 4, dtype="f4")
        nrm = ctx.texture(size, 4, dtype="f4")
        for t in (pos, nrm):
            t.filter = (moderngl.NEAREST, moderngl.NEAREST)
        depth = ctx.depth_renderbuffer(size)
        fbo = ctx.framebuffer([pos, nrm], depth)
        fbo.use()
        fbo.viewport = (0, 0, size[0], size[1])
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        ctx.disable(moderngl.CULL_FACE | moderngl.BLEND)
        progs = self.atlas_surface if atlas else self.surface
        for prog in () if atlas else progs:
            uniform(prog, "u_uv_space").value = uv_space
            if not uv_space:
                uniform(prog, "u_map").write(_mat(world_to_map))
        if uv_space or atlas:  # later draws win: faces after the reliefs they cover
            ctx.disable(moderngl.DEPTH_TEST)
        else:  # seen from above: the highest surface
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.depth_func = "<"
        self._draw(progs, group_ids)
        self.depth_fbo[0].use()  # never release the bound framebuffer (moderngl rebinds it)
        fbo.release()
        depth.release()
        return pos, nrm

    def occlusion(self, targets, occluders, dirs: np.ndarray, cut: bool = True) -> list[np.ndarray]:
        """Per target (its position and normal textures and size), (H, W, 4) float:
        AO, sky visibility, and the visibility of the sky's low band and of the sky
        above it. The depth maps, drawn from ``occluders`` (with their spall holes:
        ``cut``), frame the world points of every target at once."""
        ctx, plan = self.ctx, self.plan
        points = np.concatenate([t[3] for t in targets])
        lo, hi = points.min(0), points.max(0)
        centre = (lo + hi) / 2
        radius = float(np.linalg.norm(hi - lo) / 2) + 0.05
        reach = float(np.linalg.norm(plan.bounds[1] - plan.bounds[0])) + radius
        accs = []
        for _, _, size, _ in targets:
            acc = [ctx.texture(size, 4, dtype="f4") for _ in range(2)]  # all, the low band
            fbo = ctx.framebuffer(acc)
            fbo.use()
            fbo.clear(0.0, 0.0, 0.0, 0.0)
            accs.append((acc, fbo))
        texel = 2 * radius / DEPTH_SIZE  # metres per depth-map texel
        g = self.gather
        uniform(g, "u_position").value, uniform(g, "u_normal").value = 0, 1
        uniform(g, "u_depth").value = tuple(range(2, 2 + BATCH))
        uniform(g, "u_offset").value = 1.5 * texel
        uniform(g, "u_bias").value = 1.5 * texel / (2 * reach)
        clip_depth_zero_to_one(False)
        for b0 in range(0, len(dirs), BATCH):
            batch = dirs[b0 : b0 + BATCH]
            lights = [_ortho(centre, d, radius, reach) for d in batch]
            ctx.disable(moderngl.BLEND | moderngl.CULL_FACE)
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.depth_func = "<"
            for depth_fbo, light in zip(self.depth_fbo, lights, strict=False):
                depth_fbo.use()
                depth_fbo.viewport = (0, 0, DEPTH_SIZE, DEPTH_SIZE)
                depth_fbo.clear(depth=1.0)
                for prog in self.shadow:
                    uniform(prog, "u_light").write(_mat(light))
                self._draw(self.shadow, occluders, cut)
            ctx.disable(moderngl.DEPTH_TEST)
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = moderngl.ONE, moderngl.ONE
            pad = BATCH - len(batch)
            uniform(g, "u_light").write(b"".join(_mat(m) for m in [*lights, *[np.eye(4)] * pad]))
            uniform(g, "u_dir").write(
                np.concatenate([batch, np.zeros((pad, 3))]).astype(np.float32)
            )
            uniform(g, "u_count").value = len(batch)
            for k, tex in enumerate(self.depth):
                tex.use(location=2 + k)
            for (pos, nrm, size, _), (_, fbo) in zip(targets, accs, strict=True):
                fbo.use()
                fbo.viewport = (0, 0, size[0], size[1])
                pos.use(location=0)
                nrm.use(location=1)
                self.quad.render(moderngl.TRIANGLES)
        ctx.disable(moderngl.BLEND)
        self.depth_fbo[0].use()
        out = []
        for (_, _, size, _), (acc, fbo) in zip(targets, accs, strict=True):
            sums, low = (_read(a, size) for a in acc)
            fbo.release()
            for a in acc:
                a.release()
            covered = sums[..., 1] > 0
            ao = _share(sums[..., 0], sums[..., 1], covered, 0.0)
            sky = _share(sums[..., 2], sums[..., 3], sums[..., 3] > 0, ao)
            low_sky = _share(low[..., 0], low[..., 1], low[..., 1] > 0, sky)
            high = sums[..., 3] - low[..., 1]
            high_sky = _share(sums[..., 2] - low[..., 0], high, high > 1e-6, sky)
            maps = np.stack([ao, sky, low_sky, high_sky], -1).astype(np.float32)
            out.append(_fill_gaps(maps, covered))
        return out

    def release(self) -> None:
        owned: list[moderngl.VertexArray | moderngl.Texture | moderngl.Framebuffer]
        owned = [*self.vaos.values(), self.quad, *self.damage.values(), *self.depth_fbo]
        for obj in [*owned, *self.depth]:
            obj.release()
        for buffer in (self.quad_vbo, self.vbo, self.ibo):
            buffer.release()


def _share(visible: np.ndarray, total: np.ndarray, some: np.ndarray, other) -> np.ndarray:
    """The open share ``visible / total`` where ``some``, else ``other``."""
    return np.where(some, np.clip(visible / np.maximum(total, 1e-9), 0.0, 1.0), other)


def _mat(m: np.ndarray) -> bytes:
    """A matrix as a GLSL mat4 uniform's bytes (column-major float32)."""
    return np.ascontiguousarray(m.T, np.float32).tobytes()


def _encode(values: np.ndarray, mips: bool = True) -> TextureData:
    level0 = np.round(np.clip(values, 0, 1) * 255).astype(np.uint8)
    return TextureData("ao", mip_chain(level0, srgb=False) if mips else (level0,))


def _runs(plan: UploadPlan, group_ids) -> list[slice]:
    return [slice(plan.groups[i].first, plan.groups[i].first + plan.groups[i].count)
            for i in group_ids]  # fmt: skip


def atlas_layout(plan: UploadPlan, group_ids) -> tuple[UploadPlan, tuple[int, int]]:
    """``plan`` with the triangles of ``group_ids`` laid out in one AO atlas (xatlas):
    their vertices split along the charts' seams and carrying their atlas UVs, and the
    atlas's size in texels. Every index keeps its place and every triangle its
    corners' values (only the vertices it points at change); vertices nothing points
    at any more are dropped."""
    runs = _runs(plan, group_ids)
    if not runs:
        raise ValueError("no groups to lay out")
    idx = np.concatenate([plan.indices[r] for r in runs])
    ids, local = np.unique(idx, return_inverse=True)
    faces = local.reshape(-1, 3).astype(np.uint32)
    xyz = np.ascontiguousarray(plan.vertices[ids, :3])
    corners = xyz[faces].astype(np.float64)
    cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    area = 0.5 * float(np.linalg.norm(cross, axis=1).sum())
    # fewer texels per metre where the charts would not fit (xatlas fills about 80 %)
    per_m = min(ATLAS_TEXELS_PER_M, ATLAS_LIMIT * math.sqrt(0.7 / max(area, 1e-9)))
    for _ in range(8):  # then as packed: only tiny charts by the thousand stay larger
        atlas = xatlas.Atlas()
        atlas.add_mesh(xyz, faces, np.ascontiguousarray(plan.vertices[ids, 3:6]))
        pack = xatlas.PackOptions()
        pack.texels_per_unit, pack.padding, pack.bilinear = per_m, ATLAS_PADDING, True
        atlas.generate(xatlas.ChartOptions(), pack)
        if max(atlas.width, atlas.height) <= ATLAS_LIMIT:
            break
        per_m *= 0.9 * ATLAS_LIMIT / max(atlas.width, atlas.height)
    split, new_faces, uvs = atlas[0]
    if not np.array_equal(split[new_faces.reshape(-1)], faces.reshape(-1)):
        raise RuntimeError("xatlas changed the triangles it was given")
    # the vertices the other groups use, then the atlas's
    mine = np.zeros(len(plan.indices), bool)
    for r in runs:
        mine[r] = True
    kept = np.unique(plan.indices[~mine])
    remap = np.zeros(len(plan.vertices), np.uint32)
    remap[kept] = np.arange(len(kept), dtype=np.uint32)
    added = plan.vertices[ids[split]].copy()
    added[:, 24:26] = uvs
    indices = remap[plan.indices]
    indices[mine] = new_faces.reshape(-1).astype(np.uint32) + np.uint32(len(kept))
    vertices = np.concatenate([plan.vertices[kept], added])
    return replace(plan, vertices=vertices, indices=indices), (atlas.width, atlas.height)


def _read(tex: moderngl.Texture, size) -> np.ndarray:
    w, h = size
    return np.frombuffer(tex.read(), np.float32).reshape(h, w, 4)


def is_baked(plan: UploadPlan) -> bool:
    """Whether ``plan`` carries AO maps (``bake_ambient``'s result)."""
    return any(t.kind == "ao" for t in plan.textures)


def bake_ambient(
    plan: UploadPlan, ctx: moderngl.Context | None = None, directions: int = DIRECTIONS
) -> UploadPlan:
    """``plan`` with its AO maps (see the module docstring): every page group gets its
    page's map (``DrawGroup.ao``), every ground group the ground map
    (``UploadPlan.ground_ao``, ``ground_rect``). ``ctx``: the OpenGL context to bake
    on (default: a temporary headless one); ``directions`` over the sphere (fewer:
    faster and coarser; the ground gets half as many)."""
    if directions < 16:
        raise ValueError(f"directions: {directions}; allowed: >= 16")
    if ctx is not None:  # the caller's context, current as it is
        return _bake_bound(ctx, plan, directions)
    context = create_context()
    try:
        with context:  # made current for the bake, the caller's given back after
            return _bake_bound(context, plan, directions)
    finally:
        context.release()


def _bake_bound(ctx: moderngl.Context, plan: UploadPlan, count: int) -> UploadPlan:
    bound = ctx.detect_framebuffer()  # given back bound as the caller left it
    try:
        return _bake(ctx, plan, count)
    finally:
        bound.use()


def _bake(ctx: moderngl.Context, plan: UploadPlan, count: int) -> UploadPlan:
    classes = [_group_scene_class(plan, g.first) for g in plan.groups]
    # the meshes off the pages and off the ground: one AO atlas
    off = [
        i
        for i, g in enumerate(plan.groups)
        if not g.page and g.count and classes[i] not in GROUND_CLASSES
    ]
    atlas_size = None
    if off:
        plan, atlas_size = atlas_layout(plan, off)
    baker = _Baker(ctx, plan)
    textures = list(plan.textures)
    groups = list(plan.groups)
    made: list = []  # GL textures to release
    try:
        ground = [i for i, c in enumerate(baker.classes) if c in GROUND_CLASSES]
        standing = [
            i
            for i, g in enumerate(plan.groups)
            if g.casts_shadow and baker.classes[i] not in GROUND_CLASSES
        ]
        # the pages: every component's texels, against every occluder with its holes
        pages = sorted({g.base for g in plan.groups if g.page and g.base is not None})
        targets, owners = [], []
        for page in pages:
            pw, ph = plan.textures[page].size
            size = (max(1, pw // AO_STEP), max(1, ph // AO_STEP))
            on_page = [i for i, g in enumerate(plan.groups) if g.page and g.base == page]
            # reliefs first, the faces over them: a face wins wherever it is not cut
            order = sorted(on_page, key=lambda i: not plan.groups[i].inside)
            pos, nrm = baker.surface_maps(size, order, uv_space=True)
            made += [pos, nrm]
            points = _read(pos, size)
            valid = points[..., 3] > 0
            if valid.any():
                targets.append((pos, nrm, size, points[valid][:, :3]))
                owners.append(on_page)
        if targets:
            found = baker.occlusion(targets, standing, directions(count))
            for values, on_page in zip(found, owners, strict=True):
                textures.append(_encode(values))
                for i in on_page:
                    groups[i] = replace(groups[i], ao=len(textures) - 1)
        # the atlas, against every occluder (half the directions: these surfaces are
        # seen from further away than the building's)
        if atlas_size is not None:
            pos, nrm = baker.surface_maps(atlas_size, off, uv_space=True, atlas=True)
            made += [pos, nrm]
            points = _read(pos, atlas_size)
            valid = points[..., 3] > 0
            if valid.any():
                target = (pos, nrm, atlas_size, points[valid][:, :3])
                (values,) = baker.occlusion([target], standing, directions(count // 2), False)
                textures.append(_encode(values, mips=False))
                for i in off:
                    groups[i] = replace(groups[i], ao=len(textures) - 1, ao_atlas=True)
        # the ground, seen from above, around what stands on it (beyond: an open sky);
        # the reliefs and spall holes are too small to matter at its resolution
        ground_ao, rect = None, None
        ext, stand = _bounds(plan, ground), _bounds(plan, standing)
        if ext is not None and stand is not None:
            lo, hi = ext[0].copy(), ext[1].copy()
            lo[:2] = np.maximum(lo[:2], stand[0][:2] - GROUND_MARGIN_M)
            hi[:2] = np.minimum(hi[:2], stand[1][:2] + GROUND_MARGIN_M)
            span_x, span_y = max(hi[0] - lo[0], 1e-3), max(hi[1] - lo[1], 1e-3)
            side = max(span_x, span_y)
            n = (max(1, round(GROUND_SIZE * span_x / side)),
                 max(1, round(GROUND_SIZE * span_y / side)))  # fmt: skip
            top, bottom = max(hi[2], stand[1][2]) + 1.0, lo[2] - 1.0
            m = np.eye(4)  # x, y -> [-1, 1] over the rectangle; higher z nearer
            m[0, 0], m[0, 3] = 2 / span_x, -1 - 2 * lo[0] / span_x
            m[1, 1], m[1, 3] = 2 / span_y, -1 - 2 * lo[1] / span_y
            m[2, 2], m[2, 3] = -2 / (top - bottom), (top + bottom) / (top - bottom)
            clip_depth_zero_to_one(False)
            pos, nrm = baker.surface_maps(n, ground, uv_space=False, world_to_map=m)
            made += [pos, nrm]
            points = _read(pos, n)
            valid = points[..., 3] > 0
            if valid.any():
                coarse = [i for i in standing if not plan.groups[i].inside]
                target = (pos, nrm, n, points[valid][:, :3])
                # half the directions: the ground's occlusion varies slowly
                (values,) = baker.occlusion([target], coarse, directions(count // 2), False)
                textures.append(_encode(values))
                ground_ao = len(textures) - 1
                rect = (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))
                for i in ground:
                    groups[i] = replace(groups[i], ground_ao=True)
    finally:
        for t in made:
            t.release()
        baker.release()
    return replace(
        plan, textures=tuple(textures), groups=tuple(groups), ground_ao=ground_ao, ground_rect=rect
    )
