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
        ".rastergen-output.json",  # which command wrote the folder (it may replace it)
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


def test_opensees_worker_output_only_in_the_verbose_log(tmp_path):
    cfg = tmp_path / "a.yaml"
    short = TINY_ANALYSIS.replace("duration_s: 5.0", "duration_s: 2.0")
    cfg.write_text(short.replace("CACHE", str(tmp_path / "cache")))
    quiet = run("analyze", str(cfg), "--out", str(tmp_path / "q"), "--no-local")
    assert quiet.returncode == 0, quiet.stderr
    assert "Terminating" not in quiet.stdout + quiet.stderr
    assert "global analysis: 2/2 direction" in quiet.stderr  # progress as log lines
    loud = run("--verbose", "analyze", str(cfg), "--out", str(tmp_path / "v"), "--no-local")
    assert loud.returncode == 0, loud.stderr
    assert "Process 0 Terminating" in loud.stderr
    chatter = [s for s in loud.stderr.splitlines() if "Terminating" in s]
    assert all(s.startswith("rastergen: [rastergen.structure.worker] ") for s in chatter)


# Re-running a command into its own output folder, and refusing any other folder

TINY_ALL = (
    TINY_ANALYSIS.replace("duration_s: 5.0", "duration_s: 2.0")
    + """
geometry: {texel_mm: 50.0}
damage: {texel_mm: 20}
render: {width: 48, height: 32, camera: {far: 2000.0}}
scene: {city: {enabled: false}}
dataset:
  damaged: false
  surveys: [{plan: {kind: uav_survey, rings: 1, views_per_ring: 2}}]
"""
)
COMMANDS = ["building", "render", "analyze", "damage", "generate"]
# each command with all its files, and with fewer: which of the first's files the second keeps
VARIANTS = {
    "building": (["--preview-size", "32x24"], ["--no-preview"], lambda k: k != "preview.png"),
    "render": (
        [],
        ["--passes", "rgb,depth"],
        lambda k: (
            k == "preview"
            or k.startswith(("frame_rgb", "frame_depth", "frame_camera"))
            or k.startswith("preview/frame_depth")
        ),
    ),
    "analyze": ([], ["--no-local"], lambda k: k != "components.json" and k[:6] != "fields"),
    "damage": (["--masks"], [], lambda k: not k.startswith("masks")),
}
VOLATILE = {"summary.json", "timing.json"}  # hold run times
MARKER = ".rastergen-output.json"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One small config for every command; FE panels cached across this module's tests."""
    folder = tmp_path_factory.mktemp("tiny")
    cfg = folder / "tiny.yaml"
    cfg.write_text(TINY_ALL.replace("CACHE", str(folder / "cache")))
    return cfg


def _main(command: str, config: Path, out: Path, *flags: str) -> int:
    from rastergen.cli import main

    return main([command, str(config), "--out", str(out), *flags])


def _snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every entry under ``folder``, hidden ones included: path -> bytes (None: folder)."""
    return {
        p.relative_to(folder).as_posix(): (p.read_bytes() if p.is_file() else None)
        for p in sorted(folder.rglob("*"))
    }


def _comparable(name: str, data: bytes | None) -> object:
    """A file's bytes, without what differs between two runs of the same command."""
    if Path(name).name in VOLATILE:
        return None
    if name == "components.json" and data is not None:  # says which panels were cached
        info = json.loads(data)
        for t in info["types"].values():
            t.pop("cached", None)
            t.pop("seconds", None)
        return info
    return data


def _same_output(a: dict[str, bytes | None], b: dict[str, bytes | None]) -> None:
    assert sorted(a) == sorted(b)
    assert [k for k in a if _comparable(k, a[k]) != _comparable(k, b[k])] == []


def _hidden(parent: Path) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


@pytest.mark.parametrize(
    "command",
    [
        pytest.param("building", marks=pytest.mark.gl),
        pytest.param("render", marks=pytest.mark.gl),
        "analyze",
        "damage",
    ],
)
def test_a_second_run_replaces_the_first_runs_output_whole(
    tmp_path: Path, tiny: Path, command: str
) -> None:
    full, fewer, kept = VARIANTS[command]
    out = tmp_path / "out"

    def run_into_out(flags: list[str]) -> dict[str, bytes | None]:
        assert _main(command, tiny, out, *flags) == 0
        made = _snapshot(out)
        listed = json.loads(made.pop(MARKER) or b"")["entries"]
        assert listed == sorted(made)  # the marker lists exactly what is there
        assert _hidden(tmp_path) == []
        return made

    first = run_into_out(full)
    _same_output(run_into_out(full), first)  # the same run again (the issue's case)
    fewer_files = run_into_out(fewer)
    _same_output(fewer_files, {k: v for k, v in first.items() if kept(k)})
    assert len(fewer_files) < len(first)
    _same_output(run_into_out(full), first)  # and back


@pytest.mark.gl
def test_generate_twice_refuses_then_resumes_then_forces(
    tmp_path: Path, tiny: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "ds"
    assert _main("generate", tiny, out) == 0
    made = _snapshot(out)
    capsys.readouterr()
    assert _main("generate", tiny, out) == 2
    err = capsys.readouterr().err
    assert str(out) in err and "--resume" in err and "Traceback" not in err
    assert _snapshot(out) == made
    assert _main("generate", tiny, out, "--resume") == 0
    _same_output(_snapshot(out), made)
    assert _main("generate", tiny, out, "--force") == 0
    _same_output(_snapshot(out), made)
    assert _hidden(tmp_path) == []


@pytest.mark.parametrize("command", COMMANDS)
def test_a_folder_with_a_users_files_is_refused_and_left_byte_for_byte(
    tmp_path: Path, tiny: Path, command: str, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    (out / "sub").mkdir(parents=True)
    (out / "notes.txt").write_text("mine")
    (out / "sub" / "x.bin").write_bytes(bytes(range(256)))
    made = _snapshot(out)
    assert _main(command, tiny, out) == 2
    err = capsys.readouterr().err
    assert str(out) in err and "Traceback" not in err
    assert _snapshot(out) == made and _hidden(tmp_path) == []


@pytest.fixture(scope="module")
def outputs(tmp_path_factory: pytest.TempPathFactory, tiny: Path) -> dict[str, Path]:
    """One output folder of every command (small variants)."""
    folder = tmp_path_factory.mktemp("outputs")
    flags = {"building": ["--no-preview"], "render": ["--passes", "depth"]}
    for command in COMMANDS:
        assert _main(command, tiny, folder / command, *flags.get(command, [])) == 0
    return {command: folder / command for command in COMMANDS}


@pytest.mark.gl
@pytest.mark.parametrize(
    ("owner", "intruder"), [(a, b) for a in COMMANDS for b in COMMANDS if a != b]
)
def test_a_command_refuses_another_commands_folder(
    tmp_path: Path,
    tiny: Path,
    outputs: dict[str, Path],
    owner: str,
    intruder: str,
    capsys: pytest.CaptureFixture[str],
) -> None:
    import shutil

    out = tmp_path / "out"
    shutil.copytree(outputs[owner], out)
    made = _snapshot(out)
    capsys.readouterr()
    assert _main(intruder, tiny, out) == 2
    err = capsys.readouterr().err
    if intruder == "generate":
        needle = "holds no rastergen dataset"
    elif owner == "generate":
        needle = "holds a dataset of 'rastergen generate'"
    else:
        needle = f"holds the output of 'rastergen {owner}'"
    assert str(out) in err and needle in err and "Traceback" not in err
    assert _snapshot(out) == made and _hidden(tmp_path) == []


@pytest.mark.gl
def test_rerunning_render_as_in_the_issue(tmp_path: Path) -> None:
    """The issue's report: the same render twice (its preview/ folder exists both times)."""
    for _ in range(2):
        out = run(
            "render",
            str(REPO / "configs" / "quickstart.yaml"),
            "--width",
            "64",
            "--height",
            "48",
            "--out",
            "R",
            cwd=tmp_path,
        )
        assert out.returncode == 0 and "Traceback" not in out.stderr, out.stderr
    assert (tmp_path / "R" / MARKER).is_file() and (tmp_path / "R" / "preview").is_dir()
    assert _hidden(tmp_path) == []
