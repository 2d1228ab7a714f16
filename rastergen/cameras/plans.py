"""Flight plans -> camera views: the generators of the four plan kinds and ``plan_views``.

``plan_views`` turns one ``PlanSpec`` (``rastergen.spec.plans``) into a list of
``View`` (``rastergen.cameras.poses``): UAV surveys, facade passes and ground views
are generated here, waypoints are read by ``rastergen.cameras.waypoints``, and
every view is checked by ``rastergen.cameras.checks`` (standoff, ground, building
and obstacle boxes). Problems raise ``PlanError`` naming the plan, the field, the
value and what is allowed. Random draws (jitter) come only from the ``rng`` passed in.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rastergen.cameras.checks import (
    EPS,
    MIN_CAMERA_HEIGHT,
    as_boxes,
    check_plan,
    check_pose,
    check_poses,
    check_views,
    inside,
)
from rastergen.cameras.from_spec import camera_from_spec, zoomed
from rastergen.cameras.pinhole import Camera, CameraError
from rastergen.cameras.poses import PlanError, Pose, View, view_from_pose
from rastergen.cameras.waypoints import Imported, plan_poses
from rastergen.spec.plans import FacadePass, GroundViews, PlanSpec, UavSurvey, WaypointsPlan
from rastergen.spec.render import CameraSpec

__all__ = [
    "PlanError",
    "View",
    "facade_spacing",
    "footprint_m",
    "plan_views",
    "ring_altitudes",
]


def footprint_m(camera: Camera, distance_m: float) -> tuple[float, float]:
    """Width and height (m) of the ideal pinhole image on a plane ``distance_m`` ahead,
    perpendicular to the optical axis (pixel edges, not centres)."""
    return distance_m * camera.width / camera.K[0, 0], distance_m * camera.height / camera.K[1, 1]


# -- geometry helpers -------------------------------------------------------------


@dataclass(frozen=True)
class _Facade:
    centre: np.ndarray  # (2,) middle of the face in XY
    normal: np.ndarray  # (2,) outward unit normal
    right: np.ndarray  # (2,) image right for a camera facing the face
    half_width: float
    yaw_deg: float  # yaw of a camera looking at the face along -normal


def _facade(bounds: np.ndarray, name: str) -> _Facade:
    (x0, y0, _), (x1, y1, _) = bounds
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    table = {
        "south": ((cx, y0), (0, -1), (1, 0), (x1 - x0) / 2, 90.0),
        "east": ((x1, cy), (1, 0), (0, 1), (y1 - y0) / 2, 180.0),
        "north": ((cx, y1), (0, 1), (-1, 0), (x1 - x0) / 2, -90.0),
        "west": ((x0, cy), (-1, 0), (0, -1), (y1 - y0) / 2, 0.0),
    }
    c, n, r, hw, yaw = table[name]
    return _Facade(np.array(c, float), np.array(n, float), np.array(r, float), float(hw), yaw)


def _direction_angles(eye: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    d = target - eye
    return math.degrees(math.atan2(d[1], d[0])), math.degrees(math.atan2(d[2], math.hypot(*d[:2])))


def _grid(length: float, footprint: float, spacing: float) -> int:
    """How many images ``spacing`` apart, ``footprint`` wide, it takes to cover ``length``."""
    if length <= footprint + EPS:
        return 1
    return math.ceil((length - footprint) / spacing - 1e-9) + 1


# -- the generators -------------------------------------------------------------


def ring_altitudes(plan: UavSurvey, bounds: np.ndarray) -> list[float]:
    """Ring altitudes (m above ground) of a survey; one ring flies halfway up the range."""
    if plan.altitudes_m is not None:
        return [float(a) for a in plan.altitudes_m]
    base, top = float(bounds[0, 2]), float(bounds[1, 2])
    lo = base + plan.lowest_fraction * (top - base)
    hi = top + plan.top_margin_m
    if plan.rings == 1:
        return [(lo + hi) / 2]
    return [float(a) for a in np.linspace(lo, hi, plan.rings)]


def _survey(plan: UavSurvey, bounds: np.ndarray, rng: np.random.Generator) -> list[Pose]:
    centre = (bounds[0] + bounds[1]) / 2
    radius = float(np.linalg.norm(bounds[1, :2] - bounds[0, :2]) / 2) + plan.standoff_m
    n = plan.views_per_ring
    altitudes = ring_altitudes(plan, bounds)
    jitter = rng.uniform(-1.0, 1.0, size=(len(altitudes), n)) * plan.azimuth_jitter_deg
    poses: list[Pose] = []
    for i, alt in enumerate(altitudes):
        offset = 180.0 / n if plan.stagger and i % 2 else 0.0
        target = np.array([centre[0], centre[1], np.clip(alt, bounds[0, 2], bounds[1, 2])])
        for j in range(n):
            az = np.radians(plan.start_azimuth_deg + j * 360.0 / n + offset + jitter[i, j])
            eye = np.array([centre[0] + radius * np.cos(az), centre[1] + radius * np.sin(az), alt])
            yaw, pitch = _direction_angles(eye, target)
            pitch = pitch if plan.pitch_deg is None else plan.pitch_deg
            poses.append((float(eye[0]), float(eye[1]), float(eye[2]), yaw, pitch, 0.0))
    return poses


def facade_spacing(plan: FacadePass, probe: Camera) -> tuple[float, float, float, float]:
    """Footprint width, height and waypoint spacing along and across the track (m)."""
    fw, fh = footprint_m(probe, plan.standoff_m)
    return fw, fh, (1 - plan.overlap) * fw, (1 - plan.across_overlap) * fh


def _facade_pass(plan: FacadePass, bounds: np.ndarray, probe: Camera) -> list[Pose]:
    fw, fh, step_a, step_v = facade_spacing(plan, probe)
    z_lo = plan.z_min_m
    z_hi = float(bounds[1, 2]) if plan.z_max_m is None else plan.z_max_m
    n_v = _grid(z_hi - z_lo, fh, step_v)
    # centred like the tracks' waypoints: every optical axis meets the covered band
    rows = (z_lo + z_hi) / 2 + (np.arange(n_v) - (n_v - 1) / 2) * step_v
    rows += max(0.0, MIN_CAMERA_HEIGHT - rows[0])  # keep the lowest track off the ground
    poses: list[Pose] = []
    for name in plan.facades:
        f = _facade(bounds, name)
        lo, hi = -f.half_width, f.half_width  # along the facade, from its middle
        if plan.span_m is not None:
            if plan.span_m[0] >= 2 * f.half_width:
                raise PlanError(
                    f"plan {plan.name!r} (facade_pass): span_m: {plan.span_m} starts beyond "
                    f"the {name} facade's width {2 * f.half_width:.3f} m"
                )
            lo, hi = lo + plan.span_m[0], min(hi, lo + plan.span_m[1])
        half = (hi - lo) / 2 + plan.margin_m
        n_a = _grid(2 * half, fw, step_a)
        along = (lo + hi) / 2 + (np.arange(n_a) - (n_a - 1) / 2) * step_a
        for j, z in enumerate(rows):
            for s in along if j % 2 == 0 else along[::-1]:
                xy = f.centre + f.normal * plan.standoff_m + f.right * s
                poses.append((float(xy[0]), float(xy[1]), float(z), f.yaw_deg, plan.pitch_deg, 0.0))
    return poses


def _shares(total: int, weights: Sequence[float]) -> list[int]:
    """``total`` split in proportion to ``weights`` (largest remainder, ties by order)."""
    w = np.asarray(weights, float)
    exact = total * w / w.sum()
    counts = np.floor(exact).astype(int)
    order = sorted(range(len(w)), key=lambda i: (-(exact[i] - counts[i]), i))
    for i in order[: total - int(counts.sum())]:
        counts[i] += 1
    return [int(c) for c in counts]


def _ground(plan: GroundViews, bounds: np.ndarray, rng: np.random.Generator) -> list[Pose]:
    facades = [_facade(bounds, name) for name in plan.facades]
    counts = _shares(plan.views, [f.half_width for f in facades])
    draws = rng.uniform(-1.0, 1.0, size=(plan.views, 4))
    lo, hi = plan.pitch_deg
    roof = float(bounds[1, 2]) - plan.eye_height_m
    poses: list[Pose] = []
    for f, count in zip(facades, counts, strict=True):
        spacing = 2 * f.half_width / max(count, 1)
        for i in range(count):
            u = draws[len(poses)]
            s = -f.half_width + (i + 0.5) * spacing + u[0] * plan.along_jitter * spacing / 2
            d = plan.street_offset_m + u[1] * plan.across_jitter_m
            # aim inside the facade's width, so that the optical axis meets the building
            aim = s + d * math.tan(math.radians(u[2] * plan.yaw_jitter_deg))
            aim = float(np.clip(aim, -f.half_width, f.half_width))
            turn = math.degrees(math.atan2(aim - s, d))
            reach = math.hypot(d, aim - s)
            top = max(lo, min(hi, math.degrees(math.atan2(roof, reach))))
            pitch = lo + (top - lo) * (u[3] + 1) / 2
            xy = f.centre + f.normal * d + f.right * s
            x, y = float(xy[0]), float(xy[1])
            poses.append((x, y, plan.eye_height_m, f.yaw_deg - turn, pitch, 0.0))
    return poses


# -- the entry point ------------------------------------------------------------


def _poses(
    plan: PlanSpec,
    bounds: np.ndarray,
    camera: CameraSpec,
    size: tuple[int, int],
    rng: np.random.Generator,
    base_dir: Path | None,
) -> Imported:
    """The plan's poses and, for imported ones, where each came from and their zoom."""

    def made(poses: list[Pose]) -> Imported:
        return Imported(poses, [], [None] * len(poses))

    if isinstance(plan, UavSurvey):
        return made(_survey(plan, bounds, rng))
    if isinstance(plan, FacadePass):  # spaced by the footprint of an image
        probe = camera_from_spec(camera, *size, np.eye(3), np.zeros(3))
        return made(_facade_pass(plan, bounds, probe))
    if isinstance(plan, GroundViews):
        return made(_ground(plan, bounds, rng))
    if isinstance(plan, WaypointsPlan):
        return plan_poses(plan, base_dir)
    raise PlanError(f"plan kind: {getattr(plan, 'kind', plan)!r}; allowed: a PlanSpec")


def plan_views(
    plan: PlanSpec,
    bounds: np.ndarray,
    camera: CameraSpec,
    width: int,
    height: int,
    rng: np.random.Generator,
    obstacles: np.ndarray | None = None,
    base_dir: Path | None = None,
) -> list[View]:
    """The views of one plan around a building with bounding box ``bounds`` (2, 3).

    ``camera`` gives the intrinsics (its pose fields are ignored), ``obstacles``
    (N, 2, 3) boxes no camera may be inside, ``base_dir`` the folder that a
    waypoint plan's ``path`` is relative to (default: the working directory).
    Deterministic given ``rng``; raises ``PlanError`` for an impossible plan. A
    generated view (survey, facade pass, ground) whose camera would be inside an
    obstacle (a tree crown, a neighbour) is left out, as a pilot would skip it, and
    keeps its index free so that the other views keep their ids; an imported waypoint
    inside one is an error.
    """
    bounds, boxes = as_boxes(bounds, obstacles)
    check_plan(plan)
    got = _poses(plan, bounds, camera, (width, height), rng, base_dir)
    poses, where = got.poses, got.where
    check_poses(plan, poses)
    views = []
    imported = isinstance(plan, WaypointsPlan)
    for i, pose in enumerate(poses):
        label = f" ({where[i]})" if where else ""
        try:
            spec = zoomed(camera, width, height, got.hfov[i])
        except CameraError as err:
            raise PlanError(f"plan {plan.name!r} view {i}{label}: {err}") from None
        view = view_from_pose(plan.name, i, pose, spec, width, height)
        if not imported and any(inside(view.camera.center, box) for box in boxes):
            continue
        check_pose(plan, i, label, view.camera.center, bounds, boxes)
        views.append(view)
    check_views(plan, views)
    return views
