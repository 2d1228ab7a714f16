"""Procedural building geometry (stage ``geometry``): spec -> ``Building`` of components."""

from rastergen.geometry.building import Building, Component, build_building
from rastergen.geometry.mesh import Chart, MeshData, PanelFrame

__all__ = ["Building", "Chart", "Component", "MeshData", "PanelFrame", "build_building"]
