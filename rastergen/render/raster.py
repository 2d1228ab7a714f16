"""The raster backend: moderngl on a standalone EGL context (llvmpipe without a GPU).

One ``RasterRenderer`` holds one GL context for its whole life. A scene is uploaded
once (vertex buffer, textures) and re-rendered from any camera; the upload is keyed
by the scene's meshes tuple, so a scene with the same meshes under another sun or sky
(``Scene(scene.meshes, sun, sky)``) reuses it; render targets are
kept per image size and the sun's shadow map per (scene, sun), so a frame costs
only its passes. A frame draws only the chunks of triangles its camera may show, and
one level of detail of each mesh that has them (``rastergen.render.cull``). Per frame:

1. label pass (when any label, depth or normal pass is asked): one geometry pass
   into integer targets (class, instance, damage state, damage, scene), linear depth
   (R32F) and normals; no multisampling, no blending;
2. image pass: PBR shading; without MSAA it reuses the label pass's depth buffer
   (depth test GEQUAL, no depth writes, ``invariant gl_Position``), so each pixel is
   shaded once; then the sky fills the pixels that no geometry covered.

GL objects are released explicitly (``close``), never left to the garbage collector.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import cv2
import moderngl
import numpy as np

from rastergen.cameras import Camera, look_at
from rastergen.constants import GLOSSY_BELOW, LABEL_TARGETS
from rastergen.core.colour import srgb_to_linear, tonemap_srgb8
from rastergen.core.sky import (
    GROUND_ALBEDO,
    ground_radiance,
    sh_irradiance_parts,
    sky_uniforms,
)
from rastergen.labels import PAPER_COMPONENT_LUT, SCENE
from rastergen.render.bake import DIRECTIONS as AO_DIRECTIONS
from rastergen.render.bake import GROUND_CLASSES, bake_ambient, is_baked
from rastergen.render.brdf import env_brdf_table
from rastergen.render.compress import FORMATS as COMPRESS_FORMATS
from rastergen.render.compress import encoder
from rastergen.render.context import (
    HeapTrimmer,
    clip_depth_zero_to_one,
    create_context,
    damage_texture,
    finish_without_gil,
    float_depth_texture,
    upload_compressed_levels,
    upload_levels,
)
from rastergen.render.cull import Chunks, chunk_groups, lod_rows, runs, visible
from rastergen.render.distortion import DistortionWarp, distortion_warp
from rastergen.render.frame import PASSES, Frame, NothingInView, RenderError, check_passes
from rastergen.render.shaders import load_program, uniform
from rastergen.render.upload import (
    LodTable,
    TextureData,
    UploadPlan,
    plan_upload,
    vertex_format,
)
from rastergen.render.windows import (
    ENV_SIZE,
    ENV_SKY,
    block_light,
    capture_point,
    cube_faces,
    face_cameras,
)
from rastergen.scene import Scene

_SRGB8_ALPHA8 = 0x8C43
_GL_TEXTURE_CUBE_MAP_SEAMLESS = 0x884F
_BUILDING = SCENE.by_name("building").id
# reversed z (``Camera.gl_projection(reversed_z=True)``) into float depth: near is 1,
# far and "nothing drawn" 0, so nearer is greater
_DEPTH_TIES = {"first": ">", "last": ">="}
#: per draw group, the (first index, index count) runs a frame draws (None: all)
_Draws = list[list[tuple[int, int]]] | None
#: what a window pane shows (``RasterRenderer(windows=...)``, ``render.windows``)
WINDOWS = ("plain", "interior")


@dataclass
class _Group:
    """A run of the index buffer drawn in one call: same textures and program variant
    (``rastergen.render.upload.DrawGroup`` with its GL textures)."""

    first: int  # first index in the index buffer
    count: int
    base_color: tuple[float, float, float, float]
    roughness: float
    metallic: float
    textures: dict[str, moderngl.Texture]  # "base", "surface" present
    normals: bool  # the surface map carries normals (NORMAL_MAP)
    damage: moderngl.Texture | None
    crack: moderngl.Texture | None  # crack distance field (CRACK variants)
    casts_shadow: bool
    cut: bool = False  # spall and rebar texels are holes (SceneMesh.cut)
    inside: bool = False  # labelled spall (or rebar) all over (SceneMesh.inside_spall)
    ao: moderngl.Texture | None = None  # baked AO over its UVs (AO variant)
    ground_ao: bool = False  # the ground's AO map by world x, y (GROUND_AO variant)
    window: bool = False  # panes with rooms behind them (WINDOW variant)
    ao_atlas: bool = False  # ``ao`` over the vertices' atlas UVs (AO_ATLAS variant)


#: block compression of the surface map (normal xy, roughness, metal): formats the
#: driver compresses on upload (S3TC DXT5, BPTC) and formats encoded on the CPU
#: (ETC2, ASTC 4x4: ``rastergen.render.compress``). Measured by
#: ``tools/bench_compression.py``; off by default (docs/store.md, "Block compression").
#: The base map is never compressed: its alpha holds the damage labels, which stay exact.
SURFACE_COMPRESSION = {"none": None, "s3tc": 0x83F3, "bptc": 0x8E8C, "etc2": None, "astc": None}


#: the image pass filters the sun's shadow map over 3 x 3 texels (four taps) in a frame
#: that shows a texel of the building's cascade wider than this many pixels; else over
#: 2 x 2 (one tap: the hardware's bilinear percentage-closer filter)
SOFT_SHADOW_PX = 2.0


class _Shadow(NamedTuple):
    """The sun's shadow map: both cascades side by side in ``texture`` (the block's
    on the left, the building's on the right), their light matrices and depth biases
    per unit of slope, and the world size of a texel of the building's cascade."""

    texture: moderngl.Texture
    fbo: moderngl.Framebuffer
    light: np.ndarray
    bias: float
    fine: np.ndarray
    fine_bias: float
    texel: float


def _texture(ctx: moderngl.Context, data: TextureData, variant: str = "none") -> moderngl.Texture:
    """A GL texture of ``data`` with its mip levels uploaded as they are: no mipmap
    generation on the GL. The crack offsets are fetched texel by texel (nearest, one
    level); the base map is sRGB, trilinear, and filtered anisotropically by the shader
    (pbr.glsl's ``base_map``: where it shows, colour); the surface map (normal,
    roughness, metal) trilinear."""
    level0 = data.levels[0]
    w, h = data.size
    comps = 1 if level0.ndim == 2 else level0.shape[2]
    srgb = data.kind == "base"
    if data.kind == "ao":  # RG8 ambient occlusion and sky visibility: trilinear
        tex = ctx.texture((w, h), comps, level0, alignment=1)
        upload_levels(tex, data.levels[1:], comps, False)
        # an atlas comes as one level (its charts would bleed into each other in mips)
        mips = len(data.levels) > 1
        tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR if mips else moderngl.LINEAR, moderngl.LINEAR)
        tex.repeat_x = tex.repeat_y = False
        return tex
    surface = SURFACE_COMPRESSION[variant] if data.kind == "surface" else None
    internal = _SRGB8_ALPHA8 if srgb else surface
    encode = encoder(variant) if variant in COMPRESS_FORMATS and data.kind == "surface" else None
    tex = ctx.texture((w, h), comps, level0, alignment=1, internal_format=internal)
    if data.kind == "crack":
        tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        tex.repeat_x = tex.repeat_y = False
        return tex
    if encode is not None and data.kind == "surface":
        # every level replaced by its blocks (glCompressedTexImage2D redefines them)
        upload_compressed_levels(
            tex,
            [encode(level) for level in data.levels],
            [(a.shape[1], a.shape[0]) for a in data.levels],
            COMPRESS_FORMATS[variant],
        )
    else:
        upload_levels(tex, data.levels[1:], comps, srgb, internal)
    tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    return tex


def ground_albedo(meshes) -> tuple[float, float, float]:
    """The area-weighted mean linear albedo of the ground (``GROUND_CLASSES``: ground,
    road, marking, sidewalk, curb) of ``meshes``: what the ambient light's ground
    below the horizon reflects (``rastergen.core.sky.GROUND_ALBEDO`` without any)."""
    total, weight = np.zeros(3), 0.0
    for m in meshes:
        if m.scene_class not in GROUND_CLASSES or not len(m.faces):
            continue
        p = m.vertices[m.faces].astype(np.float64)
        area = 0.5 * float(
            np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
        )
        colour = np.asarray(m.material.base_color[:3], np.float64)
        if m.material.base_color_map is not None:
            texels = m.material.base_color_map[..., :3].reshape(-1, 3)
            texels = texels[:: max(1, len(texels) // 4096)] / 255.0  # about 4096 of them
            colour = colour * srgb_to_linear(texels).mean(0)
        total += area * colour
        weight += area
    if weight <= 0:
        return (GROUND_ALBEDO,) * 3
    return tuple(float(c) for c in total / weight)  # type: ignore[return-value]


class _GpuScene:
    """A scene's buffers and textures on one context, made from its ``UploadPlan``."""

    def __init__(
        self,
        ctx: moderngl.Context,
        scene: Scene,
        plan: UploadPlan,
        compression: str = "none",
        ambient: bool = False,
    ) -> None:
        self.ctx, self.uid = ctx, scene.uid
        # the geometry and textures depend on the meshes only: a scene that keeps the
        # meshes tuple and changes its sun or sky reuses this upload
        self.meshes = scene.meshes
        self._sh: tuple | None = None
        self.textures = [_texture(ctx, t, compression) for t in plan.textures]
        # the damage labels of each damaged base map, their own R8UI texture
        # (context.damage_texture: the cut test's fetches)
        self.damage = {
            i: damage_texture(ctx, plan.textures[i].levels[0])
            for i in sorted({g.damage for g in plan.groups if g.damage is not None})
        }
        # resident bytes (with mipmaps)
        self.texture_bytes = plan.texture_bytes + sum(
            t.width * t.height for t in self.damage.values()
        )

        def get(i: int | None) -> moderngl.Texture | None:
            return self.textures[i] if i is not None else None

        self.groups = [
            _Group(
                g.first,
                g.count,
                g.base_color,
                g.roughness,
                g.metallic,
                {k: self.textures[i] for k, i in (("base", g.base), ("surface", g.surface))
                 if i is not None},
                g.normals,
                self.damage[g.damage] if g.damage is not None else None,
                get(g.crack),
                g.casts_shadow,
                g.cut,
                g.inside,
                get(g.ao) if ambient else None,
                ambient and g.ground_ao and plan.ground_ao is not None,
                g.window,
                ambient and g.ao_atlas,
            )
            for g in plan.groups
        ]  # fmt: skip
        self.ground_ao = get(plan.ground_ao) if ambient else None
        self.ground_rect = plan.ground_rect
        self.vbo = ctx.buffer(plan.vertices)
        self.ibo = ctx.buffer(plan.indices)
        # the levels of detail, and the groups' triangles in chunks for the frame
        # camera's culling and choice of level
        self.lods = _lod_table(plan.lods, self.groups)
        self.chunks: Chunks = chunk_groups(
            plan.vertices[:, 0:3], plan.indices, _spans(plan.groups, self.lods)
        )
        self.bounds = plan.bounds
        self.caster_bounds = plan.caster_bounds
        # the inspected building: the sun's fine cascade frames it
        own = [m.bounds() for m in scene.meshes if m.scene_class == _BUILDING and m.casts_shadow]
        self.building_bounds = (
            np.stack([np.min([b[0] for b in own], 0), np.max([b[1] for b in own], 0)])
            if own
            else None
        )
        # the environment map (the windows' reflections, the occluders' light): where
        # it is captured
        self.windows = any(g.window for g in plan.groups)
        self.ambient = ambient
        self.env_centre = (
            capture_point(self.building_bounds)
            if (self.windows or ambient) and self.building_bounds is not None
            else None
        )
        self.ground_albedo = ground_albedo(scene.meshes)
        # with the bake, the open share of the ground's sky around what stands on it
        # (the ground map's texels that see any sky): what lights the ground below a
        # wall's horizon (core.sky.ground_radiance; None: the sky's zenith)
        self.ground_open: float | None = None
        own_lo = self.building_bounds[0] if self.building_bounds is not None else None
        self.ground_z = float(own_lo[2]) if own_lo is not None else 0.0  # its height
        # and the same map's open share alone, small and with one level: what the
        # GROUND_SKY variant looks up at the ground in front of a surface
        self.ground_sky: moderngl.Texture | None = None
        if ambient and plan.ground_ao is not None:
            level = plan.textures[plan.ground_ao].levels[0][..., 0] / 255.0
            seen = level > 0.05
            if seen.any():
                self.ground_open = float(level[seen].mean())
            h, w = level.shape
            small = cv2.resize(level.astype(np.float32), (max(w // 4, 1), max(h // 4, 1)),
                               interpolation=cv2.INTER_AREA)  # fmt: skip
            self.ground_sky = ctx.texture(
                small.shape[::-1], 1, np.round(small * 255).astype(np.uint8).tobytes()
            )
            self.ground_sky.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self.ground_sky.repeat_x = self.ground_sky.repeat_y = False
        self.vaos: dict[int, moderngl.VertexArray] = {}

    def vao(self, prog: moderngl.Program) -> moderngl.VertexArray:
        """The vertex array binding this scene's buffers to ``prog``'s attributes (the
        attributes a program does not use are skipped as padding)."""
        key = prog.glo
        if key not in self.vaos:
            self.vaos[key] = self.ctx.vertex_array(
                prog, [(self.vbo, *vertex_format(prog))], self.ibo
            )
        return self.vaos[key]

    def draw(self, prog: moderngl.Program, g: _Group, draws: _Draws, k: int) -> None:
        """Group ``g`` (the ``k``-th) through ``prog``: whole, or its ``draws`` runs."""
        vao = self.vao(prog)
        for first, count in ((g.first, g.count),) if draws is None else draws[k]:
            vao.render(moderngl.TRIANGLES, vertices=count, first=first)

    def release(self) -> None:
        owned: list[moderngl.VertexArray | moderngl.Texture | moderngl.Buffer]
        owned = [*self.vaos.values(), *self.textures, *self.damage.values(), self.vbo, self.ibo]
        if self.ground_sky is not None:
            owned.append(self.ground_sky)
            self.ground_sky = None
        for obj in owned:
            obj.release()
        self.vaos.clear()
        self.textures.clear()
        self.damage.clear()


class _Targets:
    """Render targets for one image size (and MSAA setting)."""

    def __init__(
        self, ctx: moderngl.Context, size: tuple[int, int], msaa: int, linear: bool = False
    ) -> None:
        self.size, self.msaa, self.linear = size, msaa, linear
        colour = "f4" if linear else "f1"  # linear radiance (the camera model) or 8-bit sRGB
        self.depth = float_depth_texture(ctx, size)
        # one target per label: attachment k is label.glsl's output location k
        formats = {  # components, dtype
            "component_class": (1, "u1"),
            "instance": (1, "u2"),
            "damage_state": (1, "u1"),
            "damage": (1, "u1"),
            "depth": (1, "f4"),
            "normals": (4, "f4"),
            "scene": (1, "u1"),
        }
        self.labels = {
            name: ctx.texture(size, formats[name][0], dtype=formats[name][1])
            for name in LABEL_TARGETS
        }
        for t in self.labels.values():
            t.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.label_fbo = ctx.framebuffer(list(self.labels.values()), self.depth)
        # every target but the normals, the last (a frame that does not keep them)
        assert LABEL_TARGETS[-1] == "normals"
        self.no_normals_fbo = ctx.framebuffer(list(self.labels.values())[:-1], self.depth)
        # the depth target alone (label.glsl's DEPTH_ONLY variant)
        self.depth_fbo = ctx.framebuffer([self.labels["depth"]], self.depth)
        # the depth buffer alone: an image's depth pre-pass, nothing read back
        self.z_fbo = ctx.framebuffer([], self.depth)
        self.color = ctx.texture(size, 4, dtype=colour)
        self.owned: list[moderngl.Framebuffer | moderngl.Texture | moderngl.Renderbuffer] = [
            self.label_fbo,
            self.no_normals_fbo,
            self.depth_fbo,
            self.z_fbo,
            *self.labels.values(),
            self.color,
            self.depth,
        ]
        if msaa > 1:
            self.ms_color = ctx.renderbuffer(size, 4, samples=msaa, dtype=colour)
            self.ms_depth = ctx.depth_renderbuffer(size, samples=msaa)
            self.rgb_fbo = ctx.framebuffer([self.ms_color], self.ms_depth)
            self.resolve_fbo = ctx.framebuffer([self.color])
            self.owned += [self.rgb_fbo, self.resolve_fbo, self.ms_color, self.ms_depth]
        else:
            self.rgb_fbo = ctx.framebuffer([self.color], self.depth)  # shares label depth
            self.owned.append(self.rgb_fbo)

    def release(self) -> None:
        for obj in self.owned:
            obj.release()


def _write_mat(prog: moderngl.Program, name: str, m: np.ndarray) -> None:
    if name in prog:  # GL is column-major
        uniform(prog, name).write(np.ascontiguousarray(m.T, np.float32).tobytes())


def _set(prog: moderngl.Program, name: str, value) -> None:
    """Set a uniform unless it already holds ``value`` (a program keeps its uniforms
    between draws; with hundreds of draws a frame the writes add up). Uniforms the
    compiler optimised away are absent (looked up directly: ``name in prog`` walks
    every member of the program)."""
    cache = prog.extra
    if cache is None:
        cache = prog.extra = {}
    if name in cache and cache[name] == value:
        return
    try:
        member = uniform(prog, name)
    except KeyError:
        cache[name] = value
        return
    member.value = value
    cache[name] = value


class RasterRenderer:
    """The ``raster`` backend (see module docstring)."""

    backend = "raster"
    supported_passes = frozenset(PASSES)

    def __init__(
        self,
        msaa: int = 1,
        shadow_map_size: int = 2048,
        anisotropy: float = 8.0,
        texture_pages: bool = True,
        depth_ties: str = "first",
        surface_compression: str = "none",
        linear_rgb: bool = False,
        ambient_occlusion: bool = False,
        ao_directions: int = AO_DIRECTIONS,
        windows: str = "plain",
        cull: bool = True,
    ):
        """``anisotropy``: the most trilinear taps the shader takes along the long axis
        of a pixel's footprint in a colour map (1: trilinear alone; pbr.glsl's
        ``base_map``).

        ``texture_pages``: pack the meshes' maps into shared pages and draw them in a
        few calls (``rastergen.render.pages``); off, every material keeps its own
        textures and draws apart (the reference the pages are tested against).

        ``depth_ties``: which of two fragments at exactly equal depth the label pass
        keeps, ``"first"`` (drawn first; depth test ``>``, the default) or ``"last"``
        (``>=``). Two renders that differ only in it differ exactly at the pixels that
        depend on a depth tie: the tie detector of ``tests/render/test_ties.py``.

        ``surface_compression``: "none" (the default), "s3tc" or "bptc" (the surface
        maps compressed by the driver on upload), "etc2" or "astc" (encoded on the CPU
        at upload: the ``compression`` extra); see ``tools/bench_compression.py``.

        ``linear_rgb``: the image pass renders linear radiance (the shaders' ``LINEAR``
        variant, a float32 target) into ``Frame.radiance``, for the camera model; its
        ``rgb`` is then ``tonemap_srgb8`` of it in Python. Off (the default), the shaders
        tone-map and nothing of this path runs.

        ``ambient_occlusion``: the ambient light and the sky reflections are occluded by
        the scene's baked AO maps (``rastergen.render.bake``): a prepared plan's bake,
        or one made at upload for a plan without (seconds, once per scene) over
        ``ao_directions`` directions. What occludes a surface sends it the light of the
        block around the inspected building (the environment map seen from its centre,
        once per scene and light: ``rastergen.render.windows.block_light``). Off (the
        library's default) the ambient term is the unoccluded sky, as before the bake; a
        run config turns it on (``render.ambient_occlusion``).

        ``windows``: "plain" (the library's default: a pane is glass that mirrors the
        sky) or "interior" (rooms behind the glass, which mirrors the block:
        ``rastergen.render.windows``; a run config's default, ``render.windows``).

        ``cull`` (on by default): the label and image passes send the GL only the chunks
        of triangles that the frame's camera may show (``rastergen.render.cull``:
        conservative, the same bits as without); off, every triangle of the levels of
        detail drawn (``SceneMesh.coarser``: a frame draws one level of each mesh that
        has them either way)."""
        if windows not in WINDOWS:
            raise RenderError(
                f"windows: {windows!r}; allowed: " + ", ".join(repr(k) for k in WINDOWS)
            )
        self.windows = windows
        if surface_compression not in SURFACE_COMPRESSION:
            raise RenderError(
                f"surface_compression: {surface_compression!r}; allowed: "
                + ", ".join(repr(k) for k in SURFACE_COMPRESSION)
            )
        self.surface_compression = surface_compression
        if depth_ties not in _DEPTH_TIES:
            raise RenderError(f"depth_ties: {depth_ties!r}; allowed: 'first', 'last'")
        self.depth_ties = depth_ties
        if msaa not in (1, 2, 4, 8):
            raise RenderError(f"msaa: {msaa}; allowed: 1, 2, 4, 8")
        if not 1.0 <= float(anisotropy) <= 16.0:
            raise RenderError(
                f"anisotropy: {anisotropy}; allowed: 1 (trilinear) to 16 taps along a "
                "footprint's long axis"
            )
        self._ctx: moderngl.Context | None = create_context()  # None once closed
        # the windows' environment cube maps filter across their faces' edges
        self._ctx.enable_direct(_GL_TEXTURE_CUBE_MAP_SEAMLESS)
        # both cascades side by side in one texture (_Shadow): twice as wide as a map
        widest = int(self.ctx.info["GL_MAX_TEXTURE_SIZE"]) // 2
        if not 16 <= int(shadow_map_size) <= widest:
            self._ctx.release()  # nothing made on it yet
            self._ctx = None
            raise RenderError(
                f"shadow_map_size: {shadow_map_size}; allowed: 16 to {widest} (the two sun "
                "cascades lie side by side in one texture of twice that width)"
            )
        self._trimmer = HeapTrimmer()  # flat resident memory over long render loops
        self.msaa = min(msaa, max(1, self.ctx.max_samples))
        self.anisotropy = float(anisotropy)  # the shader's taps (pbr.glsl's base_map)
        self.shadow_map_size = shadow_map_size
        self.texture_pages = texture_pages
        self.cull = bool(cull)
        self.linear_rgb = bool(linear_rgb)
        self.ambient_occlusion = bool(ambient_occlusion)
        self.ao_directions = int(ao_directions)
        self._linear: tuple[str, ...] = ("LINEAR",) if self.linear_rgb else ()
        # label, depth and shadow programs by file and defines, made on first use
        self._programs: dict[tuple[str, tuple[str, ...]], moderngl.Program] = {}
        self._sky_vbo = self.ctx.buffer(_sky_grid().tobytes())
        # sky programs by (linear, clouds), made on first use: (program, vertex array)
        self._skies: dict[tuple[bool, bool], tuple[moderngl.Program, moderngl.VertexArray]] = {}
        self._pbr: dict[tuple[str, ...], moderngl.Program] = {}  # variants by defines
        self._scene: _GpuScene | None = None
        self._targets: _Targets | None = None
        self._shadow: tuple[tuple, _Shadow] | None = None  # (key, _shadow_map's map)
        self._env: tuple | None = None  # (key, _environment's map and block light)
        # the split-sum environment BRDF (rastergen.render.brdf): (A, B), float, bilinear
        table = env_brdf_table()
        self._env_brdf = self.ctx.texture(table.shape[1::-1], 2, table.tobytes(), dtype="f4")
        self._env_brdf.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self._env_brdf.repeat_x = self._env_brdf.repeat_y = False
        self._warps: dict[tuple, DistortionWarp] = {}
        # the samples an image's depth pre-pass drew (nothing in view: none)
        self._seen = self.ctx.query(samples=True)

    # -- lifecycle --------------------------------------------------------------------
    @property
    def ctx(self) -> moderngl.Context:
        """The renderer's GL context."""
        if self._ctx is None:
            raise RenderError("this renderer has been closed")
        return self._ctx

    def close(self) -> None:
        if self._ctx is None:
            return
        with self._ctx:
            self._release_all()
        self._ctx.release()
        self._ctx = None

    def _release_all(self) -> None:
        for obj in (self._scene, self._targets):
            if obj is not None:
                obj.release()
        self._release_shadow()
        self._release_env()
        for prog, vao in self._skies.values():
            vao.release()
            prog.release()
        self._sky_vbo.release()
        self._env_brdf.release()  # (the samples query goes with the context)
        for p in (*self._programs.values(), *self._pbr.values()):
            p.release()

    def __enter__(self) -> RasterRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- rendering -----------------------------------------------------------------------
    def render(
        self, scene: Scene, camera: Camera, passes=PASSES, only_scene_class: int = 0
    ) -> Frame:
        """``only_scene_class`` (a ``SCENE`` id; 0: every mesh) draws only the meshes of
        that scene class in the label passes (the sweep's view of the building alone);
        it needs passes without ``rgb``."""
        if self._ctx is None:
            raise RenderError("this renderer has been closed")
        passes = check_passes(passes, self.supported_passes)
        if only_scene_class and "rgb" in passes:
            raise RenderError("only_scene_class: label passes only; leave out 'rgb'")
        self._trimmer.tick()
        with self.ctx:  # current for this call, whatever other contexts the process has
            return self._render(scene, camera, passes, int(only_scene_class))

    def _render(
        self, scene: Scene, camera: Camera, passes: tuple[str, ...], only: int = 0
    ) -> Frame:
        gpu = self._upload(scene)
        warp = self._warp(camera) if camera.distorted else None
        cam = warp.render_camera if warp else camera
        targets = self._targets_for((cam.width, cam.height))
        # the label pass always runs: it is the image pass's depth pre-pass too. An
        # image alone writes the depth buffer only and reads nothing back in between
        # (llvmpipe bins the image pass while it still rasterizes the pre-pass), and
        # learns from a samples query whether anything was in view
        draws = self._draws(gpu, cam)
        image_only = set(passes) == {"rgb"}
        asked = set(passes) if image_only else {*passes, "depth"}
        arrays = self._label_pass(gpu, cam, targets, asked, only, draws)
        if not image_only and not arrays["depth"].any():
            raise self._nothing_in_view(camera, gpu)
        if "rgb" in passes:
            arrays["rgb"] = self._rgb_pass(gpu, scene, cam, targets, draws)
        if image_only and self._seen.samples == 0:  # the image read back: at no wait
            raise self._nothing_in_view(camera, gpu)
        if self.linear_rgb and "rgb" in passes:
            arrays["radiance"] = arrays["rgb"]
        if warp is not None:
            smooth = ("rgb", "radiance")
            arrays = {k: warp.apply(v, nearest=(k not in smooth)) for k, v in arrays.items()}
        radiance = arrays.pop("radiance", None)
        if radiance is not None:
            arrays["rgb"] = tonemap_srgb8(radiance, scene.exposure)
        passed = {p: arrays[p] for p in passes}
        return Frame(camera, passed, self.backend, self.supported_passes, radiance=radiance)

    @staticmethod
    def _nothing_in_view(camera: Camera, gpu: _GpuScene) -> NothingInView:
        return NothingInView(
            f"camera at {np.round(camera.center, 2).tolist()} looking along "
            f"{np.round(camera.R[2], 3).tolist()} sees no scene geometry (the scene spans "
            f"{np.round(gpu.bounds[0], 1).tolist()} to {np.round(gpu.bounds[1], 1).tolist()}"
            f"; near {camera.near}, far {camera.far})"
        )

    def _upload(self, scene: Scene) -> _GpuScene:
        if self._scene is None or self._scene.meshes is not scene.meshes:
            if self._scene is not None:
                self._scene.release()
            self._scene = None
            plan = scene.prepared.get("raster")
            if (
                not self.texture_pages
                or not isinstance(plan, UploadPlan)
                or plan.largest_texture > self.ctx.info["GL_MAX_TEXTURE_SIZE"]
            ):
                plan = plan_upload(scene.meshes, self.texture_pages)
            if self.ambient_occlusion and not is_baked(plan):
                plan = bake_ambient(plan, self.ctx, self.ao_directions)
            self._scene = _GpuScene(
                self.ctx,
                scene,
                plan,
                self.surface_compression,
                self.ambient_occlusion,
            )
        return self._scene

    def prepare(self, scene: Scene) -> None:
        """Upload ``scene`` now (its textures and mipmaps), not at its first frame."""
        self.scene_stats(scene)

    def scene_stats(self, scene: Scene) -> dict[str, int]:
        """``draws`` (per pass) and resident ``texture_bytes`` of ``scene`` once uploaded."""
        with self.ctx:
            gpu = self._upload(scene)
        return {"draws": len(gpu.groups), "texture_bytes": gpu.texture_bytes}

    def _targets_for(self, size: tuple[int, int]) -> _Targets:
        if self._targets is None or self._targets.size != size:
            if self._targets is not None:
                self._targets.release()
            self._targets = _Targets(self.ctx, size, self.msaa, self.linear_rgb)
        return self._targets

    def _warp(self, camera: Camera) -> DistortionWarp:
        key = (camera.width, camera.height, camera.K.tobytes(), camera.distortion)
        if key not in self._warps:
            self._warps = {key: distortion_warp(camera)}  # keep only the latest
        w = self._warps[key]
        render = Camera(
            w.render_camera.K,
            w.render_camera.width,
            w.render_camera.height,
            camera.R,
            camera.t,
            camera.near,
            camera.far,
        )
        return DistortionWarp(render, w.map_x, w.map_y)

    def _draws(self, gpu: _GpuScene, cam: Camera) -> _Draws:
        """Per group, the (first index, index count) runs that ``cam`` may show
        (``rastergen.render.cull``) of the levels of detail it draws, or None to draw
        every group whole (no culling and no levels)."""
        chunks = gpu.chunks
        if not self.cull and gpu.lods is None:
            return None
        shown = np.ones(len(chunks), bool)
        if self.cull:
            clip = cam.gl_projection(reversed_z=True) @ cam.view_matrix()
            shown = visible(chunks, clip, cam.center)
        if gpu.lods is not None:  # one level of each mesh with levels of detail
            drawn = np.r_[lod_rows(gpu.lods, cam), True]  # unit -1: not a level
            shown &= drawn[chunks.unit]
        return runs(chunks, shown, len(gpu.groups))

    def _label_pass(
        self, gpu: _GpuScene, cam: Camera, tg: _Targets, passes, only: int = 0, draws: _Draws = None
    ) -> dict:
        ctx = self.ctx
        # no label asked for but depth (the live view): the depth target alone; an image
        # alone: the depth buffer alone, its samples counted (``_render``)
        depth_only = set(passes) - {"rgb"} <= {"depth"}
        image_only = not set(passes) - {"rgb"}
        fbo = (
            tg.z_fbo
            if image_only
            else tg.depth_fbo
            if depth_only
            else tg.label_fbo
            if "normals" in passes
            else tg.no_normals_fbo
        )
        fbo.use()
        fbo.viewport = (0, 0, *tg.size)
        ctx.disable(moderngl.BLEND)
        ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.front_face = "cw"  # window space mirrors the image (Camera.gl_projection)
        ctx.depth_func = _DEPTH_TIES[self.depth_ties]
        clip_depth_zero_to_one(True)
        fbo.depth_mask = True
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=0.0)
        # the crack field decides the damage label only (never depth or a hole): a render
        # without the damage pass skips it (the same labels, fewer texture fetches)
        cracks = "damage" in passes
        ready: set[int] = set()  # programs whose per-frame uniforms are set

        def draw_all() -> None:
            for k, g in enumerate(gpu.groups):
                if draws is not None and not draws[k]:
                    continue  # nothing of it in view
                defines = tuple(
                    d
                    for d, on in (
                        ("DEPTH_ONLY", depth_only),
                        ("CRACK", not depth_only and g.crack is not None and cracks),
                        ("CUT", g.cut),
                        ("ONLY_SCENE", only != 0),
                    )
                    if on
                )
                prog = self._program("label.glsl", defines)
                if prog.glo not in ready:
                    ready.add(prog.glo)
                    if only:
                        _set(prog, "u_only_scene", only)
                    _write_mat(prog, "u_view", cam.view_matrix())
                    _write_mat(prog, "u_proj", cam.gl_projection(reversed_z=True))
                has = g.damage is not None
                _set(prog, "u_has_damage", has)
                _set(prog, "u_inside", g.inside)
                if g.damage is not None:
                    g.damage.use(location=0)
                    _set(prog, "u_damage", 0)
                if g.crack is not None:
                    g.crack.use(location=1)
                    _set(prog, "u_crack_map", 1)
                gpu.draw(prog, g, draws, k)

        if image_only:  # nothing to read back: the samples say whether anything shows
            with self._seen:
                draw_all()
            return {}
        draw_all()
        return self._read_labels(tg, passes)

    def _read_labels(self, tg: _Targets, passes) -> dict:
        """Read back the requested label targets; arrays are read-only, in image order."""
        w, h = tg.size
        dtypes = {"instance": np.uint16, "depth": np.float32, "normals": np.float32}
        wanted = set(passes) | ({"component_class"} if "component" in passes else set())
        out = {}
        finish_without_gil()
        for name, tex in tg.labels.items():
            if name in wanted:
                arr = np.frombuffer(tex.read(), dtypes.get(name, np.uint8))
                out[name] = (
                    arr.reshape(h, w, 4)[..., :3] if name == "normals" else arr.reshape(h, w)
                )
        if "component" in passes:
            out["component"] = np.take(PAPER_COMPONENT_LUT, out["component_class"])
        return out

    def _shadow_map(self, gpu: _GpuScene, scene: Scene) -> _Shadow | None:
        """The sun's shadow map of ``gpu`` under ``scene``'s sun, or None without
        casters: two cascades side by side in one depth texture (one sampler, one set of
        taps a pixel), over every caster on the left and over the inspected building
        alone on the right (every caster again without one)."""
        key = (gpu.uid, tuple(scene.sun.direction), self.shadow_map_size)
        if self._shadow is not None and self._shadow[0] == key:
            return self._shadow[1]
        if gpu.caster_bounds is None:
            return None
        self._release_shadow()
        sun, size = scene.sun.unit(), self.shadow_map_size
        light = _light_matrix(gpu.caster_bounds, sun)
        if gpu.building_bounds is None:
            fine, fine_bias = light, 1.0 / size
        else:
            fine, fine_bias = _light_matrix_within(
                gpu.building_bounds, gpu.caster_bounds, sun, size
            )
        ctx = self.ctx
        tex = ctx.depth_texture((2 * size, size))
        tex.compare_func = "<="
        tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        tex.repeat_x = tex.repeat_y = False
        fbo = ctx.framebuffer(depth_attachment=tex)
        fbo.use()
        fbo.viewport = (0, 0, 2 * size, size)
        fbo.clear(depth=1.0)
        for x0, matrix in ((0, light), (size, fine)):
            fbo.viewport = (x0, 0, size, size)
            self._shadow_pass(gpu, matrix)
        # the world size of a texel of the building's cascade (its x row scales by
        # 2 / width): a frame that shows it larger than SOFT_SHADOW_PX filters it wider
        texel = 2.0 / (size * float(np.linalg.norm(fine[0, :3])))
        shadow = _Shadow(tex, fbo, light, 1.0 / size, fine, fine_bias, texel)
        self._shadow = (key, shadow)
        return shadow

    def _release_shadow(self) -> None:
        if self._shadow is not None:
            self._shadow[1].fbo.release()
            self._shadow[1].texture.release()
        self._shadow = None

    def _shadow_pass(self, gpu: _GpuScene, light: np.ndarray) -> None:
        """Every caster's depth through ``light`` into the bound framebuffer's viewport."""
        ctx = self.ctx
        clip_depth_zero_to_one(False)  # the light's projection is GL's standard one
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.disable(moderngl.CULL_FACE)
        ctx.depth_func = "<"
        for g in gpu.groups:
            if g.casts_shadow:
                prog = self._program("shadow.glsl", ("CUT",) if g.cut else ())
                _write_mat(prog, "u_light", light)
                if g.cut:  # the sun shines into a spall
                    assert g.damage is not None  # only a damaged mesh is cut
                    g.damage.use(location=0)
                    _set(prog, "u_damage", 0)
                gpu.vao(prog).render(moderngl.TRIANGLES, vertices=g.count, first=g.first)

    def _soft_shadows(self, gpu: _GpuScene, shadow: _Shadow, cam: Camera) -> bool:
        """Whether ``cam`` sees a texel of the building's cascade wider than
        ``SOFT_SHADOW_PX`` pixels where it comes closest to the building: then the
        image pass filters the map over 3 x 3 texels (four taps) instead of 2 x 2 (one
        tap), so that no stair steps show at close range; farther off one tap suffices
        (with the single texture for both cascades, 9 % of a 1080p frame less)."""
        bounds = gpu.building_bounds if gpu.building_bounds is not None else gpu.bounds
        nearest = np.clip(cam.center, bounds[0], bounds[1])
        distance = max(float(np.linalg.norm(cam.center - nearest)), cam.near)
        return shadow.texel * float(cam.K[0, 0]) / distance > SOFT_SHADOW_PX

    def _rgb_pass(
        self, gpu: _GpuScene, scene: Scene, cam: Camera, tg: _Targets, draws: _Draws = None
    ) -> np.ndarray:
        ctx = self.ctx
        shadow = self._shadow_map(gpu, scene)
        env, block = None, None
        if gpu.env_centre is not None and (self._interiors(gpu) or gpu.ambient):
            env, block = self._environment(gpu, scene, shadow)
            env = env if self._interiors(gpu) else None
        clip_depth_zero_to_one(True)  # reversed z, as in the label pass
        fbo = tg.rgb_fbo
        fbo.use()
        fbo.viewport = (0, 0, *tg.size)
        ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.front_face = "cw"  # window space mirrors the image (Camera.gl_projection)
        if self.msaa == 1:  # depth from the label pass (always run first): shade each pixel once
            fbo.depth_mask = False  # clear() then leaves the depth buffer as it is
            fbo.clear(0.0, 0.0, 0.0, 1.0)
            # only the fragment the label pass kept passes: a spall hole (cut there, so
            # the relief behind set the depth) needs no cut test of its own, and without
            # a discard the shaders keep llvmpipe's early depth test
            ctx.depth_func = "=="
        else:
            fbo.depth_mask = True
            fbo.clear(0.0, 0.0, 0.0, 1.0, depth=0.0)
            ctx.depth_func = ">"
        soft = shadow is not None and self._soft_shadows(gpu, shadow, cam)
        self._draw_image(
            gpu,
            scene,
            cam,
            shadow,
            env=env,
            block=block,
            own_depth=self.msaa > 1,
            soft=soft,
            draws=draws,
        )
        self._sky(scene, cam, tg.size, fbo, self.linear_rgb)
        fbo.depth_mask = True
        if self.msaa > 1:
            ctx.copy_framebuffer(tg.resolve_fbo, tg.rgb_fbo)
        w, h = tg.size
        fbo = tg.resolve_fbo if self.msaa > 1 else tg.rgb_fbo
        finish_without_gil()
        if self.linear_rgb:  # linear radiance, float32
            return np.frombuffer(fbo.read(components=3, dtype="f4"), np.float32).reshape(h, w, 3)
        return np.frombuffer(fbo.read(components=3), np.uint8).reshape(h, w, 3)

    def _interiors(self, gpu: _GpuScene) -> bool:
        return self.windows == "interior" and gpu.env_centre is not None

    def _draw_image(
        self,
        gpu: _GpuScene,
        scene: Scene,
        cam: Camera,
        shadow: _Shadow | None,
        env=None,
        capture=False,
        own_depth=True,
        soft=False,
        block: np.ndarray | None = None,
        draws: _Draws = None,
    ) -> None:
        """Every group through its PBR variant (``capture``: the environment map's,
        linear and without the inspected building; ``env``: the windows' map; ``block``:
        the occluders' light, ``block_light``'s ambient cube (BOUNCE);
        ``own_depth`` off: the label pass's depth is in the buffer, tested for equality,
        so spall holes need no cut test here; ``soft``: the wider shadow filter;
        ``draws``: the frame camera's runs, culled, of the levels of detail it draws:
        ``_draws``)."""
        ready: set[int] = set()  # programs whose per-frame uniforms are set
        self._env_brdf.use(location=9)  # no other texture takes unit 9
        for k, g in enumerate(gpu.groups):
            if draws is not None and not draws[k]:
                continue  # nothing of it in view
            prog = self._pbr_program(
                g,
                shadow is not None,
                scene.sky.cloud_cover > 0,
                capture,
                own_depth,
                soft,
                block is not None and (g.ao is not None or g.ground_ao),
                g.ao is not None and gpu.ground_sky is not None,
            )
            if prog.glo not in ready:
                ready.add(prog.glo)
                self._set_lighting(prog, gpu, scene, cam)
                _write_mat(prog, "u_view", cam.view_matrix())
                _write_mat(prog, "u_proj", cam.gl_projection(reversed_z=True))
                if shadow is not None:
                    _write_mat(prog, "u_light", shadow.light)
                    _write_mat(prog, "u_light_fine", shadow.fine)
                    _set(prog, "u_shadow", 3)
                    _set(prog, "u_shadow_texel", shadow.bias)
                    _set(prog, "u_shadow_fine_texel", shadow.fine_bias)
                _set(prog, "u_env_brdf", 9)
                if capture:
                    _set(prog, "u_skip_scene", _BUILDING)
                    _set(prog, "u_ground_classes", sum(1 << c for c in GROUND_CLASSES))
                if block is not None and "u_block" in prog:
                    uniform(prog, "u_block").write(block.tobytes())
                if env is not None and "u_env" in prog:
                    assert gpu.env_centre is not None  # an environment map's capture point
                    _set(prog, "u_env", 8)
                    _set(prog, "u_env_distance", 10)
                    _set(prog, "u_env_centre", tuple(gpu.env_centre))
            if shadow is not None:
                shadow.texture.use(location=3)
            if env is not None and g.window:
                env[0].use(location=8)
                env[1].use(location=10)
            self._set_material(prog, g)
            if g.cut and own_depth:
                assert g.damage is not None  # only a damaged mesh is cut
                g.damage.use(location=4)
                _set(prog, "u_damage", 4)
            if g.crack is not None:
                g.crack.use(location=5)
                _set(prog, "u_crack_map", 5)
            if g.ao is not None or g.ground_ao:
                ao = g.ao if g.ao is not None else gpu.ground_ao
                assert ao is not None  # a GROUND_AO group has the scene's ground map
                ao.use(location=6)
                _set(prog, "u_ao", 6)
                if g.ao is None or gpu.ground_sky is not None:
                    _set(prog, "u_ground_rect", gpu.ground_rect)
                if g.ao is not None and gpu.ground_sky is not None:  # GROUND_SKY
                    gpu.ground_sky.use(location=7)
                    _set(prog, "u_ground_map", 7)
                    _set(prog, "u_ground_z", gpu.ground_z)
            gpu.draw(prog, g, draws, k)

    def _environment(
        self, gpu: _GpuScene, scene: Scene, shadow: _Shadow | None
    ) -> tuple[tuple[moderngl.TextureCube, moderngl.TextureCube], np.ndarray | None]:
        """The environment map of ``gpu`` under ``scene``'s light
        (``rastergen.render.windows``): six faces of the block without the inspected
        building, as two cube maps, linear radiance and the distance from the capture
        point, rendered once per scene and light; and the mean
        light of what stands in them, an ambient cube (``block_light``; None: nothing)."""
        key = (gpu.uid, scene.sun, scene.sky, scene.exposure)
        if self._env is not None and self._env[0] == key:
            return self._env[1], self._env[2]
        self._release_env()
        assert gpu.env_centre is not None  # only a scene with a building
        ctx, n = self.ctx, ENV_SIZE
        colour = ctx.texture((n, n), 4, dtype="f4")
        depth = float_depth_texture(ctx, (n, n))
        fbo = ctx.framebuffer([colour], depth)
        faces: list[np.ndarray] = []  # radiance and distance
        standing: list[np.ndarray] = []
        cams = face_cameras(gpu.env_centre, n)
        try:
            for cam in cams:
                fbo.use()
                fbo.viewport = (0, 0, n, n)
                ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
                ctx.front_face = "cw"
                ctx.depth_func = ">"
                fbo.depth_mask = True
                fbo.clear(0.0, 0.0, 0.0, 1.0, depth=0.0)
                clip_depth_zero_to_one(True)
                self._draw_image(gpu, scene, cam, shadow, capture=True)
                self._sky(scene, cam, (n, n), fbo, True)
                fbo.depth_mask = True
                finish_without_gil()
                raw = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32)
                face = raw.reshape(n, n, 4).copy()
                # alpha: the distance from the capture point, negative on the ground
                # (CAPTURE); depth 0: nothing drawn (the sky, ENV_SKY away)
                drawn = np.frombuffer(depth.read(), np.float32).reshape(n, n) > 0
                standing.append(drawn & (face[..., 3] > 0.0))
                face[..., 3] = np.where(drawn, np.abs(face[..., 3]), ENV_SKY)
                faces.append(face)
        finally:
            for obj in (fbo, depth, colour):
                obj.release()
        block = block_light([f[..., :3] for f in faces], standing, cams)
        # as cube maps (seamless: enabled with the context), the GL's faces of the same
        # axes; their lookups pick the face and texel themselves (window.glsl)
        tex = ctx.texture_cube((n, n), 3, dtype="f4")
        away = ctx.texture_cube((n, n), 1, dtype="f4")
        for k, face in enumerate(cube_faces(faces)):
            tex.write(k, np.ascontiguousarray(face[..., :3]))
            away.write(k, np.ascontiguousarray(face[..., 3]))
        tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        # unfiltered: the two sides of a silhouette never blend into a distance between
        away.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self._env = (key, (tex, away), block)
        return (tex, away), block

    def _release_env(self) -> None:
        if self._env is not None:
            for tex in self._env[1]:
                tex.release()
        self._env = None

    def _sh(self, gpu: _GpuScene, scene: Scene) -> np.ndarray:
        key = (scene.sky, scene.sun)
        if gpu._sh is None or gpu._sh[0] != key:
            # whole, around, the low band, around in it; the ground below the horizon
            # is the scene's own, and its radiance the last row
            # the ground's light in two (the sun's on it, the sky's on open ground), and
            # with the bake the sky's share its mean open sky (else the zenith's light)
            sun_part = ground_radiance(scene.sky, scene.sun, gpu.ground_albedo, sky_open=0.0)
            sky_part = ground_radiance(scene.sky, scene.sun, gpu.ground_albedo, 1.0) - sun_part
            if gpu.ground_open is None:
                ground = ground_radiance(scene.sky, scene.sun, gpu.ground_albedo)
            else:
                ground = sun_part + gpu.ground_open * sky_part
            parts = sh_irradiance_parts(scene.sky, scene.sun, ground_light=ground, low_band=True)
            both = np.concatenate([*parts, ground[None], sun_part[None], sky_part[None]])
            gpu._sh = (key, both.astype(np.float32))
        return gpu._sh[1]

    def _program(self, name: str, defines: tuple[str, ...]) -> moderngl.Program:
        """The variant ``defines`` of shader file ``name`` (label, shadow), made once."""
        if (name, defines) not in self._programs:
            self._programs[name, defines] = load_program(self.ctx, name, defines=defines)
        return self._programs[name, defines]

    def _pbr_program(
        self,
        g: _Group,
        shadow: bool,
        clouds: bool = False,
        capture: bool = False,
        own_depth: bool = True,
        soft: bool = False,
        bounce: bool = False,
        ground_sky: bool = False,
    ) -> moderngl.Program:
        """The PBR variant for a group: features compiled in, not branched on (``clouds``:
        a glossy surface reflects the sky's cloud layer; ``capture``: the windows'
        environment map, linear and without the inspected building; ``bounce``: its
        occluders send the block's light, BOUNCE; ``ground_sky``: the ground below its
        horizon takes the ground map's open sky, GROUND_SKY)."""
        tex, cut = g.textures, g.cut and own_depth
        defines = tuple(
            d
            for d, on in (
                ("BASE_MAP", "base" in tex),
                ("SURFACE_MAP", "surface" in tex),
                ("NORMAL_MAP", "surface" in tex and g.normals),
                ("GLOSSY", g.roughness < GLOSSY_BELOW),
                ("CLOUDS", clouds and g.roughness < GLOSSY_BELOW),
                ("SHADOW", shadow),
                ("SOFT_SHADOW", shadow and soft),
                ("CUT", cut),
                ("CRACK", g.crack is not None),
                ("AO", g.ao is not None),
                ("AO_ATLAS", g.ao is not None and g.ao_atlas),
                ("GROUND_AO", g.ao is None and g.ground_ao),
                ("GROUND_SKY", ground_sky),
                ("WINDOW", g.window and self.windows == "interior" and not capture),
                ("CAPTURE", capture),
                ("LINEAR", self.linear_rgb or capture),
                ("BOUNCE", bounce and not capture),
            )
            if on
        )
        if defines not in self._pbr:
            self._pbr[defines] = load_program(self.ctx, "pbr.glsl", defines=defines)
        return self._pbr[defines]

    def _set_lighting(self, prog, gpu: _GpuScene, scene: Scene, cam: Camera) -> None:
        for name, value in sky_uniforms(scene.sky, scene.sun):  # sun, CIE sky, clouds
            _set(prog, name, value)
        _set(prog, "u_exposure", float(scene.exposure))
        _set(prog, "u_eye", tuple(cam.center))
        _set(prog, "u_anisotropy", float(self.anisotropy))
        sh = self._sh(gpu, scene)
        if "u_sh" in prog:
            prog["u_sh"].write(sh[:9].tobytes())
        if "u_sh_sun" in prog:
            prog["u_sh_sun"].write(sh[9:18].tobytes())
        if "u_sh_low" in prog:  # the sky's low band (AO: its visibility is baked apart)
            # its 9 coefficients, the ground's radiance below the horizon and its two
            # parts (one array: a lone vec3 uniform beside these arrays read as zero on
            # llvmpipe)
            low = uniform(prog, "u_sh_low")  # the compiler may drop an unused tail
            low.write(np.concatenate([sh[18:27], sh[36:39]])[: low.array_length].tobytes())
            if "u_sh_low_sun" in prog:  # absent without the sun's shadow
                prog["u_sh_low_sun"].write(sh[27:36].tobytes())

    def _set_material(self, prog, g: _Group) -> None:
        tex = g.textures
        _set(prog, "u_base_color", g.base_color)
        _set(prog, "u_roughness", g.roughness)
        _set(prog, "u_metallic", g.metallic)
        for loc, (name, sampler) in enumerate(
            (("base", "u_base_map"), ("surface", "u_surface_map"))
        ):
            if name in tex:
                tex[name].use(location=loc)
                _set(prog, sampler, loc)

    def _sky(self, scene: Scene, cam: Camera, size: tuple[int, int], fbo, linear: bool) -> None:
        """The sky behind everything drawn into ``fbo`` (``linear``: radiance, else
        tone-mapped), its CLOUDS variant under clouds; each program made on first use."""
        clouds = scene.sky.cloud_cover > 0
        if (linear, clouds) not in self._skies:
            defines = (*(("LINEAR",) if linear else ()), *(("CLOUDS",) if clouds else ()))
            prog = load_program(self.ctx, "sky.glsl", defines=defines)
            vao = self.ctx.vertex_array(prog, [(self._sky_vbo, "2f", "in_ndc")])
            self._skies[linear, clouds] = (prog, vao)
        prog, vao = self._skies[linear, clouds]
        for name, value in sky_uniforms(scene.sky, scene.sun):  # sun, CIE sky, clouds
            _set(prog, name, value)
        _set(prog, "u_exposure", float(scene.exposure))
        _set(prog, "u_eye", tuple(cam.center))
        ray = cam.R.T @ np.linalg.inv(cam.K)
        uniform(prog, "u_ray").write(np.ascontiguousarray(ray.T, np.float32).tobytes())
        _set(prog, "u_size", (float(size[0]), float(size[1])))
        self.ctx.depth_func = ">="  # the far plane, 0 in reversed z
        fbo.depth_mask = False
        self.ctx.disable(moderngl.CULL_FACE)
        vao.render(moderngl.TRIANGLES)


def _lod_table(table: LodTable | None, groups: list[_Group]) -> LodTable | None:
    """``table`` as this upload draws it: a mesh drawn with an AO atlas keeps level 0
    (only its own vertices carry atlas UVs: ``rastergen.render.bake.atlas_layout``)."""
    if table is None:
        return None
    atlas = np.array([groups[k].ao_atlas for k in table.group.tolist()], bool)
    if not atlas.any():
        return table
    return replace(table, below=np.where(atlas & (table.level > 0), 0.0, table.below))


def _spans(groups, lods: LodTable | None) -> list[tuple[int, int, int, int]]:
    """(first, count, group, LodTable row or -1) spans of the index buffer in buffer
    order: every group's run, split at its meshes' level-0 runs, then the coarser
    levels' runs after them."""
    cuts: dict[int, list[tuple[int, int, int]]] = {}
    coarse = []
    if lods is not None:
        rows = zip(
            lods.group.tolist(),
            lods.first.tolist(),
            lods.count.tolist(),
            lods.level.tolist(),
            strict=True,
        )
        for row, (g, first, count, level) in enumerate(rows):
            if level == 0:
                cuts.setdefault(g, []).append((first, count, row))
            else:
                coarse.append((first, count, g, row))
    spans = []
    for k, g in enumerate(groups):
        at, end = g.first, g.first + g.count
        for first, count, row in sorted(cuts.get(k, [])):
            if first > at:
                spans.append((at, first - at, k, -1))
            spans.append((first, count, k, row))
            at = first + count
        if end > at:
            spans.append((at, end - at, k, -1))
    return spans + sorted(coarse)


def _sky_grid(nx: int = 48, ny: int = 27) -> np.ndarray:
    """Triangles of a screen-filling grid in NDC, (6 nx ny, 2) float32."""
    x = np.linspace(-1, 1, nx + 1, dtype=np.float32)
    y = np.linspace(-1, 1, ny + 1, dtype=np.float32)
    x0, y0 = np.meshgrid(x[:-1], y[:-1])
    x1, y1 = np.meshgrid(x[1:], y[1:])
    quads = np.stack([x0, y0, x1, y0, x1, y1, x0, y0, x1, y1, x0, y1], -1)
    return quads.reshape(-1, 2)


def _light_matrix_within(
    bounds: np.ndarray, casters: np.ndarray, sun: np.ndarray, size: int
) -> tuple[np.ndarray, float]:
    """World -> light clip space of the building's cascade: orthographic along the sun,
    framing ``bounds`` across and every caster (``casters`` bounds) in depth; and its
    depth bias per unit of slope (1.5 texels in depth units, as the block's map has)."""
    centre = bounds.mean(axis=0)
    radius = float(np.linalg.norm(bounds[1] - bounds[0]) / 2) + 1e-3
    far_corner = np.maximum(np.abs(casters[0] - centre), np.abs(casters[1] - centre))
    reach = float(np.linalg.norm(far_corner)) + radius
    up = (0.0, 0.0, 1.0) if abs(sun[2]) < 0.99 else (1.0, 0.0, 0.0)
    R, t = look_at(centre + sun * reach, centre, up)
    view = np.eye(4)
    view[:3, :3], view[:3, 3] = R, t
    near, far = 0.0, 2 * reach
    ortho = np.diag([1 / radius, 1 / radius, 2 / (far - near), 1.0])
    ortho[2, 3] = -(far + near) / (far - near)
    # the block's map: texel 2 r / size over a depth span of 3 r, bias 1 / size
    per_texel = (2 * radius / size) / (far - near) * 1.5
    return ortho @ view, per_texel


def _light_matrix(bounds: np.ndarray, sun: np.ndarray) -> np.ndarray:
    """World -> light clip space: orthographic along the sun, framing the casters."""
    centre = bounds.mean(axis=0)
    radius = float(np.linalg.norm(bounds[1] - bounds[0]) / 2) + 1e-3
    up = (0.0, 0.0, 1.0) if abs(sun[2]) < 0.99 else (1.0, 0.0, 0.0)
    R, t = look_at(centre + sun * 2 * radius, centre, up)
    view = np.eye(4)
    view[:3, :3], view[:3, 3] = R, t
    near, far = radius * 0.5, radius * 3.5
    ortho = np.diag([1 / radius, 1 / radius, 2 / (far - near), 1.0])
    ortho[2, 3] = -(far + near) / (far - near)
    return ortho @ view
