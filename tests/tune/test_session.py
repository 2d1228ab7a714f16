"""The tuner's state and edit API on a real renderer: edits move cameras and change the
metrics exactly as scoring the same views directly does, only changed views are scored
again, the live view is the renderer's frame, files round-trip, and the dataset of the
path is generated in the background."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rastergen.cameras.poses import PlanError

pytestmark = pytest.mark.gl


def _direct_metrics(tuner):
    """The path's metrics computed as ``rastergen sweep`` does: every view scored afresh by
    the session's scorer, summed, ``plan_metrics``."""
    from rastergen.sweep.metrics import plan_metrics

    views = tuner.path.snapshot().views()
    t = tuner.targets
    acc = tuner.gl.call(lambda s: s.accumulate(views))
    return plan_metrics(tuner.surface, acc, t.views_per_point, t.detect_px, t.measure_px)


def test_it_starts_from_the_config_plans(tuner):
    labels = [s.label for s in tuner.starts]
    assert labels == ["survey 0: south (facade_pass)", "survey 1: uav_survey (uav_survey)"]
    assert len(tuner.path.waypoints) > 3
    assert tuner.min_standoff_m == 2.0  # the facade pass's min_standoff_m
    assert tuner.live_size == (640, 480)  # the config's 320 x 240: 4:3


def test_dragging_a_waypoint_moves_its_camera_and_the_metrics_follow(tuner):
    tuner.refresh_metrics()
    before = dict(tuner.last_refresh.metrics)
    i = 1
    wp = tuner.path.waypoints[i]
    target = (wp.x, wp.y - 4.0, wp.z + 1.0)  # farther from the south facade, higher
    tuner.move(i, target)
    cam = tuner.path.views()[i].camera
    np.testing.assert_allclose(cam.center, target, atol=1e-9)
    r = tuner.refresh_metrics()
    assert r.scored <= 1  # only the moved view (0: a refresh after the edit came first)
    direct = _direct_metrics(tuner)
    for key, value in direct.items():
        got = r.metrics[key]
        assert (math.isnan(value) and math.isnan(got)) or got == value, key
    assert r.metrics["gsd_p95_mm"] != before["gsd_p95_mm"] or (
        r.metrics["coverage_gsd"] != before["coverage_gsd"]
    )
    # the flight and the image count are the path's
    assert r.metrics["images"] == len(tuner.path.waypoints)
    tuner.move(i, (wp.x, wp.y, wp.z))


def test_yaw_pitch_zoom_insert_delete(tuner):
    n = len(tuner.path.waypoints)
    tuner.update(0, yaw_deg=100.0, pitch_deg=-20.0, hfov_deg=40.0)
    cam = tuner.path.views()[0].camera
    assert cam.R[2][2] == pytest.approx(-math.sin(math.radians(20.0)))
    assert 2 * math.degrees(math.atan((cam.width / 2) / cam.K[0, 0])) == pytest.approx(40.0)
    tuner.insert(1)
    assert len(tuner.path.waypoints) == n + 1 and tuner.selected == 1
    tuner.delete(1)
    assert len(tuner.path.waypoints) == n
    with pytest.raises(PlanError, match="pitch_deg: 91"):
        tuner.update(0, pitch_deg=91.0)
    with pytest.raises(PlanError, match="live pass 'rgbx'"):
        tuner.set_pass("rgbx")
    tuner.start_label(tuner.starts[0].label)  # back to the plan


def test_problems_follow_the_edits(tuner):
    wp = tuner.path.waypoints[0]
    lo, hi = tuner.bounds
    centre = (lo + hi) / 2
    tuner.move(0, tuple(centre))
    tuner.settle()
    assert tuner.problems.waypoints[0] == "inside the building"
    assert 0 in tuner.problems.segments
    tuner.move(0, (wp.x, wp.y, wp.z))
    tuner.settle()
    assert 0 not in tuner.problems.waypoints


def test_the_live_view_is_the_renderer_frame_of_the_selected_camera(tuner):
    from rastergen.dataset.writer import colourise
    from rastergen.render import renderer_for

    tuner.select(2)
    cam = tuner.live_camera()
    assert (cam.width, cam.height) == tuner.live_size
    direct = renderer_for(tuner.config.render)  # as generate renders: ambient occlusion
    try:
        frame = direct.render(tuner.scene, cam, ("rgb", "component", "depth"))
        tuner.set_pass("rgb")
        np.testing.assert_array_equal(tuner.render_live(), frame["rgb"])
        tuner.set_pass("component")
        want = colourise("component", frame["component"])[..., ::-1]
        np.testing.assert_array_equal(tuner.render_live(), want)
        tuner.set_timeline(2.5)  # between waypoints 2 and 3: the timeline's pose
        mid = tuner.live_camera()
        a, b = (tuner.path.waypoints[k].position for k in (2, 3))
        assert np.linalg.norm(mid.center - (a + b) / 2) < 0.5 * np.linalg.norm(b - a)
    finally:
        direct.close()
        tuner.set_pass("rgb")
        tuner.select(0)


def test_save_load_and_refused_names(tuner):
    before = [w.position for w in tuner.path.waypoints]
    for name in ("saved.yaml", "saved.csv", "saved.plan"):
        path = tuner.save(name)
        assert path.parent == tuner.workdir.resolve()
        tuner.load(name)
        np.testing.assert_allclose([w.position for w in tuner.path.waypoints], before, atol=1e-6)
    mission = json.loads((tuner.workdir / "saved.plan").read_text())
    assert mission["mission"]["plannedHomePosition"][:2] == list(tuner.home[:2])
    for bad in ("../x.plan", "/tmp/x.plan", "x.txt"):
        with pytest.raises(PlanError):
            tuner.save(bad)
    (tuner.workdir / "broken.csv").write_text("x,y,z,yaw,pitch\n1,2,3,4,5\n1,2,oops,4,5\n")
    with pytest.raises(PlanError, match=r"broken.csv: line 3: column 'z': 'oops'"):
        tuner.load("broken.csv")
    np.testing.assert_allclose([w.position for w in tuner.path.waypoints], before, atol=1e-6)
    tuner.start_label(tuner.starts[0].label)


def test_the_dataset_of_the_path_is_generated_in_the_background(tuner):
    from rastergen.tune.path import Waypoint

    start = list(tuner.path.waypoints)
    with tuner.lock:
        tuner.path.replace_all(start[:3])
    seen = []
    tuner.listeners.job.append(seen.append)
    try:
        out = tuner.start_dataset("bg")
        with pytest.raises(PlanError, match="being generated"):
            tuner.start_dataset("again")
        for bad in ("../up", "a b", "", "x" * 65):
            with pytest.raises(PlanError, match="allowed: 1 to 64 letters"):
                tuner.start_dataset(bad)
        job = tuner.wait_dataset(300)
        assert job.state == "done", job.message
        # another path under the same name: refused, the dataset left as it was
        before = (out / "manifest.jsonl").read_text()
        with tuner.lock:
            tuner.path.replace_all(start[:2])
        tuner.start_dataset("bg")
        again = tuner.wait_dataset(300)
        assert again.state == "failed" and "holds the dataset of another config" in again.message
        assert (out / "manifest.jsonl").read_text() == before
    finally:
        tuner.listeners.job.remove(seen.append)
        with tuner.lock:
            tuner.path.replace_all(start)
    lines = (out / "manifest.jsonl").read_text().splitlines()
    assert len(lines) == 3
    assert 3 in [s.done for s in seen if s.state == "running"]  # progress reached the page
    assert isinstance(start[0], Waypoint)
