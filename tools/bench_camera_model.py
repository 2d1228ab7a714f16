"""Benchmark: the camera model's cost per frame, and JPEG against PNG encoding.

One process, one scene (a bundled preset, undamaged, no city), an orbit of cameras at
``--size`` (1920x1080 by default). Median wall time per frame (after warm-up) of:

  * reference: the raster render alone, RGB through the shader's tone curve (today's
    path, ``camera_model: null``), read back to numpy;
  * the same render with ``linear_rgb`` (float32 radiance target, tone curve in Python);
  * each camera-model stage on that frame's radiance, and the whole model with every
    stage on (``FULL`` below), JPEG quality drawn as in a dataset;
  * writing the RGB image: PNG (zlib 1, SUB filter: the dataset writer's) and JPEG at
    95 and 85 (the file sizes too), of the render and of the camera model's (noisy)
    image.

Everything is measured in this one command against the reference in the same run. Not
a test.

    python tools/bench_camera_model.py [--frames 10] [--preset corner-1] [--size 1920x1080]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
FULL = {
    "exposure": {"mode": "auto", "ev": [-0.3, 0.3]},
    "white_balance": {"gain_r": [0.9, 1.1], "gain_b": [0.9, 1.1]},
    "vignetting": {"strength": [0.5, 1.0]},
    "chromatic_aberration": {"lateral_px": [0.5, 1.5]},
    "motion_blur": {"speed_m_s": 5.0, "exposure_s": 0.004},
    "defocus": {"f_number": 2.8},
    "noise": {"full_well_e": [6000, 20000], "read_noise_e": [2, 5]},
}
STAGES: dict[str, dict] = {
    "vignetting": {"vignetting": {"strength": 1.0}},
    "chromatic aberration": {"chromatic_aberration": {"lateral_px": 1.0}},
    "motion blur (5 m/s, 4 ms)": {"motion_blur": {"speed_m_s": 5.0, "exposure_s": 0.004}},
    "defocus (f/2.8)": {"defocus": {"f_number": 2.8}},
    "auto exposure": {"exposure": {"mode": "auto"}},
    "noise": {"noise": {"full_well_e": 10000, "read_noise_e": 3}},
    "none (tone curve only)": {},
}


def _median_ms(fn: Callable[[int], object], frames: int, warm: int = 1) -> float:
    for k in range(warm):
        fn(k)
    times = []
    for k in range(frames):
        t = time.perf_counter()
        fn(k)
        times.append((time.perf_counter() - t) * 1000)
    return statistics.median(times)


def setup(preset: str, width: int, height: int):
    from rastergen.cameras.from_spec import camera_from_options
    from rastergen.geometry import build_building
    from rastergen.scene import scene_from_building
    from rastergen.spec import load_config
    from rastergen.spec.render import RenderOptions

    spec = load_config(ROOT / "configs" / "buildings" / f"{preset}.yaml").building_spec()
    building = build_building(spec)
    scene = scene_from_building(building)
    cams = []
    for az in range(-60, 60, 10):
        opts = RenderOptions.model_validate(
            {"width": width, "height": height, "camera": {"orbit": {"azimuth_deg": az}}}
        )
        cams.append(camera_from_options(opts, building.bounds()))
    return scene, cams


def main() -> None:
    from rastergen.dataset.writer import write_rgb
    from rastergen.render.camera_model import camera_shot
    from rastergen.render.raster import RasterRenderer
    from rastergen.seeding import Seeds
    from rastergen.spec.render import RenderOptions

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--preset", default="corner-1")
    ap.add_argument("--size", default="1920x1080")
    args = ap.parse_args()
    w, h = (int(x) for x in args.size.split("x"))
    scene, cams = setup(args.preset, w, h)
    rows: list[tuple[str, float, str]] = []
    with RasterRenderer() as today:
        ref = _median_ms(lambda k: today.render(scene, cams[k % len(cams)]), args.frames)
        rgb = today.render(scene, cams[0])["rgb"]
    rows.append(("render, camera model off (reference)", ref, ""))
    with RasterRenderer(linear_rgb=True) as linear:
        lin = _median_ms(lambda k: linear.render(scene, cams[k % len(cams)]), args.frames)
        frame = linear.render(scene, cams[0])
    rows.append(("render, linear radiance (model on)", lin, ""))
    forward = np.asarray(cams[0].R[0])  # flying along the image's x axis
    for name, section in STAGES.items():
        opts = RenderOptions(camera_model=section)
        ms = _median_ms(
            lambda k, o=opts: camera_shot(frame, o, Seeds(k), scene.exposure, forward),
            args.frames,
        )
        rows.append((f"camera model: {name}", ms, ""))
    opts = RenderOptions(camera_model=FULL, output={"format": "jpg", "jpeg_quality": [85, 95]})
    full = _median_ms(
        lambda k: camera_shot(frame, opts, Seeds(k), scene.exposure, forward), args.frames
    )
    rows.append(("camera model: every stage on", full, ""))
    shot = camera_shot(frame, opts, Seeds(0), scene.exposure, forward)[0]["rgb"]
    with tempfile.TemporaryDirectory() as tmp:
        for image, what in ((rgb, "render"), (shot, "camera model (noisy)")):
            for fmt, q in (("PNG (zlib 1, SUB)", None), ("JPEG q95", 95), ("JPEG q85", 85)):
                stem = Path(tmp) / f"img{q}"
                ms = _median_ms(lambda k, s=stem, i=image, q=q: write_rgb(s, i, q), args.frames)
                size = write_rgb(stem, image, q).stat().st_size
                rows.append((f"write {fmt}: {what}", ms, f"{size / 1e6:.2f} MB"))
    print(f"camera model, {w}x{h}, {args.preset}, median of {args.frames} frames")
    print(f"{'step':<48} {'ms':>8} {'x reference':>12}  file")
    for name, ms, note in rows:
        print(f"{name:<48} {ms:>8.1f} {ms / ref:>12.2f}  {note}")


if __name__ == "__main__":
    main()
