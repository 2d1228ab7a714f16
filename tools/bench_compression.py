"""Benchmark: GPU block compression on llvmpipe for the surface maps, against the
uncompressed maps measured in the same run.

Lists the compressed texture formats the GL exposes (S3TC, RGTC, BPTC, ETC2, ASTC) and
whether the driver compresses each on upload. Then, on the damaged quickstart scene
(prepared-scene cache), per variant of the surface map (normal xy, roughness, metal):
upload seconds, the median frame time at 1920x1080 and 640x360 over UAV views (every
pass; every variant open at once, timed in interleaved rounds), and the RGB error
against the uncompressed render (mean absolute difference, share of pixels within 8
levels) beside the texture-page
test's tolerance (> 99 % within 8 levels, mean < 0.5). Labels are compared too: they
must stay exact. The base map is not compressed in any variant: its alpha holds the
damage labels. S3TC and BPTC are compressed by the driver on upload; ETC2 (etcpak) and
ASTC 4x4 (astc-encoder, fastest preset), which llvmpipe decodes but cannot encode, are
compressed on the CPU at upload (``rastergen.render.compress``; the upload column
includes the encoding) and uploaded with ``glCompressedTexImage2D``. Not a test.

    python tools/bench_compression.py [--frames 8] [--rounds 3]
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


def variants(frames: int, rounds: int) -> None:
    from rastergen import pipeline
    from rastergen.render import RasterRenderer
    from rastergen.store.cache import SceneCache

    path = ROOT / "configs" / "quickstart.yaml"
    config = pipeline.load_config(path)
    run = pipeline.BuildingRun(config, base_dir=path.parent, cache=SceneCache())
    scene = run.survey_scene(0)
    views = run.views[0][:frames]
    variants_ = ("none", "s3tc", "bptc", "etc2", "astc")
    sizes = ((1920, 1080), (640, 360))
    cams = {size: [_resized(v.camera, *size) for v in views] for size in sizes}
    renderers, upload = {}, {}
    try:
        for variant in variants_:
            r = renderers[variant] = RasterRenderer(surface_compression=variant)
            t = time.perf_counter()
            r.prepare(scene)
            upload[variant] = time.perf_counter() - t
        # frame times in interleaved rounds: every variant once per round
        times = {(v, size): [] for v in variants_ for size in sizes}
        frames = {}
        for _ in range(rounds):
            for variant, r in renderers.items():
                for size in sizes:
                    r.render(scene, cams[size][0])  # warm-up
                    got = []
                    for c in cams[size]:
                        t = time.perf_counter()
                        got.append(r.render(scene, c))
                        times[(variant, size)].append(time.perf_counter() - t)
                    frames[(variant, size)] = got
    finally:
        for r in renderers.values():
            r.close()
    print(
        f"\n{'surface map':<12}{'upload s':>9}{'1080p ms':>10}{'360p ms':>9}"
        f"{'mean |dRGB|':>13}{'<= 8 levels':>13}{'labels':>8}"
    )
    base = frames[("none", sizes[0])]
    for variant in variants_:
        got = frames[(variant, sizes[0])]
        diffs = [
            np.abs(a["rgb"].astype(int) - b["rgb"]).max(-1) for a, b in zip(got, base, strict=True)
        ]
        mean = float(np.mean([d.mean() for d in diffs]))
        within = float(np.mean([(d <= 8).mean() for d in diffs]))
        exact = all(
            np.array_equal(a[p], b[p])
            for a, b in zip(got, base, strict=True)
            for p in ("instance", "damage", "damage_state", "depth")
        )
        ms = [statistics.median(times[(variant, size)]) * 1000 for size in sizes]
        print(
            f"{variant:<12}{upload[variant]:>9.2f}{ms[0]:>10.0f}{ms[1]:>9.1f}"
            f"{mean:>13.3f}{100 * within:>12.2f}%{'exact' if exact else 'DIFFER':>8}"
        )
    print(
        "\nreference = 'none' (uncompressed RGBA8 surface maps), same run; tolerance of "
        "tests/render/test_pages.py: > 99 % within 8 levels and mean < 0.5."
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
    parser.add_argument("--rounds", type=int, default=3, help="interleaved timing rounds")
    args = parser.parse_args()
    formats_table()
    variants(args.frames, args.rounds)


if __name__ == "__main__":
    main()
