"""Waypoint files: CSV and QGroundControl ``.plan`` import, CSV export, malformed files.

References are computed here from first principles (metres per degree of the WGS84
equator, yaw from the heading), not with the module's helpers.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pydantic import TypeAdapter

from rastergen.cameras.poses import PlanError
from rastergen.cameras.waypoints import read_qgc_plan, read_waypoints_csv, write_waypoints_csv
from rastergen.spec.plans import PlanSpec
from rastergen.spec.render import CameraSpec

# the building and camera of test_plans.py
BOUNDS = np.array([[0.0, 0.0, 0.0], [12.0, 7.6, 9.2]])
W, HT = 64, 48
PINHOLE = CameraSpec(sensor=None, hfov_deg=70.0)
PLAN = TypeAdapter(PlanSpec)


# -- CSV ------------------------------------------------------------------------


def test_csv_round_trip(tmp_path, views_of):
    views = (
        views_of({"kind": "uav_survey", "views_per_ring": 5})
        + views_of({"kind": "ground", "views": 6})
        + views_of({"kind": "facade_pass", "facades": ["east"], "overlap": 0.2})
    )
    path = write_waypoints_csv(views, tmp_path / "all.csv")
    back = views_of({"kind": "waypoints", "path": "all.csv"}, base_dir=tmp_path)
    assert len(back) == len(views)
    for a, b in zip(views, back, strict=True):
        np.testing.assert_allclose(b.camera.center, a.camera.center, atol=1e-6)
        np.testing.assert_allclose(b.camera.R, a.camera.R, atol=1e-6)
        np.testing.assert_allclose(b.camera.K, a.camera.K)
    assert path.read_text().splitlines()[0] == "x,y,z,yaw,pitch,roll"


def test_csv_columns_any_order_roll_optional_and_origin(tmp_path, views_of):
    (tmp_path / "w.csv").write_text("pitch,yaw,x,y,z\n-90,0,6,3,20\n\n0,90,6,-5,3\n")
    views = views_of(
        {"kind": "waypoints", "path": "w.csv", "origin": [1.0, 0.0, 0.5]}, base_dir=tmp_path
    )
    np.testing.assert_allclose(views[0].camera.center, [7, 3, 20.5])
    np.testing.assert_allclose(views[0].camera.R[2], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(views[0].camera.R[1], [-1, 0, 0], atol=1e-12)  # image up = +x
    np.testing.assert_allclose(views[1].camera.R[2], [0, 1, 0], atol=1e-12)


def test_read_waypoints_csv_gives_plain_float_waypoints(tmp_path):
    (tmp_path / "w.csv").write_text("x,y,z,yaw,pitch,roll\n1,2,3,4,5,6\n\n-1.5,0,2,90,-90,0\n")
    assert read_waypoints_csv(tmp_path / "w.csv") == [
        {"x": 1.0, "y": 2.0, "z": 3.0, "yaw_deg": 4.0, "pitch_deg": 5.0, "roll_deg": 6.0},
        {"x": -1.5, "y": 0.0, "z": 2.0, "yaw_deg": 90.0, "pitch_deg": -90.0, "roll_deg": 0.0},
    ]
    assert all(type(v) is float for w in read_waypoints_csv(tmp_path / "w.csv") for v in w.values())


# -- QGroundControl .plan -------------------------------------------------------


def qgc_item(command: int, params: list, frame: int = 3) -> dict:
    return {
        "type": "SimpleItem",
        "command": command,
        "params": params,
        "frame": frame,
        "autoContinue": True,
    }


def test_qgc_plan_imports_local_coordinates_and_yaw(tmp_path, views_of):
    lat0, lon0, alt0 = 46.5, 7.25, 510.0
    # WGS84 radii of curvature at lat0 (closed form), at the waypoints' heights (about
    # 520 m above the ellipsoid): metres per degree north and east
    a, e2, h = 6378137.0, 6.69437999014e-3, alt0 + 13.5
    w = math.sqrt(1 - e2 * math.sin(math.radians(lat0)) ** 2)
    per_deg_lat = (a * (1 - e2) / w**3 + h) * math.pi / 180
    per_deg_lon = (a / w + h) * math.cos(math.radians(lat0)) * math.pi / 180
    # east 20 m, south 10 m; then north 30 m and west 5 m
    p1 = (lat0 - 10 / per_deg_lat, lon0 + 20 / per_deg_lon)
    p2 = (lat0 + 30 / per_deg_lat, lon0 - 5 / per_deg_lon)
    mission = {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "geoFence": {},
        "rallyPoints": {},
        "mission": {
            "version": 2,
            "firmwareType": 12,
            "vehicleType": 2,
            "cruiseSpeed": 15,
            "hoverSpeed": 5,
            "plannedHomePosition": [lat0, lon0, alt0],
            "items": [
                qgc_item(22, [0, 0, 0, None, lat0, lon0, 10]),  # takeoff: not a view
                qgc_item(16, [0, 0, 0, 30.0, *p1, 12.0]),  # heading 30 deg east of north
                qgc_item(205, [-25.0, 0, 0, 0, 0, 0, 2]),
                qgc_item(16, [0, 0, 0, None, *p2, alt0 + 15.0], frame=0),
            ],
        },
    }
    (tmp_path / "m.plan").write_text(json.dumps(mission))
    wps = read_qgc_plan(tmp_path / "m.plan", default_pitch_deg=-5.0)
    assert len(wps) == 2
    # a few metres away the tangent plane and the radii agree to well under a mm
    assert (wps[0]["x"], wps[0]["y"], wps[0]["z"]) == pytest.approx((20, -10, 12), abs=1e-3)
    assert wps[0]["yaw_deg"] == pytest.approx(60.0)  # 30 deg clockwise from north
    assert wps[0]["pitch_deg"] == pytest.approx(-25.0)  # from the following gimbal item
    assert (wps[1]["x"], wps[1]["y"], wps[1]["z"]) == pytest.approx((-5, 30, 15), abs=1e-3)
    assert wps[1]["pitch_deg"] == pytest.approx(-25.0)  # the gimbal keeps its pitch
    assert wps[1]["yaw_deg"] == pytest.approx(60.0)  # last, no heading: as the one before
    views = views_of(
        {"kind": "waypoints", "path": "m.plan", "origin": [6.0, 3.8, 0.0]}, base_dir=tmp_path
    )
    np.testing.assert_allclose(views[0].camera.center, [26, -6.2, 12], atol=1e-3)
    yaw, pitch = math.radians(60), math.radians(-25)
    np.testing.assert_allclose(
        views[0].camera.R[2],
        [math.cos(pitch) * math.cos(yaw), math.cos(pitch) * math.sin(yaw), math.sin(pitch)],
        atol=1e-9,
    )


def test_qgc_without_gimbal_uses_default_and_heading_towards_next(tmp_path):
    mission = {
        "mission": {
            "plannedHomePosition": [10.0, 20.0, 0.0],
            "items": [
                qgc_item(16, [0, 0, 0, None, 10.0, 20.0, 30.0]),
                qgc_item(16, [0, 0, 0, None, 10.001, 20.0, 30.0]),
            ],
        }
    }
    (tmp_path / "n.plan").write_text(json.dumps(mission))
    wps = read_qgc_plan(tmp_path / "n.plan", default_pitch_deg=-45.0)
    assert [w["pitch_deg"] for w in wps] == [-45.0, -45.0]
    assert wps[0]["yaw_deg"] == pytest.approx(90.0)  # north, towards the next waypoint


# -- malformed files -------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("x,y,z,yaw\n1,2,3,4\n", r"line 1: header .*missing column\(s\) \['pitch'\]"),
        ("x,y,z,yaw,pitch,speed\n1,2,3,4,5,6\n", r"unknown column\(s\) \['speed'\]"),
        ("x,y,z,yaw,pitch\n30,2,3,4,5\n30,2,abc,4,5\n", r"line 3: column 'z': 'abc'"),
        ("x,y,z,yaw,pitch\n30,2,3,4\n", "line 2: 4 fields; the header has 5"),
        ("x,y,z,yaw,pitch\n30,2,nan,0,0\n", "allowed: a finite number"),
        ("x,y,z,yaw,pitch\n", "no views"),
        ("", "empty file"),
    ],
)
def test_malformed_csv_names_the_problem(tmp_path, text, match, views_of):
    (tmp_path / "bad.csv").write_text(text)
    with pytest.raises(PlanError, match=match) as err:
        views_of({"kind": "waypoints", "path": "bad.csv", "name": "survey1"}, base_dir=tmp_path)
    assert "plan 'survey1'" in str(err.value)
    assert err.value.exit_code == 2


def test_missing_or_malformed_waypoint_files(tmp_path, views_of):
    with pytest.raises(PlanError, match=r"nowhere\.csv: waypoint file not found"):
        views_of({"kind": "waypoints", "path": "nowhere.csv"}, base_dir=tmp_path)
    (tmp_path / "bad.plan").write_text('{"mission": {')
    with pytest.raises(PlanError, match="line 1: malformed JSON"):
        views_of({"kind": "waypoints", "path": "bad.plan"}, base_dir=tmp_path)
    mission = {
        "mission": {
            "plannedHomePosition": [10.0, 20.0, 0.0],
            "items": [qgc_item(16, [0, 0, 0, 0, None, 20.0, 30.0])],
        }
    }
    (tmp_path / "null.plan").write_text(json.dumps(mission))
    with pytest.raises(PlanError, match=r"mission\.items\[0\]: params\[4\.\.6\]"):
        views_of({"kind": "waypoints", "path": "null.plan"}, base_dir=tmp_path)
    (tmp_path / "nohome.plan").write_text(json.dumps({"mission": {"items": []}}))
    with pytest.raises(PlanError, match="plannedHomePosition"):
        views_of({"kind": "waypoints", "path": "nohome.plan"}, base_dir=tmp_path)


def test_geodetic_conversion_about_home_is_exact_both_ways():
    """A kilometre from home the tangent plane is the truth (no equirectangular error of
    centimetres): local -> WGS84 -> local returns the metres to a micrometre, and the
    up axis dips under a level flight by the Earth's curvature (d^2 / 2R)."""
    from rastergen.cameras.waypoints import geodetic_from_local, local_from_geodetic

    home = (19.4326, -99.1332, 2240.0)  # Mexico City
    for p in [(0.0, 0.0, 0.0), (1000.0, -250.0, 80.0), (-30.5, 12.25, 3.0)]:
        back = local_from_geodetic(*geodetic_from_local(*p, home), home)
        assert back == pytest.approx(p, abs=1e-6)
    lat, lon, _ = geodetic_from_local(1000.0, 0.0, 0.0, home)
    _, _, up = local_from_geodetic(lat, lon, home[2], home)  # 1 km east at home's height
    assert up == pytest.approx(-(1000.0**2) / (2 * 6.38e6), rel=0.01)


# -- zoom: a horizontal field of view per waypoint ------------------------------


def _hfov(view) -> float:
    """The horizontal field of view (deg) of a view's camera, from its K."""
    return math.degrees(2 * math.atan((view.camera.width / 2) / view.camera.K[0, 0]))


def test_zoom_inline_csv_and_qgc_give_the_same_cameras(tmp_path, views_of):
    from rastergen.cameras.waypoints import qgc_mission, waypoints_csv

    poses = [(20.0, 3.0, 4.0, 180.0, -10.0, 0.0), (20.0, 6.0, 4.0, 180.0, -5.0, 0.0)]
    zoom = [30.0, 45.0]
    nikon = CameraSpec(sensor="nikon_d3300")
    inline = views_of(
        {"kind": "waypoints", "poses": [[*p, h] for p, h in zip(poses, zoom, strict=True)]},
        camera=nikon,
    )
    (tmp_path / "z.csv").write_text(waypoints_csv(poses, zoom))
    csv_views = views_of({"kind": "waypoints", "path": "z.csv"}, camera=nikon, base_dir=tmp_path)
    mission = qgc_mission(poses, (47.0, 8.0, 400.0), hfov=zoom)
    (tmp_path / "z.plan").write_text(json.dumps(mission))
    qgc_views = views_of({"kind": "waypoints", "path": "z.plan"}, camera=nikon, base_dir=tmp_path)
    for views in (inline, csv_views, qgc_views):
        assert [round(_hfov(v), 6) for v in views] == zoom
        np.testing.assert_allclose(views[1].camera.center, poses[1][:3], atol=1e-6)
    # one SET_CAMERA_ZOOM (531, type 4: horizontal FOV) per change of zoom
    zooms = [i["params"][:2] for i in mission["mission"]["items"] if i["command"] == 531]
    assert zooms == [[4, 30.0], [4, 45.0]]


def test_zoom_outside_the_lens_range_names_the_view_and_the_range(tmp_path, views_of):
    # 18-55 mm; a 4:3 image crops the 23.5 x 15.6 mm sensor to 20.8 mm wide:
    # 2 atan(10.4 / 55) = 21.42 .. 2 atan(10.4 / 18) = 60.04 deg
    nikon = CameraSpec(sensor="nikon_d3300")
    with pytest.raises(PlanError, match=r"view 0 \(poses\[0\]\): hfov: 80 deg .*21.42..60.04"):
        views_of({"kind": "waypoints", "poses": [[20, 3, 4, 180, 0, 0, 80]]}, camera=nikon)
    with pytest.raises(ValueError, match="one of 'path'"):
        PLAN.validate_python({"kind": "waypoints"})
    with pytest.raises(ValueError, match="hfov 200"):
        PLAN.validate_python({"kind": "waypoints", "poses": [[0, 0, 1, 0, 0, 0, 200]]})
    (tmp_path / "bad.csv").write_text("x,y,z,yaw,pitch,hfov\n20,3,4,180,0,0.5\n")
    with pytest.raises(PlanError, match=r"bad.csv: line 2: column 'hfov': 0.5"):
        views_of({"kind": "waypoints", "path": "bad.csv"}, base_dir=tmp_path)
