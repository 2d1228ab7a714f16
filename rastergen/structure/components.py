"""Local analyses of every wall of a building, one per distinct wall type.

Walls whose FE panels are identical (same clear span and height, opening, sections,
materials, mesh and load protocol) share one analysis: the cache key of
``rastergen.structure.cache`` identifies the type, so repeated panels across stories,
bays, facades and buildings are analysed once. Types run two at a time (one worker
process per core); progress (types done of n, cache hits) goes through
``rastergen.progress``.
"""

from __future__ import annotations

import json
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from rastergen import progress as progress_
from rastergen.spec.building import FACADES, BuildingSpec
from rastergen.spec.structure import LocalOptions
from rastergen.structure.cache import cached_panel, panel_key
from rastergen.structure.panel import PanelFields, PanelSpec, panel_spec


@dataclass(frozen=True)
class WallType:
    key: str
    panel: PanelSpec
    walls: tuple[str, ...]  # component names (rastergen.geometry), e.g. "wall/south/s2/b1"
    fields: PanelFields
    cached: bool


def panel_grid(p: PanelSpec, n: int) -> tuple[int, int]:
    return n, max(2, round(n * p.height / p.width))


def wall_types(spec: BuildingSpec, opts: LocalOptions) -> dict[str, tuple[PanelSpec, list[str]]]:
    types: dict[str, tuple[PanelSpec, list[str]]] = {}
    for facade in FACADES:
        for story in range(1, spec.stories + 1):
            for bay in range(spec.facade_bays(facade)):
                p = replace(
                    panel_spec(spec, facade, story, bay, opts.mesh_m), step_m=opts.step_mm / 1000
                )
                key = panel_key(p, panel_grid(p, opts.grid))
                types.setdefault(key, (p, []))[1].append(f"wall/{facade}/s{story}/b{bay}")
    return types


def analyse_walls(
    spec: BuildingSpec, opts: LocalOptions, progress: bool | None = None
) -> list[WallType]:
    """Every wall type of ``spec``, sorted by key; ``progress``: see ``rastergen.progress``."""
    types = wall_types(spec, opts)
    cache = Path(opts.cache_dir) if opts.cache_dir else None
    hits, lock = 0, threading.Lock()

    with progress_.task(f"{spec.name}: FE panels", len(types), "type", enabled=progress) as bar:

        def run(item: tuple[str, tuple[PanelSpec, list[str]]]) -> WallType:
            nonlocal hits
            key, (p, walls) = item
            fields, hit = cached_panel(p, panel_grid(p, opts.grid), cache, opts.timeout_s)
            with lock:
                hits += hit
                bar.update(cached=hits)
            return WallType(key, p, tuple(walls), fields, hit)

        with ThreadPoolExecutor(max_workers=2) as pool:  # each panel runs in its own process
            return list(pool.map(run, sorted(types.items())))


def write_wall_types(
    types: list[WallType], folder: Path
) -> tuple[dict[str, dict[str, Any]], list[Path]]:
    """``fields/<key>.npz`` and ``fields/<key>.png`` per type; returns the JSON summary."""
    out = folder / "fields"
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    summary: dict[str, dict[str, Any]] = {"types": {}, "walls": {}}
    for t in types:
        f = t.fields
        npz = out / f"{t.key}.npz"
        np.savez_compressed(
            npz,
            drifts=np.asarray(f.drifts),
            tension_damage=f.tension_damage,
            compression_damage=f.compression_damage,
            plastic_strain=f.plastic_strain,
            **{f"member_{k}": v for k, v in f.members.items()},
            allow_pickle=False,  # plain arrays only; named, so the type checker keeps ** off it
        )
        written += [npz, _plot(t, out / f"{t.key}.png")]
        p = t.panel
        summary["types"][t.key] = {
            "walls": list(t.walls),
            "clear_span_m": p.width,
            "clear_height_m": p.height,
            "opening_m": p.opening,
            "mesh_m": p.mesh_m,
            "elements": f.elements,
            "drifts": list(f.drifts),
            "converged": f.converged,
            "message": f.message,
            "cached": t.cached,
            "seconds": round(f.seconds, 2),
        }
        for w in t.walls:
            summary["walls"][w] = t.key
    (folder / "components.json").write_text(json.dumps(summary, indent=2) + "\n")
    written.append(folder / "components.json")
    return summary, written


def _plot(t: WallType, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = t.fields
    n = max(1, len(f.drifts))
    rows = (
        ("tension damage d+", f.tension_damage, 1.0),
        ("compression damage d-", f.compression_damage, 1.0),
        ("tensile plastic strain", f.plastic_strain, None),
    )
    fig, axes = plt.subplots(3, n, figsize=(2.6 * n, 6.2), squeeze=False)
    extent = (0, t.panel.width, 0, t.panel.height)
    for r, (label, data, vmax) in enumerate(rows):
        top = vmax or (float(data.max()) if data.size else 1.0) or 1.0
        for k in range(n):
            ax = axes[r, k]
            if k < len(f.drifts):
                ax.imshow(data[k], extent=extent, vmin=0, vmax=top, cmap="inferno")
                ax.set_title(f"{label}\n{100 * f.drifts[k]:.3g} % drift", fontsize=7)
            ax.set_xticks([])
            ax.set_yticks([])
    fig.suptitle(f"wall type {t.key[:8]}: {len(t.walls)} walls, e.g. {t.walls[0]}", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
