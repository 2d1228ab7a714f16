"""Benchmark: ``rastergen generate`` end to end, against the paper's Table 10.

Generates the quickstart config's dataset (one damaged building in its city, a UAV
survey and ground views, every output written) at 1920x1080 and at 640x360, each into
a fresh folder, and reports the stages like the paper's Table 10 (global and local
analysis, damage, materials, scene, cameras, rendering, writing) and the frame rate
of the frame loop (render + write, after the building's textures are uploaded). In
the same run, the reference: the same frames
rendered with the same renderer and nothing written. The paper's figure is about
108 s per fully annotated 1920x1080 frame on two GPUs (Table 10). The FE panel cache
is used when warm (run it once cold to see the cold analysis time). Not a test.

    python tools/bench_generate.py [--config configs/quickstart.yaml]
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from pathlib import Path

from rastergen.generate import frame_jobs, generate, render_passes
from rastergen.pipeline import BuildingRun
from rastergen.render.raster import RasterRenderer
from rastergen.spec import load_config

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


def _render_only(config, config_path: Path) -> tuple[int, float]:
    """Frames and seconds to render every frame of building 0 without writing."""
    run = BuildingRun(config, 0, config.dataset.damaged, config_path.parent)
    jobs, passes = frame_jobs([run]), render_passes(config)
    with RasterRenderer(msaa=config.render.msaa) as r:
        r.prepare(run.survey_scene(jobs[0].survey))  # upload outside the timing
        t = time.perf_counter()
        for job in jobs:
            r.render(run.survey_scene(job.survey), job.view.camera, passes)
        return len(jobs), time.perf_counter() - t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(ROOT / "configs" / "quickstart.yaml"))
    args = parser.parse_args()
    path = Path(args.config)
    rows = []
    for w, h in ((1920, 1080), (640, 360)):
        config = load_config(path, {"render": {"width": w, "height": h}})
        folder = Path(tempfile.mkdtemp(prefix="bench_generate_"))
        try:
            t = time.perf_counter()
            result = generate(config, path, folder / "ds", progress=False)
            total = time.perf_counter() - t
            timing = json.loads((folder / "ds" / "timing.json").read_text())
            size = sum(p.stat().st_size for p in (folder / "ds").rglob("*") if p.is_file())
        finally:
            shutil.rmtree(folder, ignore_errors=True)
        n, t_ref = _render_only(config, path)
        loop = timing["frame loop"]
        rows.append((f"{w}x{h}", result.frames, total, timing, loop, n / t_ref, size))
    print(f"{'stage (s)':<24}" + "".join(f"{r[0]:>14}" for r in rows))
    for stage in STAGES:
        print(f"{'  ' + stage:<24}" + "".join(f"{r[3].get(stage, 0.0):>14.1f}" for r in rows))
    print(f"{'  total (wall)':<24}" + "".join(f"{r[2]:>14.1f}" for r in rows))
    print(f"{'frames':<24}" + "".join(f"{r[1]:>14d}" for r in rows))
    print(f"{'dataset MB':<24}" + "".join(f"{r[6] / 1e6:>14.1f}" for r in rows))
    print(f"{'frame loop frames/s':<24}" + "".join(f"{r[1] / r[4]:>14.2f}" for r in rows))
    print(f"{'end to end frames/s':<24}" + "".join(f"{r[1] / r[2]:>14.2f}" for r in rows))
    print(f"{'ref: render only /s':<24}" + "".join(f"{r[5]:>14.2f}" for r in rows))
    print(f"{'s per frame (loop)':<24}" + "".join(f"{r[4] / r[1]:>14.3f}" for r in rows))
    print(
        f"\npaper (Table 10): {PAPER_S_PER_FRAME:.0f} s per fully annotated 1920x1080 frame "
        "on two GPUs; frame loop = wall time of rendering and writing (the writer thread "
        "overlaps the renderer, so render + write exceeds it); ref = the same frames "
        "rendered by the same renderer, nothing written"
    )


if __name__ == "__main__":
    main()
