"""What every rendering backend returns, and the protocol a backend implements.

Passes (names are stable; arrays are in OpenCV image order, row 0 at the top):

=================  ===================  ==============================================
pass               array                meaning
=================  ===================  ==============================================
rgb                (H, W, 3) uint8      tone-mapped sRGB image (the only anti-aliased pass)
depth              (H, W) float32       z along the optical axis in metres; 0 = no surface
normals            (H, W, 3) float32    world-space unit normal; 0 = no surface
component_class    (H, W) uint8         ``component_class`` label ids
component          (H, W) uint8         ``component`` label ids (the paper's key)
instance           (H, W) uint16        component instance id; 0 = not a component
damage_state       (H, W) uint8         ``damage_state`` label ids (DS + 1; 0 = none)
damage             (H, W) uint8         ``damage`` label ids (crack, spall, rebar)
=================  ===================  ==============================================
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from rastergen.cameras import Camera
from rastergen.errors import RastergenError
from rastergen.scene import Scene
from rastergen.spec.render import PASSES


class RenderError(RastergenError):
    """A render request that cannot be met (bad pass name, camera sees nothing)."""

    exit_code = 2


class NothingInView(RenderError):
    """The camera sees no scene geometry (a caller that expects empty views catches it)."""


def check_passes(passes, supported: frozenset[str]) -> tuple[str, ...]:
    passes = tuple(passes)
    if not passes:
        raise RenderError(f"passes: empty; allowed: any of {', '.join(PASSES)}")
    for p in passes:
        if p not in PASSES:
            raise RenderError(f"pass {p!r} is unknown; allowed: {', '.join(PASSES)}")
        if p not in supported:
            raise RenderError(f"pass {p!r} is not supported by this backend")
    return passes


@dataclass
class Frame:
    camera: Camera
    arrays: dict[str, np.ndarray]
    backend: str
    supported_passes: frozenset[str] = field(default_factory=frozenset)
    #: (H, W, 3) float32 linear scene radiance (before exposure) where the backend was
    #: asked for it (``linear_rgb``): the camera model's input; None otherwise
    radiance: np.ndarray | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    def __contains__(self, name: str) -> bool:
        return name in self.arrays


class Renderer(Protocol):
    """A backend: long-lived; ``render`` is a cheap call for any scene and camera."""

    backend: str
    supported_passes: frozenset[str]

    def render(self, scene: Scene, camera: Camera, passes=PASSES) -> Frame: ...

    def prepare(self, scene: Scene) -> None:
        """Translate or upload ``scene`` ahead of its first frame (optional to call)."""
        ...

    def close(self) -> None: ...
