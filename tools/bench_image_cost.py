"""Benchmark: the image pass's cost at 1920x1080 against another rastergen tree.

The realism budget is stated against the frame time before the work: this renders the
image pass (``rgb`` only, after a warm-up, medians of ``--frames``) of
``tools/bench_fidelity.py``'s ten views of the quickstart with the config's renderer
settings (ambient occlusion as configured), once with this tree and once with the
``--reference`` tree (e.g. a ``git worktree`` of an older commit), each in its own
process, ``--rounds`` times in turn (the order of the two swapped every round: on a
shared 2-core machine a process's frame times drift by 30 % from one process to the
next), and prints per view the medians over all rounds and their ratio. Not a test.

    git worktree add /tmp/before 2c6ed78
    python tools/bench_image_cost.py --reference /tmp/before [--rounds 5]
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def measure(config_path: str, frames: int) -> dict[str, float]:
    """ms per image pass per view, with the rastergen importable here."""
    sys.path.insert(0, str(ROOT / "tools"))
    import bench_fidelity as bf

    from rastergen.pipeline import BuildingRun, load_config
    from rastergen.render.raster import RasterRenderer
    from rastergen.scene.solar import daylight_at
    from rastergen.store.cache import SceneCache

    config = load_config(config_path)
    run = BuildingRun(config, 0, cache=SceneCache())
    lo, hi = run.building.bounds()
    options = inspect.signature(RasterRenderer).parameters
    kw = {}
    if "ambient_occlusion" in options:  # older trees have no such option
        kw["ambient_occlusion"] = config.render.ambient_occlusion
    if "windows" in options:  # nor this one (rastergen.render.windows)
        kw["windows"] = config.render.windows
    out = {}
    with RasterRenderer(**kw) as r:
        for v in bf.views():
            az, el, overcast = bf.SUNS[v.sun]
            sun, sky = daylight_at(az, el, overcast)
            scene = run.scene(sun, sky)
            cam = bf._camera(v, lo, hi, 1920, 1080)
            r.render(scene, cam, ("rgb",))
            times = []
            for _ in range(frames):
                t = time.perf_counter()
                r.render(scene, cam, ("rgb",))
                times.append((time.perf_counter() - t) * 1e3)
            out[v.name] = statistics.median(times)
    return out


def _run(tree: Path, config: str, frames: int) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--measure", config]
    cmd += ["--frames", str(frames)]
    done = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reference", type=Path, help="the other rastergen tree (a checkout)")
    ap.add_argument("--config", default=str(ROOT / "configs" / "quickstart.yaml"))
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--measure", metavar="CONFIG", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.measure:  # the child process: one tree, one round
        print(json.dumps(measure(args.measure, args.frames)))
        return
    if args.reference is None:
        ap.error("--reference: the rastergen tree to compare with (e.g. a git worktree)")
    ref_runs, new_runs = [], []
    for i in range(args.rounds):
        turn = [(ref_runs, args.reference.resolve()), (new_runs, ROOT)]
        for runs, tree in turn[:: 1 if i % 2 == 0 else -1]:
            runs.append(_run(tree, args.config, args.frames))
    print(
        f"\nimage pass at 1920x1080, ms (median of {args.frames} frames, then of "
        f"{args.rounds} rounds in turn); reference: {args.reference}\n"
    )
    print("| view | reference | this tree | ratio |")
    print("|---|---|---|---|")
    ratios = []
    for view in ref_runs[0]:
        ref = statistics.median(r[view] for r in ref_runs)
        new = statistics.median(r[view] for r in new_runs)
        ratios.append(new / ref)
        print(f"| {view} | {ref:.1f} | {new:.1f} | {new / ref:.2f}x |")
    print(f"| **median ratio** | | | **{statistics.median(ratios):.2f}x** |")
    # the spread: each round's own median ratio over the views (its pair of processes)
    per_round = [
        statistics.median(n[v] / r[v] for v in r) for r, n in zip(ref_runs, new_runs, strict=True)
    ]
    print("\nmedian ratio per round: " + ", ".join(f"{x:.2f}x" for x in per_round))


if __name__ == "__main__":
    main()
