"""Flight plans: coverage, standoff, overlap, ground views, obstacles, the plan spec.

References are computed here from first principles (ray-box slabs, rays through the
image's corner pixel edges cut with the facade plane), not with the module's helpers.
Waypoint files are tested in test_waypoints.py, the checks in test_checks.py.
"""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from pydantic import TypeAdapter, ValidationError

from rastergen.cameras.plans import PlanError, View, plan_views
from rastergen.spec.plans import FlightPlanSpec, PlanSpec
from rastergen.spec.render import CameraSpec

BOUNDS = np.array([[0.0, 0.0, 0.0], [12.0, 7.6, 9.2]])
H = BOUNDS[1, 2]
W, HT = 64, 48
PINHOLE = CameraSpec(sensor=None, hfov_deg=70.0)
PLAN = TypeAdapter(PlanSpec)


def ray_hits_box(origin: np.ndarray, direction: np.ndarray, box: np.ndarray) -> bool:
    """Slab test: does the half-line origin + s direction (s >= 0) meet the box?"""
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (box[0] - origin) / direction, (box[1] - origin) / direction
    lo = np.nanmax(np.where(np.isfinite(t0), np.minimum(t0, t1), -np.inf))
    hi = np.nanmin(np.where(np.isfinite(t0), np.maximum(t0, t1), np.inf))
    inside = (direction == 0) & ((origin < box[0]) | (origin > box[1]))
    return bool(not inside.any() and hi >= max(lo, 0.0))


def distance_to_box(p: np.ndarray, box: np.ndarray) -> float:
    d = np.clip(p, box[0], box[1]) - p
    return float(np.linalg.norm(d))


def assert_aimed_at_building(views: list[View], inflate: float = 0.5) -> None:
    box = BOUNDS + np.array([[-inflate] * 3, [inflate] * 3])
    for v in views:
        assert ray_hits_box(v.camera.center, v.camera.R[2], box), v.waypoint


# -- UAV survey -----------------------------------------------------------------


def test_survey_rings_cover_the_height(views_of):
    views = views_of({"kind": "uav_survey", "rings": 4, "views_per_ring": 8})
    z = sorted({round(v.camera.center[2], 6) for v in views})
    assert len(views) == 32 and len(z) == 4
    assert z[0] < 0.4 * H and z[-1] >= H
    assert [v.index for v in views] == list(range(32))
    assert all(v.plan == "uav_survey" for v in views)


def test_survey_aims_at_building_and_keeps_standoff(views_of):
    views = views_of({"kind": "uav_survey", "standoff_m": 7.5, "azimuth_jitter_deg": 10})
    assert_aimed_at_building(views)
    gaps = [distance_to_box(v.camera.center, BOUNDS) for v in views]
    assert min(gaps) >= 7.5 - 1e-6
    top = [v for v in views if v.camera.center[2] > H]
    assert top and all(v.waypoint["pitch_deg"] < 0 for v in top)


def test_survey_explicit_altitudes_and_json_waypoints(views_of):
    views = views_of({"kind": "uav_survey", "altitudes_m": [2.0, 12.0], "views_per_ring": 3})
    assert sorted({v.waypoint["z"] for v in views}) == [2.0, 12.0]
    json.dumps([v.waypoint for v in views])
    assert all(type(x) is float for v in views for x in v.waypoint.values())


def test_plan_names_unique():
    with pytest.raises(ValidationError, match="used twice"):
        FlightPlanSpec.model_validate({"plans": [{"kind": "ground"}, {"kind": "ground"}]})
    spec = FlightPlanSpec.model_validate(
        {"plans": [{"kind": "ground"}, {"kind": "ground", "name": "ground2"}]}
    )
    assert [p.name for p in spec.plans] == ["ground", "ground2"]


# -- facade pass ----------------------------------------------------------------


def footprint_on_plane(v: View, plane_y: float) -> tuple[float, float, float, float]:
    """x and z extent of the image on the plane y = plane_y, from rays through the image's
    corner pixel edges."""
    K_inv = np.linalg.inv(v.camera.K)
    pts = []
    for u in (-0.5, W - 0.5):
        for r in (-0.5, HT - 0.5):
            d = v.camera.R.T @ (K_inv @ np.array([u, r, 1.0]))
            s = (plane_y - v.camera.center[1]) / d[1]
            pts.append(v.camera.center + s * d)
    pts = np.array(pts)
    return pts[:, 0].min(), pts[:, 0].max(), pts[:, 2].min(), pts[:, 2].max()


@pytest.mark.parametrize(("overlap", "side"), [(0.7, None), (0.5, 0.3), (0.0, 0.0)])
def test_facade_pass_spacing_matches_overlap(overlap, side, views_of):
    views = views_of(
        {
            "kind": "facade_pass",
            "facades": ["south"],
            "standoff_m": 4.0,
            "overlap": overlap,
            "side_overlap": side,
        }
    )
    side = overlap if side is None else side
    feet = [footprint_on_plane(v, BOUNDS[0, 1]) for v in views]
    rows: dict[float, list] = {}
    for f in feet:
        rows.setdefault(round((f[2] + f[3]) / 2, 6), []).append(f)
    assert len(rows) >= 2
    for row in rows.values():
        row.sort()
        for a, b in itertools.pairwise(row):
            assert (a[1] - b[0]) / (a[1] - a[0]) == pytest.approx(overlap, abs=1e-6)
        assert row[0][0] <= BOUNDS[0, 0] + 1e-6 and row[-1][1] >= BOUNDS[1, 0] - 1e-6
    bands = sorted((r[0][2], r[0][3]) for r in rows.values())
    for a, b in itertools.pairwise(bands):
        assert (a[1] - b[0]) / (a[1] - a[0]) == pytest.approx(side, abs=1e-6)
    assert bands[0][0] <= 1e-6 and bands[-1][1] >= H - 1e-6


def test_facade_pass_looks_perpendicular_at_each_facade(views_of):
    views = views_of({"kind": "facade_pass", "standoff_m": 5.0, "overlap": 0.3})
    normals = {"south": (0, -1, 0), "east": (1, 0, 0), "north": (0, 1, 0), "west": (-1, 0, 0)}
    seen = set()
    for v in views:
        axis = v.camera.R[2]
        match = [n for n, vec in normals.items() if np.allclose(axis, -np.array(vec), atol=1e-9)]
        assert len(match) == 1
        seen.add(match[0])
        assert distance_to_box(v.camera.center, BOUNDS) >= 5.0 - 1e-6
    assert seen == set(normals)
    assert_aimed_at_building(views)


# -- ground views ---------------------------------------------------------------


def test_ground_views_at_eye_height_pitched_up(views_of):
    views = views_of({"kind": "ground", "views": 40, "pitch_deg": [15.0, 35.0]})
    assert len(views) == 40
    for v in views:
        assert v.camera.center[2] == pytest.approx(1.6)
        pitch = math.degrees(math.asin(v.camera.R[2, 2]))  # independent of the waypoint
        assert 15.0 - 1e-9 <= pitch <= 35.0 + 1e-9
        assert v.waypoint["pitch_deg"] == pytest.approx(pitch)
        assert abs(v.camera.R[0, 2]) < 1e-9  # no roll: image x axis horizontal
        assert distance_to_box(v.camera.center, BOUNDS) >= 2.0
    assert_aimed_at_building(views, inflate=0.01)


def test_same_seed_same_views(views_of):
    for data in (
        {"kind": "ground", "views": 9},
        {"kind": "uav_survey", "azimuth_jitter_deg": 5},
    ):
        a, b = views_of(data, seed=4), views_of(data, seed=4)
        c = views_of(data, seed=5)
        assert [v.waypoint for v in a] == [v.waypoint for v in b]
        assert all(np.array_equal(x.camera.R, y.camera.R) for x, y in zip(a, b, strict=True))
        assert [v.waypoint for v in a] != [v.waypoint for v in c]


# -- the plan spec --------------------------------------------------------------


def test_spec_rejects_bad_fields():
    with pytest.raises(ValidationError, match="pitch_deg"):
        PLAN.validate_python({"kind": "ground", "pitch_deg": [40.0, 10.0]})
    with pytest.raises(ValidationError, match="overlap"):
        PLAN.validate_python({"kind": "facade_pass", "overlap": 0.99})
    with pytest.raises(ValidationError, match="facades"):
        PLAN.validate_python({"kind": "facade_pass", "facades": ["south", "south"]})
    with pytest.raises(ValidationError):
        PLAN.validate_python({"kind": "orbit"})
    with pytest.raises(ValidationError, match="street_offset_m"):
        PLAN.validate_python({"kind": "ground", "street_offset_m": 2.2, "across_jitter_m": 0.5})


# -- on the real renderer -------------------------------------------------------


@pytest.mark.gl
def test_rendered_views_see_the_building_at_the_image_centre(renderer, small_building):
    from rastergen.scene import scene_from_building

    scene = scene_from_building(small_building)
    bounds = np.asarray(small_building.bounds(), float)
    camera = CameraSpec(sensor=None, hfov_deg=60.0, near=0.5, far=300.0)
    rng = np.random.default_rng(1)
    views = []
    for data in (
        {"kind": "uav_survey", "rings": 2, "views_per_ring": 3},
        {"kind": "facade_pass", "facades": ["south"], "overlap": 0.2},
        {"kind": "ground", "views": 3},
    ):
        plan = PLAN.validate_python(data)
        views += plan_views(plan, bounds, camera, 32, 24, rng)[:4]
    for v in views:
        inst = renderer.render(scene, v.camera, ["instance"])["instance"]
        assert (inst[11:13, 15:17] != 0).all(), v.waypoint


def test_generated_views_inside_an_obstacle_are_left_out_and_keep_their_ids(views_of):
    plan = {"kind": "uav_survey", "rings": 2, "views_per_ring": 6}
    free = views_of(plan)
    c = free[3].camera.center
    tree = np.array([[c - 0.5, c + 0.5]])  # a crown around the fourth view
    views = views_of(plan, obstacles=tree)
    assert [v.index for v in views] == [v.index for v in free if v.index != 3]
    for a, b in zip([v for v in free if v.index != 3], views, strict=True):
        assert np.array_equal(a.camera.R, b.camera.R) and np.array_equal(a.camera.t, b.camera.t)
    everywhere = np.array([[[-1e3, -1e3, 0.0], [1e3, 1e3, 1e3]]])
    with pytest.raises(PlanError, match="every view is inside an obstacle"):
        views_of(plan, obstacles=everywhere)
