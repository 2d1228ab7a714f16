"""Dataset options of a run config: which buildings, which surveys, what is written.

``rastergen generate`` renders every survey's views of every building it names; the
intrinsics, passes and exposure are the config's ``render`` section (a survey may fly
its own ``camera`` and image ``size``), the city and the lighting its ``scene`` section.
"""

from __future__ import annotations

from typing import Annotated

from pydantic import Field, model_validator

from rastergen.spec.building import BuildingSpec, FieldProblem, SpecModel
from rastergen.spec.city import CitySpec
from rastergen.spec.lighting import LightingSpec
from rastergen.spec.plans import PlanSpec
from rastergen.spec.render import CameraSpec

ImageSide = Annotated[int, Field(ge=16, le=8192)]


class Survey(SpecModel):
    """One flight plan flown around some (by default all) of the dataset's buildings."""

    plan: PlanSpec
    buildings: list[int] | None = Field(
        None, description="building indices (0-based, in dataset.buildings order); null: all"
    )
    camera: CameraSpec | None = Field(
        None, description="this survey's camera (sensor, lens); null: render.camera"
    )
    size: Annotated[list[ImageSide], Field(min_length=2, max_length=2)] | None = Field(
        None, description="[width, height] of this survey's images; null: render.width, height"
    )

    @model_validator(mode="after")
    def _pose_free(self) -> Survey:
        if self.camera is not None and (self.camera.look_at or self.camera.orbit):
            raise FieldProblem("camera", "a survey's camera takes no pose (look_at, orbit)")
        return self


class SplitSpec(SpecModel):
    test_buildings: list[int] | None = Field(
        None,
        description="building indices in the test split; null: the last building when "
        "there are several, none for one building",
    )


class DatasetOptions(SpecModel):
    buildings: list[BuildingSpec] | None = Field(
        None,
        description="bundled preset names, paths or inline specs; null: the config's "
        "own building (or family draw)",
    )
    surveys: list[Survey] = Field(min_length=1, description="flight plans to fly")
    damaged: bool = Field(True, description="analyse, damage and texture the buildings")
    depth_float: bool = Field(False, description="also write float32 depth (.npy)")
    normals: bool = Field(False, description="also write world normals (.npy)")
    previews: bool = Field(True, description="a colourised preview per frame")
    pack_labels: bool = Field(
        False,
        description="the 8-bit label sets in one RGBA PNG per frame (labels/packed: "
        "component_class, damage_state, damage, scene) instead of eight files",
    )
    contact_sheet: bool = Field(True, description="a contact sheet per building")
    split: SplitSpec = SplitSpec()

    @model_validator(mode="after")
    def _names(self) -> DatasetOptions:
        names = [s.plan.name for s in self.surveys]
        for k, name in enumerate(names):
            if name in names[:k]:
                raise FieldProblem(
                    f"surveys.{k}.plan.name", f"{name!r} is used twice; plan names are unique"
                )
        return self

    def count(self, fallback: int = 1) -> int:
        return len(self.buildings) if self.buildings is not None else fallback

    def check_indices(self, n: int) -> None:
        """Survey and split indices must name existing buildings (``n`` of them)."""
        for k, s in enumerate(self.surveys):
            for b in s.buildings or []:
                if not 0 <= b < n:
                    raise FieldProblem(
                        f"surveys.{k}.buildings", f"{b}: no such building; allowed: 0..{n - 1}"
                    )
        for b in self.split.test_buildings or []:
            if not 0 <= b < n:
                raise FieldProblem(
                    "split.test_buildings", f"{b}: no such building; allowed: 0..{n - 1}"
                )


class SceneOptions(SpecModel):
    city: CitySpec = CitySpec()
    lighting: LightingSpec = LightingSpec()
