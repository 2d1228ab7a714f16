"""The ``rastergen damage`` outputs: the damage table and its figures.

``damage_table.json`` / ``.csv`` (one row per wall, column and beam), ``fragility.png``
(the curves, like the paper's Figure 17), ``parameters.png`` (the Table 4 distributions
per damage state, like Figure 18) and ``gallery.png`` (per class, one component per
damage state present: the FE plastic strain and compression damage on its principal
face at its drift, its crack, spall and rebar masks). ``write_masks`` writes every
component's masks laid out in its texture atlas.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from types import ModuleType

import numpy as np

from rastergen.damage.building import (
    ComponentDamage,
    atlas_layer,
    damage_table,
    principal_fields,
    state_counts,
)
from rastergen.damage.fragility import exceedance
from rastergen.geometry import Building
from rastergen.spec.damage import DamageOptions
from rastergen.structure.components import WallType


def _plt() -> ModuleType:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def write_report(
    damage: list[ComponentDamage],
    opts: DamageOptions,
    folder: Path,
    building: Building,
    wall_types: list[WallType],
) -> list[Path]:
    """The table and the figures; ``building`` and ``wall_types`` give the FE fields the
    gallery shows under the masks."""
    folder.mkdir(parents=True, exist_ok=True)
    rows = damage_table(damage)
    paths = [folder / "damage_table.json", folder / "damage_table.csv"]
    summary = {"state_counts": state_counts(damage).tolist(), "components": rows}
    paths[0].write_text(json.dumps(summary, indent=2) + "\n")
    with open(paths[1], "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]) if rows else ["component"])
        writer.writeheader()
        writer.writerows(rows)
    paths.append(_fragility(opts, folder / "fragility.png"))
    paths.append(_parameters(opts, folder / "parameters.png"))
    paths.append(_gallery(damage, building, wall_types, folder / "gallery.png"))
    return paths


MASK_LAYERS = (
    "crack",
    "crack_line",
    "crack_width_mm",
    "crack_depth_mm",
    "spall",
    "spall_depth_mm",
    "rebar",
)


def write_masks(damage: list[ComponentDamage], building: Building, folder: Path) -> list[Path]:
    """``<folder>/<component name with / as __>.npz``: every mask layer over the
    component's texture atlas (row = v texel, as the glTF UVs), bool layers as bool and
    depth/width maps as float32 millimetres, plus the damage state."""
    folder.mkdir(parents=True, exist_ok=True)
    comps = {c.name: c for c in building.components}
    paths = []
    for d in damage:
        comp = comps[d.name]
        path = folder / (d.name.replace("/", "__") + ".npz")
        np.savez_compressed(
            path,
            damage_state=np.int8(d.params.state),
            texel_mm=np.float32(comp.texel_mm),
            **{k: atlas_layer(comp, d, k) for k in MASK_LAYERS},
            allow_pickle=False,  # plain arrays only; named, so the type checker keeps ** off it
        )
        paths.append(path)
    return paths


def _fragility(opts: DamageOptions, path: Path) -> Path:
    plt = _plt()
    d = np.geomspace(1e-4, 0.03, 300)
    p = exceedance(opts.fragility, d)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for i in range(3):
        ax.semilogx(
            d * 100, p[:, i], label=f"DS >= {i + 1} (median {opts.fragility.medians[i] * 100:g} %)"
        )
    ax.set(xlabel="interstory drift ratio (%)", ylabel="P(DS >= ds | IDR)", ylim=(0, 1))
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _parameters(opts: DamageOptions, path: Path) -> Path:
    plt = _plt()
    t = opts.parameters
    names = (
        "crack_width_mm",
        "crack_length_ratio",
        "crack_count",
        "spall_radius_ratio",
        "spall_area_ratio",
    )
    fig, axes = plt.subplots(1, 5, figsize=(16, 3.2))
    for ax, name in zip(axes, names, strict=True):
        dist = getattr(t, name)
        for ds in range(1, 4):
            mu, beta = dist.median[ds], dist.dispersion[ds]
            x = np.geomspace(mu * np.exp(-3.5 * beta), mu * np.exp(3.5 * beta), 200)
            pdf = np.exp(-(np.log(x / mu) ** 2) / (2 * beta**2)) / (x * beta * np.sqrt(2 * np.pi))
            ax.plot(x, pdf, label=f"DS{ds}")
        ax.set_xscale("log")
        ax.set(title=name, xlabel=name, ylabel="density")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _gallery(
    damage: list[ComponentDamage], building: Building, wall_types: list[WallType], path: Path
) -> Path:
    plt = _plt()
    picks: dict[tuple[str, int], ComponentDamage] = {}
    for d in damage:  # per class and state: the first, or one that shows rebar
        key = (d.cls, d.params.state)
        if key not in picks or (d.masks.rebar.any() and not picks[key].masks.rebar.any()):
            picks[key] = d
    keys = sorted(picks, key=lambda k: (("wall", "column", "beam").index(k[0]), k[1]))
    n = max(1, len(keys))
    fig, axes = plt.subplots(n, 5, figsize=(14, 2.4 * n), squeeze=False)
    for r, key in enumerate(keys):
        d = picks[key]
        plastic, comp = principal_fields(building, wall_types, d)
        m = d.masks
        portrait = m.shape[0] > 2 * m.shape[1]  # columns: shown lying down
        panels = (
            (plastic, "plastic strain (FE)", "inferno"),
            (comp, "compression damage (FE)", "inferno"),
            (m.crack, f"cracks ({d.params.crack_width_mm:.2f} mm)", "gray"),
            (m.spall, "spalls", "gray"),
            (m.rebar, "exposed rebar", "gray"),
        )
        for c, (img, title, cmap) in enumerate(panels):
            ax = axes[r, c]
            ax.imshow(np.rot90(img) if portrait else img, cmap=cmap, interpolation="antialiased")
            head = f"DS{d.params.state} {d.name}\n" if c == 0 else ""
            ax.set_title(head + title, fontsize=7)
            ax.set_xticks([])
            ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
