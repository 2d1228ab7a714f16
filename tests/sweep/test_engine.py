"""``rastergen sweep`` end to end on the testbed building: outputs, determinism with one
and two workers, a SIGKILL'd sweep resumed, infeasible plans and bad input."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from rastergen.cli import main
from rastergen.resources import config_path

pytestmark = pytest.mark.gl

SWEEP = {
    "plan": {"kind": "facade_pass", "facades": ["south", "east"], "standoff_m": 3.0},
    "axes": {"standoff_m": [3.0, 5.0], "overlap": [0.5, 0.75], "sensor": ["dji_phantom3", None]},
    "targets": {"gsd_mm": 20.0},
    "top": 3,
}


def _config(tmp: Path, sweep: dict, name: str = "sweep.yaml") -> Path:
    data = yaml.safe_load(config_path("testing.yaml").read_text(encoding="utf-8"))
    data["sweep"] = sweep
    path = tmp / name
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """The 8-plan sweep, once with one worker."""
    tmp = tmp_path_factory.mktemp("sweep")
    cfg = _config(tmp, SWEEP)
    out = tmp / "one"
    assert main(["sweep", str(cfg), "--out", str(out), "--workers", "1"]) == 0
    return cfg, out


def _rows(out: Path) -> list[dict]:
    import csv

    with open(out / "sweep.csv", newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_a_sweep_writes_its_tables_plans_and_report(swept):
    _, out = swept
    rows = _rows(out)
    assert [r["plan"] for r in rows] == [f"p{i:04d}" for i in range(8)]
    # grid order: the last axis varies fastest
    assert [(r["axis.standoff_m"], r["axis.overlap"], r["axis.sensor"]) for r in rows[:3]] == [
        ("3.0", "0.5", "dji_phantom3"),
        ("3.0", "0.5", ""),
        ("3.0", "0.75", "dji_phantom3"),
    ]
    assert all(r["feasible"] == "true" for r in rows)
    for r in rows:
        assert 0 <= float(r["coverage_gsd"]) <= float(r["coverage_seen"]) <= 1
        assert int(r["images"]) > 0 and float(r["flight_time_s"]) > 0
    # a closer plan sees the facades it flies at a finer GSD
    near, far = rows[0], rows[4]
    assert float(near["gsd_median_mm"]) < float(far["gsd_median_mm"])
    assert float(near["coverage_seen_south"]) > 0.5 and float(near["coverage_seen_east"]) > 0.5
    # more overlap: more images, longer flight, more multi-view coverage
    assert int(rows[2]["images"]) > int(rows[0]["images"])
    assert float(rows[2]["coverage_multi"]) >= float(rows[0]["coverage_multi"])
    import pyarrow.parquet as pq

    table = pq.read_table(out / "sweep.parquet")
    assert table.num_rows == 8 and table.column("plan").to_pylist() == [r["plan"] for r in rows]
    assert table.column("images").type == "int64"
    for r in rows:
        pid = r["plan"]
        for ext in ("yaml", "plan", "csv"):
            assert (out / "plans" / f"{pid}.{ext}").is_file()
    assert len(list((out / "heatmaps").glob("*.png"))) == 3
    assert (out / "pareto.png").stat().st_size > 1000
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "Pareto front" in html and "plotly" in html.lower() and "heatmaps/p" in html


def test_a_plan_file_flies_the_same_views_as_a_survey_and_in_qgroundcontrol(swept, tmp_path):
    """plans/<id>.yaml is a dataset survey; its .plan and .csv read back to its poses."""
    from rastergen.cameras.waypoints import read_qgc_plan, read_waypoints_csv

    cfg, out = swept
    doc = yaml.safe_load((out / "plans" / "p0000.yaml").read_text(encoding="utf-8"))
    csv_poses = read_waypoints_csv(out / "plans" / "p0000.csv")
    qgc_poses = read_qgc_plan(out / "plans" / "p0000.plan")
    assert len(csv_poses) == len(qgc_poses) == int(_rows(out)[0]["images"])
    for a, b in zip(csv_poses, qgc_poses, strict=True):
        for k in ("x", "y", "z", "pitch_deg"):
            assert b[k] == pytest.approx(a[k], abs=1e-6)
        assert (b["yaw_deg"] - a["yaw_deg"] + 180) % 360 - 180 == pytest.approx(0, abs=1e-6)
    data = yaml.safe_load(Path(cfg).read_text(encoding="utf-8"))
    data.pop("sweep")
    data["render"] |= {"camera": doc["camera"], "width": doc["width"], "height": doc["height"]}
    data["dataset"]["surveys"] = [{"plan": doc["plan"]}]
    from rastergen import pipeline
    from rastergen.spec import parse_config

    config = parse_config(data)
    run = pipeline.BuildingRun(config, 0)
    views = run.views[0]
    import numpy as np

    got = np.array([v.camera.center for v in views])
    assert got == pytest.approx(np.array([[p["x"], p["y"], p["z"]] for p in csv_poses]), abs=1e-9)


def test_the_same_sweep_gives_the_same_tables_with_two_workers(swept, tmp_path):
    cfg, one = swept
    two = tmp_path / "two"
    assert main(["sweep", str(cfg), "--out", str(two), "--workers", "2"]) == 0
    assert (two / "sweep.csv").read_bytes() == (one / "sweep.csv").read_bytes()
    for pid in ("p0000", "p0007"):
        a = json.loads((one / "results" / f"{pid}.json").read_text(encoding="utf-8"))
        b = json.loads((two / "results" / f"{pid}.json").read_text(encoding="utf-8"))
        assert a == b
    import pyarrow.parquet as pq

    assert (two / "sweep.parquet").read_bytes() == (one / "sweep.parquet").read_bytes()
    assert pq.read_table(two / "sweep.parquet").num_rows == 8


def test_the_same_sweep_on_ray_gives_the_same_tables(swept, tmp_path):
    """``--ray``: a local Ray instance of two CPUs, a renderer per CPU, plans in tasks."""
    cfg, one = swept
    out = tmp_path / "ray"
    args = ["--ray", "--ray-cpus", "2", "--render-cpus", "1"]
    assert main(["sweep", str(cfg), "--out", str(out), *args]) == 0
    for name in ("sweep.csv", "sweep.parquet"):
        assert (out / name).read_bytes() == (one / name).read_bytes()
    for pid in (f"p{i:04d}" for i in range(8)):
        a = (one / "results" / f"{pid}.json").read_bytes()
        assert (out / "results" / f"{pid}.json").read_bytes() == a


def test_a_killed_sweep_resumes_to_the_same_table(swept, tmp_path):
    cfg, one = swept
    out = tmp_path / "killed"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-m", "rastergen", "sweep", str(cfg), "--out", str(out)]
    proc = subprocess.Popen(
        [*cmd, "--workers", "1"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and proc.poll() is None:
            if len(list((out / "results").glob("p*.json"))) >= 2:
                break
            time.sleep(0.02)
        assert proc.poll() is None, "the sweep ended before it could be killed"
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
    kept = sorted(p.name for p in (out / "results").glob("p*.json"))
    assert 2 <= len(kept) < 8 and not (out / "sweep.csv").exists()
    for p in (out / "results").glob("p*.json"):
        json.loads(p.read_text(encoding="utf-8"))  # no torn result
    # without --resume the folder is refused, with it the sweep completes
    assert main(["sweep", str(cfg), "--out", str(out), "--workers", "1"]) == 2
    assert main(["sweep", str(cfg), "--out", str(out), "--workers", "1", "--resume"]) == 0
    assert (out / "sweep.csv").read_bytes() == (one / "sweep.csv").read_bytes()


def test_a_plan_with_a_view_inside_the_building_is_infeasible_not_an_error(tmp_path, capsys):
    wp = tmp_path / "path.csv"
    wp.write_text("x,y,z,yaw,pitch\n4.0,-6.0,3.0,90,0\n4.0,-5.0,3.0,90,0\n", encoding="utf-8")
    sweep = {
        "plan": {"kind": "waypoints", "path": "path.csv"},
        # the second origin moves the first waypoint into the building
        "axes": {"origin": [[0.0, 0.0, 0.0], [0.0, 7.0, 0.0]], "speed_m_s": [2.0]},
    }
    cfg = _config(tmp_path, sweep)
    out = tmp_path / "out"
    assert main(["sweep", str(cfg), "--out", str(out), "--workers", "1"]) == 0
    ok, bad = _rows(out)
    assert ok["feasible"] == "true" and ok["reason"] == ""
    assert bad["feasible"] == "false" and "inside the building" in bad["reason"]
    assert bad["coverage_gsd"] == "" and not (out / "plans" / "p0001.yaml").exists()
    assert "1 feasible" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"axes": {"stand_off": [3.0]}}, "sweep.axes.stand_off: unknown axis; allowed: "),
        ({"axes": {"standoff_m": [3.0, -1.0]}}, "sweep.axes.standoff_m.1: -1.0"),
        ({"axes": {"standoff_m": [1.0]}}, "min_standoff_m"),
        ({"axes": {"overlap": {"min": 0.2, "max": 0.99, "steps": 3}}}, "sweep.axes.overlap"),
        ({"axes": {"facades": {"min": 0, "max": 1}}}, "a range needs a numeric field"),
        ({"axes": {}}, "sweep.axes"),
        ({"axes": {"standoff_m": []}}, "sweep.axes.standoff_m"),
        ({"targets": {"gsd_mm": 0}}, "sweep.targets.gsd_mm: got 0; must be greater than 0"),
        ({"targets": {"detect_px": -2}}, "sweep.targets.detect_px"),
        ({"axes": {"image_size": [[640, 0]]}}, "sweep.axes.image_size.0"),
        ({"sampling": {"mode": "lhs"}}, "sweep.sampling.samples: missing"),
        ({"axes": {"sensor": ["gopro"]}}, "sweep.axes.sensor.0: 'gopro'"),
        ({"scoring": {"building": 3}}, "sweep.scoring.building: 3; allowed: 0..0"),
    ],
)
def test_bad_sweep_input_exits_2_naming_the_field(tmp_path, capsys, change, message):
    cfg = _config(tmp_path, {**SWEEP, **change})
    assert main(["sweep", str(cfg), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert not (tmp_path / "out").exists()


def test_a_config_without_a_sweep_section_exits_2(tmp_path, capsys):
    assert main(["sweep", str(config_path("testing.yaml")), "--out", str(tmp_path / "o")]) == 2
    assert "sweep: missing" in capsys.readouterr().err
