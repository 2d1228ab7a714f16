"""Benchmark ``generate --ray`` against one process on this machine (the reference).

Generates a config (default: the quickstart) into fresh folders from a warm scene
cache, alternating one process and a local Ray instance (``--ray-cpus`` CPUs, render
tasks of ``--render-cpus``), and prints the median seconds and frames/s of each and
their ratio; the Ray time includes starting and stopping the local instance. Every
Ray dataset is checked byte for byte against the single-process one.

    python tools/bench_ray.py [--config configs/quickstart.yaml] [--rounds 3]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from rastergen import pipeline
from rastergen.cluster import RayOptions, generate_on_ray
from rastergen.generate import generate
from rastergen.store.cache import SceneCache

REPO = Path(__file__).resolve().parent.parent


def _files(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != "timing.json"
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=REPO / "configs" / "quickstart.yaml")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--ray-cpus", type=int, default=2)
    parser.add_argument("--render-cpus", type=int, default=2)
    parser.add_argument("--chunk", type=int, default=16)
    args = parser.parse_args()
    config = pipeline.load_config(args.config)
    cache = SceneCache()
    tmp = Path(tempfile.mkdtemp(prefix="bench_ray_"))
    try:
        print("warming the scene cache ...", file=sys.stderr)
        first = generate(config, args.config, tmp / "warm", progress=False, cache=cache)
        reference = _files(tmp / "warm")
        options = RayOptions(None, args.ray_cpus, args.render_cpus, args.chunk)
        times: dict[str, list[float]] = {"one process": [], "ray": []}
        for r in range(args.rounds):
            for name in ("one process", "ray"):
                out = tmp / f"{name.replace(' ', '_')}{r}"
                t = time.perf_counter()
                if name == "ray":
                    generate_on_ray(config, args.config, out, options, progress=False, cache=cache)
                else:
                    generate(config, args.config, out, progress=False, cache=cache)
                times[name].append(time.perf_counter() - t)
                if _files(out) != reference:
                    raise SystemExit(f"{out}: not the same bytes as the single-process dataset")
                shutil.rmtree(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    frames = first.frames
    ref = statistics.median(times["one process"])
    print(f"{args.config.name}: {frames} frames, warm cache, {args.rounds} rounds (medians)")
    print("| run | seconds | frames/s | vs one process |")
    print("|---|---|---|---|")
    for name, ts in times.items():
        m = statistics.median(ts)
        label = (
            name
            if name != "ray"
            else (
                f"--ray ({args.ray_cpus} CPUs, render tasks of {args.render_cpus}, "
                f"{args.chunk} frames)"
            )
        )
        print(f"| {label} | {m:.1f} | {frames / m:.2f} | {ref / m:.2f}x |")


if __name__ == "__main__":
    main()
