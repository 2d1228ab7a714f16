"""Shared fixtures: small buildings that exercise every component class."""

from __future__ import annotations

from pathlib import Path

import pytest

from rastergen.geometry import build_building
from rastergen.spec import BuildingSpec

REPO = Path(__file__).resolve().parent.parent

SMALL = {
    "name": "small",
    "stories": 3,
    "story_heights": [3.4, 2.9, 2.9],
    "bays_x": 3,
    "bay_widths_x": [4.0, 3.5, 4.5],
    "bays_y": 2,
    "bay_widths_y": 3.8,
    "column": {"width_x": 0.4, "width_y": 0.35},
    "openings": {
        "south": {
            "typical": {"kind": "window", "width": 1.4, "height": 1.2, "sill": 0.9, "offset": 0.2},
            "ground": {"kind": "door", "width": 1.0, "height": 2.2, "sill": 0.0},
            "overrides": [{"story": 2, "bay": 1, "kind": "none"}],
        },
        "east": {"typical": {"kind": "window", "width": 1.0, "height": 1.0, "sill": 1.0}},
        "north": {"typical": {"kind": "window", "width": 2.0, "height": 1.3, "sill": 0.8}},
        "west": {"typical": {"kind": "none"}},
    },
    "balconies": [
        {"facade": "south", "stories": [2, 3], "bays": [0, 2], "depth": 1.1},
        {"facade": "north", "stories": [3], "depth": 0.8, "railing": {"kind": "solid"}},
    ],
}


@pytest.fixture(scope="session")
def small_spec() -> BuildingSpec:
    return BuildingSpec.model_validate(SMALL)


@pytest.fixture(scope="session")
def small_building(small_spec):
    return build_building(small_spec, texel_mm=2.0)


def pytest_addoption(parser):
    parser.addoption(
        "--regen-golden",
        action="store_true",
        help="rewrite the golden images under tests/**/golden/ from the current renderer",
    )


@pytest.fixture(scope="session")
def regen_golden(request) -> bool:
    return request.config.getoption("--regen-golden")


@pytest.fixture(scope="session")
def renderer():
    """One raster renderer (one EGL context) for the whole session, as users keep one."""
    from rastergen.render.raster import RasterRenderer

    r = RasterRenderer()
    yield r
    r.close()


def _ray_uvs(mesh, camera):
    """(pixel indices hit, (N, 2) UVs there) of ``mesh`` (vertices, faces, uvs) seen by
    ``camera``: trimesh ray casting through the pixel centres, UVs interpolated by the
    barycentric coordinates of the hit; the reference for texel lookups in the shaders."""
    import numpy as np
    import trimesh

    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    origin, dirs = camera.rays()
    d = dirs.reshape(-1, 3)
    tri, ray, loc = tm.ray.intersects_id(
        np.repeat(origin[None], len(d), 0), d, multiple_hits=False, return_locations=True
    )
    bary = trimesh.triangles.points_to_barycentric(tm.triangles[tri], loc)
    return ray, np.einsum("ij,ijk->ik", bary, mesh.uvs[mesh.faces[tri]].astype(np.float64))


@pytest.fixture(scope="session")
def testbed_dataset():
    """``make(folder, width, height, surveys=(), **options)``: the bundled testbed
    (damaged, in its city; ``configs/testing.yaml``) generated at ``width`` x ``height``
    into ``folder/ds``, with ``surveys`` added to its UAV ring of 6 views and
    ``options`` set in its dataset section; the config is kept as
    ``folder/testbed.yaml``. Returns ``folder/ds``."""
    import yaml

    from rastergen.cli import main
    from rastergen.resources import config_path

    def make(folder: Path, width: int, height: int, surveys=(), **options) -> Path:
        data = yaml.safe_load(config_path("testing.yaml").read_text(encoding="utf-8"))
        data["render"].update(width=width, height=height)
        data["dataset"]["surveys"] += list(surveys)
        data["dataset"].update(options)
        cfg = folder / "testbed.yaml"
        cfg.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
        assert main(["generate", str(cfg), "--out", str(folder / "ds")]) == 0
        return folder / "ds"

    return make


@pytest.fixture(scope="session")
def ray_uvs():
    return _ray_uvs


@pytest.fixture(scope="session", autouse=True)
def _scene_cache(tmp_path_factory):
    """The session's prepared-scene cache: a temporary folder, never the user's
    (``RASTERGEN_CACHE_DIR``, which the CLI's subprocesses inherit too). Shared by the
    session's tests: a scene opens the same from the cache as made (tests/store)."""
    import os

    folder = tmp_path_factory.mktemp("scene-cache")
    saved = os.environ.get("RASTERGEN_CACHE_DIR")
    os.environ["RASTERGEN_CACHE_DIR"] = str(folder)
    yield folder
    if saved is None:
        os.environ.pop("RASTERGEN_CACHE_DIR", None)
    else:
        os.environ["RASTERGEN_CACHE_DIR"] = saved


@pytest.fixture(autouse=True)
def _restore_logging():
    """``rastergen.cli.main`` configures logging (a stderr handler on the root logger);
    a test, or a module fixture, that calls it in-process must not leave that handler
    to the tests after it: each test starts without one, and whatever it configures
    is undone after it."""
    import logging

    from rastergen.progress import LogHandler

    root, ours = logging.getLogger(), logging.getLogger("rastergen")
    saved = [h for h in root.handlers if not isinstance(h, LogHandler)]
    levels = (root.level, ours.level)
    root.handlers[:] = saved
    yield
    root.handlers[:] = saved
    root.setLevel(levels[0])
    ours.setLevel(levels[1])
