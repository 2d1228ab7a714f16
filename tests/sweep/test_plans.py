"""The sweep's plans and flights without rendering: axis expansion, the flight-time model
against hand arithmetic, QGroundControl missions written and read back, and the plan
fields the sweep varies (gimbal pitch, facade span, a survey's own camera)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rastergen.cameras.plans import plan_views
from rastergen.cameras.poses import PlanError, rotation_from_angles
from rastergen.cameras.waypoints import qgc_mission, read_qgc
from rastergen.spec.plans import FacadePass, UavSurvey
from rastergen.spec.render import CameraSpec
from rastergen.spec.sweep import FlightSpec, SweepSpec, apply_axes
from rastergen.sweep.flight import blur_px, flight_cost, slowest_shutter_s
from rastergen.sweep.metrics import weighted_quantile

BOUNDS = np.array([[0.0, 0.0, 0.0], [12.0, 8.0, 9.0]])


def _sweep(**kw) -> SweepSpec:
    base = {"plan": {"kind": "uav_survey"}, "axes": {"rings": [2, 3], "standoff_m": [5.0, 8.0]}}
    return SweepSpec.model_validate({**base, **kw})


def test_a_grid_flies_every_combination_last_axis_fastest():
    plans = _sweep().expand(1)
    assert plans == [
        {"rings": 2, "standoff_m": 5.0},
        {"rings": 2, "standoff_m": 8.0},
        {"rings": 3, "standoff_m": 5.0},
        {"rings": 3, "standoff_m": 8.0},
    ]
    ranged = _sweep(axes={"standoff_m": {"min": 4.0, "max": 10.0, "steps": 4}}).expand(1)
    assert [p["standoff_m"] for p in ranged] == [4.0, 6.0, 8.0, 10.0]


def test_latin_hypercube_samples_are_seeded_and_stratified():
    spec = _sweep(
        axes={"standoff_m": {"min": 4.0, "max": 12.0}, "rings": {"min": 2, "max": 5}},
        sampling={"mode": "lhs", "samples": 8, "seed": 3},
    )
    a, b = spec.expand(0), spec.expand(99)  # its own seed: the config's does not matter
    assert a == b
    standoffs = sorted(p["standoff_m"] for p in a)
    # one sample in each eighth of the range
    assert [int((s - 4.0) / 1.0) for s in standoffs] == list(range(8))
    assert all(isinstance(p["rings"], int) and 2 <= p["rings"] <= 5 for p in a)
    assert {p["rings"] for p in a} == {2, 3, 4, 5}  # two samples per whole number
    other = _sweep(
        axes={"standoff_m": {"min": 4.0, "max": 12.0}, "rings": {"min": 2, "max": 5}},
        sampling={"mode": "lhs", "samples": 8, "seed": 4},
    ).expand(0)
    assert other != a
    rnd = _sweep(sampling={"mode": "random", "samples": 5}).expand(7)
    assert rnd == _sweep(sampling={"mode": "random", "samples": 5}).expand(7)
    assert all(p["rings"] in (2, 3) and p["standoff_m"] in (5.0, 8.0) for p in rnd)


def test_axes_set_the_plan_the_flight_the_camera_and_the_image_size():
    spec = SweepSpec.model_validate(
        {
            "plan": {"kind": "facade_pass", "standoff_m": 4.0},
            "axes": {
                "standoff_m": [3.0],
                "speed_m_s": [5.0],
                "sensor": ["nikon_d3300"],
                "focal_mm": [35.0],
                "image_size": [[1920, 1080]],
            },
        }
    )
    (values,) = spec.expand(0)
    plan, flight, cam, size = apply_axes(spec, values, CameraSpec())
    assert isinstance(plan, FacadePass) and plan.standoff_m == 3.0
    assert flight.speed_m_s == 5.0 and flight.exposure_s == FlightSpec().exposure_s
    assert (cam.sensor, cam.focal_mm, size) == ("nikon_d3300", 35.0, [1920, 1080])


def test_flight_time_of_a_square_at_constant_height_by_hand():
    """Home (0, 0, 0) -> four photos on a 10 m square at 5 m -> home."""
    f = FlightSpec(
        speed_m_s=2.0,
        climb_m_s=1.0,
        descent_m_s=0.5,
        acceleration_m_s2=1.0,
        yaw_rate_deg_s=720.0,
        min_photo_interval_s=2.0,
    )
    centres = np.array([[0.0, 0.0, 5.0], [10.0, 0.0, 5.0], [10.0, 10.0, 5.0], [0.0, 10.0, 5.0]])
    cost = flight_cost(centres, np.zeros(4), f)
    legs = [5 / 1.0, 10 / 2.0, 10 / 2.0, 10 / 2.0, max(10 / 2.0, 5 / 0.5)]  # climb ... descent
    # turns of 90 deg at photos 1 and 2: a velocity change of 2 v sin 45 deg each; none at
    # photo 3 (the next leg goes home horizontally at 90 deg too: a third turn)
    turns = 3 * 2 * 2.0 * math.sin(math.radians(45)) / 1.0
    assert cost.time_s == pytest.approx(sum(legs) + turns)
    assert cost.path_m == pytest.approx(5 + 30 + math.hypot(10, 5))
    assert cost.images == 4
    assert cost.photo_interval_s == pytest.approx(5.0 + 2 * 2.0 * math.sin(math.radians(45)))
    assert cost.interval_ok
    hover = flight_cost(
        centres, np.zeros(4), f.model_copy(update={"stop_at_photos": True, "hover_s": 1.0})
    )
    # from rest to rest: 10 m at 2 m/s with 1 m/s^2 takes 10 / 2 + 2 / 1 = 7 s, plus hovers
    assert hover.photo_interval_s == pytest.approx(7.0 + 1.0)


def test_motion_blur_and_the_slowest_shutter():
    f = FlightSpec(speed_m_s=4.0, exposure_s=0.002)
    assert blur_px(f, 2.0) == pytest.approx(4000 * 0.002 / 2.0)  # 8 mm travel over 2 mm/px
    assert slowest_shutter_s(f, 2.0, 1.0) == pytest.approx(2.0 / 4000)
    assert blur_px(f.model_copy(update={"stop_at_photos": True}), 2.0) == 0.0


def test_weighted_quantile():
    v, w = np.array([1.0, 2.0, 3.0, 4.0]), np.array([1.0, 1.0, 1.0, 5.0])
    assert weighted_quantile(v, w, 0.5) == 4.0 and weighted_quantile(v, w, 0.1) == 1.0
    assert math.isnan(weighted_quantile(v[:0], w[:0], 0.5))


def test_a_qgroundcontrol_mission_reads_back_to_its_poses(tmp_path):
    import json

    poses = [(3.0, -4.0, 6.5, 90.0, -20.0, 0.0), (-1.5, 2.0, 12.0, -135.0, -60.0, 0.0)]
    home = (37.8715, -122.2730, 80.0)  # Berkeley
    path = tmp_path / "m.plan"
    path.write_text(json.dumps(qgc_mission(poses, home, 3.0)), encoding="utf-8")
    back = read_qgc(path, 0.0).poses
    assert len(back) == 2
    for a, b in zip(poses, back, strict=True):
        assert b[:3] == pytest.approx(a[:3], abs=1e-6)
        assert (b[3] - a[3] + 180) % 360 - 180 == pytest.approx(0, abs=1e-9)
        assert b[4] == pytest.approx(a[4])
    commands = [i["command"] for i in json.loads(path.read_text())["mission"]["items"]]
    assert commands == [22, 16, 205, 2000, 16, 205, 2000, 20]


def test_gimbal_pitch_of_surveys_and_facade_passes():
    cam = CameraSpec(sensor=None, hfov_deg=70)
    rng = np.random.default_rng(0)
    down = plan_views(
        UavSurvey(rings=1, views_per_ring=4, pitch_deg=-30.0), BOUNDS, cam, 64, 48, rng
    )
    for v in down:
        assert v.camera.R[2][2] == pytest.approx(math.sin(math.radians(-30)))
        assert v.waypoint["pitch_deg"] == pytest.approx(-30.0)
    level = plan_views(FacadePass(facades=["south"], pitch_deg=15.0), BOUNDS, cam, 64, 48, rng)
    assert all(np.allclose(v.camera.R, rotation_from_angles(90.0, 15.0)) for v in level)


def test_a_facade_pass_span_covers_only_that_part_of_the_facade():
    cam = CameraSpec(sensor=None, hfov_deg=60)
    rng = np.random.default_rng(0)
    full = plan_views(FacadePass(facades=["south"], standoff_m=3.0), BOUNDS, cam, 64, 48, rng)
    part = plan_views(
        FacadePass(facades=["south"], standoff_m=3.0, span_m=[8.0, 12.0]), BOUNDS, cam, 64, 48, rng
    )
    xs = np.array([v.camera.center[0] for v in part])
    assert len(part) < len(full)
    half_fp = 3.0 * math.tan(math.radians(30))  # half the footprint width
    assert xs.min() - half_fp <= 8.0 + 1e-9 and xs.max() + half_fp >= 12.0 - 1e-9
    assert xs.min() > 8.0 - half_fp and xs.max() < 12.0 + half_fp
    with pytest.raises(PlanError, match="span_m"):
        plan_views(FacadePass(facades=["east"], span_m=[9.0, 10.0]), BOUNDS, cam, 64, 48, rng)


def test_a_survey_flies_its_own_camera_and_image_size(tmp_path):
    import yaml

    from rastergen import pipeline
    from rastergen.resources import config_path
    from rastergen.spec import parse_config

    data = yaml.safe_load(config_path("testing.yaml").read_text(encoding="utf-8"))
    data["dataset"]["surveys"].append(
        {
            "plan": {"kind": "facade_pass", "name": "close", "facades": ["south"]},
            "camera": {"sensor": "nikon_d3300", "focal_mm": 55.0},
            "size": [900, 600],
        }
    )
    config = parse_config(data)
    run = pipeline.BuildingRun(config, 0)
    uav, close = run.views
    assert (uav[0].camera.width, uav[0].camera.height) == (320, 240)
    c = close[0].camera
    assert (c.width, c.height, c.name) == (900, 600, "nikon_d3300")
    assert c.K[0, 0] == pytest.approx(900 * 55.0 / min(23.5, 15.6 * 900 / 600))  # 3:2 crop
    data["dataset"]["surveys"][1]["camera"]["look_at"] = {"eye": [0, 0, 0], "target": [1, 0, 0]}
    from rastergen.errors import ConfigError

    with pytest.raises(ConfigError, match=r"surveys\.1\.camera"):
        parse_config(data)
