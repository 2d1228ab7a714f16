"""Typed, validated specs parsed from YAML configs (stage ``spec``)."""

from rastergen.spec.building import FACADES, BuildingSpec, Facade, FieldProblem, Opening
from rastergen.spec.config import GeometryOptions, RunConfig, load_config, parse_config
from rastergen.spec.family import BuildingFamily

__all__ = [
    "FACADES",
    "BuildingFamily",
    "BuildingSpec",
    "Facade",
    "FieldProblem",
    "GeometryOptions",
    "Opening",
    "RunConfig",
    "load_config",
    "parse_config",
]
