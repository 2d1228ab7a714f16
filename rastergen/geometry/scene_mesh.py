"""A building component as a renderer-neutral scene mesh (``rastergen.core.scene``)."""

from __future__ import annotations

import numpy as np

from rastergen.core.scene import Material, SceneMesh
from rastergen.geometry.building import Component
from rastergen.labels import SceneClass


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
