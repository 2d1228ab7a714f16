"""The tuner on the testbed building (``configs/testing.yaml``), opened once per module
that asks for it, with a facade pass along the south and east facades."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

PLAN = {"kind": "facade_pass", "name": "south", "facades": ["south", "east"], "standoff_m": 3.0}


@pytest.fixture(scope="module")
def tune_config(tmp_path_factory) -> Path:
    """The testbed config with a pinhole camera (it zooms to any field of view), in a
    folder of its own."""
    from rastergen.resources import config_path

    folder = tmp_path_factory.mktemp("tune-config")
    data = yaml.safe_load(config_path("testing.yaml").read_text(encoding="utf-8"))
    data["dataset"]["surveys"].insert(0, {"plan": PLAN})
    data["render"]["camera"]["sensor"] = None  # a pinhole: any zoom
    path = folder / "tune.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def tuner(tune_config, tmp_path_factory):
    """An open ``TuneSession`` (module-scoped: tests leave it as they found it)."""
    from rastergen import pipeline
    from rastergen.store.cache import SceneCache
    from rastergen.tune import TuneSession

    work = tmp_path_factory.mktemp("tune-work")
    session = TuneSession(pipeline.load_config(tune_config), tune_config, work, SceneCache())
    session.set_target_gsd(20.0)
    yield session
    session.close()
