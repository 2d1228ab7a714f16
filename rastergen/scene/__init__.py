"""City context, sun and sky (stage ``scene``): the renderer-neutral ``Scene``."""

from rastergen.scene.building import scene_from_building
from rastergen.scene.model import CrackMap, Material, Scene, SceneMesh
from rastergen.scene.sky import Sky, Sun

__all__ = ["CrackMap", "Material", "Scene", "SceneMesh", "Sky", "Sun", "scene_from_building"]
