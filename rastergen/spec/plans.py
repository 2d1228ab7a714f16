"""Flight plans of a run config: where the cameras go (paper sections 4.1 and 4.3).

A plan is one of four kinds, told apart by its ``kind`` field:

``uav_survey``
    The paper's UAV survey: horizontal circles around the building at several
    altitudes that together cover its whole height, the camera aimed at the
    building's vertical axis.
``facade_pass``
    Facade-parallel lawnmower passes: horizontal tracks at a fixed distance from a
    facade, stepped upwards, the camera looking perpendicular at the facade;
    waypoint spacing follows from the requested image overlap.
``ground``
    A person walking along the street in front of the facades, camera at eye
    height, pointing at the building and upwards.
``waypoints``
    Poses imported from a file: CSV (``x,y,z,yaw,pitch[,roll]``) or a
    QGroundControl ``.plan`` mission.

Angles (every plan and every waypoint file written or read by rastergen): ``yaw``
in degrees counter-clockwise from +x in the XY plane (0 looks east, 90 north);
``pitch`` in degrees, positive up (-90 looks straight down); ``roll`` in degrees
about the optical axis, positive right side down. Facades follow
``rastergen.spec.building``: ``south``/``east``/``north``/``west`` are the faces of
the building's bounding box at min y, max x, max y, min x.

Standoff rule (one formula, ``standoff_rule``): a plan keeps every view at least
``least`` metres from the building's bounding box, the distance its standoff field
sets less the most its seeded jitter can bring a view nearer, and ``least`` must be
at least ``min_standoff_m``. The plan models check it on validation;
``rastergen.cameras.checks`` checks the same rule for plans built without validation,
and every generated view against ``least``.

``FlightPlanSpec`` holds a run's list of plans and checks that names are unique.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Annotated, Literal

from pydantic import Field, model_validator

from rastergen.spec.building import Facade, FieldProblem, SpecModel

PlanName = Annotated[
    str,
    Field(
        pattern=r"^[A-Za-z0-9_.-]{1,64}$",
        description="unique name of the plan in the config (letters, digits, '_.-')",
    ),
]
Standoff = Annotated[float, Field(gt=0, le=1000, allow_inf_nan=False)]
MinStandoff = Annotated[float, Field(ge=0, le=1000, allow_inf_nan=False)]
Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]
#: an inline waypoint: x, y, z, yaw, pitch and optionally roll and hfov
InlinePose = Annotated[list[float], Field(min_length=5, max_length=7)]
FacadeList = Annotated[list[Facade], Field(min_length=1, max_length=4)]


@dataclass(frozen=True)
class StandoffRule:
    """The standoff rule of one plan (module docstring): ``least >= minimum``."""

    field: str  # the field that sets the distance: standoff_m or street_offset_m
    value: float  # that field's value (m)
    minimum: float  # min_standoff_m (m)
    jitter_field: str = ""  # the field of the jitter towards the building; "" when none
    jitter: float = 0.0  # the most that jitter brings a view nearer (m)

    @property
    def least(self) -> float:
        """Least distance (m) of any view from the building's bounding box."""
        return self.value - self.jitter

    @property
    def formula(self) -> str:
        """How ``least`` follows from the fields, for messages."""
        return f"{self.field} - {self.jitter_field}" if self.jitter_field else self.field

    def problem(self) -> str | None:
        """None where the rule holds, else the value and what is allowed (after the field)."""
        if self.least >= self.minimum:
            return None
        value = f"{self.value} m"
        if self.jitter_field:
            value += f" less {self.jitter_field} {self.jitter} m = {self.least:.6g} m"
        return f"{value}; allowed: >= min_standoff_m ({self.minimum} m) from the building"


def _check_standoff(plan: UavSurvey | FacadePass | GroundViews) -> None:
    rule = standoff_rule(plan)
    problem = None if rule is None else rule.problem()
    if rule is not None and problem is not None:
        raise FieldProblem(rule.field, problem)


def _check_unique(items: list[str], field: str) -> None:
    if len(set(items)) != len(items):
        raise FieldProblem(field, f"{items}: each entry at most once")


class UavSurvey(SpecModel):
    """Circles around the building at several altitudes (the paper's UAV survey).

    The circle's radius is the half diagonal of the building's footprint plus
    ``standoff_m``, so no camera comes nearer than ``standoff_m`` (horizontally) to
    the bounding box. Ring altitudes are ``altitudes_m`` when given, else ``rings``
    altitudes spread evenly from ``lowest_fraction`` x H to H + ``top_margin_m``
    (H: building height). Each camera aims at the point of the building's vertical
    axis at its ring's altitude, clipped to the roof height: rings above the roof
    look down at the roof edge. ``pitch_deg`` fixes the gimbal pitch instead (the yaw
    still faces the axis).
    """

    kind: Literal["uav_survey"] = "uav_survey"
    name: PlanName = "uav_survey"
    rings: int = Field(4, ge=1, le=100, description="number of altitudes (without altitudes_m)")
    altitudes_m: list[Annotated[float, Field(ge=0, le=2000)]] | None = Field(
        None, min_length=1, description="explicit ring altitudes above ground (m); null: rings"
    )
    lowest_fraction: float = Field(
        0.3, ge=0, le=1, description="lowest ring altitude as a fraction of the building height"
    )
    top_margin_m: float = Field(
        2.0, ge=0, le=500, description="highest ring altitude above the roof (m)"
    )
    views_per_ring: int = Field(12, ge=1, le=3600, description="images per ring, evenly spaced")
    standoff_m: Standoff = Field(
        10.0, description="least horizontal distance from the building's bounding box (m)"
    )
    min_standoff_m: MinStandoff = Field(
        2.0, description="smallest standoff_m allowed (collision margin, m)"
    )
    start_azimuth_deg: float = Field(
        -90.0, ge=-360, le=360, description="azimuth of the first view, from +x towards +y"
    )
    stagger: bool = Field(True, description="offset every other ring by half a view spacing")
    azimuth_jitter_deg: float = Field(
        0.0, ge=0, le=90, description="uniform random azimuth jitter (+-, degrees, seeded)"
    )
    pitch_deg: float | None = Field(
        None, ge=-90, le=90, description="gimbal pitch (deg, + up); null: aim at the axis"
    )

    @model_validator(mode="after")
    def _checks(self) -> UavSurvey:
        _check_standoff(self)
        return self


class FacadePass(SpecModel):
    """Lawnmower passes parallel to facades, camera perpendicular to the facade.

    Each facade is covered from ``z_min_m`` to ``z_max_m`` (null: the roof) and over
    its width plus ``margin_m`` on both sides. The footprint of one image on the
    facade plane at ``standoff_m`` is ``standoff_m x width / fx`` by
    ``standoff_m x height / fy``; neighbouring waypoints along a track are
    ``(1 - overlap)`` footprint widths apart, neighbouring tracks
    ``(1 - side_overlap)`` footprint heights. Both grids are centred on the covered
    band, so every optical axis meets it (the images overshoot its edges by under one
    spacing). Tracks run bottom up, alternating direction (serpentine); tracks are
    raised together where the lowest camera would be below 0.3 m. ``pitch_deg`` tilts
    the camera up or down (the spacing stays that of a level camera); ``span_m`` covers
    only part of each facade's width (clipped to the facade).
    """

    kind: Literal["facade_pass"] = "facade_pass"
    name: PlanName = "facade_pass"
    facades: FacadeList = Field(
        ["south", "east", "north", "west"], description="facades to fly, in this order"
    )
    standoff_m: Standoff = Field(6.0, description="distance from the facade plane (m)")
    min_standoff_m: MinStandoff = Field(2.0, description="smallest standoff_m allowed (m)")
    overlap: float = Field(0.7, ge=0, le=0.95, description="image overlap along the track")
    side_overlap: float | None = Field(
        None, ge=0, le=0.95, description="overlap between tracks; null: same as overlap"
    )
    margin_m: float = Field(
        0.0, ge=0, le=100, description="extra coverage beyond the facade's side edges (m)"
    )
    z_min_m: float = Field(0.0, ge=0, le=2000, description="bottom of the covered band (m)")
    z_max_m: float | None = Field(
        None, gt=0, le=2000, description="top of the covered band (m); null: the roof"
    )
    pitch_deg: float = Field(
        0.0, ge=-89, le=89, description="gimbal pitch (deg, + up); 0 looks level at the facade"
    )
    span_m: Annotated[list[float], Field(min_length=2, max_length=2)] | None = Field(
        None,
        description="[from, to] part of each facade's width to cover, metres from its left "
        "end as the camera sees it; null: the whole width",
    )

    @model_validator(mode="after")
    def _checks(self) -> FacadePass:
        _check_standoff(self)
        _check_unique(list(self.facades), "facades")
        if self.z_max_m is not None and self.z_max_m <= self.z_min_m:
            raise FieldProblem("z_max_m", f"{self.z_max_m} <= z_min_m {self.z_min_m}")
        if self.span_m is not None and not 0 <= self.span_m[0] < self.span_m[1] <= 2000:
            raise FieldProblem("span_m", f"{self.span_m}; allowed: 0 <= from < to <= 2000")
        return self

    @property
    def across_overlap(self) -> float:
        return self.overlap if self.side_overlap is None else self.side_overlap


class GroundViews(SpecModel):
    """A person on the street in front of the facades, camera at eye height.

    Views are spread evenly along the street lines ``street_offset_m`` in front of
    ``facades`` (in proportion to their lengths), each moved by seeded jitter. The
    camera points at the facade (yaw along the facade's inward normal plus jitter)
    and upwards, pitch drawn uniformly from ``pitch_deg``; the upper end is lowered
    to the roof edge's elevation angle (never below the lower end) so that the
    optical axis meets the building.
    """

    kind: Literal["ground"] = "ground"
    name: PlanName = "ground"
    facades: FacadeList = Field(
        ["south", "east", "north", "west"], description="facades with a street in front"
    )
    street_offset_m: Standoff = Field(6.0, description="distance of the walk from the facade (m)")
    min_standoff_m: MinStandoff = Field(
        2.0, description="least distance of any view from the facade after jitter (m)"
    )
    eye_height_m: float = Field(1.6, ge=0.3, le=5.0, description="camera height above ground (m)")
    pitch_deg: Annotated[list[float], Field(min_length=2, max_length=2)] = Field(
        [10.0, 40.0], description="[lo, hi] upward pitch range (degrees)"
    )
    views: int = Field(12, ge=1, le=100000, description="number of images")
    along_jitter: float = Field(
        0.5, ge=0, le=1, description="along-street jitter, as a fraction of the view spacing (+-)"
    )
    across_jitter_m: float = Field(0.5, ge=0, le=50, description="across-street jitter (+-, m)")
    yaw_jitter_deg: float = Field(15.0, ge=0, le=80, description="yaw jitter (+-, degrees)")

    @model_validator(mode="after")
    def _checks(self) -> GroundViews:
        _check_unique(list(self.facades), "facades")
        lo, hi = self.pitch_deg
        if not -89 <= lo <= hi <= 89:
            raise FieldProblem("pitch_deg", f"{self.pitch_deg}; allowed: -89 <= lo <= hi <= 89")
        _check_standoff(self)
        return self


class WaypointsPlan(SpecModel):
    """Poses imported from a file (relative to the config's folder), or given inline.

    Inline (``poses``): one list per view, ``[x, y, z, yaw, pitch]`` and optionally
    ``roll`` and a zoom ``hfov`` (horizontal field of view, degrees; without it the
    survey's camera); what ``rastergen tune`` saves as a plan YAML.
    CSV: a header naming ``x,y,z,yaw,pitch`` and optionally ``roll`` and ``hfov`` (any
    order), one pose per line (metres, degrees; conventions in the module docstring).
    QGroundControl ``.plan``: every NAV_WAYPOINT (command 16) is a view; latitude,
    longitude and altitude become local east (+x), north (+y) and up (+z) metres in the
    WGS84 tangent plane at ``plannedHomePosition`` (pymap3d's ``geodetic2enu``; the
    home's altitude is the plane's height, so only altitude differences matter); the
    heading (params[3], clockwise from north; null: towards the next waypoint) becomes
    yaw. A MOUNT_CONTROL (205) or GIMBAL_MANAGER_PITCHYAW (1000)
    item sets the gimbal pitch for the waypoint it follows and later ones, until
    the next such item; before any, ``default_pitch_deg``. A SET_CAMERA_ZOOM (531) of
    zoom type 4 (horizontal FOV, params[1] in degrees) sets the zoom the same way; other
    zoom types are ignored. ``origin`` is added to every imported position (all forms).
    """

    kind: Literal["waypoints"] = "waypoints"
    name: PlanName = "waypoints"
    path: str | None = Field(
        None, min_length=1, description="CSV or .plan file, relative to the config"
    )
    poses: list[InlinePose] | None = Field(
        None,
        min_length=1,
        max_length=100_000,
        description="inline views: [x, y, z, yaw, pitch(, roll(, hfov))] (m, degrees)",
    )
    format: Literal["auto", "csv", "qgc"] = Field(
        "auto", description="auto: by extension (.plan: qgc, otherwise csv)"
    )
    origin: Vec3 = Field(
        [0.0, 0.0, 0.0], description="world position of the file's local origin (m)"
    )
    default_pitch_deg: float = Field(
        0.0, ge=-90, le=90, description="QGC: gimbal pitch before any gimbal command"
    )

    @model_validator(mode="after")
    def _one_source(self) -> WaypointsPlan:
        if (self.path is None) == (self.poses is None):
            raise FieldProblem("path", "give one of 'path' (a file) and 'poses' (inline)")
        for i, pose in enumerate(self.poses or []):
            if not all(math.isfinite(v) for v in pose):
                raise FieldProblem(f"poses.{i}", f"{pose}; allowed: finite numbers")
            if not -90 <= pose[4] <= 90:
                raise FieldProblem(f"poses.{i}", f"pitch {pose[4]}; allowed: -90..90 degrees")
            if len(pose) > 6 and not 1 < pose[6] < 179:
                raise FieldProblem(f"poses.{i}", f"hfov {pose[6]}; allowed: 1 < hfov < 179")
        return self


PlanSpec = Annotated[
    UavSurvey | FacadePass | GroundViews | WaypointsPlan, Field(discriminator="kind")
]
PLAN_KINDS = ("uav_survey", "facade_pass", "ground", "waypoints")


def standoff_rule(plan: PlanSpec) -> StandoffRule | None:
    """The standoff rule of ``plan``; None for imported waypoints (they have none)."""
    if isinstance(plan, GroundViews):
        return StandoffRule(
            "street_offset_m",
            plan.street_offset_m,
            plan.min_standoff_m,
            "across_jitter_m",
            plan.across_jitter_m,
        )
    if isinstance(plan, UavSurvey | FacadePass):
        return StandoffRule("standoff_m", plan.standoff_m, plan.min_standoff_m)
    return None


def _default_plans() -> list[PlanSpec]:
    return [UavSurvey()]


class FlightPlanSpec(SpecModel):
    """The flight plans of a run: each gives its own views, named by the plan."""

    plans: list[PlanSpec] = Field(
        default_factory=_default_plans, min_length=1, description="plans, in order"
    )

    @model_validator(mode="after")
    def _unique(self) -> FlightPlanSpec:
        names = [p.name for p in self.plans]
        for i, n in enumerate(names):
            if n in names[:i]:
                raise FieldProblem(f"plans.{i}.name", f"{n!r} is used twice; names must be unique")
        return self
