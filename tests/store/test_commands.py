"""``rastergen prepare``, ``rastergen cache list|prune`` and the cache options of
``render`` and ``generate``, run as a user runs them."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from rastergen.cli import main
from rastergen.resources import config_path
from rastergen.store.cache import SUFFIX

pytestmark = pytest.mark.gl

TESTBED = config_path("testing.yaml")


def _entries(folder: Path) -> list[Path]:
    return sorted(folder.glob(f"*{SUFFIX}"))


def test_prepare_then_list_then_prune(tmp_path, capsys):
    cache = tmp_path / "cache"
    assert main(["prepare", str(TESTBED), "--cache-dir", str(cache)]) == 0
    err = capsys.readouterr().err
    assert "testbed: prepared" in err and SUFFIX in err
    assert len(_entries(cache)) == 1
    assert main(["prepare", str(TESTBED), "--cache-dir", str(cache)]) == 0
    assert "already prepared" in capsys.readouterr().err
    assert main(["cache", "list", "--cache-dir", str(cache)]) == 0
    out = capsys.readouterr().out
    assert "1 entries" in out and "testbed #0 damaged in city" in out
    assert main(["cache", "prune", "--cache-dir", str(cache), "--older-than-days", "1"]) == 0
    assert len(_entries(cache)) == 1  # used just now
    assert main(["cache", "prune", "--cache-dir", str(cache), "--all"]) == 0
    assert "removed 1 entries" in capsys.readouterr().err
    assert _entries(cache) == []


def test_render_damaged_opens_the_same_scene_from_the_cache(tmp_path):
    cache = tmp_path / "cache"
    outs = []
    for k, extra in enumerate(([], [], ["--no-cache"])):
        out = tmp_path / f"r{k}"
        args = ["render", str(TESTBED), "--damaged", "--out", str(out), "--cache-dir", str(cache)]
        assert main(args + extra) == 0
        outs.append(out)
    assert len(_entries(cache)) == 1  # the building alone on its ground plane

    def files(folder: Path) -> list[str]:
        return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())

    for out in outs[1:]:
        names = files(out)
        assert names == files(outs[0]) and len(names) > 5
        for name in names:
            assert (out / name).read_bytes() == (outs[0] / name).read_bytes(), name


def test_an_unwritable_cache_exits_3_naming_it(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(["prepare", str(TESTBED), "--cache-dir", str(blocker / "c")])
    assert code == 3
    err = capsys.readouterr().err
    assert str(blocker / "c") in err and "RASTERGEN_CACHE_DIR" in err and "--no-cache" in err


def test_a_bad_config_exits_2_and_prepares_nothing(tmp_path, capsys):
    data = yaml.safe_load(TESTBED.read_text(encoding="utf-8"))
    data["building"]["stories"] = -1
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data), encoding="utf-8")
    cache = tmp_path / "cache"
    assert main(["prepare", str(bad), "--cache-dir", str(cache)]) == 2
    assert "building.stories" in capsys.readouterr().err
    assert _entries(cache) == []
