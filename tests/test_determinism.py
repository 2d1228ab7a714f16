"""Same config and seed, same bytes, in any process (DESIGN.md, Determinism).

Each test runs the real command twice, at the real size of its config, in two fresh
Python processes started at the same time (as a user's shards run) with different
``PYTHONHASHSEED`` values, each into its own folder, and requires every output file
to be byte-identical: labels, depth (PNG and ``.npy``), RGB, normals, previews,
manifest and JSON. The only file left out is a dataset's ``timing.json``, which holds
wall-clock seconds and is documented as not part of the data. The sorted file lists
are compared too, so a file that only one run writes fails the test.

This is the cross-process check that the in-process tests cannot make: an order that
comes from memory addresses, string hashing, set iteration or thread completion is
the same within one process and differs between two. On the old renderer (draw order
from object ids, a depth buffer too coarse for the surfaces that meet at seams, so
that they tied in the depth test), two runs of the quickstart ``generate`` differed
in 13 of its 300 label and depth PNGs.

The FE panel cache of both runs is a temporary folder (``structure.local.cache_dir``),
shared by the two concurrent processes, so the result does not depend on the user's
cache and both processes may analyse, and write, the same panels at the same time.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
QUICKSTART = REPO / "configs" / "quickstart.yaml"
HASH_SEEDS = ("1", "2")
NOT_DATA = {"timing.json"}  # wall-clock seconds of the run (rastergen.generate)
TIMEOUT_S = 900  # a cold panel cache: the FE analyses run in both processes at once


@pytest.fixture(scope="module")
def panel_cache(tmp_path_factory) -> Path:
    """One FE panel cache for the module: both processes of a pair share it."""
    return tmp_path_factory.mktemp("panel-cache")


@pytest.fixture(scope="module")
def quickstart(tmp_path_factory, panel_cache) -> Path:
    """The bundled quickstart config with its panel cache in ``panel_cache``."""
    data = yaml.safe_load(QUICKSTART.read_text(encoding="utf-8"))
    data.setdefault("structure", {}).setdefault("local", {})["cache_dir"] = str(panel_cache)
    path = tmp_path_factory.mktemp("config") / "quickstart.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def run_pair(
    command: list[str], tmp: Path, seeds: tuple[str, ...] = HASH_SEEDS
) -> tuple[Path, ...]:
    """``rastergen <command> --out <tmp>/run<seed>`` in concurrent processes, one per
    ``PYTHONHASHSEED`` of ``seeds``; returns their output folders."""
    procs = []
    for seed in seeds:
        out = tmp / f"run{seed}"
        log = open(tmp / f"run{seed}.log", "w+", encoding="utf-8")  # noqa: SIM115
        env = {**os.environ, "PYTHONHASHSEED": seed}
        proc = subprocess.Popen(
            [sys.executable, "-m", "rastergen", *command, "--out", str(out)],
            cwd=REPO,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            text=True,
        )
        procs.append((seed, out, proc, log))
    failures = []
    try:
        for seed, _, proc, log in procs:
            try:
                rc = proc.wait(timeout=TIMEOUT_S)
            except subprocess.TimeoutExpired:
                proc.kill()
                rc = proc.wait()
            log.seek(0)
            text = log.read()
            if rc != 0:
                failures.append(f"PYTHONHASHSEED={seed}: exit {rc}\n{text[-4000:]}")
    finally:
        for _, _, proc, log in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            log.close()
    assert not failures, f"rastergen {' '.join(command)} failed:\n" + "\n".join(failures)
    return tuple(p[1] for p in procs)


def files_of(folder: Path) -> list[str]:
    return sorted(
        p.relative_to(folder).as_posix()
        for p in folder.rglob("*")
        if p.is_file() and p.relative_to(folder).as_posix() not in NOT_DATA
    )


def describe(a: Path, b: Path) -> str:
    """Where two differing files differ: pixels and values for images and arrays."""
    name = a.name
    try:
        if name.endswith(".png"):
            x = cv2.imread(str(a), cv2.IMREAD_UNCHANGED)
            y = cv2.imread(str(b), cv2.IMREAD_UNCHANGED)
        elif name.endswith(".npy"):
            x, y = np.load(a), np.load(b)
        else:
            return f"{len(a.read_bytes())} vs {len(b.read_bytes())} bytes"
    except Exception as err:  # a torn or unreadable file: say so, the test fails anyway
        return f"unreadable: {err}"
    if x is None or y is None or x.shape != y.shape or x.dtype != y.dtype:
        return "shapes " + str(getattr(x, "shape", None)) + " vs " + str(getattr(y, "shape", None))
    diff = x != y
    if diff.ndim == 3:
        diff = diff.any(axis=2)
    rows, cols = np.nonzero(diff)
    if not len(rows):
        return "same pixels, different bytes (encoding or metadata)"
    at = ", ".join(
        f"(y={r}, x={c}): {x[r, c].tolist()} vs {y[r, c].tolist()}"
        for r, c in zip(rows[:6], cols[:6], strict=True)
    )
    return f"{len(rows)} pixels differ, e.g. {at}"


def assert_same_files(a: Path, b: Path) -> None:
    names = files_of(a)
    assert names, f"{a}: no files written"
    other = files_of(b)
    assert names == other, (
        f"the two runs wrote different files: only in {a.name}: "
        f"{sorted(set(names) - set(other))}, only in {b.name}: {sorted(set(other) - set(names))}"
    )
    differ = [n for n in names if (a / n).read_bytes() != (b / n).read_bytes()]
    assert not differ, f"{len(differ)} of {len(names)} files differ:\n" + "\n".join(
        f"  {n}: {describe(a / n, b / n)}" for n in differ[:40]
    )


def test_generate_quickstart_gives_the_same_bytes_in_two_processes(tmp_path, quickstart):
    """Both processes start on an empty scene cache: one prepares the building while the
    other waits for its entry and reads it; a third run opens it warm, a fourth runs on
    Ray. Made, read after waiting, read warm and sharded: the same bytes."""
    cache = ["--cache-dir", str(tmp_path / "scenes")]
    a, b = run_pair(["generate", str(quickstart), *cache], tmp_path)
    assert_same_files(a, b)
    assert len(list((tmp_path / "scenes").glob("*.rgscene"))) == 1
    (warm,) = run_pair(["generate", str(quickstart), *cache], tmp_path, ("3",))
    assert_same_files(a, warm)
    # sharded on a local Ray instance: shards in tasks of 4 frames on two render workers,
    # results arriving out of frame order; the driver writes the same bytes
    ray = ["--ray", "--ray-cpus", "2", "--render-cpus", "1", "--ray-chunk", "4"]
    (sharded,) = run_pair(["generate", str(quickstart), *cache, *ray], tmp_path, ("4",))
    assert_same_files(a, sharded)
    # the whole dataset is there: 55 frames, each with its label and depth files
    lines = (a / "manifest.jsonl").read_text(encoding="utf-8").splitlines()
    assert len(lines) == 55 and len(list((a / "depth").glob("*.png"))) == 55
    # damage a user can see: components in DS0-DS3, and close-ups near enough that 2 mm
    # cracks are over 3 px wide (GSD = depth / f on the facade they face) and show
    damage = json.loads((a / "buildings" / "b00.json").read_text(encoding="utf-8"))["damage"]
    assert {row["damage_state"] for row in damage} == {0, 1, 2, 3}
    close = [json.loads(x) for x in lines if '"plan":"closeup"' in x]
    assert len(close) == 25
    cracked = 0
    for entry in close:
        depth = cv2.imread(str(a / entry["files"]["depth_mm"]), cv2.IMREAD_UNCHANGED)
        fx = entry["camera"]["K"][0][0]
        assert np.median(depth[depth > 0]) / fx <= 2.0 / 3.0  # mm per px
        cracks = cv2.imread(str(a / entry["files"]["crack"]), cv2.IMREAD_UNCHANGED)
        cracked += bool(cracks.any())
    assert cracked >= 10


def test_render_damaged_quickstart_gives_the_same_bytes_in_two_processes(tmp_path, quickstart):
    cache = ["--cache-dir", str(tmp_path / "scenes")]
    a, b = run_pair(["render", str(quickstart), "--damaged", *cache], tmp_path)
    assert_same_files(a, b)
    (warm,) = run_pair(["render", str(quickstart), "--damaged", *cache], tmp_path, ("3",))
    assert_same_files(a, warm)
    assert cv2.imread(str(a / "frame_instance.png"), cv2.IMREAD_UNCHANGED).shape == (360, 640)


@pytest.mark.parametrize("preset", ["corner-1", "narrow-2", "commercial-3"])
def test_render_preset_gives_the_same_bytes_in_two_processes(tmp_path, preset):
    config = tmp_path / f"{preset}.yaml"
    config.write_text(yaml.safe_dump({"seed": 1, "building": preset}), encoding="utf-8")
    a, b = run_pair(["render", str(config), "--no-cache"], tmp_path)
    assert_same_files(a, b)
