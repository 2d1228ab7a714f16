"""Benchmark: damage masks per building against the paper's Table 10 (25 min).

For a preset (default corner-1, the default config's building): the time to draw the
damage of every wall, column and beam (states, parameters, crack / spall / rebar
masks and depth maps at the texture resolution) from its FE fields at the building's
peak drifts, at the damage stage's default 5 mm and at the geometry's 2 mm. Measured
in the same run: the same job on one thread, and the reference pipeline with OpenCV's
exact Gaussian blur in place of rastergen's three-box approximation, and how closely the
two agree: the share of Canny edge texels (the candidate crack lines of every wall) that
have an edge of the other within 10 mm. The FE fields come from the panel cache
(analysed first, and not timed, when the cache is cold); the drifts from the global
analysis. The paper's figure is its Table 10 "damage texture generation, per
building". Not a test.

    python tools/bench_damage.py [--preset corner-1] [--texels 5 2] [--repeat 3]
"""

from __future__ import annotations

import argparse
import resource
import statistics
import time
from pathlib import Path

import cv2
import numpy as np

import rastergen.damage.masks as masks_module
from rastergen import pipeline
from rastergen.damage.building import BLUR_PER_ELEMENT, damage_building, material
from rastergen.damage.masks import blur_sigma
from rastergen.geometry import build_building
from rastergen.spec import load_config

ROOT = Path(__file__).resolve().parent.parent
PAPER_S = 25 * 60
AGREE_MM = 10.0


def _gaussian(field: np.ndarray, sigma: float) -> np.ndarray:
    return cv2.GaussianBlur(field.astype(np.float32), (0, 0), sigma, borderType=cv2.BORDER_REFLECT)


def _wall_edges(building, walls, damage) -> list[np.ndarray]:
    """The Canny edges (candidate crack lines) of every wall at its drift, with the
    module's current ``smooth``."""
    type_of = {w: t for t in walls for w in t.walls}
    comps = {c.name: c for c in building.components}
    out = []
    for d in damage:
        if d.cls != "wall":
            continue
        comp, wall_type = comps[d.name], type_of[d.name]
        shape = d.masks.shape
        plastic = masks_module.resample(wall_type.fields.at_drift(d.drift)[2], shape)
        if plastic.max() <= 0:
            continue
        valid = material(shape, comp.texel_mm / 1000, wall_type.panel.opening)
        sigma = blur_sigma(BLUR_PER_ELEMENT * wall_type.panel.mesh_m * 1000, comp.texel_mm)
        out.append(masks_module.crack_edges([plastic], sigma, [valid])[0])
    return out


def _agreement(a: list[np.ndarray], b: list[np.ndarray], texel_mm: float) -> float:
    """Share of edge texels of either set with an edge of the other within 10 mm."""
    near = hits = 0
    reach = max(1, round(AGREE_MM / texel_mm))
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * reach + 1, 2 * reach + 1))
    for x, y in zip(a, b, strict=True):
        for p, q in ((x, y), (y, x)):
            grown = cv2.dilate(q.astype(np.uint8), kernel) > 0
            near += int((p & grown).sum())
            hits += int(p.sum())
    return near / max(hits, 1)


def _timed(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="corner-1")
    parser.add_argument("--texels", type=float, nargs="*", default=[5.0, 2.0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    config = load_config(ROOT / "configs" / "buildings" / f"{args.preset}.yaml")
    path = ROOT / "configs" / "buildings" / f"{args.preset}.yaml"
    run = pipeline.BuildingRun(config, base_dir=path.parent)
    spec = run.building.spec
    peak = run.response.global_.peak_drift()
    walls = list(run.response.walls)
    t_global = run.timing.seconds["global analysis"]
    t_local = run.timing.seconds.get("local analysis", 0.0)
    print(
        f"{args.preset}: global analysis {t_global:.1f} s, wall fields {t_local:.1f} s "
        f"({sum(w.cached for w in walls)}/{len(walls)} types cached); not in the table\n"
    )
    head = (
        f"{'texel mm':>9}{'comps':>7}{'Mtexels':>9}{'masks s':>9}{'1 thread s':>12}"
        f"{'gauss ref s':>13}{'edges agree':>13}{'paper s':>9}{'speed-up':>10}{'RSS GB':>8}"
    )
    print(head)
    print("-" * len(head))
    seeds = config.building_seeds()
    for texel in args.texels:
        building = build_building(spec, texel_mm=texel)

        def run(workers: int = 2, b=building):
            return damage_building(b, peak, walls, config.damage, seeds, workers=workers)

        t_fast, dmg = _timed(run, args.repeat)
        t_serial, _ = _timed(lambda: run(1), 1)
        box = masks_module.smooth
        edges_box = _wall_edges(building, walls, dmg)
        masks_module.smooth = _gaussian
        try:
            t_ref, _ = _timed(run, 1)
            edges_ref = _wall_edges(building, walls, dmg)
        finally:
            masks_module.smooth = box
        texels = sum(s.masks.crack.size for d in dmg for s in d.sheets)
        agree = _agreement(edges_box, edges_ref, texel)
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
        print(
            f"{texel:>9g}{len(dmg):>7}{texels / 1e6:>9.1f}{t_fast:>9.1f}{t_serial:>12.1f}"
            f"{t_ref:>13.1f}{agree:>13.3f}{PAPER_S:>9}"
            f"{PAPER_S / t_fast:>9.0f}x{rss:>8.1f}"
        )
        del dmg
    print(
        "\nmasks = rastergen (2 threads, median of --repeat); 1 thread = the same, serial; "
        "gauss ref = exact Gaussian blurs instead of box filters (edges agree = share of the "
        "walls' Canny edge texels within 10 mm of the other's); paper = Table 10, "
        "damage texture generation per building; RSS = peak resident memory so far"
    )


if __name__ == "__main__":
    main()
