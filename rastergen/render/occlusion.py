"""An occlusion pass on a raster renderer's context: depth and instance, one draw call.

The sweep (``rastergen.sweep``) asks of every view only what is in front of each
surface point: the depth along the optical axis and the instance id of the nearest
surface at each pixel. ``OcclusionPass`` draws a set of meshes for that alone: one
vertex buffer, one draw call, no textures (``shaders/occlusion.glsl``), into its own
R32F + R16UI targets, with the label pass's camera transform, reversed-z depth test
(the nearer of two fragments at equal depth: the one drawn first, as the label pass)
and face culling. Where the label pass would show a mesh, this pass shows it at the
same depth and instance; the caller chooses the meshes (the sweep leaves out spall
reliefs, ~90 % of a damaged building's triangles, and a mesh with spall holes is drawn
closed: ``rastergen.sweep.score``). It does not touch the renderer's uploaded scene,
so a sweep's occlusion passes and full frames share one context.
"""

from __future__ import annotations

from collections.abc import Sequence

import moderngl
import numpy as np

from rastergen.cameras import Camera
from rastergen.core.scene import SceneMesh
from rastergen.render.context import (
    clip_depth_zero_to_one,
    finish_without_gil,
    float_depth_texture,
)
from rastergen.render.frame import RenderError
from rastergen.render.shaders import load_program, uniform


def merge_meshes(meshes: Sequence[SceneMesh]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices (V, 3) float32, faces (F, 3) uint32, instance id per vertex (V,) uint32)
    of ``meshes`` as one mesh."""
    if not meshes:
        raise RenderError("occlusion pass: no meshes to draw")
    offsets = np.cumsum([0] + [len(m.vertices) for m in meshes])
    return (
        np.concatenate([np.asarray(m.vertices, np.float32) for m in meshes]),
        np.concatenate(
            [
                np.asarray(m.faces, np.uint32) + np.uint32(o)
                for m, o in zip(meshes, offsets, strict=False)
            ]
        ),
        np.concatenate([np.full(len(m.vertices), m.instance_id, np.uint32) for m in meshes]),
    )


class OcclusionPass:
    """Depth and instance of ``meshes`` from any camera (module docstring)."""

    def __init__(
        self, renderer, vertices: np.ndarray, faces: np.ndarray, instance: np.ndarray
    ) -> None:
        """``vertices`` (V, 3) world positions, ``faces`` (F, 3) indices into them,
        ``instance`` (V,) the instance id of each vertex's mesh (``of_meshes``)."""
        if not len(faces):
            raise RenderError("occlusion pass: no triangles to draw")
        self.renderer = renderer
        ctx: moderngl.Context = renderer.ctx
        data = np.zeros(len(vertices), dtype=[("p", np.float32, 3), ("i", np.uint32)])
        data["p"], data["i"] = vertices, instance
        index = np.ascontiguousarray(faces, np.uint32).reshape(-1)
        self.triangles = len(index) // 3
        with ctx:
            self.prog = load_program(ctx, "occlusion.glsl")
            self.vbo = ctx.buffer(data.tobytes())
            self.ibo = ctx.buffer(index.tobytes())
            self.vao = ctx.vertex_array(
                self.prog, [(self.vbo, "3f 1u", "in_position", "in_instance")], self.ibo, 4
            )
        self._targets: tuple | None = None  # (size, depth texture, targets, fbo)

    @classmethod
    def of_meshes(cls, renderer, meshes: Sequence[SceneMesh]) -> OcclusionPass:
        """The pass drawing ``meshes`` (each with its ``instance_id``)."""
        return cls(renderer, *merge_meshes(meshes))

    def _fbo(self, size: tuple[int, int]):
        if self._targets is None or self._targets[0] != size:
            self._release_targets()
            ctx = self.renderer.ctx
            depth = float_depth_texture(ctx, size)
            z = ctx.texture(size, 1, dtype="f4")
            inst = ctx.texture(size, 1, dtype="u2")
            self._targets = (size, depth, (z, inst), ctx.framebuffer([z, inst], depth))
        return self._targets

    def render(self, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
        """(depth (H, W) float32 m, 0 where nothing; instance (H, W) uint16) of the
        ideal pinhole ``camera`` (its distortion is not applied)."""
        ctx = self.renderer.ctx
        size = (camera.width, camera.height)
        with ctx:
            _, _, (z, inst), fbo = self._fbo(size)
            fbo.use()
            fbo.viewport = (0, 0, *size)
            ctx.disable(moderngl.BLEND)
            ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
            ctx.front_face = "cw"  # window space mirrors the image (Camera.gl_projection)
            ctx.depth_func = ">"  # reversed z; ties: the first drawn
            clip_depth_zero_to_one(True)
            fbo.depth_mask = True
            fbo.clear(0.0, 0.0, 0.0, 0.0, depth=0.0)
            for name, m in (
                ("u_view", camera.view_matrix()),
                ("u_proj", camera.gl_projection(reversed_z=True)),
            ):
                uniform(self.prog, name).write(np.ascontiguousarray(m.T, np.float32).tobytes())
            self.vao.render(moderngl.TRIANGLES)
            w, h = size
            finish_without_gil()
            depth = np.frombuffer(z.read(), np.float32).reshape(h, w)
            instance = np.frombuffer(inst.read(), np.uint16).reshape(h, w)
        return depth, instance

    def _release_targets(self) -> None:
        if self._targets is not None:
            _, depth, (z, inst), fbo = self._targets
            for obj in (fbo, z, inst, depth):
                obj.release()
            self._targets = None

    def release(self) -> None:
        with self.renderer.ctx:
            self._release_targets()
            for obj in (self.vao, self.vbo, self.ibo, self.prog):
                obj.release()
