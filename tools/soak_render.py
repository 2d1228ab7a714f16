"""Soak: thousands of frames from one long-lived renderer; resident memory must stay flat.

Renders ``--frames`` frames (every pass, read back to numpy) of one scene from a moving
camera, and also switches image size and re-uploads the scene now and then, the things
a flight-path sweep does. Prints resident memory (VmRSS) after warm-up and at the end,
against the budget of 5 % growth. Not a test.

    python tools/soak_render.py [--frames 2000] [--size 640x360]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_render import setup_scene

from rastergen.render.raster import RasterRenderer
from rastergen.scene import Scene


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--size", default="640x360")
    # warm-up covers the first scene switch and size change: llvmpipe compiles and caches
    # its shader and state variants lazily, once, in the first few hundred frames
    parser.add_argument("--warmup", type=int, default=500)
    args = parser.parse_args()
    w, h = (int(x) for x in args.size.split("x"))
    scene, cams = setup_scene("corner-1", w, h)
    _, small = setup_scene("corner-1", w // 2, h // 2)
    times, base, trace = [], None, []
    with RasterRenderer() as r:
        for k in range(args.frames):
            if k == args.warmup:
                base = rss_mb()
            if k % 250 == 125:  # a new scene object: the old one's GL objects must go
                scene = Scene(scene.meshes, scene.sun, scene.sky, scene.exposure)
            cam = small[k % len(small)] if k % 100 == 50 else cams[k % len(cams)]
            t = time.perf_counter()
            frame = r.render(scene, cam)
            times.append((time.perf_counter() - t) * 1000)
            del frame
            if k % 250 == 0:
                trace.append(f"{k}: {rss_mb():.0f}")
        end = rss_mb()
    growth = (end - base) / base * 100
    print("resident memory (MB) by frame: " + ", ".join(trace))
    print(
        f"{args.frames} frames at {w}x{h} (every 100th at {w // 2}x{h // 2}, a new scene "
        "every 250): median "
        f"{statistics.median(times):.1f} ms/frame"
    )
    print(
        f"resident memory after {args.warmup} frames: {base:.0f} MB, at the end: {end:.0f} MB,"
        f" growth {growth:+.1f} % (budget: below 5 %) -> {'OK' if growth < 5 else 'FAIL'}"
    )


if __name__ == "__main__":
    main()
