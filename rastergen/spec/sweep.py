"""The ``sweep:`` section of a run config: many flight plans scored by what they see.

::

    sweep:
      plan: {kind: facade_pass, facades: [south], standoff_m: 4}   # the base plan
      axes:                                     # what to vary
        standoff_m: [3, 4, 6]                   # a list: these values
        overlap: {min: 0.5, max: 0.9, steps: 3} # a range: steps values (grid), or drawn
        sensor: [dji_phantom3, nikon_d3300]
      sampling: {mode: grid}                    # grid | random | lhs (samples, seed)
      targets: {gsd_mm: 1.0}

The base ``plan`` is any plan kind (``rastergen.spec.plans``, imported waypoints too).
An axis is named by the field it sets:

- a field of the base plan's kind (``standoff_m``, ``rings``, ``views_per_ring``,
  ``overlap``, ``side_overlap``, ``altitudes_m``, ``lowest_fraction``, ``top_margin_m``,
  ``z_min_m``, ``z_max_m``, ``pitch_deg``, ``street_offset_m``, ``views``, ``origin``,
  ...; not ``kind``, ``name``, ``path``, ``format``);
- a field of ``flight`` (``speed_m_s``, ``exposure_s``, ...: ``FlightSpec``);
- ``sensor``, ``focal_mm``, ``hfov_deg`` (the camera, ``render.camera`` by default);
- ``image_size`` (``[width, height]``; ``render.width`` x ``render.height`` by default).

Values are a list (those values, in order) or a range ``{min, max, steps}``: ``steps``
evenly spaced values from min to max, both included, for a grid; drawn uniformly
between min and max for ``random`` and ``lhs`` (rounded for whole-number fields).
Every value (a range's two ends) is checked against what its field allows when the
config is read. ``grid`` flies every combination (the last axis varies fastest);
``random`` and ``lhs`` (Latin hypercube, scipy's ``qmc.LatinHypercube``) draw
``samples`` plans from ``seed`` (default: the config's seed). Plans are numbered
``p0000``, ``p0001``, ... in that order.

Targets (``TargetSpec``) say what the inspection needs; ``scoring`` how finely to
score (``ScoringSpec``). Documented in ``docs/sweep.md``.
"""

from __future__ import annotations

import itertools
import math
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, ValidationError, model_validator

from rastergen.spec.building import FieldProblem, SpecModel
from rastergen.spec.plans import PlanSpec
from rastergen.spec.render import CameraSpec

#: plan fields that are not axes
FIXED_PLAN_FIELDS = ("kind", "name", "path", "format")
CAMERA_AXES = ("sensor", "focal_mm", "hfov_deg")
IMAGE_AXES = ("image_size",)
MAX_PLANS = 100_000
Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class FlightSpec(SpecModel):
    """How the aircraft flies the plan (defaults: a small multirotor such as a DJI
    Phantom; ``docs/sweep.md`` gives the flight-time model)."""

    speed_m_s: float = Field(3.0, gt=0, le=30, description="cruise speed between photos")
    climb_m_s: float = Field(2.0, gt=0, le=20, description="largest climb rate")
    descent_m_s: float = Field(1.5, gt=0, le=20, description="largest descent rate")
    yaw_rate_deg_s: float = Field(60.0, gt=0, le=720, description="largest yaw rate")
    acceleration_m_s2: float = Field(2.0, gt=0, le=50, description="largest acceleration")
    exposure_s: float = Field(0.002, gt=0, le=10, description="shutter time of each photo")
    min_photo_interval_s: float = Field(
        2.0, ge=0, le=3600, description="shortest time between photos the camera allows"
    )
    stop_at_photos: bool = Field(
        False, description="stop (and hover hover_s) at every photo instead of flying through"
    )
    hover_s: float = Field(0.0, ge=0, le=600, description="hover at each photo when stopping")


class TargetSpec(SpecModel):
    """What the inspection needs."""

    gsd_mm: Positive = Field(2.0, le=1000, description="GSD to reach on the building (mm/px)")
    max_incidence_deg: float = Field(
        30.0, gt=0, le=89, description="largest angle between surface normal and view"
    )
    views_per_point: int = Field(2, ge=1, le=100, description="views per point (photogrammetry)")
    detect_px: Positive = Field(2.0, le=100, description="pixels across a crack to detect it")
    measure_px: Positive = Field(3.0, le=100, description="pixels across a crack to measure it")
    blur_px: Positive = Field(1.0, le=100, description="motion-blur budget (px)")


class ScoringSpec(SpecModel):
    """How finely plans are scored."""

    width: int = Field(
        320, ge=64, le=4096, description="width of the label pass that decides visibility (px)"
    )
    spacing_m: float = Field(
        0.1, ge=0.01, le=1.0, description="surface sample spacing in each component's frame"
    )
    building: int = Field(0, ge=0, description="building index (dataset.buildings order)")


class Range(SpecModel):
    min: float = Field(allow_inf_nan=False)
    max: float = Field(allow_inf_nan=False)
    steps: int | None = Field(None, ge=1, le=10_000, description="grid values; null: 2 for grid")

    @model_validator(mode="after")
    def _order(self) -> Range:
        if self.max < self.min:
            raise FieldProblem("max", f"{self.max} < min {self.min}")
        return self

    def grid(self) -> list[float]:
        n = 2 if self.steps is None else self.steps
        if n == 1 or self.max == self.min:
            return [self.min] if n == 1 else [self.min, self.max]
        return [float(x) for x in np.linspace(self.min, self.max, n)]


AxisValues = Annotated[list[Any], Field(min_length=1, max_length=10_000)] | Range


class SamplingSpec(SpecModel):
    mode: Literal["grid", "random", "lhs"] = Field("grid", description="how plans are drawn")
    samples: int | None = Field(
        None, ge=1, le=MAX_PLANS, description="random / lhs: number of plans"
    )
    seed: int | None = Field(None, ge=0, le=2**63 - 1, description="null: the config's seed")

    @model_validator(mode="after")
    def _samples(self) -> SamplingSpec:
        if self.mode != "grid" and self.samples is None:
            raise FieldProblem("samples", f"missing; mode {self.mode!r} needs a number of plans")
        if self.mode == "grid" and self.samples is not None:
            raise FieldProblem("samples", "only for mode random or lhs")
        return self


class SweepSpec(SpecModel):
    """The sweep (module docstring)."""

    plan: PlanSpec
    axes: dict[str, AxisValues] = Field(min_length=1, description="field name -> values")
    sampling: SamplingSpec = SamplingSpec()
    flight: FlightSpec = FlightSpec()
    targets: TargetSpec = TargetSpec()
    scoring: ScoringSpec = ScoringSpec()
    top: int = Field(10, ge=1, le=1000, description="plans in the console table and heat maps")

    @model_validator(mode="after")
    def _axes(self) -> SweepSpec:
        if self.targets.measure_px < self.targets.detect_px:
            raise FieldProblem(
                "targets.measure_px",
                f"{self.targets.measure_px} < detect_px {self.targets.detect_px}",
            )
        for name, values in self.axes.items():
            where = f"axes.{name}"
            kind = axis_kind(self.plan, name)
            if kind is None:
                raise FieldProblem(
                    where, f"unknown axis; allowed: {', '.join(axis_names(self.plan))}"
                )
            if isinstance(values, Range):
                if kind not in ("plan", "flight", "camera") or not _numeric(self, name):
                    raise FieldProblem(where, "a range needs a numeric field; give a list")
                checks = [values.min, values.max]
                if _integer(self, name):
                    checks = [math.ceil(values.min), math.floor(values.max)]
                    if checks[0] > checks[1]:
                        raise FieldProblem(
                            where, f"no whole number in [{values.min}, {values.max}]"
                        )
            else:
                checks = list(values)
            for i, v in enumerate(checks):
                problem = value_problem(self, name, v)
                if problem:
                    at = where if isinstance(values, Range) else f"{where}.{i}"
                    raise FieldProblem(at, problem)
        if self.sampling.mode == "grid":
            n = math.prod(
                len(v.grid()) if isinstance(v, Range) else len(v) for v in self.axes.values()
            )
            if n > MAX_PLANS:
                raise FieldProblem("axes", f"{n} plans in the grid; allowed: <= {MAX_PLANS}")
        return self

    def expand(self, default_seed: int) -> list[dict[str, Any]]:
        """The plans' axis values, in plan order (module docstring)."""
        names = list(self.axes)
        if self.sampling.mode == "grid":
            lists = [v.grid() if isinstance(v, Range) else list(v) for v in self.axes.values()]
            out = [dict(zip(names, combo, strict=True)) for combo in itertools.product(*lists)]
        else:
            n = int(self.sampling.samples or 0)
            seed = default_seed if self.sampling.seed is None else self.sampling.seed
            rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5EE9]))
            if self.sampling.mode == "random":
                u = rng.random((n, len(names)))
            else:
                from scipy.stats import qmc

                u = qmc.LatinHypercube(d=len(names), seed=rng).random(n)
            out = [
                {nm: self._draw(nm, float(u[i, j])) for j, nm in enumerate(names)} for i in range(n)
            ]
        return [{k: _plain(v) for k, v in p.items()} for p in out]

    def _draw(self, name: str, u: float) -> Any:
        values = self.axes[name]
        if isinstance(values, Range):
            if _integer(self, name):
                lo, hi = math.ceil(values.min), math.floor(values.max)
                return min(hi, lo + int(u * (hi - lo + 1)))
            return values.min + u * (values.max - values.min)
        return values[min(len(values) - 1, int(u * len(values)))]


def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    return v


def axis_names(plan: PlanSpec) -> list[str]:
    fields = [f for f in type(plan).model_fields if f not in FIXED_PLAN_FIELDS]
    return [*fields, *FlightSpec.model_fields, *CAMERA_AXES, *IMAGE_AXES]


def axis_kind(plan: PlanSpec, name: str) -> str | None:
    if name in FIXED_PLAN_FIELDS:
        return None
    if name in type(plan).model_fields:
        return "plan"
    if name in FlightSpec.model_fields:
        return "flight"
    if name in CAMERA_AXES:
        return "camera"
    if name in IMAGE_AXES:
        return "image"
    return None


def _annotation(sweep: SweepSpec, name: str) -> Any:
    kind = axis_kind(sweep.plan, name)
    model = {"plan": type(sweep.plan), "flight": FlightSpec, "camera": CameraSpec}[kind or ""]
    return model.model_fields[name].annotation


def _numeric(sweep: SweepSpec, name: str) -> bool:
    a = str(_annotation(sweep, name))
    return ("float" in a or "int" in a) and "list" not in a


def _integer(sweep: SweepSpec, name: str) -> bool:
    a = str(_annotation(sweep, name))
    return "int" in a and "float" not in a and "list" not in a


def _message(err: ValidationError) -> str:
    e = err.errors()[0]
    msg = str(e.get("msg", "invalid"))
    ctx = e.get("ctx") or {}
    if isinstance(ctx.get("error"), FieldProblem):
        return ctx["error"].message
    return msg.removeprefix("Value error, ")


def value_problem(sweep: SweepSpec, name: str, value: Any) -> str | None:
    """None when axis ``name`` may take ``value``, else what is wrong and allowed."""
    kind = axis_kind(sweep.plan, name)
    if kind == "image":
        ok = (
            isinstance(value, list)
            and len(value) == 2
            and all(isinstance(x, int) and not isinstance(x, bool) for x in value)
            and 16 <= value[0] <= 8192
            and 16 <= value[1] <= 8192
        )
        return None if ok else f"{value!r}; allowed: [width, height], whole numbers 16..8192"
    if _integer(sweep, name) and isinstance(value, float) and value.is_integer():
        value = int(value)
    try:
        apply_axes(sweep, {name: value}, CameraSpec())
    except ValidationError as err:
        return f"{value!r}: {_message(err)}"
    except FieldProblem as err:
        return f"{value!r}: {err.message}"
    return None


def apply_axes(
    sweep: SweepSpec, values: dict[str, Any], camera: CameraSpec
) -> tuple[PlanSpec, FlightSpec, CameraSpec, list[int] | None]:
    """The plan, flight, camera and image size (None: the config's) of one set of axis
    values; raises ``ValidationError`` for a value its field does not allow."""
    plan_upd, flight_upd, cam_upd = {}, {}, {}
    size = None
    for name, v in values.items():
        kind = axis_kind(sweep.plan, name)
        if kind != "image" and _integer(sweep, name) and isinstance(v, float) and v.is_integer():
            v = int(v)
        if kind == "plan":
            plan_upd[name] = v
        elif kind == "flight":
            flight_upd[name] = v
        elif kind == "camera":
            cam_upd[name] = v
        elif kind == "image":
            size = [int(x) for x in v]
        else:
            raise FieldProblem(name, "unknown axis")
    plan_type = type(sweep.plan)
    plan = plan_type.model_validate({**sweep.plan.model_dump(), **plan_upd})
    flight = FlightSpec.model_validate({**sweep.flight.model_dump(), **flight_upd})
    cam = CameraSpec.model_validate({**camera.model_dump(), **cam_upd})
    return plan, flight, cam, size
