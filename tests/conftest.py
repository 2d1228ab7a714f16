"""Shared fixtures: small buildings that exercise every component class."""

from __future__ import annotations

from pathlib import Path

import pytest

from rastergen.geometry import build_building
from rastergen.spec import BuildingSpec

REPO = Path(__file__).resolve().parent.parent

SMALL = {
    "name": "small",
    "stories": 3,
    "story_heights": [3.4, 2.9, 2.9],
    "bays_x": 3,
    "bay_widths_x": [4.0, 3.5, 4.5],
    "bays_y": 2,
    "bay_widths_y": 3.8,
    "column": {"width_x": 0.4, "width_y": 0.35},
    "openings": {
        "south": {
            "typical": {"kind": "window", "width": 1.4, "height": 1.2, "sill": 0.9, "offset": 0.2},
            "ground": {"kind": "door", "width": 1.0, "height": 2.2, "sill": 0.0},
            "overrides": [{"story": 2, "bay": 1, "kind": "none"}],
        },
        "east": {"typical": {"kind": "window", "width": 1.0, "height": 1.0, "sill": 1.0}},
        "north": {"typical": {"kind": "window", "width": 2.0, "height": 1.3, "sill": 0.8}},
        "west": {"typical": {"kind": "none"}},
    },
    "balconies": [
        {"facade": "south", "stories": [2, 3], "bays": [0, 2], "depth": 1.1},
        {"facade": "north", "stories": [3], "depth": 0.8, "railing": {"kind": "solid"}},
    ],
}


@pytest.fixture(scope="session")
def small_spec() -> BuildingSpec:
    return BuildingSpec.model_validate(SMALL)


@pytest.fixture(scope="session")
def small_building(small_spec):
    return build_building(small_spec, texel_mm=2.0)


def pytest_addoption(parser):
    parser.addoption(
        "--regen-golden",
        action="store_true",
        help="rewrite the golden images under tests/**/golden/ from the current renderer",
    )


@pytest.fixture(scope="session")
def regen_golden(request) -> bool:
    return request.config.getoption("--regen-golden")


@pytest.fixture(scope="session")
def renderer():
    """One raster renderer (one EGL context) for the whole session, as users keep one."""
    from rastergen.render.raster import RasterRenderer

    r = RasterRenderer()
    yield r
    r.close()
