"""Every check on a flight plan and its views, in one place.

A plan's standoff is the rule of ``rastergen.spec.plans.standoff_rule`` (one formula,
also what the plan models check on validation): ``check_plan`` applies it to plans
built without validation, ``check_pose`` holds each view to the least distance it
promises. No camera is below ``MIN_CAMERA_HEIGHT`` or inside the building's bounding
box or an obstacle box. Problems raise ``PlanError`` naming the plan, the field or
view, the value and what is allowed.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rastergen.cameras.poses import PlanError, Pose, View
from rastergen.spec.plans import PlanSpec, standoff_rule

#: Lowest camera centre above the ground (m): below it a tripod or drone would touch down.
MIN_CAMERA_HEIGHT = 0.3
#: Slack of the geometric checks (m), far below any planned distance.
EPS = 1e-6


def as_boxes(bounds: np.ndarray, obstacles: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """The building's bounds (2, 3) and the obstacle boxes (N, 2, 3) as float64, checked."""
    bounds = np.asarray(bounds, np.float64)
    if bounds.shape != (2, 3) or not np.all(bounds[1] > bounds[0]):
        raise PlanError(f"bounds: {bounds.tolist()}; allowed: (2, 3) min/max with min < max")
    boxes = np.zeros((0, 2, 3)) if obstacles is None else np.asarray(obstacles, np.float64)
    if boxes.ndim != 3 or boxes.shape[1:] != (2, 3):
        raise PlanError(f"obstacles: shape {boxes.shape}; allowed: (N, 2, 3) min/max boxes")
    return bounds, boxes


def box_distance(point: np.ndarray, box: np.ndarray) -> float:
    """Euclidean distance (m) from a point (3,) to an axis-aligned box (2, 3); 0 inside."""
    gap = np.maximum(np.maximum(box[0] - point, point - box[1]), 0.0)
    return float(np.linalg.norm(gap))


def inside(point: np.ndarray, box: np.ndarray) -> bool:
    """Whether a point (3,) is inside the box (2, 3) or within ``EPS`` of it."""
    return bool(np.all(point >= box[0] - EPS) and np.all(point <= box[1] + EPS))


def _name(plan: PlanSpec) -> str:
    return f"plan {plan.name!r} ({plan.kind})"


def check_plan(plan: PlanSpec) -> None:
    """The standoff rule, for plans built without validation (``model_construct``)."""
    rule = standoff_rule(plan)
    problem = None if rule is None else rule.problem()
    if rule is not None and problem is not None:
        raise PlanError(f"{_name(plan)}: {rule.field}: {problem}")


def check_poses(plan: PlanSpec, poses: Sequence[Pose]) -> None:
    """A plan gives at least one pose."""
    if not poses:
        raise PlanError(f"{_name(plan)}: no views; allowed: at least one")


def check_pose(
    plan: PlanSpec,
    index: int,
    where: str,
    centre: np.ndarray,
    bounds: np.ndarray,
    boxes: np.ndarray,
) -> None:
    """View ``index`` (``where``: its place in a waypoint file, or "") with camera centre
    ``centre`` (3,): above the ground, outside the building's ``bounds`` (2, 3) and the
    obstacle ``boxes`` (N, 2, 3), as far from the building as the plan's standoff rule
    says."""
    head = f"{_name(plan)} view {index}{where}: camera centre {np.round(centre, 3)}"
    if centre[2] < MIN_CAMERA_HEIGHT:
        z = centre[2]
        raise PlanError(f"{head}: z = {z:.3f} m; allowed: >= {MIN_CAMERA_HEIGHT} m (ground)")
    if inside(centre, bounds):
        raise PlanError(f"{head} is inside the building's bounds {bounds.tolist()}")
    for k, box in enumerate(boxes):
        if inside(centre, box):
            raise PlanError(f"{head} is inside obstacle {k} {box.tolist()}")
    rule = standoff_rule(plan)
    gap = box_distance(centre, bounds)
    if rule is not None and gap < rule.least - EPS:
        raise PlanError(
            f"{head}: {gap:.3f} m from the building; "
            f"allowed: >= {rule.least:.6g} m ({rule.formula})"
        )


def check_views(plan: PlanSpec, views: Sequence[View]) -> None:
    """A plan keeps at least one view after those inside obstacles are left out."""
    if not views:
        raise PlanError(
            f"{_name(plan)}: every view is inside an obstacle; "
            "allowed: at least one free view (change the standoff or the altitudes)"
        )
