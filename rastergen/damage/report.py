"""The ``rastergen damage`` outputs: the damage table and its figures.

``fragility.png`` (the curves, like the paper's Figure 17), ``parameters.png`` (the
Table 4 distributions per damage state, like Figure 18) and ``gallery.png`` (one wall
per damage state present: its FE plastic strain and compression damage at its drift,
its crack and spall masks).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from rastergen.damage.building import ComponentDamage, damage_table, state_counts
from rastergen.damage.fragility import exceedance
from rastergen.spec.damage import DamageOptions


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def write_report(
    damage: list[ComponentDamage],
    opts: DamageOptions,
    folder: Path,
    fields: dict[str, tuple[np.ndarray, np.ndarray]],
) -> list[Path]:
    """``fields`` maps a wall name to its (plastic strain, compression damage) at its drift."""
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
    paths.append(_gallery(damage, fields, folder / "gallery.png"))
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


def _gallery(damage: list[ComponentDamage], fields, path: Path) -> Path:
    plt = _plt()
    by_state = {}
    for d in damage:
        by_state.setdefault(d.params.state, d)
    states = sorted(by_state)
    fig, axes = plt.subplots(
        max(1, len(states)), 4, figsize=(12, 2.6 * max(1, len(states))), squeeze=False
    )
    for r, ds in enumerate(states):
        d = by_state[ds]
        plastic, comp = fields[d.name]
        panels = (
            (plastic, "plastic strain (FE)", "inferno"),
            (comp, "compression damage (FE)", "inferno"),
            (d.masks.crack, f"cracks ({d.params.crack_width_mm:.2f} mm)", "gray"),
            (d.masks.spall, "spalls", "gray"),
        )
        for c, (img, title, cmap) in enumerate(panels):
            axes[r, c].imshow(img, cmap=cmap)
            axes[r, c].set_title(f"DS{ds} {d.name}\n{title}" if c == 0 else title, fontsize=7)
            axes[r, c].set_xticks([])
            axes[r, c].set_yticks([])
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
