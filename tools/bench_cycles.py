"""Benchmark: seconds per frame, Cycles on the CPU against the raster backend.

The quickstart building, damaged and textured, in its city block under the sun of
its first survey, rendered from its first UAV views by both backends at the same
resolution, in one run: the raster backend with every pass, Cycles with the image at
16 and 64 samples plus its one-sample label render (median of the frames after the
first; the first frames, which upload or translate the scene, are reported apart).
The paper rendered with Cycles on two GPUs: about 108 s per annotated 1920x1080
frame (Table 10). Not a test; needs the Cycles environment (RASTERGEN_CYCLES=1).

    python tools/bench_cycles.py [--frames 3] [--sizes 640x360,1920x1080] [--samples 16,64]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from rastergen.generate import frame_jobs
from rastergen.pipeline import BuildingRun
from rastergen.render import RasterRenderer
from rastergen.render.cycles import CyclesRenderer
from rastergen.spec import load_config

ROOT = Path(__file__).resolve().parent.parent


def _time(renderer, scene, cameras) -> tuple[float, float]:
    t = time.perf_counter()
    renderer.render(scene, cameras[0])
    first = time.perf_counter() - t
    times = []
    for cam in cameras[1:]:
        t = time.perf_counter()
        renderer.render(scene, cam)
        times.append(time.perf_counter() - t)
    return first, statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=3)
    parser.add_argument("--sizes", default="640x360,1920x1080")
    parser.add_argument("--samples", default="16,64", help="Cycles samples per pixel")
    args = parser.parse_args()
    path = ROOT / "configs" / "quickstart.yaml"
    print(f"{'size':<12}{'backend':<22}{'s per frame':>12}{'first frame s':>15}{'vs raster':>11}")
    for size in args.sizes.split(","):
        w, h = (int(x) for x in size.split("x"))
        config = load_config(path, {"render": {"width": w, "height": h}})
        run = BuildingRun(config, 0, base_dir=path.parent)
        jobs = frame_jobs([run])
        scene = run.survey_scene(jobs[0].survey)
        cams = [j.view.camera for j in jobs[: args.frames + 1]]
        with RasterRenderer() as r:
            first, raster = _time(r, scene, cams)
        print(f"{size:<12}{'raster (all passes)':<22}{raster:>12.3f}{first:>15.1f}{1:>10.0f}x")
        for samples in (int(x) for x in args.samples.split(",")):
            with CyclesRenderer(samples=samples) as c:
                first, cyc = _time(c, scene, cams)
            name = f"cycles {samples} spp"
            print(f"{size:<12}{name:<22}{cyc:>12.2f}{first:>15.1f}{cyc / raster:>10.0f}x")
    print("\npaper (Table 10): about 108 s per fully annotated 1920x1080 frame, Cycles, two GPUs")


if __name__ == "__main__":
    main()
