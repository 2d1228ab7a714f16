"""Locating the data that ships with rastergen: shaders and bundled configs.

In a wheel they sit inside the package (``rastergen/_data``); in a source
checkout (editable install) they are the repository's top-level ``shaders/``
and ``configs/`` folders. Both are looked up through ``importlib.resources``
first so that an installed wheel never depends on the source tree.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

_REPO_ROOT = Path(__file__).resolve().parent.parent


def data_dir(name: str) -> Path:
    """The folder of shipped data called ``name`` ("shaders" or "configs")."""
    packaged = resources.files("rastergen") / "_data" / name
    if packaged.is_dir():
        return Path(str(packaged))
    source = _REPO_ROOT / name
    if source.is_dir():
        return source
    raise FileNotFoundError(f"rastergen data folder {name!r} is missing from this installation")


def config_path(*parts: str) -> Path:
    return data_dir("configs").joinpath(*parts)


def shader_path(name: str) -> Path:
    return data_dir("shaders") / name
