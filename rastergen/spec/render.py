"""Render options of a run config: the camera, its pose, the passes and the light."""

from __future__ import annotations

from typing import Annotated, Literal, get_args

from pydantic import Field, model_validator

from rastergen.spec.building import FieldProblem, SpecModel
from rastergen.spec.camera_model import CameraModelSpec, OutputSpec

Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
#: the name of a pass a backend can be asked for (documented in ``rastergen.render.frame``)
PassName = Literal[
    "rgb",
    "depth",
    "normals",
    "component_class",
    "component",
    "instance",
    "damage_state",
    "damage",
    "scene",
]
#: every pass, in order: the values of ``PassName`` (one list for the checker and the code)
PASSES: tuple[PassName, ...] = get_args(PassName)


class LookAt(SpecModel):
    eye: Vec3 = Field(description="camera centre, world metres")
    target: Vec3 = Field(description="point the optical axis goes through")


class Orbit(SpecModel):
    """A pose on a sphere around the building, framing it by default."""

    azimuth_deg: float = Field(-55.0, ge=-360, le=360, description="from +x towards +y")
    elevation_deg: float = Field(25.0, ge=-89, le=89)
    distance_m: float | None = Field(None, gt=0, le=5000, description="null: frame the building")
    target: Vec3 | None = Field(None, description="null: the building's centre")


class CameraSpec(SpecModel):
    sensor: Literal["dji_phantom3", "nikon_d3300"] | None = Field(
        "dji_phantom3", description="real sensor preset; null: a pinhole with hfov_deg"
    )
    focal_mm: float | None = Field(None, gt=0, description="zoom lenses: focal length")
    hfov_deg: float = Field(60.0, gt=1, lt=179, description="pinhole without a sensor")
    distortion: Annotated[list[float], Field(min_length=5, max_length=5)] = Field(
        [0.0, 0.0, 0.0, 0.0, 0.0], description="OpenCV k1, k2, p1, p2, k3"
    )
    near: float = Field(0.1, gt=0)
    far: float = Field(1000.0, gt=0)
    look_at: LookAt | None = None
    orbit: Orbit | None = None

    @model_validator(mode="after")
    def _pose(self) -> CameraSpec:
        if self.look_at is not None and self.orbit is not None:
            raise FieldProblem("look_at", "give one of 'look_at' and 'orbit', not both")
        if self.far <= self.near:
            raise FieldProblem("far", f"{self.far} <= near {self.near}; allowed: far > near")
        return self


class SunSpec(SpecModel):
    direction: Vec3 = Field([-0.45, -0.55, 0.70], description="towards the sun, Z up")
    radiance: Vec3 = Field([3.2, 3.0, 2.7], description="linear RGB irradiance facing the sun")

    @model_validator(mode="after")
    def _above(self) -> SunSpec:
        if self.direction[2] <= 0:
            raise FieldProblem("direction", f"{self.direction}: the sun must be above the horizon")
        return self


class CyclesOptions(SpecModel):
    """The Cycles backend (``rastergen.render.cycles``): CPU path tracing."""

    samples: int = Field(16, ge=1, le=65536, description="samples per pixel of the image")
    denoise: bool = Field(False, description="OpenImageDenoise on the image")
    tile_size: int = Field(2048, ge=8, le=16384, description="render tile side (pixels)")


class RenderOptions(SpecModel):
    backend: Literal["raster", "cycles"] = Field(
        "raster", description="raster (moderngl, fast) or cycles (Blender, path traced)"
    )
    cycles: CyclesOptions = CyclesOptions()
    width: int = Field(640, ge=1, le=16384)
    height: int = Field(360, ge=1, le=16384)
    camera: CameraSpec = CameraSpec()
    passes: list[PassName] = Field(list(PASSES), min_length=1)
    msaa: Literal[1, 2, 4, 8] = 1
    sun: SunSpec = SunSpec()
    overcast: bool = False
    exposure: float = Field(1.0, gt=0, le=100)
    ambient_occlusion: bool = Field(
        True,
        description="raster backend: ambient light and sky reflections occluded by AO "
        "maps baked once per prepared scene (rastergen.render.bake)",
    )
    ambient_occlusion_directions: int = Field(
        256,
        ge=16,
        le=4096,
        description="directions over the sphere the AO bake tests (fewer: faster, coarser)",
    )
    windows: Literal["interior", "plain"] = Field(
        "interior",
        description="raster backend: window panes show the room behind them (interior "
        "mapping) and mirror the block around the building (rastergen.render.windows); "
        "plain: dark glass mirroring the sky",
    )
    camera_model: CameraModelSpec | None = Field(
        None, description="camera (sensor) model on the RGB image; null: the image as rendered"
    )
    output: OutputSpec = OutputSpec()

    @model_validator(mode="after")
    def _camera_model_depth(self) -> RenderOptions:
        cm = self.camera_model
        if cm is not None and (cm.motion_blur or cm.defocus) and "depth" not in self.passes:
            raise FieldProblem(
                "passes", "the camera model's motion_blur and defocus need the 'depth' pass"
            )
        return self
