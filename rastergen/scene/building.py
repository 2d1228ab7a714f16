"""A scene holding one building on a ground plane, with plain materials per class.

Until the procedural materials stage provides texture sets, each component class gets
a uniform metallic-roughness material coloured from the building's ``finish``.
"""

from __future__ import annotations

import numpy as np

from rastergen.geometry import Building, Component
from rastergen.labels import ComponentClass as C
from rastergen.labels import SceneClass
from rastergen.scene.model import Material, Scene, SceneMesh
from rastergen.scene.sky import Sky, Sun


def srgb_to_linear(hex_colour: str) -> tuple[float, float, float, float]:
    c = np.array([int(hex_colour[i : i + 2], 16) for i in (1, 3, 5)]) / 255.0
    lin = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return (*(float(x) for x in lin), 1.0)


def class_materials(building: Building) -> dict[C, Material]:
    f = building.spec.finish
    frame = f.frame_paint or f.concrete
    return {
        C.COLUMN: Material("column", srgb_to_linear(frame), 0.85),
        C.BEAM: Material("beam", srgb_to_linear(frame), 0.85),
        C.SLAB: Material("slab", srgb_to_linear(f.concrete), 0.9),
        C.WALL: Material("wall", srgb_to_linear(f.paint), 0.9),
        C.WINDOW_PANE: Material("glass", (0.02, 0.025, 0.03, 1.0), 0.05),
        C.WINDOW_FRAME: Material("window_frame", srgb_to_linear(f.window_frame), 0.5),
        C.DOOR: Material("door", srgb_to_linear(f.door), 0.6),
        C.BALCONY: Material("balcony", srgb_to_linear(f.concrete), 0.85),
        C.RAILING: Material("railing", srgb_to_linear(f.frame_paint or f.paint), 0.6),
        C.PARAPET: Material("parapet", srgb_to_linear(f.paint), 0.9),
    }


def ground_mesh(building: Building, margin: float = 60.0) -> SceneMesh:
    lo, hi = building.bounds()
    x0, y0, x1, y1 = lo[0] - margin, lo[1] - margin, hi[0] + margin, hi[1] + margin
    v = np.array([[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y1, 0]], np.float32)
    uv = ((v[:, :2] - v[0, :2]) / 10.0).astype(np.float32)  # 10 m per UV unit
    return SceneMesh(
        name="ground",
        vertices=v,
        normals=np.tile(np.float32([0, 0, 1]), (4, 1)),
        uvs=uv,
        faces=np.array([[0, 1, 2], [0, 2, 3]], np.uint32),
        material=Material("ground", (0.12, 0.12, 0.11, 1.0), 0.95),
        scene_class=int(SceneClass.GROUND),
        casts_shadow=False,
    )


def component_mesh(
    comp: Component,
    material: Material,
    damage_state: int = 0,
    damage_map: np.ndarray | None = None,
) -> SceneMesh:
    """The scene mesh of one building component, with its labels."""
    return SceneMesh(
        name=comp.name,
        vertices=comp.mesh.vertices.astype(np.float32),
        normals=comp.mesh.normals,
        uvs=comp.mesh.uvs,
        faces=comp.mesh.faces.astype(np.uint32),
        material=material,
        component_class=int(comp.cls),
        scene_class=int(SceneClass.BUILDING),
        instance_id=comp.instance_id,
        damage_state=damage_state,
        damage_map=damage_map,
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


def scene_from_building(
    building: Building, ground: bool = True, sun: Sun | None = None, sky: Sky | None = None
) -> Scene:
    mats = class_materials(building)
    meshes = [component_mesh(c, mats[c.cls]) for c in building.components]
    return building_scene(building, meshes, ground, sun, sky)
