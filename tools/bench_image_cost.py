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
    python tools/bench_image_cost.py --reference /tmp/before [--rounds 5] [--interleave]
        [--only VIEW ...]

``--interleave``: both trees in one process per round instead (each tree's modules
swapped into ``sys.modules`` while it runs, each with its own renderer and GL
context), their frames alternating view by view and frame by frame, so that whatever
makes one process slower than the next slows both trees alike.

``--images`` (with ``--interleave``): also how far the two trees' frames lie apart,
per view: mean FLIP between them (``flip-evaluator``), the share of pixels more than
8 levels apart and the mean level of each (a speed-up that should not change the
image, checked in the same run).

``--clock cpu``: each frame's CPU time (every thread of the process: llvmpipe's
rasterizer threads and the caller) instead of its wall time: the work a frame costs,
without the waits of a thread that another process held off the cores.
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

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _setup(config_path: str, only: list[str] | None = None):
    """A renderer with the config's settings and the ten views (name, scene, 1080p
    camera) of ``tools/bench_fidelity.py``, from the rastergen importable now."""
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
    views = []
    for v in bf.views():
        if only and v.name not in only:
            continue
        az, el, overcast = bf.SUNS[v.sun]
        sun, sky = daylight_at(az, el, overcast)
        views.append((v.name, run.scene(sun, sky), bf._camera(v, lo, hi, 1920, 1080)))
    return RasterRenderer(**kw), views


_CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}
_clock = _CLOCKS["wall"]


def measure(config_path: str, frames: int, only: list[str] | None = None) -> dict[str, float]:
    """ms per image pass per view, with the rastergen importable here."""
    sys.path.insert(0, str(ROOT / "tools"))
    renderer, views = _setup(config_path, only)
    out = {}
    with renderer as r:
        for name, scene, cam in views:
            r.render(scene, cam, ("rgb",))
            times = []
            for _ in range(frames):
                t = _clock()
                r.render(scene, cam, ("rgb",))
                times.append((_clock() - t) * 1e3)
            out[name] = statistics.median(times)
    return out


class _Tree:
    """One rastergen checkout imported beside others in this process: while inside
    ``with tree:`` its modules (and its own copy of ``bench_fidelity``) are the ones in
    ``sys.modules``, so that imports made at call time find this tree's."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.modules: dict[str, object] = {}
        self.saved: dict[str, object] = {}

    @staticmethod
    def _ours(name: str) -> bool:
        return name in ("rastergen", "bench_fidelity") or name.startswith("rastergen.")

    def __enter__(self) -> _Tree:
        self.saved = {k: sys.modules.pop(k) for k in list(sys.modules) if self._ours(k)}
        sys.modules.update(self.modules)  # type: ignore[arg-type]
        sys.path[:0] = [str(self.root), str(ROOT / "tools")]
        return self

    def __exit__(self, *exc) -> None:
        del sys.path[:2]
        self.modules = {k: sys.modules.pop(k) for k in list(sys.modules) if self._ours(k)}
        sys.modules.update(self.saved)  # type: ignore[arg-type]


def _apart(a: np.ndarray, b: np.ndarray) -> list[float]:
    """[mean FLIP, share of pixels more than 8 levels apart, mean level of a, of b]."""
    import flip_evaluator as flip

    fa, fb = a.astype(np.float32) / 255.0, b.astype(np.float32) / 255.0
    fmap, _, _ = flip.evaluate(fa, fb, "LDR", applyMagma=False)
    far = np.abs(a.astype(int) - b.astype(int)).max(axis=-1) > 8
    return [float(np.mean(fmap)), float(far.mean()), float(a.mean()), float(b.mean())]


def measure_both(
    reference: Path,
    config_path: str,
    frames: int,
    only: list[str] | None = None,
    images: bool = False,
) -> dict[str, list[float]]:
    """Per view, [reference ms, this tree's ms]: both trees in this process, their
    frames alternating (the order swapped every frame), medians of ``frames`` each;
    ``images``: then ``_apart`` of the two trees' last frames."""
    trees = [_Tree(reference), _Tree(ROOT)]
    setups = []
    for tree in trees:
        with tree:
            setups.append(_setup(config_path, only))
    out: dict[str, list[float]] = {}
    try:
        for k, (name, _, _) in enumerate(setups[0][1]):
            times: list[list[float]] = [[], []]
            last: list[np.ndarray] = [np.zeros(0), np.zeros(0)]
            for i in range(frames + 1):  # the first of each is a warm-up
                order = (0, 1) if i % 2 == 0 else (1, 0)
                for t in order:
                    renderer, views = setups[t]
                    _, scene, cam = views[k]
                    with trees[t]:
                        start = _clock()
                        last[t] = renderer.render(scene, cam, ("rgb",))["rgb"]
                        if i:
                            times[t].append((_clock() - start) * 1e3)
            out[name] = [statistics.median(times[0]), statistics.median(times[1])]
            if images:
                out[name] += _apart(*last)
    finally:
        for tree, (renderer, _) in zip(trees, setups, strict=True):
            with tree:
                renderer.close()
    return out


def _run(
    tree: Path, config: str, frames: int, only: list[str] | None, clock: str = "wall"
) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--measure", config]
    cmd += ["--frames", str(frames), "--clock", clock, *(["--only", *only] if only else [])]
    done = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--reference", type=Path, help="the other rastergen tree (a checkout)")
    ap.add_argument("--config", default=str(ROOT / "configs" / "quickstart.yaml"))
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument(
        "--interleave", action="store_true", help="both trees in one process, frames alternating"
    )
    ap.add_argument("--only", nargs="*", help="view names (default: all ten)")
    ap.add_argument("--clock", choices=sorted(_CLOCKS), default="wall", help="wall or CPU time")
    ap.add_argument(
        "--images", action="store_true", help="with --interleave: how far the frames lie apart"
    )
    ap.add_argument("--measure", metavar="CONFIG", help=argparse.SUPPRESS)
    ap.add_argument("--both", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    global _clock
    _clock = _CLOCKS[args.clock]
    if args.measure and args.both:  # the child process: both trees, one round
        both = measure_both(args.both, args.measure, args.frames, args.only, args.images)
        print(json.dumps(both))
        return
    if args.measure:  # the child process: one tree, one round
        print(json.dumps(measure(args.measure, args.frames, args.only)))
        return
    if args.reference is None:
        ap.error("--reference: the rastergen tree to compare with (e.g. a git worktree)")
    if args.images and not args.interleave:
        ap.error("--images: needs --interleave (both trees in one process)")
    ref_runs, new_runs = [], []
    apart: dict[str, list[float]] = {}
    for i in range(args.rounds):
        if args.interleave:
            cmd = [sys.executable, str(Path(__file__).resolve()), "--measure", args.config]
            cmd += ["--frames", str(args.frames), "--both", str(args.reference.resolve())]
            cmd += ["--clock", args.clock, *(["--images"] if args.images else [])]
            cmd += ["--only", *args.only] if args.only else []
            env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
            done = subprocess.run(
                cmd, cwd=ROOT, env=env, capture_output=True, text=True, check=True
            )
            both = json.loads(done.stdout.strip().splitlines()[-1])
            ref_runs.append({v: t[0] for v, t in both.items()})
            new_runs.append({v: t[1] for v, t in both.items()})
            apart = {v: t[2:] for v, t in both.items() if len(t) > 2}
            continue
        turn = [(ref_runs, args.reference.resolve()), (new_runs, ROOT)]
        for runs, tree in turn[:: 1 if i % 2 == 0 else -1]:
            runs.append(_run(tree, args.config, args.frames, args.only, args.clock))
    how = "in one process, frames alternating" if args.interleave else "in turn"
    print(
        f"\nimage pass at 1920x1080, {args.clock} ms (median of {args.frames} frames, then of "
        f"{args.rounds} rounds {how}); reference: {args.reference}\n"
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
    if apart:  # the last round's frames
        print("\nthe two trees' frames apart (the last round's):\n")
        print("| view | FLIP | pixels > 8 levels apart | mean level, reference | this tree |")
        print("|---|---|---|---|---|")
        for view, (f, far, a, b) in apart.items():
            print(f"| {view} | {f:.4f} | {100 * far:.2f} % | {a:.1f} | {b:.1f} |")


if __name__ == "__main__":
    main()
