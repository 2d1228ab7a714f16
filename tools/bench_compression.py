"""Benchmark: GPU block compression on llvmpipe for the surface maps, against the
uncompressed maps measured in the same run.

Lists the compressed texture formats the GL exposes (S3TC, RGTC, BPTC, ETC2, ASTC) and
whether the driver compresses each on upload. Then, on the damaged quickstart scene
(prepared-scene cache), per variant of the surface map (normal xy, roughness, metal):
upload seconds, resident texture bytes, the median frame time at 1920x1080 and
640x360 over UAV views (every pass), and the RGB error against the uncompressed render
(mean absolute difference, share of pixels within 8 levels) beside the texture-page
test's tolerance (> 99 % within 8 levels, mean < 0.5). Labels are compared too: they
must stay exact. The base map is not compressed in any variant: its alpha holds the
damage labels. Not a test.

    python tools/bench_compression.py [--frames 8]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
FORMATS = {
    "S3TC DXT5": 0x83F3,
    "S3TC DXT5 sRGB": 0x8C4F,
    "RGTC2 (BC5, 2 channels)": 0x8DBD,
    "BPTC": 0x8E8C,
    "BPTC sRGB": 0x8E8D,
    "ETC2 RGBA8": 0x9278,
    "ASTC 4x4": 0x93B0,
}
EXTENSIONS = ("s3tc", "dxt", "rgtc", "bptc", "es3_compatibility", "etc", "astc")


def formats_table() -> None:
    from rastergen.render.context import create_context

    ctx = create_context()
    exts = sorted(e for e in ctx.extensions if any(k in e.lower() for k in EXTENSIONS))
    print("extensions:", ", ".join(exts))
    rng = np.random.default_rng(0)
    small = rng.integers(0, 256, (8, 8, 4)).astype(np.float32)
    import cv2

    image = np.clip(cv2.resize(small, (512, 512), interpolation=cv2.INTER_CUBIC), 0, 255)
    image = image.astype(np.uint8)
    print(f"\n{'format':<26}{'compresses on upload':>22}{'ms / MPx':>10}{'mean abs err':>14}")
    for name, fmt in FORMATS.items():
        comps = 2 if "RGTC2" in name else 4
        data = np.ascontiguousarray(image[..., :comps])
        t = time.perf_counter()
        tex = ctx.texture((512, 512), comps, data.tobytes(), internal_format=fmt)
        ctx.finish()
        dt = (time.perf_counter() - t) / 0.262144 * 1000
        err = ctx.error
        ok = err == "GL_NO_ERROR"
        back = np.frombuffer(tex.read(), np.uint8).reshape(512, 512, comps) if ok else None
        mae = f"{np.abs(back.astype(int) - data).mean():.2f}" if back is not None else "-"
        print(
            f"{name:<26}{'yes' if ok else 'no (' + err + ')':>22}{dt if ok else 0:>10.0f}{mae:>14}"
        )
        tex.release()
    ctx.release()


def variants(frames: int) -> None:
    from rastergen import pipeline
    from rastergen.render import RasterRenderer
    from rastergen.store.cache import SceneCache

    path = ROOT / "configs" / "quickstart.yaml"
    config = pipeline.load_config(path)
    run = pipeline.BuildingRun(config, base_dir=path.parent, cache=SceneCache())
    scene = run.survey_scene(0)
    views = run.views[0][:frames]
    rows, ref = [], {}
    print(
        f"\n{'surface map':<12}{'upload s':>9}{'MB':>7}{'1080p ms':>10}{'360p ms':>9}"
        f"{'mean |dRGB|':>13}{'<= 8 levels':>13}{'labels':>8}"
    )
    for variant in ("none", "s3tc", "bptc"):
        out = {}
        with RasterRenderer(surface_compression=variant) as r:
            t = time.perf_counter()
            r.prepare(scene)
            upload = time.perf_counter() - t
            stats = r.scene_stats(scene)
            for w, h in ((1920, 1080), (640, 360)):
                cams = [_resized(v.camera, w, h) for v in views]
                r.render(scene, cams[0])
                times, got = [], []
                for c in cams:
                    t = time.perf_counter()
                    got.append(r.render(scene, c))
                    times.append(time.perf_counter() - t)
                out[(w, h)] = (statistics.median(times) * 1000, got)
        if variant == "none":
            ref = out
        frames_1080 = out[(1920, 1080)][1]
        base_1080 = ref[(1920, 1080)][1]
        diffs = [
            np.abs(a["rgb"].astype(int) - b["rgb"]).max(-1)
            for a, b in zip(frames_1080, base_1080, strict=True)
        ]
        mean = float(np.mean([d.mean() for d in diffs]))
        within = float(np.mean([(d <= 8).mean() for d in diffs]))
        exact = all(
            np.array_equal(a[p], b[p])
            for a, b in zip(frames_1080, base_1080, strict=True)
            for p in ("instance", "damage", "damage_state", "depth")
        )
        rows.append(variant)
        print(
            f"{variant:<12}{upload:>9.2f}{stats['texture_bytes'] / 2**20:>7.0f}"
            f"{out[(1920, 1080)][0]:>10.0f}{out[(640, 360)][0]:>9.1f}{mean:>13.3f}"
            f"{100 * within:>12.2f}%{'exact' if exact else 'DIFFER':>8}"
        )
    print(
        "\nreference = 'none' (uncompressed RGBA8 surface maps), same run; tolerance of "
        "tests/render/test_pages.py: > 99 % within 8 levels and mean < 0.5. MB counts "
        "uncompressed bytes (the renderer's own tally)."
    )


def _resized(camera, width: int, height: int):
    from rastergen.cameras import Camera

    s = width / camera.width
    K = camera.K.copy()
    K[0] *= s
    K[1] *= height / camera.height
    return Camera(K, width, height, camera.R, camera.t, camera.near, camera.far)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=8)
    args = parser.parse_args()
    formats_table()
    variants(args.frames)


if __name__ == "__main__":
    main()
