"""The prepared-scene cache: keys follow the scene's inputs and nothing else; a bad
entry is reported and made again; concurrent makers leave one good entry; the size
cap evicts the least recently used; an unwritable folder is named."""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rastergen.errors import EnvironmentProblem
from rastergen.spec import RunConfig
from rastergen.store.cache import SUFFIX, SceneCache, model_revision, scene_key

BASE = {
    "seed": 3,
    "building": {"name": "k", "stories": 2, "bays_x": 2, "bays_y": 1},
    "render": {"width": 320, "height": 240},
    "dataset": {"surveys": [{"plan": {"kind": "uav_survey", "rings": 1}}]},
}


def _key(**changes) -> str:
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in BASE.items()}
    revision = changes.pop("revision", "r1")
    for path, value in changes.items():
        node = data
        *parents, leaf = path.split("__")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    config = RunConfig.model_validate(data)
    return scene_key(config, 0, True, True, Path("."), revision=revision)


def test_the_key_follows_every_input_of_the_scene_and_nothing_else():
    base = _key()
    assert _key() == base  # stable
    changed = {
        "a building field": _key(building__stories=3),
        "a damage parameter": _key(damage__texel_mm=10.0),
        "the ground motion": _key(structure__ground_motion={"pga_g": 0.3}),
        "the seed": _key(seed=4),
        "the city": _key(scene__city={"enabled": False}),
        "the model revision": _key(revision="r2"),
    }
    for what, key in changed.items():
        assert key != base, what
    assert len(set(changed.values())) == len(changed)
    unchanged = {
        "the image size": _key(render__width=640),
        "the camera": _key(render__camera={"hfov_deg": 40.0}),
        "the surveys": _key(dataset__surveys=[{"plan": {"kind": "ground", "views": 3}}]),
        "the panel cache folder": _key(structure__local={"cache_dir": "/elsewhere"}),
    }
    for what, key in unchanged.items():
        assert key == base, what
    config = RunConfig.model_validate(BASE)
    keys = {
        scene_key(config, k, d, c, Path("."), "r1") for k in (0, 1) for d in (0, 1) for c in (0, 1)
    }
    assert len(keys) == 8  # building index, damaged, in its city
    # buildings listed in the dataset section: each one's spec, not only its index
    listed = {k: v for k, v in BASE.items() if k != "building"}
    surveys = [{"plan": {"kind": "ground", "views": 3}}]

    def listing(*stories: int) -> str:
        specs = [{"name": f"b{s}", "stories": s, "bays_x": 2, "bays_y": 1} for s in stories]
        data = {**listed, "dataset": {"buildings": specs, "surveys": surveys}}
        return scene_key(RunConfig.model_validate(data), 0, True, True, Path("."), "r1")

    assert listing(2, 3) == listing(2, 4)  # building 0 is the same
    assert listing(2) != listing(3)
    assert len(model_revision()) == 16 and model_revision() == model_revision()


CONFTEST = Path(__file__).with_name("conftest.py")
# a process that prepares the tiny scene into a cache, counting each time it makes it
CHILD = """
import os, sys, time
from pathlib import Path
import runpy
from rastergen.store.cache import SceneCache
tiny = runpy.run_path(sys.argv[1])["tiny_prepared"]
root, log, out = (Path(a) for a in sys.argv[2:5])
def make():
    with open(log, "a") as fh:
        fh.write(f"{os.getpid()}\\n")
    time.sleep(0.5)  # long enough for the other process to ask for the same entry
    return tiny()
cache = SceneCache(root)
got = cache.get_or_make("shared", make, {"building": "tiny"})
cache.wait()
out.write_text(str(len(got.meshes)))
"""


def _make_counted(log: Path, tiny):
    def make():
        with open(log, "a") as fh:
            fh.write(f"{os.getpid()}\n")
        return tiny()

    return make


def test_a_corrupted_or_truncated_entry_is_reported_in_one_line_and_made_again(
    tmp_path, caplog, tiny, same_scene
):
    cache = SceneCache(tmp_path / "c")
    made = cache.get_or_make("k1", tiny, {"building": "tiny"}, background=False)
    path = cache.path("k1")
    good = path.read_bytes()
    for damage in ("flip", "truncate"):
        data = bytearray(good)
        if damage == "flip":
            data[len(data) // 2] ^= 0xFF
        else:
            del data[len(data) - 100 :]
        path.write_bytes(bytes(data))
        caplog.clear()
        log = tmp_path / f"made-{damage}"
        with caplog.at_level(logging.WARNING, logger="rastergen"):
            again = cache.get_or_make("k1", _make_counted(log, tiny), {}, background=False)
        lines = [r.getMessage() for r in caplog.records]
        assert len(lines) == 1 and "k1" in lines[0] and "preparing it again" in lines[0]
        assert "\n" not in lines[0]
        assert log.read_text().count("\n") == 1  # made again
        same_scene(again, made)
        same_scene(cache.load("k1"), made)  # and stored whole again


def test_an_entry_of_a_newer_format_is_rebuilt_saying_so(tmp_path, caplog, tiny):
    cache = SceneCache(tmp_path)
    cache.get_or_make("k", tiny, {}, background=False)
    data = bytearray(cache.path("k").read_bytes())
    data[8] = 99  # the format field
    cache.path("k").write_bytes(bytes(data))
    with caplog.at_level(logging.WARNING, logger="rastergen"):
        assert cache.load("k") is None
    assert "newer rastergen" in caplog.text


def test_two_processes_preparing_one_entry_both_succeed_and_leave_one_entry(
    tmp_path, tiny, same_scene
):
    root, log = tmp_path / "c", tmp_path / "made.log"
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-c",
                CHILD,
                str(CONFTEST),
                str(root),
                str(log),
                str(tmp_path / f"o{i}"),
            ]
        )
        for i in range(2)
    ]
    assert [p.wait(120) for p in procs] == [0, 0]
    assert (tmp_path / "o0").read_text() == (tmp_path / "o1").read_text() == "5"
    assert log.read_text().count("\n") == 1  # one made it, the other read it
    entries = SceneCache(root).entries()
    assert [e.key for e in entries] == ["shared"]
    assert not [p for p in root.iterdir() if p.name.endswith(".tmp")]
    same_scene(SceneCache(root).load("shared"), tiny())


def test_the_size_cap_evicts_the_least_recently_used(tmp_path, tiny):
    cache = SceneCache(tmp_path, max_bytes=10**12)
    for k in ("a", "b", "c"):
        cache.get_or_make(k, tiny, {"building": k}, background=False)
    size = cache.path("a").stat().st_size
    now = time.time()
    for age, k in ((300, "a"), (200, "b"), (100, "c")):
        os.utime(cache.path(k), (now - age, now - age))
    assert cache.load("a") is not None  # opening marks it used: now b is the oldest
    assert [e.key for e in cache.entries()] == ["b", "c", "a"]
    removed = cache.evict(max_bytes=2 * size + 10)
    assert [e.key for e in removed] == ["b"]
    assert sorted(p.name for p in tmp_path.glob(f"*{SUFFIX}")) == [f"a{SUFFIX}", f"c{SUFFIX}"]
    # the cap applies after each write, never to the entry just written
    small = SceneCache(tmp_path, max_bytes=size + 10)
    small.get_or_make("d", tiny, {}, background=False)
    assert [e.key for e in small.entries()] == ["d"]
    assert small.prune(everything=True) and small.entries() == []


def test_an_unwritable_cache_folder_names_itself_and_what_to_set(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(EnvironmentProblem) as err:
        SceneCache(blocker / "scenes")
    message = str(err.value)
    assert str(blocker / "scenes") in message and "RASTERGEN_CACHE_DIR" in message
    assert err.value.exit_code == 3


def test_a_full_disk_leaves_no_entry_and_the_scene_still_comes(tmp_path, monkeypatch, caplog, tiny):
    from rastergen.store import container

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    cache = SceneCache(tmp_path)
    monkeypatch.setattr(container, "write", full)
    with caplog.at_level(logging.WARNING, logger="rastergen"):
        got = cache.get_or_make("k", tiny, {}, background=False)
    assert len(got.meshes) == 5
    assert "No space left on device" in caplog.text and "going on without it" in caplog.text
    assert cache.entries() == []
