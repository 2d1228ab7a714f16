"""Benchmark: process start to the first labelled frame, with and without the
prepared-scene store.

For each config (default: the quickstart and damaged corner-1), in fresh processes
one after the other in this one command:
  * reference, no store (``--no-cache``, every open before the store): global and
    local analysis (FE panels from their own cache, as before), damage, materials,
    texture pages and mip chains, upload, first frame;
  * cold: an empty scene cache: all of the above, plus writing the entry;
  * warm: the same cache again: read the entry, upload its plan, first frame.
The first frame is 640x360 with every label pass, depth and RGB, from the first view
of the config's first survey (or the config's render camera without a dataset).
Per run: seconds from spawning the process to the first frame read back, and the
stages (``rastergen.pipeline.Timing``). Then the plugin's scene
(``rastergen.testing``): a fresh process that imports rastergen, prepares the
plugin's small scene and renders 10 labelled 320x240 frames, cold and warm. Not a
test.

    python tools/bench_open.py [--configs configs/quickstart.yaml ...] [--repeat 1]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ["configs/quickstart.yaml", "configs/buildings/corner-1.yaml"]


def child_open(config: str, cache_dir: str | None) -> dict:
    """One open, in this process: prints nothing, returns its timings."""
    from rastergen import pipeline
    from rastergen.cameras.from_spec import camera_from_options
    from rastergen.render import RasterRenderer
    from rastergen.store.cache import SceneCache

    t_import = time.time()
    path = Path(config)
    cfg = pipeline.load_config(path, {"render": {"width": 640, "height": 360}})
    cache = SceneCache(Path(cache_dir)) if cache_dir else None
    run = pipeline.BuildingRun(cfg, base_dir=path.parent, cache=cache)
    if cfg.dataset is not None:
        scene = run.survey_scene(0)
        camera = next(v for views in run.views for v in views).camera
    else:
        scene = run.scene()
        camera = camera_from_options(cfg.render, run.building.bounds())
    with RasterRenderer() as r:
        t = time.perf_counter()
        r.prepare(scene)
        run.timing.add("upload", time.perf_counter() - t)
        t = time.perf_counter()
        frame = r.render(scene, camera)
        run.timing.add("first frame", time.perf_counter() - t)
        done = time.time()
        assert frame.arrays["instance"].any()
    return {"done": done, "imported": t_import, "stages": run.timing.seconds}


def child_plugin(cache_dir: str) -> dict:
    """The plugin's scene: prepare and 10 labelled 320x240 frames."""
    from rastergen.testing import Testbed

    t_import = time.time()
    bed = Testbed.open(cache_dir=Path(cache_dir))
    cams = (bed.cameras(10, 320, 240) + bed.views())[:10]
    frames = [bed.render(c, ("instance", "damage", "depth")) for c in cams]
    done = time.time()
    bed.close()
    assert len(frames) == 10 and all(f.arrays["instance"].any() for f in frames)
    return {"done": done, "imported": t_import, "stages": bed.timing.seconds}


def spawn(args: list[str]) -> dict:
    t0 = time.time()
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run(
        [sys.executable, __file__, *args], capture_output=True, text=True, env=env, check=False
    )
    if out.returncode != 0:
        sys.stderr.write(out.stderr)
        raise SystemExit(f"bench_open: child {args} failed")
    result = json.loads(out.stdout.strip().splitlines()[-1])
    result["total"] = result["done"] - t0
    result["import"] = result["imported"] - t0
    return result


def _row(name: str, runs: list[dict], ref: float | None) -> str:
    total = statistics.median(r["total"] for r in runs)
    stages = {}
    for key in sorted({k for r in runs for k in r["stages"]}):
        stages[key] = statistics.median(r["stages"].get(key, 0.0) for r in runs)
    top = sorted(stages.items(), key=lambda kv: -kv[1])[:6]
    parts = ", ".join(f"{k} {v:.1f}" for k, v in top if v >= 0.05)
    imp = statistics.median(r["import"] for r in runs)
    speed = f"{ref / total:6.1f}x" if ref else "   ref"
    return f"  {name:<10}{total:8.1f}{speed:>8}   import {imp:.1f}; {parts}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", nargs="+", default=DEFAULT)
    parser.add_argument("--repeat", type=int, default=1, help="runs per row (median)")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("--cache-dir", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child == "plugin":
        print(json.dumps(child_plugin(args.cache_dir)))
        return
    if args.child:
        print(json.dumps(child_open(args.child, args.cache_dir)))
        return
    work = Path(tempfile.mkdtemp(prefix="bench_open_"))
    try:
        print(
            "seconds from process start to the first labelled frame (median of "
            f"{args.repeat}); stages in seconds\n"
        )
        print(f"  {'':<10}{'total':>8}{'vs ref':>8}")
        for config in args.configs:
            print(config)
            cache = work / Path(config).stem
            ref = [spawn(["--child", config]) for _ in range(args.repeat)]
            cold, warm = [], []
            for _ in range(args.repeat):
                shutil.rmtree(cache, ignore_errors=True)
                cold.append(spawn(["--child", config, "--cache-dir", str(cache)]))
                warm.append(spawn(["--child", config, "--cache-dir", str(cache)]))
            r = statistics.median(x["total"] for x in ref)
            print(_row("no store", ref, None))
            print(_row("cold", cold, r))
            print(_row("warm", warm, r))
            size = sum(p.stat().st_size for p in cache.glob("*.rgscene"))
            print(f"  entry on disk: {size / 2**20:.0f} MB")
        print("plugin scene (rastergen.testing): prepare + 10 labelled 320x240 frames")
        cache = work / "plugin"
        cold, warm = [], []
        for _ in range(args.repeat):
            shutil.rmtree(cache, ignore_errors=True)
            cold.append(spawn(["--child", "plugin", "--cache-dir", str(cache)]))
            warm.append(spawn(["--child", "plugin", "--cache-dir", str(cache)]))
        print(_row("cold", cold, None))
        print(_row("warm", warm, statistics.median(x["total"] for x in cold)))
        print(
            "\nreference = no store, measured in this run; FE panels come from their "
            "own cache in every row"
        )
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
