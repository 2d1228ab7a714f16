"""The tuner's path model without a renderer: edits and their bounds, the curve, the
timeline, the checks, the working folder and the file formats."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from rastergen.cameras.poses import PlanError
from rastergen.spec.render import CameraSpec
from rastergen.tune import files
from rastergen.tune.path import (
    CURVE_SAMPLES,
    MAX_WAYPOINTS,
    TunePath,
    Waypoint,
    catmull_rom,
    problems,
    segments_hit_boxes,
)

BOUNDS = np.array([[0.0, 0.0, 0.0], [8.0, 4.0, 6.0]])
NO_BOXES = np.zeros((0, 2, 3))


def _path(points, camera=None) -> TunePath:
    p = TunePath(camera or CameraSpec(sensor=None, hfov_deg=60.0), 320, 180)
    p.replace_all([Waypoint(*xyz, 90.0, 0.0, 60.0) for xyz in points])
    return p


def test_edits_are_checked_and_bump_the_revision():
    p = _path([(4, -5, 2), (9, -5, 2), (12, 2, 2)])
    r = p.revision
    assert p.move(1, (9.5, -5, 2)) == [1] and p.revision == r + 1
    assert p.move(1, (9.5, -5, 2)) == [] and p.revision == r + 1  # no change
    assert p.update(0, yaw_deg=270.0) == [0] and p.waypoints[0].yaw_deg == -90.0  # wrapped
    for bad, match in (
        ({"pitch_deg": 95.0}, "pitch_deg: 95; allowed: -90..90"),
        ({"hfov_deg": 200.0}, "hfov_deg: 200; allowed: 1..179"),
        ({"x": math.nan}, "x: nan; allowed: a finite number"),
        ({"z": "high"}, "z: 'high'; allowed: a number"),
        ({"roll_deg": 3.0}, "allowed: x, y, z, yaw_deg, pitch_deg, hfov_deg"),
    ):
        with pytest.raises(PlanError, match=match):
            p.update(2, **bad)
    assert p.revision == r + 2  # refused edits change nothing
    with pytest.raises(PlanError, match=r"waypoint 7: no such waypoint; allowed: 0\.\.2"):
        p.move(7, (0, 0, 1))


def test_insert_delete_and_the_waypoint_bound():
    p = _path([(0, -5, 2), (10, -5, 4)])
    p.insert(1)
    np.testing.assert_allclose(p.waypoints[1].position, [5, -5, 3])  # halfway
    p.insert(3)  # after the last: a step beyond it
    np.testing.assert_allclose(p.waypoints[3].position, [15, -5, 5])
    p.delete(0)
    assert len(p.waypoints) == 3
    p.replace_all([Waypoint(0, -5, 2, 0, 0, 60)] * MAX_WAYPOINTS)
    with pytest.raises(PlanError, match=f"allowed: at most {MAX_WAYPOINTS}"):
        p.insert(0)
    with pytest.raises(PlanError, match=f"allowed: at most {MAX_WAYPOINTS}"):
        p.replace_all([Waypoint(0, -5, 2, 0, 0, 60)] * (MAX_WAYPOINTS + 1))


def test_a_zoom_outside_the_lens_is_refused():
    nikon = TunePath(CameraSpec(sensor="nikon_d3300"), 1920, 1080)
    lo, hi = nikon.hfov_limits
    # 18-55 mm across the 23.5 mm width: 2 atan(11.75 / f)
    assert lo == pytest.approx(2 * math.degrees(math.atan(11.75 / 55)), rel=1e-9)
    assert hi == pytest.approx(2 * math.degrees(math.atan(11.75 / 18)), rel=1e-9)
    nikon.replace_all([Waypoint(0, -5, 2, 90, 0, 40.0)])
    cam = nikon.camera_of(nikon.waypoints[0])
    assert 2 * math.degrees(math.atan(960 / cam.K[0, 0])) == pytest.approx(40.0, abs=1e-9)
    with pytest.raises(PlanError, match=r"hfov_deg: 70; allowed: 24.12..66.27 deg \(nikon_d3300"):
        nikon.update(0, hfov_deg=70.0)
    # the same field of view at the live size: the same K up to the scale
    live = nikon.camera_of(nikon.waypoints[0], 640, 360)
    np.testing.assert_allclose(live.K[0, 0] * 3, cam.K[0, 0], rtol=1e-9)


def test_the_curve_passes_through_the_waypoints_and_the_timeline_flies_it():
    pts = np.array([[0, 0, 1], [4, 1, 2], [5, 6, 2], [1, 8, 3.0]])
    curve = catmull_rom(pts, CURVE_SAMPLES)
    assert curve.shape == (3 * CURVE_SAMPLES + 1, 3)
    np.testing.assert_allclose(curve[::CURVE_SAMPLES], pts, atol=1e-12)
    # centripetal: no overshoot past the segment's bounding box by much, smooth steps
    steps = np.linalg.norm(np.diff(curve, axis=0), axis=1)
    assert steps.max() < 3 * steps.mean()
    p = _path(pts)
    p.update(1, yaw_deg=170.0)
    p.update(2, yaw_deg=-170.0)
    mid = p.at(1.5)
    assert abs(mid.yaw_deg) == pytest.approx(180.0)  # the short way round, not through 0
    np.testing.assert_allclose(p.at(2.0).position, pts[2], atol=1e-12)
    np.testing.assert_allclose(p.at(99).position, pts[3])  # clamped


def test_segment_box_slab_test_against_brute_force():
    rng = np.random.default_rng(3)
    boxes = np.sort(rng.uniform(-2, 2, (6, 2, 3)), axis=1)
    a, b = rng.uniform(-3, 3, (300, 3)), rng.uniform(-3, 3, (300, 3))
    a[:20, 2] = b[:20, 2] = 0.25  # flat in z: the slab's special case
    got = segments_hit_boxes(a, b, boxes)
    t = np.linspace(0, 1, 4001)
    pts = a[:, None] + t[None, :, None] * (b - a)[:, None]
    for k, box in enumerate(boxes):
        inside = np.all((pts >= box[0]) & (pts <= box[1]), axis=2).any(axis=1)
        # sampling can miss a corner graze; it never finds a hit the slab test misses
        assert not np.any(inside & ~got[:, k])
        assert (got[:, k] & ~inside).sum() <= 2


def test_problems_flag_too_close_inside_and_through():
    p = _path([(4, -5, 2), (4, -1, 2), (4, 2, 3), (4, 9, 3)])
    got = problems(p, BOUNDS, NO_BOXES, min_standoff_m=2.0)
    assert got.waypoints == {
        1: "1.00 m from the building; allowed: >= 2 m (min standoff)",
        2: "inside the building",
    }
    assert set(got.segments) == {1, 2}  # into and out of the building (0 stays in front)
    box = np.array([[[3.0, -7.0, 0.0], [5.0, -6.0, 10.0]]])
    q = _path([(4, -10, 2), (4, -3, 2)])
    assert problems(q, BOUNDS, box, 2.0).segments == {0: "passes through obstacle 0"}
    q.move(1, (10, -10, 2))
    assert problems(q, BOUNDS, box, 2.0).segments == {}
    low = _path([(4, -5, 0.1)])
    assert "z 0.10 m" in problems(low, BOUNDS, NO_BOXES, 2.0).waypoints[0]


def test_the_segment_cache_answers_as_a_fresh_check():
    rng = np.random.default_rng(5)
    lift = np.array([0.0, 0.0, 4.0])
    p = _path(rng.uniform(-6, 12, (12, 3)) + lift)
    cache: dict = {}
    for _ in range(20):
        i = int(rng.integers(len(p.waypoints)))
        p.move(i, rng.uniform(-6, 12, 3) + lift)
        assert problems(p, BOUNDS, NO_BOXES, 2.0, cache).segments == (
            problems(p, BOUNDS, NO_BOXES, 2.0).segments
        )


# -- the working folder ---------------------------------------------------------------


def test_names_stay_inside_the_working_folder(tmp_path):
    work = tmp_path / "work"
    (work / "sub").mkdir(parents=True)
    (tmp_path / "outside").mkdir()
    os.symlink(tmp_path / "outside", work / "escape")
    assert files.inside(work, "sub/p.plan") == (work / "sub" / "p.plan").resolve()
    for name, match in (
        ("../p.plan", r"'\.\.'"),
        ("sub/../../p.plan", r"'\.\.'"),
        ("/etc/p.plan", "absolute"),
        ("~/p.plan", "absolute"),
        ("escape/p.plan", "leads outside the working folder"),
        ("p.exe", "suffix '.exe'; allowed: .yaml, .yml, .csv, .plan"),
        ("", "empty"),
        ("x" * 300 + ".plan", "longer than 200"),
    ):
        with pytest.raises(PlanError, match=match):
            files.inside(work, name)


def test_save_and_read_back_in_three_formats(tmp_path):
    nikon = TunePath(CameraSpec(sensor="nikon_d3300"), 640, 360)
    nikon.replace_all(
        [Waypoint(3.0, -6.0, 2.5, 80.0, -10.0, 30.0), Waypoint(6.0, -6.5, 3.0, 95.0, 5.0, 45.0)]
    )
    home = (46.5, 7.4, 500.0)
    from rastergen.cameras.plans import plan_views

    for name in ("p.yaml", "p.csv", "p.plan"):
        target = files.save(nikon, tmp_path / name, home, 3.0)
        plan = files.read_plan(target)
        views = plan_views(
            plan, BOUNDS, nikon.camera, 640, 360, np.random.default_rng(0), base_dir=tmp_path
        )
        for v, wp in zip(views, nikon.waypoints, strict=True):
            np.testing.assert_allclose(v.camera.center, wp.position, atol=1e-6)
            want = nikon.camera_of(wp)
            np.testing.assert_allclose(v.camera.R, want.R, atol=1e-9)
            np.testing.assert_allclose(v.camera.K, want.K, rtol=1e-9)
    mission = json.loads((tmp_path / "p.plan").read_text())
    gimbal = [i["params"][0] for i in mission["mission"]["items"] if i["command"] == 205]
    assert gimbal == [-10.0, 5.0]
    assert mission["mission"]["plannedHomePosition"] == list(home)


def test_a_malformed_plan_file_names_the_file_and_the_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("kind: facade_pass\nstandoff_m: 3\nfacades: [south\n")
    with pytest.raises(PlanError, match=r"bad.yaml: line \d+: malformed YAML"):
        files.read_plan(bad)
    bad.write_text("kind: facade_pass\nname: f\noverlap: 3.5\n")
    with pytest.raises(PlanError, match=r"bad.yaml: line 3: overlap: got 3.5"):
        files.read_plan(bad)
    bad.write_text("kind: waypoints\npath: ../elsewhere.csv\n")
    with pytest.raises(PlanError, match=r"bad.yaml: line 2: path: '../elsewhere.csv'"):
        files.read_plan(bad)
    big = tmp_path / "big.csv"
    big.write_bytes(b"x" * (files.MAX_FILE_BYTES + 1))
    with pytest.raises(PlanError, match="bytes; allowed: at most"):
        files.read_plan(big)
