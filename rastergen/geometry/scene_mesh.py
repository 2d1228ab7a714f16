"""A building component as a renderer-neutral scene mesh (``rastergen.core.scene``)."""

from __future__ import annotations

import numpy as np

from rastergen.core.scene import Material, Room, SceneMesh
from rastergen.geometry.building import Building, Component
from rastergen.labels import ComponentClass, SceneClass


def component_mesh(
    comp: Component,
    material: Material,
    damage_state: int = 0,
    damage_map: np.ndarray | None = None,
    room: Room | None = None,
) -> SceneMesh:
    """The scene mesh of one building component, with its labels (``room``: a window
    pane's, ``window_rooms``)."""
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
        room=room,
    )


def window_rooms(building: Building) -> dict[int, Room]:
    """The room behind each window pane, by the pane's instance id: the box behind the
    wall panel the window opens in (the bay between its columns, the story between its
    slabs), so that rooms meet where the structure's members stand."""
    walls = {c.instance_id: c for c in building.components if c.cls == ComponentClass.WALL}
    rooms = {}
    for c in building.components:
        if c.cls == ComponentClass.WINDOW_PANE and c.parent in walls:
            p = walls[c.parent].panel
            origin = tuple(float(x) for x in p.origin)
            along = tuple(float(x) for x in p.u)
            rooms[c.instance_id] = Room(origin, along, float(p.width), float(p.height))  # type: ignore[arg-type]
    return rooms
