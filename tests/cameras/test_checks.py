"""Checks of plans and views: the standoff rule at validation and at view time, the
ground, the building and obstacle boxes, the bounds.

Distances are computed here from first principles (clamp to the box), not with the
module's helpers.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import TypeAdapter, ValidationError

from rastergen.cameras.checks import as_boxes, check_pose, inside
from rastergen.cameras.plans import plan_views
from rastergen.cameras.poses import PlanError, View
from rastergen.spec.plans import (
    FacadePass,
    GroundViews,
    PlanSpec,
    UavSurvey,
    WaypointsPlan,
    standoff_rule,
)
from rastergen.spec.render import CameraSpec

# the building and camera of test_plans.py
BOUNDS = np.array([[0.0, 0.0, 0.0], [12.0, 7.6, 9.2]])
W, HT = 64, 48
PINHOLE = CameraSpec(sensor=None, hfov_deg=70.0)
PLAN = TypeAdapter(PlanSpec)
MODELS = {"uav_survey": UavSurvey, "facade_pass": FacadePass, "ground": GroundViews}


def views_of(data: dict, camera: CameraSpec = PINHOLE, seed: int = 0, **kw) -> list[View]:
    return plan_views(
        PLAN.validate_python(data), BOUNDS, camera, W, HT, np.random.default_rng(seed), **kw
    )


def distance_to_box(p: np.ndarray, box: np.ndarray) -> float:
    d = np.clip(p, box[0], box[1]) - p
    return float(np.linalg.norm(d))


def unvalidated(data: dict) -> UavSurvey | FacadePass | GroundViews:
    """The plan of ``data`` with the defaults of its kind and no validation."""
    model = MODELS[data["kind"]]
    return model.model_construct(**{**model().model_dump(), **data})


# -- the standoff rule ----------------------------------------------------------


def test_standoff_below_minimum_rejected():
    with pytest.raises(ValidationError, match=r"standoff_m: 1\.5 m; allowed: >= min_standoff_m"):
        PLAN.validate_python({"kind": "uav_survey", "standoff_m": 1.5})
    with pytest.raises(ValidationError, match="standoff_m"):
        PLAN.validate_python({"kind": "facade_pass", "standoff_m": 3.0, "min_standoff_m": 4.0})
    unchecked = UavSurvey.model_construct(**{**UavSurvey().model_dump(), "standoff_m": 0.5})
    with pytest.raises(PlanError, match=r"plan 'uav_survey'.*standoff_m: 0\.5"):
        plan_views(unchecked, BOUNDS, PINHOLE, W, HT, np.random.default_rng(0))


STANDOFF_CASES = [
    {"kind": "uav_survey", "standoff_m": 1.5},
    {"kind": "uav_survey", "standoff_m": 2.0},
    {"kind": "uav_survey", "standoff_m": 3.0, "min_standoff_m": 3.5},
    {"kind": "facade_pass", "standoff_m": 3.0, "min_standoff_m": 4.0},
    {"kind": "facade_pass", "standoff_m": 4.0, "min_standoff_m": 4.0},
    # ground: the walk less its across-street jitter; 2.4 >= 2.0 alone would pass
    {"kind": "ground", "street_offset_m": 2.4, "across_jitter_m": 0.5},
    {"kind": "ground", "street_offset_m": 2.5, "across_jitter_m": 0.5},
    {"kind": "ground", "street_offset_m": 2.0, "across_jitter_m": 0.0},
    {"kind": "ground", "street_offset_m": 2.0, "across_jitter_m": 0.5},
    {"kind": "ground", "street_offset_m": 6.0, "across_jitter_m": 3.0, "min_standoff_m": 3.0},
    {"kind": "ground", "street_offset_m": 6.0, "across_jitter_m": 3.5, "min_standoff_m": 3.0},
]


@pytest.mark.parametrize("data", STANDOFF_CASES, ids=lambda d: str(sorted(d.items())))
def test_standoff_rule_same_verdict_at_validation_and_view_time(data):
    """One rule, two call sites: the spec's validators and the checks of plan_views (for
    a plan built without validation) accept and reject the same plans, name the same
    field, and every view of an accepted plan keeps the distance the rule promises."""
    plan = unvalidated(data)
    rule = standoff_rule(plan)
    assert rule is not None
    try:
        PLAN.validate_python(data)
    except ValidationError as err:
        assert f"{rule.field}: {rule.problem()}" in str(err)
        with pytest.raises(PlanError) as raised:
            plan_views(plan, BOUNDS, PINHOLE, W, HT, np.random.default_rng(0))
        assert (
            str(raised.value) == f"plan {plan.name!r} ({plan.kind}): {rule.field}: {rule.problem()}"
        )
        assert rule.least < rule.minimum
        return
    assert rule.problem() is None and rule.least >= rule.minimum
    for seed in range(5):
        views = plan_views(plan, BOUNDS, PINHOLE, W, HT, np.random.default_rng(seed))
        gaps = [distance_to_box(v.camera.center, BOUNDS) for v in views]
        assert min(gaps) >= rule.least - 1e-9


def test_ground_standoff_message_names_the_field_the_jitter_and_the_minimum():
    data = {"kind": "ground", "street_offset_m": 2.2, "across_jitter_m": 0.5}
    want = (
        "street_offset_m: 2.2 m less across_jitter_m 0.5 m = 1.7 m; "
        "allowed: >= min_standoff_m (2.0 m) from the building"
    )
    with pytest.raises(ValidationError) as err:
        PLAN.validate_python(data)
    assert want in str(err.value)
    with pytest.raises(PlanError) as raised:
        plan_views(unvalidated(data), BOUNDS, PINHOLE, W, HT, np.random.default_rng(0))
    assert str(raised.value) == f"plan 'ground' (ground): {want}"
    assert raised.value.exit_code == 2


def test_standoff_rule_per_kind():
    survey = standoff_rule(UavSurvey(standoff_m=7.5))
    assert survey is not None
    assert (survey.field, survey.least, survey.minimum, survey.formula) == (
        "standoff_m",
        7.5,
        2.0,
        "standoff_m",
    )
    ground = standoff_rule(GroundViews(street_offset_m=6.0, across_jitter_m=0.5))
    assert ground is not None
    assert (ground.field, ground.least, ground.formula) == (
        "street_offset_m",
        5.5,
        "street_offset_m - across_jitter_m",
    )
    assert standoff_rule(WaypointsPlan(path="w.csv")) is None


def test_view_nearer_than_the_rule_promises_rejected():
    plan = GroundViews(street_offset_m=6.0, across_jitter_m=0.5)  # least 5.5 m
    boxes = np.zeros((0, 2, 3))
    check_pose(plan, 0, "", np.array([6.0, -5.5, 1.6]), BOUNDS, boxes)
    with pytest.raises(
        PlanError,
        match=r"plan 'ground' \(ground\) view 3: camera centre .*: 5\.490 m from the building; "
        r"allowed: >= 5\.5 m \(street_offset_m - across_jitter_m\)",
    ):
        check_pose(plan, 3, "", np.array([6.0, -5.49, 1.6]), BOUNDS, boxes)
    survey = UavSurvey(standoff_m=10.0)
    with pytest.raises(PlanError, match=r"allowed: >= 10 m \(standoff_m\)"):
        check_pose(survey, 0, "", np.array([-9.0, 3.0, 5.0]), BOUNDS, boxes)


# -- ground, building, obstacles, bounds ----------------------------------------


def test_camera_inside_building_or_obstacle_or_below_ground_rejected(tmp_path):
    (tmp_path / "in.csv").write_text("x,y,z,yaw,pitch\n30,3,5,180,0\n6,3,5,0,0\n")
    with pytest.raises(PlanError, match=r"view 1 \(in\.csv line 3\).*inside the building"):
        views_of({"kind": "waypoints", "path": "in.csv"}, base_dir=tmp_path)
    box = np.array([[[25.0, 0.0, 0.0], [35.0, 6.0, 8.0]]])
    with pytest.raises(PlanError, match="inside obstacle 0"):
        views_of({"kind": "waypoints", "path": "in.csv"}, base_dir=tmp_path, obstacles=box)
    (tmp_path / "low.csv").write_text("x,y,z,yaw,pitch\n30,3,0.1,180,0\n")
    with pytest.raises(PlanError, match=r"z = 0\.100 m; allowed: >= 0\.3 m"):
        views_of({"kind": "waypoints", "path": "low.csv"}, base_dir=tmp_path)
    with pytest.raises(PlanError, match=r"uav_survey.*z = 0\.000 m"):
        views_of({"kind": "uav_survey", "lowest_fraction": 0.0})


def test_inside_has_the_check_slack_and_bounds_must_be_boxes():
    box = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    assert inside(np.array([1.0 + 5e-7, 0.5, 0.5]), box)
    assert not inside(np.array([1.0 + 5e-6, 0.5, 0.5]), box)
    with pytest.raises(PlanError, match=r"bounds: .*allowed: \(2, 3\) min/max with min < max"):
        as_boxes(np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 1.0]]), None)
    with pytest.raises(PlanError, match=r"obstacles: shape \(2, 3\); allowed: \(N, 2, 3\)"):
        as_boxes(BOUNDS, BOUNDS)
    bounds, boxes = as_boxes(BOUNDS, None)
    assert bounds.dtype == np.float64 and boxes.shape == (0, 2, 3)
