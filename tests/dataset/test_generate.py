"""``rastergen generate``: a tiny dataset on the real renderer, its files and schemas,
interruption and resume, and bad input."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from rastergen.cli import main
from rastergen.dataset.schema import LABELS_SCHEMA, MANIFEST_SCHEMA
from rastergen.labels import SceneClass

pytestmark = pytest.mark.gl

BUILDING = {
    "name": "tiny",
    "stories": 2,
    "story_heights": 3.0,
    "bays_x": 2,
    "bay_widths_x": 4.0,
    "bays_y": 1,
    "bay_widths_y": 4.0,
}


def _config(tmp_path: Path, name="tiny.yaml", views=3, size=(96, 64), **dataset) -> Path:
    data = {
        "seed": 5,
        "building": BUILDING,
        "geometry": {"texel_mm": 20.0},
        "render": {"width": size[0], "height": size[1], "camera": {"far": 2000.0}},
        "dataset": {
            "damaged": False,
            "depth_float": True,
            "surveys": [{"plan": {"kind": "uav_survey", "rings": 1, "views_per_ring": views}}],
            **dataset,
        },
    }
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def _files(folder: Path) -> dict[str, bytes]:
    skip = {"timing.json"}
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name not in skip
    }


def test_a_tiny_generation_writes_a_complete_valid_dataset(tmp_path):
    import jsonschema

    out = tmp_path / "ds"
    assert main(["generate", str(_config(tmp_path)), "--out", str(out)]) == 0
    labels = json.loads((out / "labels.json").read_text())
    jsonschema.validate(labels, LABELS_SCHEMA)
    lines = (out / "manifest.jsonl").read_text().splitlines()
    assert len(lines) == 3
    meta = json.loads((out / "dataset.json").read_text())
    assert meta["frames"] == 3 and meta["buildings"] == ["b00"]
    assert json.loads((out / "split.json").read_text()) == {"train": ["b00"], "test": []}
    assert (out / "buildings" / "b00.json").is_file()
    assert (out / "previews" / "contact_b00.jpg").is_file()
    seen_scene = set()
    for line in lines:
        entry = json.loads(line)
        jsonschema.validate(entry, MANIFEST_SCHEMA)
        for f in entry["files"].values():
            assert (out / f).is_file()
        # label values only from labels.json
        for name in ("component_class", "component", "damage_state", "damage", "scene"):
            img = cv2.imread(str(out / entry["files"][name]), cv2.IMREAD_UNCHANGED)
            allowed = {lab["id"] for lab in labels[name]["labels"]}
            assert set(np.unique(img).tolist()) <= allowed, name
        scene = cv2.imread(str(out / entry["files"]["scene"]), cv2.IMREAD_UNCHANGED)
        seen_scene |= set(np.unique(scene).tolist())
        # depth agrees with the camera pose: ground and road pixels back-project onto the
        # ground, building pixels into the building's box
        depth = np.load(out / entry["files"]["depth"])
        mm = cv2.imread(str(out / entry["files"]["depth_mm"]), cv2.IMREAD_UNCHANGED)
        near = (depth > 0) & (depth < 65.5)
        assert np.abs(mm[near].astype(float) - np.round(depth[near] * 1000)).max() <= 1
        assert (mm[depth >= 65.535] == 65535).all() and (mm[depth == 0] == 0).all()
        cam = entry["camera"]
        K, R, t = (np.array(cam[k]) for k in ("K", "R_world_to_camera", "t_world_to_camera"))
        vv, uu = np.nonzero(depth > 0)
        z = depth[vv, uu]
        rays = np.linalg.inv(K) @ np.stack([uu, vv, np.ones_like(uu)]).astype(float)
        world = (R.T @ (rays * z - t[:, None])).T
        curb = meta["config"]["scene"]["city"]["curb_height"]  # roads lie a curb down
        road = scene[vv, uu] == int(SceneClass.ROAD)
        assert road.any() and np.abs(world[road, 2] + curb).max() < 0.02
        ground = scene[vv, uu] == int(SceneClass.GROUND)
        assert np.abs(world[ground, 2]).max(initial=0) < 0.02
        bld = scene[vv, uu] == int(SceneClass.BUILDING)
        b = json.loads((out / "buildings" / "b00.json").read_text())
        assert bld.any() and b["id"] == "b00"
        assert (world[bld, 2] > -0.05).all() and (world[bld, 2] < 6.0 + 1.5).all()
    assert {int(SceneClass.BUILDING), int(SceneClass.ROAD)} <= seen_scene


def _run(args, **kw):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "rastergen", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        **kw,
    )


def test_a_killed_run_resumes_to_the_same_files(tmp_path):
    cfg = _config(tmp_path, views=16, size=(320, 240))
    ref = tmp_path / "ref"
    assert main(["generate", str(cfg), "--out", str(ref)]) == 0
    out = tmp_path / "killed"
    proc = _run(["generate", str(cfg), "--out", str(out)])
    manifest = out / "manifest.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if manifest.is_file() and manifest.read_text().count("\n") >= 2:
            break
        time.sleep(0.002)
    assert proc.poll() is None, "the run ended before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    made = manifest.read_text().count("\n")
    assert 2 <= made < 16
    # without --resume the folder is refused, and left as it was
    before = _files(out)
    assert main(["generate", str(cfg), "--out", str(out)]) == 2
    assert _files(out) == before
    # a file the kill tore mid-write, under its temporary name
    (out / "images" / ".b00_uav_survey_0009.png.tmp999.png").write_bytes(b"torn")
    assert main(["generate", str(cfg), "--out", str(out), "--resume"]) == 0
    got, want = _files(out), _files(ref)
    assert got.keys() == want.keys()
    for name in want:
        assert got[name] == want[name], name  # labels, images, manifest: bit-identical


def test_a_writer_slower_than_the_renderer_blocks_it_and_changes_no_file(tmp_path, monkeypatch):
    import rastergen.generate as gen
    from rastergen.render.raster import RasterRenderer

    cfg = _config(tmp_path, views=8)
    ref = tmp_path / "ref"
    assert main(["generate", str(cfg), "--out", str(ref), "--write-threads", "1"]) == 0
    counts = {"rendered": 0, "written": 0, "most_waiting": 0}
    lock = threading.Lock()
    render, write = RasterRenderer.render, gen.write_frame_files

    def counted_render(self, *args, **kw):
        with lock:  # frames rendered and not yet written: held in memory
            counts["most_waiting"] = max(
                counts["most_waiting"], counts["rendered"] - counts["written"]
            )
            counts["rendered"] += 1
        return render(self, *args, **kw)

    def slow_write(*args, **kw):
        time.sleep(0.4)  # a disk far slower than the renderer
        files = write(*args, **kw)
        with lock:
            counts["written"] += 1
        return files

    monkeypatch.setattr(RasterRenderer, "render", counted_render)
    monkeypatch.setattr(gen, "write_frame_files", slow_write)
    out = tmp_path / "slow"
    args = ["generate", str(cfg), "--out", str(out), "--write-threads", "2", "--write-queue", "3"]
    assert main(args) == 0
    assert counts["rendered"] == counts["written"] == 8
    assert counts["most_waiting"] == 3  # the renderer waited at the queue's depth
    got, want = _files(out), _files(ref)
    assert got.keys() == want.keys()
    for name in want:  # threads and queue change no byte, the manifest's order included
        assert got[name] == want[name], name


def test_packed_labels_hold_the_same_labels_in_one_file(tmp_path):
    import jsonschema
    from PIL import Image

    from rastergen.dataset.folder import PACKED, read_labels, read_manifest

    one, packed = tmp_path / "one", tmp_path / "packed"
    assert main(["generate", str(_config(tmp_path)), "--out", str(one)]) == 0
    cfg = _config(tmp_path, "packed.yaml", pack_labels=True)
    assert main(["generate", str(cfg), "--out", str(packed)]) == 0
    for a, b in zip(read_manifest(one).values(), read_manifest(packed).values(), strict=True):
        jsonschema.validate(b, MANIFEST_SCHEMA)
        assert {"component", "crack", "damage_state"}.isdisjoint(b["files"])
        assert b["files"]["packed"] == f"labels/packed/{b['frame']}.png"
        want, got = read_labels(one, a), read_labels(packed, b)
        assert want.keys() == got.keys() and len(want) == 9
        for name in want:
            assert got[name].dtype == want[name].dtype, name
            assert np.array_equal(got[name], want[name]), name
        # as documented: R, G, B, A = PACKED, read here by Pillow (RGBA order)
        rgba = np.asarray(Image.open(packed / b["files"]["packed"]))
        for c, name in enumerate(PACKED):
            assert np.array_equal(rgba[..., c], want[name]), name
        assert len(np.unique(want["scene"])) > 1 and len(np.unique(want["component_class"])) > 1


def test_waypoints_exported_from_a_survey_fly_the_same_poses(tmp_path):
    from rastergen.cameras.waypoints import read_waypoints_csv

    out = tmp_path / "a"
    assert main(["generate", str(_config(tmp_path)), "--out", str(out)]) == 0
    entries = [json.loads(x) for x in (out / "manifest.jsonl").read_text().splitlines()]
    rows = ["x,y,z,yaw,pitch,roll"]
    for e in entries:
        p = e["pose"]
        rows.append(
            ",".join(repr(p[k]) for k in ("x", "y", "z", "yaw_deg", "pitch_deg", "roll_deg"))
        )
    (tmp_path / "route.csv").write_text("\n".join(rows) + "\n")
    assert len(read_waypoints_csv(tmp_path / "route.csv")) == 3
    cfg = _config(
        tmp_path, "route.yaml", surveys=[{"plan": {"kind": "waypoints", "path": "route.csv"}}]
    )
    out2 = tmp_path / "b"
    assert main(["generate", str(cfg), "--out", str(out2)]) == 0
    again = [json.loads(x) for x in (out2 / "manifest.jsonl").read_text().splitlines()]
    for e1, e2 in zip(entries, again, strict=True):
        for key in ("R_world_to_camera", "t_world_to_camera"):
            assert np.allclose(e1["camera"][key], e2["camera"][key], atol=1e-6)


def test_bad_input_exits_2_and_leaves_the_folder_alone(tmp_path, capsys):
    out = tmp_path / "ds"
    missing = _config(
        tmp_path, "m.yaml", surveys=[{"plan": {"kind": "waypoints", "path": "nope.csv"}}]
    )
    assert main(["generate", str(missing), "--out", str(out)]) == 2
    assert "nope.csv" in capsys.readouterr().err and not out.exists()
    inside = tmp_path / "inside.csv"
    inside.write_text("x,y,z,yaw,pitch\n4.0,2.0,3.0,0,0\n")
    bad = _config(
        tmp_path, "i.yaml", surveys=[{"plan": {"kind": "waypoints", "path": "inside.csv"}}]
    )
    assert main(["generate", str(bad), "--out", str(out)]) == 2
    assert "inside" in capsys.readouterr().err and not out.exists()
    # another config's dataset: refused unless --force
    assert main(["generate", str(_config(tmp_path)), "--out", str(out)]) == 0
    before = _files(out)
    other = _config(tmp_path, "other.yaml", views=2)
    assert main(["generate", str(other), "--out", str(out), "--resume"]) == 2
    assert "another config" in capsys.readouterr().err
    assert _files(out) == before
    assert main(["generate", str(other), "--out", str(out), "--force"]) == 0
    assert len((out / "manifest.jsonl").read_text().splitlines()) == 2
    # a folder that is not a dataset is never written into
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "notes.txt").write_text("mine")
    assert main(["generate", str(other), "--out", str(junk), "--force"]) == 2
    assert [p.name for p in junk.iterdir()] == ["notes.txt"]


def test_plan_errors_name_the_field_as_written(tmp_path, capsys):
    cfg = _config(tmp_path, "s.yaml", surveys=[{"plan": {"kind": "uav_survey", "standoff_m": -3}}])
    assert main(["generate", str(cfg), "--out", str(tmp_path / "o")]) == 2
    assert "dataset.surveys.0.plan.standoff_m: got -3" in capsys.readouterr().err
    cfg = _config(tmp_path, "k.yaml", surveys=[{"plan": {"kind": "orbit"}}])
    assert main(["generate", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "dataset.surveys.0.plan" in err and "'uav_survey'" in err
    assert not (tmp_path / "o").exists()
