"""On-disk cache of local panel results, keyed by everything a result depends on.

The key is a SHA-256 over the panel's full ``PanelSpec`` (geometry, opening, materials,
reinforcement, mesh size, load protocol: drift levels and step), the output grid and
the model revision, so identical panels across stories and buildings are analysed
once (the paper's section 5.2 shortcut, generalised) and any change misses the cache.
Entries are written atomically (a temporary name, then a rename); an unreadable entry
is treated as missing. Failed analyses are not cached.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict
from pathlib import Path

import numpy as np

from rastergen import __version__
from rastergen.structure.panel import PanelFields, PanelSpec, analyse_panel

#: bump when the panel model changes its results (materials, mesh, boundary, outputs)
PANEL_MODEL_REVISION = 1


def default_cache_dir() -> Path:
    """``$RASTERGEN_PANEL_CACHE_DIR``, else ``$XDG_CACHE_HOME/rastergen/panels``
    (``~/.cache/rastergen/panels``)."""
    env = os.environ.get("RASTERGEN_PANEL_CACHE_DIR")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "rastergen" / "panels"


def panel_key(p: PanelSpec, grid: tuple[int, int]) -> str:
    data = {
        "panel": asdict(p),
        "grid": list(grid),
        "revision": PANEL_MODEL_REVISION,
        "rastergen": __version__,
    }
    text = json.dumps(data, sort_keys=True, default=float)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _save(path: Path, r: PanelFields) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    meta = {
        "drifts": list(r.drifts),
        "converged": r.converged,
        "message": r.message,
        "elements": r.elements,
        "seconds": r.seconds,
    }
    with open(tmp, "wb") as fh:
        np.savez_compressed(
            fh,
            tension_damage=r.tension_damage,
            compression_damage=r.compression_damage,
            plastic_strain=r.plastic_strain,
            meta=np.array(json.dumps(meta)),
            **{f"member_{k}": v for k, v in r.members.items()},
            allow_pickle=False,  # plain arrays only; named, so the type checker keeps ** off it
        )
    tmp.replace(path)


def _load(path: Path) -> PanelFields | None:
    try:
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            members = {k.removeprefix("member_"): z[k] for k in z.files if k.startswith("member_")}
            return PanelFields(
                tuple(meta["drifts"]),
                z["tension_damage"],
                z["compression_damage"],
                z["plastic_strain"],
                meta["converged"],
                meta["message"],
                meta["elements"],
                meta["seconds"],
                members,
            )
    except (OSError, KeyError, ValueError):
        return None


def cached_panel(
    p: PanelSpec,
    grid: tuple[int, int] = (128, 128),
    cache_dir: Path | None = None,
    timeout_s: float = 600.0,
) -> tuple[PanelFields, bool]:
    """The panel's fields and whether they came from the cache."""
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = folder / f"panel-{panel_key(p, grid)}.npz"
    if path.is_file():
        hit = _load(path)
        if hit is not None:
            return hit, True
    result = analyse_panel(p, grid, timeout_s)
    if result.converged:
        folder.mkdir(parents=True, exist_ok=True)
        _save(path, result)
    return result, False
