"""City context, sun position and the building on its ground (stage ``scene``).

The renderer-neutral scene types live in the bottom layer (``rastergen.core``) and
are re-exported here for convenience."""

from rastergen.core.scene import CrackMap, Lod, Material, Scene, SceneMesh
from rastergen.core.sky import Sky, Sun
from rastergen.scene.building import building_scene, scene_from_building

__all__ = [
    "CrackMap",
    "Lod",
    "Material",
    "Scene",
    "SceneMesh",
    "Sky",
    "Sun",
    "building_scene",
    "scene_from_building",
]
