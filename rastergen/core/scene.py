"""The renderer-neutral scene: plain data that every backend translates.

A ``Scene`` is a list of ``SceneMesh`` (geometry in world coordinates, one material,
its labels), a sun and a sky. Backends never own state that another backend could
not rebuild from it.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from rastergen.core.sky import Sky, Sun

_ids = itertools.count(1)


@dataclass(frozen=True, eq=False)
class Material:
    """Metallic-roughness material (glTF 2.0 / Principled BSDF parameters)."""

    name: str
    base_color: tuple[float, float, float, float] = (0.8, 0.8, 0.8, 1.0)  # linear RGBA
    roughness: float = 0.8
    metallic: float = 0.0
    # textures are images: row 0 is the top (v = 1)
    base_color_map: np.ndarray | None = None  # (H, W, 3|4) uint8, sRGB
    normal_map: np.ndarray | None = None  # (H, W, 3) uint8, tangent space
    metallic_roughness_map: np.ndarray | None = None  # (H, W, 3) uint8: G rough, B metal


@dataclass(frozen=True, eq=False)
class CrackMap:
    """Cracks of a mesh as a vector distance field (``rastergen.materials.cracks``).

    ``offsets`` (H, W, 3) uint8 is an image over the UV atlas like every texture here
    (row 0 at the top, v = 1); per texel, in its first two channels the vector from its
    centre to the nearest point of a crack's centre line, in texels along +u and +v,
    stored as ``round(o / range * 127) + 128``, in the third the crack's width factor
    at that point, ``round(factor * 100)``. A point is in a crack where the bilinear
    interpolation of its cell's four vectors is shorter than the local half width (the
    bilinear interpolation of the four factors times ``half_width``, texels) and a
    corner of its cell lies within that + 0.75 texels of a line."""

    offsets: np.ndarray
    half_width: float
    range: float


@dataclass(frozen=True)
class Room:
    """The room behind a window pane (interior mapping, ``shaders/common/window.glsl``):
    a box whose front is the wall panel the pane sits in, ``origin + a along + b up``
    for ``0 <= a <= width``, ``0 <= b <= height``, reaching inward (``-(along x up)``)
    ``depth`` metres from the glass (``rastergen.geometry.scene_mesh.window_rooms``: a
    cell of the structural grid). ``cell`` names the cell: panes into one cell show
    one room (its finishes are drawn from it, what stands at a window from the pane)."""

    origin: tuple[float, float, float]  # the panel's lower corner, world metres
    along: tuple[float, float, float]  # unit, horizontal, along the facade seen from outside
    width: float
    height: float
    depth: float  # from the glass to its back wall, metres
    cell: int = 0  # the grid cell (>= 1), shared by every pane into it

    def coordinates(self, points: np.ndarray) -> np.ndarray:
        """(N, 2) float32: ``points`` (N, 3) in the room's (along, up) metres."""
        d = np.asarray(points, np.float64) - np.asarray(self.origin)
        return np.stack([d @ np.asarray(self.along), d[:, 2]], axis=1).astype(np.float32)


@dataclass(frozen=True, eq=False)
class Lod:
    """A coarser level of a mesh's geometry (``SceneMesh.coarser``): the raster backend
    draws it instead of the finer levels in a frame whose camera shows the mesh at fewer
    than ``below_px_per_m`` pixels a metre (at the mesh's nearest point), with the same
    material, maps, labels and flags. A spall relief's cells of 6 and 12 cm where its
    3 cm cells would come out smaller than a few pixels (``rastergen.materials.relief``).
    Every other consumer of the scene (the Cycles backend, the AO bake, the shadow map,
    the sweep's surface samples) uses the mesh's own, finest geometry."""

    below_px_per_m: float
    vertices: np.ndarray  # (V, 3) float32 world
    normals: np.ndarray  # (V, 3) float32
    uvs: np.ndarray  # (V, 2) float32, over the mesh's maps
    faces: np.ndarray  # (F, 3) uint32


@dataclass(frozen=True, eq=False)
class SceneMesh:
    """One mesh to draw; labels are ids of the sets in ``rastergen.labels``."""

    name: str
    vertices: np.ndarray  # (V, 3) float32 world
    normals: np.ndarray  # (V, 3) float32
    uvs: np.ndarray  # (V, 2) float32
    faces: np.ndarray  # (F, 3) uint32
    material: Material
    component_class: int = 0
    instance_id: int = 0
    damage_state: int = 0  # DAMAGE_STATE id: 0 none, DS + 1
    # (H, W) uint8 DAMAGE ids over the UV atlas; like every texture here it is stored as an
    # image: row 0 is the top of the atlas (v = 1)
    damage_map: np.ndarray | None = None
    # cracks finer than a texel, labelled crack where ``damage_map`` says nothing
    crack_map: CrackMap | None = None
    # texels whose damage id is spall or rebar are holes in this mesh, in every pass:
    # the spall's own relief mesh (drawn behind it) shows through them
    cut: bool = False
    # the mesh lies inside a spall (a spall's relief): its damage label is rebar where
    # ``damage_map`` says rebar and spall everywhere else
    inside_spall: bool = False
    casts_shadow: bool = True
    scene_class: int = 0  # SCENE id: the inspected building (1), or what context it is
    # a window pane: the room behind it, drawn by interior mapping (RGB only: a pane
    # keeps its labels)
    room: Room | None = None
    # (H, W) uint8 over the atlas of ``damage_map``, the spalls' outline below a texel:
    # per texel round(SPALL_ZERO + d x SPALL_STEPS), d its signed distance (texels,
    # positive inside) to the outline (``rastergen.constants``); a ``cut`` mesh's holes
    # follow it. None: a hole's edge runs between its texels' centres
    spall_field: np.ndarray | None = None
    # coarser levels of this geometry for the raster backend's distant frames, each
    # drawn below a smaller ``Lod.below_px_per_m`` than the one before
    coarser: tuple[Lod, ...] = ()

    def bounds(self) -> np.ndarray:
        return np.stack([self.vertices.min(0), self.vertices.max(0)])


@dataclass(frozen=True, eq=False)
class Scene:
    meshes: tuple[SceneMesh, ...]
    sun: Sun = field(default_factory=Sun)
    sky: Sky = field(default_factory=Sky)
    exposure: float = 1.0
    # what a backend prepared for these meshes ahead of time, by backend name (the
    # raster backend's "raster": its ``UploadPlan``, e.g. from ``rastergen.store``); a
    # backend uses its own entry when present and makes it from the meshes otherwise
    prepared: Mapping[str, object] = field(default_factory=dict)
    uid: int = field(default_factory=lambda: next(_ids))  # identity for backend caches

    def bounds(self, casters_only: bool = False) -> np.ndarray | None:
        """(2, 3) min and max corner of all meshes (or of the shadow casters; None if none)."""
        meshes = [m for m in self.meshes if m.casts_shadow or not casters_only]
        if not meshes:
            return None
        b = np.stack([m.bounds() for m in meshes])
        return np.stack([b[:, 0].min(0), b[:, 1].max(0)])
