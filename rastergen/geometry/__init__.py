"""Procedural building geometry (stage ``geometry``): spec -> ``Building`` of components."""

from rastergen.geometry.building import Building, Component, build_building
from rastergen.geometry.mesh import Chart, MeshData, PanelFrame
from rastergen.geometry.scene_mesh import component_mesh

__all__ = [
    "Building",
    "Chart",
    "Component",
    "MeshData",
    "PanelFrame",
    "build_building",
    "component_mesh",
]
