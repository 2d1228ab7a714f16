"""Rendering (stage ``render``): the ``Renderer`` protocol and the raster backend on EGL."""

from rastergen.render.frame import PASSES, Frame, Renderer, RenderError
from rastergen.render.raster import RasterRenderer

__all__ = ["PASSES", "Frame", "RasterRenderer", "RenderError", "Renderer", "renderer_for"]


def renderer_for(options):
    """The backend a ``RenderOptions`` names, ready to render (close it when done)."""
    if options.backend == "cycles":
        from rastergen.render.cycles import CyclesRenderer

        c = options.cycles
        return CyclesRenderer(samples=c.samples, denoise=c.denoise, tile_size=c.tile_size)
    # the camera model starts from linear radiance (Cycles hands it out always)
    linear = options.camera_model is not None
    return RasterRenderer(
        msaa=options.msaa,
        linear_rgb=linear,
        ambient_occlusion=options.ambient_occlusion,
        ao_directions=options.ambient_occlusion_directions,
        windows=options.windows,
    )
