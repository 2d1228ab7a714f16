"""A scene holding one building on a ground plane, with plain materials per class.

Until the procedural materials stage provides texture sets, each component class gets
a uniform metallic-roughness material coloured from the building's ``finish``.
"""

from __future__ import annotations

import numpy as np

from rastergen.core.colour import hex_to_linear_rgba as lin
from rastergen.core.scene import Material, Scene, SceneMesh
from rastergen.core.sky import Sky, Sun
from rastergen.geometry import Building, component_mesh
from rastergen.geometry.scene_mesh import window_rooms
from rastergen.labels import ComponentClass as C
from rastergen.labels import SceneClass


def class_materials(building: Building) -> dict[C, Material]:
    f = building.spec.finish
    frame = f.frame_paint or f.concrete
    return {
        C.COLUMN: Material("column", lin(frame), 0.85),
        C.BEAM: Material("beam", lin(frame), 0.85),
        C.SLAB: Material("slab", lin(f.concrete), 0.9),
        C.WALL: Material("wall", lin(f.paint), 0.9),
        C.WINDOW_PANE: Material("glass", (0.02, 0.025, 0.03, 1.0), 0.05),
        C.WINDOW_FRAME: Material("window_frame", lin(f.window_frame), 0.5),
        C.DOOR: Material("door", lin(f.door), 0.6),
        C.BALCONY: Material("balcony", lin(f.concrete), 0.85),
        C.RAILING: Material("railing", lin(f.frame_paint or f.paint), 0.6),
        C.PARAPET: Material("parapet", lin(f.paint), 0.9),
    }


def ground_mesh(building: Building, margin: float = 60.0) -> SceneMesh:
    lo, hi = building.bounds()
    x0, y0, x1, y1 = lo[0] - margin, lo[1] - margin, hi[0] + margin, hi[1] + margin
    v = np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]], np.float32)
    uv = ((v[:, :2] - v[0, :2]) / 10.0).astype(np.float32)  # 10 m per UV unit
    return SceneMesh(
        name="ground",
        vertices=v,
        normals=np.tile(np.array([0, 0, 1], np.float32), (4, 1)),
        uvs=uv,
        faces=np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
        material=Material("ground", (0.12, 0.12, 0.11, 1.0), 0.95),
        scene_class=int(SceneClass.GROUND),
        casts_shadow=False,
    )


def building_scene(
    building: Building,
    meshes: list[SceneMesh],
    ground: bool = True,
    sun: Sun | None = None,
    sky: Sky | None = None,
) -> Scene:
    """A scene of a building's meshes, on a ground plane unless ``ground`` is False."""
    meshes = list(meshes) + ([ground_mesh(building)] if ground else [])
    return Scene(tuple(meshes), sun=sun or Sun(), sky=sky or Sky())


def plain_meshes(building: Building) -> list[SceneMesh]:
    """Every component's mesh with its class's plain material."""
    mats, rooms = class_materials(building), window_rooms(building)
    return [
        component_mesh(c, mats[c.cls], room=rooms.get(c.instance_id)) for c in building.components
    ]


def scene_from_building(
    building: Building, ground: bool = True, sun: Sun | None = None, sky: Sky | None = None
) -> Scene:
    """The building with plain materials (on a ground plane unless ``ground`` is False)."""
    return building_scene(building, plain_meshes(building), ground, sun, sky)
