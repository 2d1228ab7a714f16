"""``CitySpec``: the procedural city block around the inspected building (paper 3.5, 4.1).

The inspected building stands alone on the centre block of a street grid; the blocks
around it hold simpler neighbouring buildings, the sidewalks trees and light poles with
overhead cables, the curbs parked cars. Lengths are metres; colours are sRGB '#rrggbb'.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated

from pydantic import Field, model_validator

from rastergen.spec.building import Colour, FieldProblem, SpecModel

Pair = Annotated[list[float], Field(min_length=2, max_length=2)]
IntPair = Annotated[list[int], Field(min_length=2, max_length=2)]
Palette = Annotated[list[Colour], Field(min_length=1, max_length=8)]


class CitySpec(SpecModel):
    """Layout, density and colours of the city context; ``enabled`` False leaves only a
    plain ground plane to the caller."""

    enabled: bool = Field(True, description="build the city context at all")
    # -- street grid -------------------------------------------------------------------
    street_width: float = Field(8.0, gt=0, le=40.0, description="road width, curb to curb (m)")
    sidewalk_width: float = Field(3.0, gt=0, le=10.0, description="sidewalk width (m)")
    curb_height: float = Field(
        0.15, gt=0, le=0.4, description="step from the road up to the sidewalk (m)"
    )
    setback: float = Field(
        4.0, ge=1.0, le=30.0, description="inspected building to the back of its sidewalk (m)"
    )
    block_size: float = Field(
        36.0, ge=8.0, le=200.0, description="side of a neighbouring block, sidewalks excluded (m)"
    )
    blocks_per_side: int = Field(
        1, ge=1, le=2, description="rings of neighbouring blocks around the inspected one"
    )
    ground_radius: float = Field(
        250.0,
        ge=150.0,
        le=5000.0,
        description="half side of the ground square around the building; it covers the "
        "horizon under a UAV camera (m)",
    )
    # -- neighbouring buildings --------------------------------------------------------
    parcel_size: float = Field(
        12.0, ge=4.0, le=100.0, description="target parcel side; blocks split into parcels (m)"
    )
    neighbour_probability: float = Field(
        0.9, ge=0, le=1, description="chance that a parcel at a block edge holds a building"
    )
    neighbour_gap: Pair = Field(
        [0.5, 2.0], description="min, max gap from a neighbour's walls to its parcel edge (m)"
    )
    neighbour_stories: IntPair = Field([1, 5], description="min, max stories")
    neighbour_story_height: Pair = Field([2.8, 3.4], description="min, max story height (m)")
    neighbour_bay_width: float = Field(
        3.5, ge=1.0, le=10.0, description="facade texture repeat along a wall, one window (m)"
    )
    # -- street furniture --------------------------------------------------------------
    tree_spacing: float = Field(8.0, ge=2.0, le=100.0, description="tree slot spacing (m)")
    tree_probability: float = Field(0.7, ge=0, le=1, description="chance a tree slot is used")
    tree_height: Pair = Field([4.0, 8.0], description="min, max tree height (m)")
    pole_spacing: float = Field(
        25.0, ge=5.0, le=200.0, description="light pole spacing along a sidewalk (m)"
    )
    pole_height: float = Field(8.0, ge=2.0, le=20.0, description="light pole height (m)")
    cables: bool = Field(True, description="overhead cables between consecutive poles")
    cable_sag: float = Field(0.4, ge=0, le=3.0, description="cable sag at mid span (m)")
    car_spacing: float = Field(6.0, ge=4.5, le=50.0, description="parking slot length (m)")
    car_probability: float = Field(0.3, ge=0, le=1, description="chance a parking slot is used")
    shadow_radius: float = Field(
        45.0,
        ge=0,
        le=5000.0,
        description="context objects farther than this from the building centre cast no "
        "shadow, so that the shadow map stays on the building (m)",
    )
    # -- colours (sRGB) ----------------------------------------------------------------
    ground_colour: Colour = "#6e6a55"
    road_colour: Colour = "#3c3c3e"
    marking_colour: Colour = "#e6e6dc"
    sidewalk_colour: Colour = "#a9a59c"
    curb_colour: Colour = "#bcb8ae"
    neighbour_colours: Palette = Field(
        default_factory=lambda: ["#d9cdb8", "#c4b296", "#e4dfd2", "#b5a189"],
        description="facade colours of the neighbours, one material each",
    )
    roof_colour: Colour = "#77716b"
    trunk_colour: Colour = "#5a4632"
    crown_colour: Colour = "#4b6a33"
    pole_colour: Colour = "#8a8d90"
    cable_colour: Colour = "#1e1e1e"
    car_colours: Palette = Field(
        default_factory=lambda: ["#b4b8bc", "#2a2d33", "#8a1e1e", "#e6e6e6", "#2b4a7a"],
        description="car body colours, one material each",
    )

    @model_validator(mode="after")
    def _check_ranges(self) -> CitySpec:
        ranges: dict[str, tuple[Sequence[float], float, float]] = {
            "neighbour_gap": (self.neighbour_gap, 0.0, 20.0),
            "neighbour_stories": (self.neighbour_stories, 1, 40),
            "neighbour_story_height": (self.neighbour_story_height, 2.0, 6.0),
            "tree_height": (self.tree_height, 2.0, 30.0),
        }
        for name, ((lo, hi), least, most) in ranges.items():
            if not least <= lo <= hi <= most:
                raise FieldProblem(name, f"({lo}, {hi}); allowed: {least} <= min <= max <= {most}")
        if 2 * self.neighbour_gap[1] >= self.parcel_size:
            raise FieldProblem(
                "neighbour_gap",
                f"max {self.neighbour_gap[1]} m leaves no building on a "
                f"{self.parcel_size} m parcel; allowed: below parcel_size / 2",
            )
        if self.pole_height < 4.0 and self.cables:
            raise FieldProblem("pole_height", f"{self.pole_height} m; cables need 4 m or more")
        return self
