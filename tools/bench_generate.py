"""Benchmark: ``rastergen generate`` end to end, against the paper's Table 10.

Generates the quickstart config's dataset (one damaged building in its city, a UAV
survey and ground views, every output written) at 1920x1080 and at 640x360, each into
a fresh folder, and reports the stages like the paper's Table 10 (global and local
analysis, damage, materials, scene, cameras, rendering, writing) and the frame rate
of the frame loop (render + write, after the building's textures are uploaded), once
each without the prepared-scene cache. Then, in ``--rounds`` interleaved rounds with
the scene from the cache, the frames written per second and the reference: the same
frames rendered with the same renderer and nothing written. The paper's figure is about
108 s per fully annotated 1920x1080 frame on two GPUs (Table 10). The FE panel cache
is used when warm (run it once cold to see the cold analysis time). Not a test.

    python tools/bench_generate.py [--config configs/quickstart.yaml] [--rounds 3]
    python tools/bench_generate.py --every-frame-at-size   # close-ups too

A survey with its own ``size`` (the quickstart's close-ups, 1280x720) renders at it in
both columns; ``--every-frame-at-size`` drops those sizes, so that every frame is
1920x1080 in one column and 640x360 in the other.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import tempfile
import time
from pathlib import Path

from rastergen.generate import GenerateResult, frame_jobs, generate, render_passes
from rastergen.pipeline import BuildingRun
from rastergen.render.raster import RasterRenderer
from rastergen.spec import load_config
from rastergen.store.cache import SceneCache

ROOT = Path(__file__).resolve().parent.parent
PAPER_S_PER_FRAME = 108.0
STAGES = (
    "global analysis",
    "local analysis",
    "damage",
    "materials",
    "prepare",
    "cameras",
    "upload",
    "render",
    "write",
    "frame loop",
)


def _every_frame_at(config):
    """``config`` with every survey at the run's image size (no survey's own size)."""
    surveys = [s.model_copy(update={"size": None}) for s in config.dataset.surveys]
    dataset = config.dataset.model_copy(update={"surveys": surveys})
    return config.model_copy(update={"dataset": dataset})


def _render_only(config, config_path: Path, cache: SceneCache) -> tuple[int, float]:
    """Frames and seconds to render every frame of building 0 without writing."""
    run = BuildingRun(config, 0, config.dataset.damaged, config_path.parent, cache=cache)
    jobs, passes = frame_jobs([run]), render_passes(config)
    with RasterRenderer(msaa=config.render.msaa) as r:
        r.prepare(run.survey_scene(jobs[0].survey))  # upload outside the timing
        t = time.perf_counter()
        for job in jobs:
            r.render(run.survey_scene(job.survey), job.view.camera, passes)
        return len(jobs), time.perf_counter() - t


def _generate(config, path: Path, cache: SceneCache | None) -> tuple[GenerateResult, dict, int]:
    folder = Path(tempfile.mkdtemp(prefix="bench_generate_"))
    try:
        result = generate(config, path, folder / "ds", progress=False, cache=cache)
        timing = json.loads((folder / "ds" / "timing.json").read_text())
        size = sum(p.stat().st_size for p in (folder / "ds").rglob("*") if p.is_file())
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return result, timing, size


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(ROOT / "configs" / "quickstart.yaml"))
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument(
        "--every-frame-at-size",
        action="store_true",
        help="render the surveys with a size of their own (close-ups) at the column's size too",
    )
    args = parser.parse_args()
    path = Path(args.config)
    sizes = ((1920, 1080), (640, 360))
    configs = {s: load_config(path, {"render": {"width": s[0], "height": s[1]}}) for s in sizes}
    if args.every_frame_at_size:
        configs = {s: _every_frame_at(c) for s, c in configs.items()}
    # the stages of Table 10: one run per size without the prepared-scene cache
    stages = {s: _generate(c, path, None) for s, c in configs.items()}
    # frames/s: the frame loop and rendering alone, in interleaved rounds, the scene
    # from the cache (made once), so that the machine's load hits both alike
    cache = SceneCache()
    loop: dict = {s: [] for s in sizes}
    ref: dict = {s: [] for s in sizes}
    for _ in range(args.rounds):
        for s, config in configs.items():
            result, timing, _ = _generate(config, path, cache)
            loop[s].append(result.frames / timing["frame loop"])
            n, t_ref = _render_only(config, path, cache)
            ref[s].append(n / t_ref)
    cols = [f"{w}x{h}" for w, h in sizes]
    print(f"{'stage (s), no cache':<26}" + "".join(f"{c:>14}" for c in cols))
    for name in STAGES:
        print(
            f"{'  ' + name:<26}" + "".join(f"{stages[s][1].get(name, 0.0):>14.1f}" for s in sizes)
        )
    print(f"{'frames':<26}" + "".join(f"{stages[s][0].frames:>14d}" for s in sizes))
    print(f"{'dataset MB':<26}" + "".join(f"{stages[s][2] / 1e6:>14.1f}" for s in sizes))
    print(f"\nframes/s, median of {args.rounds} interleaved rounds (each round's value)")
    for label, data in (("frames written (loop)", loop), ("ref: render only", ref)):
        print(
            f"{'  ' + label:<26}" + "".join(f"{statistics.median(data[s]):>14.2f}" for s in sizes)
        )
        for s in sizes:
            print(f"{'':<8}{f'{s[0]}x{s[1]}':>12}: " + ", ".join(f"{v:.2f}" for v in data[s]))
    ratio = {
        s: statistics.median([a / b for a, b in zip(loop[s], ref[s], strict=True)]) for s in sizes
    }
    print(f"{'  written / render only':<26}" + "".join(f"{ratio[s]:>14.2f}" for s in sizes))
    print(
        f"\npaper (Table 10): {PAPER_S_PER_FRAME:.0f} s per fully annotated 1920x1080 frame "
        "on two GPUs; frame loop = wall time of rendering and writing (writer threads "
        "overlap the renderer, so render + write exceeds it); ref = the same frames "
        "rendered by the same renderer, nothing written; targets: 5 frames/s written at "
        "1920x1080, 20 at 640x360"
    )


if __name__ == "__main__":
    main()
