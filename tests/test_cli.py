"""The command line as a user runs it: real processes, real files, exit codes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import trimesh

REPO = Path(__file__).resolve().parent.parent


def run(*args: str, cwd: Path = REPO) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "rastergen", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize(
    "command", [[], ["building"], ["render"], ["analyze"], ["damage"], ["presets"]]
)
def test_help_on_every_command(command):
    out = run(*command, "--help")
    assert out.returncode == 0 and "usage: rastergen" in out.stdout


def test_building_writes_glb_summary_and_preview(tmp_path):
    out = run(
        "building",
        "configs/default.yaml",
        "--out",
        str(tmp_path / "b"),
        "--preview-size",
        "160x120",
    )
    assert out.returncode == 0, out.stderr
    folder = tmp_path / "b"
    assert sorted(p.name for p in folder.iterdir()) == [
        "building.glb",
        "building.yaml",
        "preview.png",
        "summary.json",
    ]
    info = json.loads((folder / "summary.json").read_text())
    assert info["name"] == "corner-1" and info["seed"] == 1
    scene = trimesh.load(folder / "building.glb")
    assert len(scene.geometry) == info["component_total"]
    assert cv2.imread(str(folder / "preview.png")).shape == (120, 160, 3)
    # the resolved config rebuilds the same building
    again = run(
        "building", str(folder / "building.yaml"), "--out", str(tmp_path / "c"), "--no-preview"
    )
    assert again.returncode == 0, again.stderr
    assert (tmp_path / "c" / "building.glb").read_bytes() == (folder / "building.glb").read_bytes()
    assert not list(tmp_path.glob(".*partial"))


BAD = {
    "unknown key": ("building: {stories: 3, balcony: []}\n", "building.balcony"),
    "wrong type": ("building: {stories: three}\n", "building.stories"),
    "out of range": ("building: {stories: 0}\n", "building.stories"),
    "window wider than bay": (
        "building: {bay_widths_x: 3.0, openings: {south: {typical: {width: 3.5}}}}\n",
        "building.openings.south.typical.width",
    ),
    "sill above story": (
        "building: {openings: {north: {typical: {sill: 3.5, height: 1.0}}}}\n",
        "building.openings.north.typical.sill",
    ),
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_bad_input_exits_2_names_the_field_and_writes_nothing(tmp_path, case):
    text, field = BAD[case]
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(text)
    out_dir = tmp_path / "out"
    out = run("building", str(cfg), "--out", str(out_dir))
    assert out.returncode == 2
    assert field in out.stderr
    assert "Traceback" not in out.stderr
    assert not out_dir.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]


def test_bad_input_leaves_an_existing_output_folder_untouched(tmp_path):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    (out_dir / "keep.txt").write_text("earlier result")
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("building: {stories: 0}\n")
    assert run("building", str(cfg), "--out", str(out_dir)).returncode == 2
    assert [p.name for p in out_dir.iterdir()] == ["keep.txt"]
    assert (out_dir / "keep.txt").read_text() == "earlier result"


def test_missing_config_and_bad_flags(tmp_path):
    out = run("building", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o"))
    assert out.returncode == 2 and "file not found" in out.stderr
    out = run(
        "building", "configs/default.yaml", "--out", str(tmp_path / "o"), "--preview-size", "big"
    )
    assert out.returncode == 2 and "WIDTHxHEIGHT" in out.stderr
    assert not (tmp_path / "o").exists()


def test_presets_lists_the_bundled_configs():
    out = run("presets")
    assert out.returncode == 0
    for name in ("corner", "narrow", "commercial", "corner-1", "commercial-4"):
        assert f"  {name}\n" in out.stdout


def test_render_writes_every_pass_and_the_camera(tmp_path):
    out = run(
        "render",
        "configs/default.yaml",
        "--out",
        str(tmp_path / "r"),
        "--width",
        "80",
        "--height",
        "60",
        "--sensor",
        "none",
        "--hfov",
        "70",
    )
    assert out.returncode == 0, out.stderr
    folder = tmp_path / "r"
    names = {p.name for p in folder.iterdir()}
    assert {
        "frame_rgb.png",
        "frame_instance.png",
        "frame_depth_mm.png",
        "frame_depth.npy",
        "frame_component.png",
        "frame_damage.png",
        "frame_camera.json",
        "preview",
    } <= names
    cam = json.loads((folder / "frame_camera.json").read_text())
    assert (cam["width"], cam["height"]) == (80, 60) and cam["backend"] == "raster"
    inst = cv2.imread(str(folder / "frame_instance.png"), cv2.IMREAD_UNCHANGED)
    assert inst.dtype.name == "uint16" and inst.shape == (60, 80) and inst.max() > 0
    rgb = cv2.imread(str(folder / "frame_rgb.png"))
    assert rgb.shape == (60, 80, 3)


def test_render_camera_flags_and_bad_requests(tmp_path):
    out = run(
        "render",
        "configs/default.yaml",
        "--out",
        str(tmp_path / "a"),
        "--width",
        "40",
        "--height",
        "30",
        "--eye",
        "7",
        "-25",
        "6",
        "--target",
        "7",
        "5",
        "6",
        "--passes",
        "depth,instance",
    )
    assert out.returncode == 0, out.stderr
    cam = json.loads((tmp_path / "a" / "frame_camera.json").read_text())
    assert cam["center_world"] == pytest.approx([7, -25, 6])
    assert not (tmp_path / "a" / "frame_rgb.png").exists()
    for flags, needle in (
        (["--passes", "rgb,albedo"], "render.passes.1"),
        (["--width", "0"], "render.width"),
        (["--eye", "0", "-30", "5", "--target", "0", "-60", "40"], "sees no scene geometry"),
        (["--eye", "0", "-30", "5"], "--eye and --target"),
        (["--sensor", "gopro"], "render.camera.sensor"),
    ):
        bad = run("render", "configs/default.yaml", "--out", str(tmp_path / "b"), *flags)
        assert bad.returncode == 2, (flags, bad.stderr)
        assert needle in bad.stderr and "Traceback" not in bad.stderr
        assert not (tmp_path / "b").exists()


TINY_ANALYSIS = """
seed: 4
building: {stories: 2, story_heights: 3.0, bays_x: 1, bay_widths_x: 4.0, bays_y: 1,
           bay_widths_y: 4.0}
structure:
  ground_motion: {source: stochastic, pga_g: 0.1, stochastic: {duration_s: 5.0}}
  local: {mesh_m: 0.3, step_mm: 2.0, grid: 32, cache_dir: CACHE}
"""


def test_analyze_writes_the_response_and_plots(tmp_path):
    cfg = tmp_path / "a.yaml"
    cfg.write_text(TINY_ANALYSIS.replace("CACHE", str(tmp_path / "cache")))
    out = run("analyze", str(cfg), "--out", str(tmp_path / "r"))
    assert out.returncode == 0, out.stderr
    comps = json.loads((tmp_path / "r" / "components.json").read_text())
    assert len(comps["walls"]) == 2 * 4  # 2 stories x 4 facades x 1 bay
    for key, t in comps["types"].items():
        assert t["converged"] and t["drifts"] == [0.00125, 0.0025, 0.0082, 0.015]
        assert (tmp_path / "r" / "fields" / f"{key}.png").is_file()
        fields = np.load(tmp_path / "r" / "fields" / f"{key}.npz")
        assert fields["compression_damage"].shape[0] == 4
    again = run("analyze", str(cfg), "--out", str(tmp_path / "r2"))
    assert again.returncode == 0 and f"({len(comps['types'])} from the cache)" in again.stderr
    resp = json.loads((tmp_path / "r" / "response.json").read_text())
    for d in ("x", "y"):
        r = resp["directions"][d]
        assert len(r["peak_interstory_drift_ratio"]) == 2 and r["converged"]
        assert 0 < r["periods_s"][0] < r["bare_frame_periods_s"][0]  # infill stiffens
    assert resp["ground_motion"]["pga_g"] == pytest.approx(0.1)
    for name in ("ground_motion.png", "drift_and_modes.png", "response.npz"):
        assert (tmp_path / "r" / name).stat().st_size > 1000


@pytest.mark.parametrize(
    ("motion", "needle"),
    [
        ("{pga_g: 0}", "structure.ground_motion.pga_g"),
        ("{source: file, file: missing.AT2}", "missing.AT2"),
        ("{source: record, record: 999}", "record: 999"),
    ],
)
def test_analyze_bad_motion_exits_2(tmp_path, motion, needle):
    cfg = tmp_path / "a.yaml"
    cfg.write_text(f"building: {{stories: 2}}\nstructure: {{ground_motion: {motion}}}\n")
    out = run("analyze", str(cfg), "--out", str(tmp_path / "r"))
    assert out.returncode == 2 and needle in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "r").exists()


def test_damage_writes_the_table_and_figures(tmp_path):
    cfg = tmp_path / "d.yaml"
    cfg.write_text(
        TINY_ANALYSIS.replace("CACHE", str(tmp_path / "cache")) + "damage: {texel_mm: 20}\n"
    )
    out = run("damage", str(cfg), "--out", str(tmp_path / "d"), "--masks")
    assert out.returncode == 0, out.stderr
    table = json.loads((tmp_path / "d" / "damage_table.json").read_text())
    rows = table["components"]
    classes = [r["component"].split("/")[0] for r in rows]
    # 1 x 1 bays, 2 stories: 8 walls, 4 columns and 4 beams per story
    assert classes.count("wall") == 8 and classes.count("column") == 8
    assert classes.count("beam") == 8 and sum(table["state_counts"]) == 24
    for row in rows:
        assert row["damage_state"] in (0, 1, 2, 3)
    for name in ("fragility.png", "parameters.png", "gallery.png", "damage_table.csv"):
        assert (tmp_path / "d" / name).stat().st_size > 500
    masks = sorted((tmp_path / "d" / "masks").glob("*.npz"))
    assert len(masks) == 24
    with np.load(masks[0]) as z:
        assert z["crack"].dtype == bool and z["spall_depth_mm"].dtype == np.float32
        assert not (z["rebar"] & ~z["spall"]).any()


@pytest.mark.gl
def test_render_damaged_shows_the_damage_labels(tmp_path):
    cfg = tmp_path / "d.yaml"
    cfg.write_text(
        TINY_ANALYSIS.replace("CACHE", str(tmp_path / "cache")).replace("pga_g: 0.1", "pga_g: 0.6")
        + "damage: {texel_mm: 20, rebar_probability: [0, 1, 1, 1]}\n"
    )
    out = run(
        "render",
        str(cfg),
        "--out",
        str(tmp_path / "r"),
        "--damaged",
        "--width",
        "96",
        "--height",
        "64",
    )
    assert out.returncode == 0, out.stderr
    damage = cv2.imread(str(tmp_path / "r" / "frame_damage.png"), cv2.IMREAD_UNCHANGED)
    states = cv2.imread(str(tmp_path / "r" / "frame_damage_state.png"), cv2.IMREAD_UNCHANGED)
    assert damage is not None and states is not None
    assert set(np.unique(damage)) <= {0, 1, 2, 3}
    assert (states > 1).any()  # components above DS0 carry their state
