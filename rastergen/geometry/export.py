"""Writing a ``Building``: a glTF binary with component metadata, and a JSON summary.

glTF is Y-up, rastergen's world is Z-up: vertices are rotated -90 degrees about X
on export (world ``(x, y, z)`` -> glTF ``(x, z, -y)``), so Blender's importer,
which converts back to Z-up, shows the building standing in world coordinates.
Each component is one mesh node named after the component, with one material per
component class (its ``component_class`` label colour) and the component's
metadata (class, instance id, story, grid, panel frame...) in the mesh extras.
"""

from __future__ import annotations

import numpy as np
import trimesh
from trimesh.visual.material import PBRMaterial
from trimesh.visual.texture import TextureVisuals

from rastergen import __version__
from rastergen.geometry.building import Building
from rastergen.labels import COMPONENT_CLASS, ComponentClass

#: world Z-up -> glTF Y-up
Z_UP_TO_Y_UP = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])


def _materials() -> dict[ComponentClass, PBRMaterial]:
    mats: dict[ComponentClass, PBRMaterial] = {}
    for cls in ComponentClass:
        if cls == ComponentClass.NONE:
            continue
        r, g, b = COMPONENT_CLASS.labels[int(cls)].color
        metallic = 0.0
        rough = 0.2 if cls == ComponentClass.WINDOW_PANE else 0.8
        mats[cls] = PBRMaterial(
            name=cls.key,
            baseColorFactor=[r, g, b, 255],
            metallicFactor=metallic,
            roughnessFactor=rough,
            doubleSided=False,
        )
    return mats


def to_trimesh_scene(building: Building) -> trimesh.Scene:
    mats = _materials()
    scene = trimesh.Scene()
    for comp in building.components:
        m = comp.mesh
        mesh = trimesh.Trimesh(
            vertices=m.vertices @ Z_UP_TO_Y_UP.T,
            faces=m.faces,
            vertex_normals=m.normals @ Z_UP_TO_Y_UP.T,
            visual=TextureVisuals(uv=m.uvs, material=mats[comp.cls]),
            process=False,
            metadata=comp.metadata(),
        )
        scene.add_geometry(mesh, node_name=comp.name, geom_name=comp.name)
    scene.metadata.update(
        {
            "generator": f"rastergen {__version__}",
            "building": building.spec.name,
            "up_axis": "glTF Y-up; rastergen world Z-up rotated -90 deg about X",
            "texel_mm": building.texel_mm,
        }
    )
    return scene


def export_glb(building: Building) -> bytes:
    """The building as glTF binary bytes (deterministic for a given building)."""
    return to_trimesh_scene(building).export(file_type="glb", include_normals=True)


def summary(building: Building, seed: int, seed_path: str) -> dict:
    """What ``rastergen building`` writes as ``summary.json``."""
    lo, hi = building.bounds()
    texels = sum(int(c.atlas_size[0]) * int(c.atlas_size[1]) for c in building.components)
    return {
        "name": building.spec.name,
        "seed": seed,
        "seed_path": seed_path,
        "rastergen_version": __version__,
        "components": building.counts(),
        "component_total": len(building.components),
        "triangles": building.triangle_count,
        "bounding_box_m": {
            "min": [round(float(x), 6) for x in lo],
            "max": [round(float(x), 6) for x in hi],
        },
        "stories": building.spec.stories,
        "bays": [building.spec.bays_x, building.spec.bays_y],
        "texel_mm": building.texel_mm,
        "atlas_texels_total": texels,
    }
