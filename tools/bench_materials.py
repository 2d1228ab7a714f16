"""Benchmark: procedural damaged materials per building against the paper's Table 10.

For a preset (default corner-1) damaged at its peak drifts (FE panels from the cache):
the time to build every texture set (layered materials with the damage applied, normal
maps, label textures, crack distance fields) of the whole building at the damage
resolution, on two threads and on one; their size (texels per map; draws per pass and
resident texture bytes as the renderer reports them once uploaded on its texture
pages); then the raster frame time at 1920x1080 and 640x360 with these materials against the plain
per-class materials, same geometry and cameras, in the same run (the first frame, which
uploads the textures and builds their mipmaps, is reported apart). The paper's figure
is Table 10's "damage texture generation, per building" (25 min, with the damage
masks). Not a test.

    python tools/bench_materials.py [--preset corner-1] [--frames 12]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from rastergen import pipeline
from rastergen.cameras import camera_from_sensor, look_at
from rastergen.materials.compose import textured_meshes
from rastergen.render import RasterRenderer
from rastergen.scene import building_scene, scene_from_building

ROOT = Path(__file__).resolve().parent.parent
PAPER_S = 25 * 60


def _texels(scene) -> int:
    """Texels per map over the scene's materials (a relief shares its face's)."""
    seen: set[int] = set()
    total = 0
    for m in scene.meshes:
        if m.material.base_color_map is not None and id(m.material) not in seen:
            seen.add(id(m.material))
            total += m.material.base_color_map.shape[0] * m.material.base_color_map.shape[1]
    return total


def _frames(scene, cameras) -> tuple[float, float, dict]:
    with RasterRenderer() as r:
        t = time.perf_counter()
        r.render(scene, cameras[0])
        first = time.perf_counter() - t
        stats = r.scene_stats(scene)
        times = []
        for cam in cameras[1:]:
            t = time.perf_counter()
            r.render(scene, cam)
            times.append(time.perf_counter() - t)
    return first, statistics.median(times), stats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="corner-1")
    parser.add_argument("--frames", type=int, default=12)
    args = parser.parse_args()
    path = ROOT / "configs" / "buildings" / f"{args.preset}.yaml"
    config = pipeline.load_config(path)
    seeds = config.building_seeds()
    run = pipeline.BuildingRun(config, base_dir=path.parent)
    texel = config.damage.texel_mm
    building, damage = run.building, run.damage

    t = time.perf_counter()
    scene = building_scene(building, textured_meshes(building, seeds, damage))
    t_two = time.perf_counter() - t
    t = time.perf_counter()
    textured_meshes(building, seeds, damage, workers=1)
    t_one = time.perf_counter() - t
    print(f"{args.preset} at {texel:g} mm: {_texels(scene) / 1e6:.0f} M texels per map\n")
    print(f"{'texture generation':<28}{'seconds':>9}{'paper s':>9}{'speed-up':>10}")
    print(f"{'  2 threads':<28}{t_two:>9.1f}{PAPER_S:>9}{PAPER_S / t_two:>9.0f}x")
    print(f"{'  1 thread':<28}{t_one:>9.1f}{PAPER_S:>9}{PAPER_S / t_one:>9.0f}x")

    plain = scene_from_building(building)
    lo, hi = building.bounds()
    centre = (lo + hi) / 2
    radius = 1.6 * float(np.linalg.norm(hi - lo))
    print(f"\n{'frame (median ms)':<28}{'plain':>9}{'materials':>11}{'first frame s':>15}")
    stats = {}
    for w, h in ((1920, 1080), (640, 360)):
        cams = []
        for k in range(args.frames):
            a = 2 * np.pi * k / args.frames
            eye = centre + radius * np.array([np.cos(a), np.sin(a), 0.45])
            R, tt = look_at(eye, centre)
            cams.append(camera_from_sensor("dji_phantom3", w, h, R, tt))
        _, t_plain, stats["plain"] = _frames(plain, cams)
        first, t_mat, stats["materials"] = _frames(scene, cams)
        print(f"{f'  {w}x{h}':<28}{t_plain * 1000:>9.0f}{t_mat * 1000:>11.0f}{first:>15.1f}")
    for name, st in stats.items():
        print(
            f"{name}: {st['draws']} draws per pass, textures resident "
            f"{st['texture_bytes'] / 2**30:.2f} GiB (with mipmaps)"
        )
    print(
        "\npaper = Table 10, damage texture generation per building (with the masks); "
        "plain = uniform per-class materials; first frame = texture upload and mipmaps"
    )


if __name__ == "__main__":
    main()
