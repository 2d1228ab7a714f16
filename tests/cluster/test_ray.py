"""``generate --ray`` on a local Ray instance (``ray.init(num_cpus=2)``): the same bytes
as one process from a cold cache (FE panels, prepared scenes and frames as Ray tasks),
a worker SIGKILL'd mid-shard, resuming, the extra missing, an address that does not
answer, and the shared-folder probe. The real-size comparison (the quickstart) is in
``tests/test_determinism.py``."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from rastergen.cli import main
from rastergen.cluster.session import probe

pytestmark = pytest.mark.gl

REPO = Path(__file__).resolve().parents[2]
BUILDING = {
    "stories": 2,
    "story_heights": 3.0,
    "bays_x": 2,
    "bay_widths_x": 4.0,
    "bays_y": 1,
    "bay_widths_y": 4.0,
}
NOT_DATA = {"timing.json"}


def _config(tmp: Path, size=(96, 64)) -> Path:
    """Two damaged buildings (they share FE panel types), a UAV survey of both and a
    ground survey of the second: three shards."""
    names = []
    for name, extra in (("one", {}), ("two", {"bays_x": 3, "bay_widths_x": 3.5})):
        (tmp / f"{name}.yaml").write_text(yaml.safe_dump({"name": name, **BUILDING, **extra}))
        names.append(f"{name}.yaml")
    data = {
        "seed": 7,
        "structure": {
            "ground_motion": {
                "source": "stochastic",
                "pga_g": 0.8,
                "stochastic": {"duration_s": 4.0, "dt_s": 0.02, "rise_s": 0.5, "strong_s": 2.0},
            },
            "local": {"mesh_m": 0.5, "step_mm": 4.0, "grid": 32},
        },
        "damage": {"texel_mm": 12.0},
        "geometry": {"texel_mm": 12.0},
        "render": {
            "width": size[0],
            "height": size[1],
            "ambient_occlusion": False,
            "camera": {"hfov_deg": 60, "far": 500},
        },
        "dataset": {
            "buildings": names,
            "surveys": [
                {"plan": {"kind": "uav_survey", "rings": 1, "views_per_ring": 5, "standoff_m": 8}},
                {"plan": {"kind": "ground", "views": 3}, "buildings": [1]},
            ],
        },
    }
    path = tmp / "city.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _files(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name not in NOT_DATA
    }


def _caches(tmp: Path, name: str, monkeypatch) -> list[str]:
    """A cold scene cache and FE panel cache of this run's own."""
    monkeypatch.setenv("RASTERGEN_PANEL_CACHE_DIR", str(tmp / f"{name}-panels"))
    return ["--cache-dir", str(tmp / f"{name}-scenes")]


def _warm(single: Path, monkeypatch) -> list[str]:
    """The caches the reference run filled (its scenes and panels)."""
    return _caches(single.parent, "single", monkeypatch)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny city generated in one process, from cold caches."""
    tmp = tmp_path_factory.mktemp("ray")
    cfg = _config(tmp)
    with pytest.MonkeyPatch.context() as mp:
        cache = _caches(tmp, "single", mp)
        assert main(["generate", str(cfg), "--out", str(tmp / "single"), *cache]) == 0
    return cfg, tmp / "single"


def test_ray_generation_from_cold_caches_equals_one_process_byte_for_byte(
    reference, tmp_path, monkeypatch
):
    cfg, single = reference
    out = tmp_path / "ray"
    cache = _caches(tmp_path, "ray", monkeypatch)
    # two CPUs; one-frame tasks, so that results come back out of frame order
    args = ["--ray", "--ray-cpus", "2", "--render-cpus", "1", "--ray-chunk", "1"]
    assert main(["generate", str(cfg), "--out", str(out), *cache, *args]) == 0
    want = _files(single)
    assert len([f for f in want if f.startswith("images/")]) == 13
    assert _files(out) == want
    # the Ray run analysed the panels and prepared both scenes in its own caches
    assert len(list((tmp_path / "ray-scenes").glob("*.rgscene"))) == 2
    assert list((tmp_path / "ray-panels").glob("panel-*.npz"))


def _ray_frames_workers() -> list[int]:
    """PIDs of the Ray workers running a render task now (Ray titles a worker process
    ``ray::<task>`` while it runs one)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmd = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if cmd.startswith(b"ray::frames_task"):
                pids.append(int(entry.name))
    return pids


def _scratch_files(pid: int) -> int:
    """Frame files a worker has written into its scratch folder so far."""
    root = Path("/dev/shm/rastergen-ray")
    if not root.is_dir():
        return 0
    return sum(1 for d in root.glob(f"w{pid}-*") for _ in d.rglob("*.png"))


def test_a_worker_killed_mid_shard_is_retried_and_the_dataset_is_the_same(
    reference, tmp_path, monkeypatch
):
    """A render task's worker is SIGKILL'd once it has written part of its shard: Ray
    runs the task again elsewhere, and no file of the killed attempt reaches the
    dataset (the driver writes every file)."""
    cfg, single = reference
    out = tmp_path / "killed"
    cache = _warm(single, monkeypatch)
    killed: list[int] = []
    stop = threading.Event()

    def killer() -> None:
        while not stop.is_set() and not killed:
            for pid in _ray_frames_workers():
                if _scratch_files(pid) >= 3:  # mid-shard: some frames written, not all
                    os.kill(pid, signal.SIGKILL)
                    killed.append(pid)
                    break
            time.sleep(0.005)

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    try:
        # whole shards per task (at most 16 frames): the kill lands inside one
        args = ["--ray", "--ray-cpus", "2", "--render-cpus", "2"]
        assert main(["generate", str(cfg), "--out", str(out), *cache, *args]) == 0
    finally:
        stop.set()
        thread.join()
    assert killed, "no render task was caught mid-shard"
    assert _files(out) == _files(single)
    assert not [p for p in out.rglob("*") if ".tmp" in p.name]


def test_a_ray_run_resumes_a_single_process_one(reference, tmp_path, monkeypatch):
    """Half a dataset made in one process (its manifest cut after 6 frames, their files
    kept), completed with --ray --resume: the same bytes."""
    cfg, single = reference
    out = tmp_path / "resumed"
    cache = _warm(single, monkeypatch)
    assert main(["generate", str(cfg), "--out", str(out), *cache]) == 0
    manifest = out / "manifest.jsonl"
    lines = manifest.read_text(encoding="utf-8").splitlines(keepends=True)
    manifest.write_text("".join(lines[:6]) + lines[6][:40], encoding="utf-8")  # torn line
    # one CPU: render tasks default to what a node has (1), not 2 (never schedulable)
    args = ["--resume", "--ray", "--ray-cpus", "1", "--ray-chunk", "2"]
    assert main(["generate", str(cfg), "--out", str(out), *cache, *args]) == 0
    assert _files(out) == _files(single)


def test_without_ray_installed_ray_exits_3_naming_the_extra(reference, tmp_path):
    cfg, _ = reference
    out = tmp_path / "out"
    code = (
        "import sys; sys.modules['ray'] = None\n"  # import ray raises ImportError
        "from rastergen.cli import main\n"
        f"sys.exit(main(['generate', {str(cfg)!r}, '--out', {str(out)!r}, '--ray']))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 3, proc.stderr
    assert "rastergen[ray]" in proc.stderr and "Traceback" not in proc.stderr
    assert not out.exists()


def test_an_unreachable_ray_address_exits_3_naming_it_and_writes_nothing(
    reference, tmp_path, capsys
):
    cfg, _ = reference
    out = tmp_path / "out"
    # port 9 (discard) on this machine: nothing listens there
    assert main(["generate", str(cfg), "--out", str(out), "--ray", "127.0.0.1:9"]) == 3
    err = capsys.readouterr().err
    assert "--ray 127.0.0.1:9" in err and "no Ray cluster answers" in err
    assert not out.exists()
    assert main(["generate", str(cfg), "--out", str(out), "--ray", "not an address"]) == 2
    assert "--ray: 'not an address'" in capsys.readouterr().err


def test_ray_with_no_cache_or_render_tasks_larger_than_a_node_exits_2(reference, tmp_path, capsys):
    cfg, _ = reference
    out = tmp_path / "o"
    assert main(["generate", str(cfg), "--out", str(out), "--ray", "--no-cache"]) == 2
    assert "--no-cache" in capsys.readouterr().err
    args = ["--ray", "--ray-cpus", "1", "--render-cpus", "2"]
    assert main(["generate", str(cfg), "--out", str(out), *args]) == 2
    assert "--render-cpus: 2; allowed: at most 1" in capsys.readouterr().err
    assert not out.exists()


def test_the_shared_folder_probe_names_a_folder_that_a_node_does_not_see(tmp_path):
    seen, unseen, other = tmp_path / "seen", tmp_path / "unseen", tmp_path / "other"
    for d in (seen, unseen, other):
        d.mkdir()
    (seen / ".rastergen-probe-abc").write_text("abc")
    (other / ".rastergen-probe-abc").write_text("another run's token")
    assert probe([str(seen), str(unseen), str(other)], "abc") == [str(unseen), str(other)]


def test_an_error_inside_a_task_exits_as_it_does_without_ray(reference, tmp_path, capsys):
    """A survey whose waypoint file is missing fails in the views tasks on the
    workers: the same message and exit status as in one process, nothing written."""
    cfg, _ = reference
    data = yaml.safe_load(cfg.read_text())
    data["dataset"]["surveys"].append({"plan": {"kind": "waypoints", "path": "missing.csv"}})
    bad = cfg.parent / "bad.yaml"  # beside the buildings it names
    bad.write_text(yaml.safe_dump(data, sort_keys=False))
    code = main(["generate", str(bad), "--out", str(tmp_path / "one")])
    plain = capsys.readouterr().err
    args = ["--ray", "--ray-cpus", "2"]
    assert main(["generate", str(bad), "--out", str(tmp_path / "ray"), *args]) == code == 2
    on_ray = capsys.readouterr().err
    assert "missing.csv" in plain
    assert on_ray.splitlines()[-3:] == plain.splitlines()[-3:]
    assert not (tmp_path / "ray").exists() or not any((tmp_path / "ray").iterdir())
