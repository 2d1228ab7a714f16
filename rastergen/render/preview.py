"""A quick look at a building: flat class colours from a three-quarter view, on EGL.

This is the preview that ``rastergen building`` writes; the full PBR renderer
with exact label passes lives beside it in ``rastergen.render``.
"""

from __future__ import annotations

import numpy as np

from rastergen.cameras import Camera
from rastergen.cameras.from_spec import camera_from_options
from rastergen.geometry import Building
from rastergen.labels import COMPONENT_CLASS
from rastergen.render.context import create_context
from rastergen.render.shaders import load_program, uniform
from rastergen.spec.render import RenderOptions

_GROUND_RGB = (0.55, 0.56, 0.52)
_SKY_RGB = (0.78, 0.86, 0.95)


def preview_camera(building: Building, width: int, height: int) -> Camera:
    """A pinhole camera south-east of the building, 25 degrees up, framing it."""
    opts = RenderOptions.model_validate(
        {
            "width": width,
            "height": height,
            "camera": {
                "sensor": None,
                "hfov_deg": 50.0,
                "orbit": {"azimuth_deg": -55.0, "elevation_deg": 25.0},
            },
        }
    )
    return camera_from_options(opts, building.bounds())


def _vertex_data(building: Building) -> np.ndarray:
    chunks = []
    for comp in building.components:
        rgb = np.asarray(COMPONENT_CLASS.labels[int(comp.cls)].color, np.float32) / 255.0
        m = comp.mesh
        tri = m.faces.reshape(-1)
        colors = np.repeat(rgb[None], len(tri), axis=0)
        chunks.append(np.hstack([m.vertices[tri], m.normals[tri], colors]).astype(np.float32))
    lo, hi = building.bounds()
    pad = float(np.max(hi - lo))
    gx0, gy0, gx1, gy1 = lo[0] - 3 * pad, lo[1] - 3 * pad, hi[0] + 3 * pad, hi[1] + 3 * pad
    quad = np.array([[gx0, gy0], [gx1, gy0], [gx1, gy1], [gx0, gy0], [gx1, gy1], [gx0, gy1]])
    ground = np.zeros((6, 9), np.float32)
    ground[:, :2], ground[:, 2] = quad, -1e-3  # just below z = 0: no coplanar fight
    ground[:, 5], ground[:, 6:] = 1.0, _GROUND_RGB
    chunks.append(ground)
    return np.concatenate(chunks)


def render_preview(building: Building, width: int = 960, height: int = 720) -> np.ndarray:
    """(H, W, 3) uint8 sRGB image of the building, row 0 at the top."""
    cam = preview_camera(building, width, height)
    ctx = create_context()
    try:
        prog = load_program(ctx, "preview.glsl")
        vbo = ctx.buffer(_vertex_data(building).tobytes())
        vao = ctx.vertex_array(prog, [(vbo, "3f 3f 3f", "in_position", "in_normal", "in_color")])
        samples = min(4, ctx.max_samples)
        msaa = ctx.framebuffer(
            color_attachments=[ctx.renderbuffer((width, height), 4, samples=samples)],
            depth_attachment=ctx.depth_renderbuffer((width, height), samples=samples),
        )
        resolved = ctx.framebuffer(color_attachments=[ctx.renderbuffer((width, height), 4)])
        uniform(prog, "u_view_proj").write(
            (cam.gl_projection() @ cam.view_matrix()).T.astype("f4").tobytes()
        )
        sun = np.array([-0.4, -0.6, 0.7])
        uniform(prog, "u_sun_dir").value = tuple(sun / np.linalg.norm(sun))
        msaa.use()
        ctx.enable(ctx.DEPTH_TEST)
        msaa.clear(*_SKY_RGB, 1.0)
        vao.render()
        ctx.copy_framebuffer(resolved, msaa)
        data = resolved.read(components=3)
        for obj in (vao, vbo, prog, msaa, resolved):
            obj.release()
    finally:
        ctx.release()
    return np.frombuffer(data, np.uint8).reshape(height, width, 3).copy()  # image row order
