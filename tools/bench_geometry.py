"""Benchmark: procedural building geometry per preset.

For each preset, in one process, median wall time of
  * rastergen: ``build_building`` (every component, charted UVs) and ``export_glb``;
  * reference: trimesh primitives, ``trimesh.creation.box`` for the bounding box of
    every component, concatenated into one mesh (no openings, no UVs, no metadata),
    the cheapest way to get the same number of solids from the peer library;
and the paper's figure for the same step (Table 10: graphics mesh, 0.5 min per
building in Blender). Prints a table; not a test.

    python tools/bench_geometry.py [--repeat 5] [--presets corner-1 commercial-2]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import trimesh

from rastergen.geometry import build_building
from rastergen.geometry.export import export_glb
from rastergen.spec import load_config

ROOT = Path(__file__).resolve().parent.parent
PAPER_MESH_S = 30.0  # Table 10: graphics mesh per building


def _median_s(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def _trimesh_boxes(building) -> trimesh.Trimesh:
    boxes = []
    for c in building.components:
        lo, hi = c.mesh.vertices.min(0), c.mesh.vertices.max(0)
        box = trimesh.creation.box(extents=hi - lo)
        box.apply_translation((lo + hi) / 2)
        boxes.append(box)
    return trimesh.util.concatenate(boxes)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--presets", nargs="*", default=["corner-1", "narrow-2", "commercial-2"])
    args = parser.parse_args()
    head = (
        f"{'preset':<14}{'comps':>6}{'tris':>7}  {'build ms':>9}{'glb ms':>8}"
        f"{'trimesh boxes ms':>17}{'ratio':>7}{'paper s':>9}"
    )
    print(head)
    print("-" * len(head))
    for name in args.presets:
        spec = load_config(ROOT / "configs" / "buildings" / f"{name}.yaml").building_spec()
        building = build_building(spec)
        t_build = _median_s(lambda spec=spec: build_building(spec), args.repeat)
        t_glb = _median_s(lambda b=building: export_glb(b), args.repeat)
        t_ref = _median_s(lambda b=building: _trimesh_boxes(b), args.repeat)
        print(
            f"{name:<14}{len(building.components):>6}{building.triangle_count:>7}  "
            f"{t_build * 1e3:>9.1f}{t_glb * 1e3:>8.1f}{t_ref * 1e3:>17.1f}"
            f"{t_build / t_ref:>7.2f}{PAPER_MESH_S:>9.0f}"
        )
    print(
        "\nratio = rastergen build / trimesh boxes (same components, no openings or UVs); "
        "paper = Table 10, graphics mesh per building"
    )


if __name__ == "__main__":
    main()
