"""Rendering (stage ``render``): the ``Renderer`` protocol and the raster backend on EGL."""

from rastergen.render.frame import PASSES, Frame, Renderer, RenderError
from rastergen.render.raster import RasterRenderer

__all__ = ["PASSES", "Frame", "RasterRenderer", "RenderError", "Renderer"]
