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
    """The room behind each window pane, by the pane's instance id: the cell of the
    structural grid it opens into, between the columns beside its wall panel, the slabs
    below and above, and from the glass back to the next column line inward (to its
    column faces). The panes of one cell (a corner room has windows on two facades, a
    room one bay deep on both) share its ``cell`` id, so every backend shows the same
    room through each of them."""
    walls = {c.instance_id: c for c in building.components if c.cls == ComponentClass.WALL}
    lines = (np.asarray(building.spec.x_lines, float), np.asarray(building.spec.y_lines, float))
    rooms = {}
    for c in building.components:
        if c.cls != ComponentClass.WINDOW_PANE or c.parent not in walls:
            continue
        p = walls[c.parent].panel
        origin, along = np.asarray(p.origin, float), np.asarray(p.u, float)
        inward = np.cross((0.0, 0.0, 1.0), along)
        k = int(np.argmax(np.abs(inward[:2])))  # the grid axis the room reaches along
        sign = float(np.sign(inward[k]))
        glass = float(c.mesh.vertices[:, k].mean())
        # the panel's inset from the column line beside it: the column's half width
        side = int(1 - k)
        inset = float(min(np.abs(lines[side] - origin[side])))
        ahead = [x for x in lines[k] if (x - glass) * sign > 0.5]
        back = min(ahead, key=lambda x: (x - glass) * sign) if ahead else glass + 4 * sign
        depth = max(abs(back - glass) - inset, 0.5)
        inside = origin + along * (p.width / 2) + inward * (abs(glass - origin[k]) + depth / 2)
        cell = (
            int(np.searchsorted(lines[0], inside[0])),
            int(np.searchsorted(lines[1], inside[1])),
            c.story,
        )
        rooms[c.instance_id] = Room(
            tuple(float(x) for x in origin),  # type: ignore[arg-type]
            tuple(float(x) for x in along),  # type: ignore[arg-type]
            float(p.width),
            float(p.height),
            float(depth),
            1 + cell[0] + 100 * cell[1] + 10_000 * cell[2],
        )
    return rooms
