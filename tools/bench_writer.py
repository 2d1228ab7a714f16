"""Benchmark: encoding a dataset frame's files, per output kind and per setting.

Renders quickstart frames (UAV, ground and close-up views, prepared-scene cache) at
1920x1080 with every pass, then for each output kind (RGB, the 8-bit index labels, the
0/1 masks, the 16-bit instance ids, 16-bit depth) encodes the same arrays with each
candidate setting (libpng's zlib level, filter and strategy through OpenCV; JPEG
quality for RGB; rastergen's own encoder, ``rastergen.dataset.png``, with each filter)
and prints the median milliseconds of one core per image and the bytes, against the
setting rastergen used before issue 18 (libpng at zlib level 1, filter SUB for RGB,
NONE for 8-bit labels, UP for 16-bit images, default strategy), the first row of each
kind, measured in the same run.
Encoding runs in memory (``cv2.imencode``), so the disk is not in the figures; the
last table writes whole frames to a folder with 1 and 2 writer threads. Not a test.

    python tools/bench_writer.py [--frames 6] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
F = {
    "NONE": cv2.IMWRITE_PNG_FILTER_NONE,
    "SUB": cv2.IMWRITE_PNG_FILTER_SUB,
    "UP": cv2.IMWRITE_PNG_FILTER_UP,
    "PAETH": cv2.IMWRITE_PNG_FILTER_PAETH,
}
S = {
    "default": cv2.IMWRITE_PNG_STRATEGY_DEFAULT,
    "rle": cv2.IMWRITE_PNG_STRATEGY_RLE,
    "huffman": cv2.IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY,
}
Encode = Callable[[np.ndarray], bytes]


def libpng(level: int, filt: str, strategy: str = "default") -> tuple[str, Encode]:
    """OpenCV's PNG (libpng, zlib); images in RGB order, swapped to its BGR."""
    params = [cv2.IMWRITE_PNG_COMPRESSION, level, cv2.IMWRITE_PNG_FILTER, F[filt]]
    params += [cv2.IMWRITE_PNG_STRATEGY, S[strategy]]

    def encode(im: np.ndarray) -> bytes:
        bgr = np.ascontiguousarray(im[..., ::-1]) if im.ndim == 3 else im
        return cv2.imencode(".png", bgr, params)[1].tobytes()

    return f"libpng z{level} {filt} {strategy}", encode


def ours(filt: str) -> tuple[str, Encode]:
    """rastergen's PNG (``rastergen.dataset.png``: NumPy filter, zlib-ng deflate)."""
    from rastergen.dataset.png import encode_png

    return f"rastergen {filt.upper()}", lambda im: encode_png(im, filt)  # type: ignore[arg-type]


def isal(filt: str) -> list[tuple[str, Encode]]:
    """The same filter deflated by ISA-L at level 1 (``isal``, installed by hand), the
    deflate rastergen used first and dropped: its bytes were not always reproducible."""
    try:
        from isal import isal_zlib
    except ImportError:
        return []
    from rastergen.dataset import png

    def encode(im: np.ndarray) -> bytes:
        data = isal_zlib.compress(png.filtered(im, filt).data, 1)  # type: ignore[arg-type]
        return png.container(im, data)

    return [(f"ISA-L z1 {filt.upper()} (dropped)", encode)]


def jpeg(quality: int) -> tuple[str, Encode]:
    params = [cv2.IMWRITE_JPEG_QUALITY, quality]
    return f"jpeg q{quality}", lambda im: cv2.imencode(".jpg", im[..., ::-1], params)[1].tobytes()


# per output kind: the setting before issue 18 first, then the candidates
OURS = ("none", "sub", "up")
WRITER_KIND = {"rgb": "rgb", "label 8-bit": "label", "mask 0/1": "mask"} | {
    "instance 16-bit": "instance",
    "depth 16-bit": "depth",
}  # this table's kinds -> rastergen.dataset.writer.PNG_FILTER's
KINDS: dict[str, list[tuple[str, Encode]]] = {
    "rgb": [
        *(libpng(1, "SUB"), libpng(1, "SUB", "rle"), libpng(1, "UP"), libpng(1, "PAETH")),
        *(libpng(2, "SUB"), libpng(1, "SUB", "huffman"), jpeg(95), jpeg(90)),
    ],
    "label 8-bit": [libpng(1, "NONE"), libpng(1, "NONE", "rle"), libpng(1, "UP", "rle")],
    "mask 0/1": [libpng(1, "NONE"), libpng(1, "NONE", "rle"), libpng(1, "UP", "rle")],
    "instance 16-bit": [libpng(1, "UP"), libpng(1, "UP", "rle"), libpng(1, "SUB", "rle")],
    "depth 16-bit": [libpng(1, "UP"), libpng(1, "SUB"), libpng(1, "PAETH"), libpng(1, "UP", "rle")],
}


def frames(n: int) -> list[dict[str, np.ndarray]]:
    """``n`` quickstart frames at 1920x1080 with every pass, from each survey in turn."""
    from rastergen import pipeline
    from rastergen.cameras import Camera
    from rastergen.render import RasterRenderer
    from rastergen.store.cache import SceneCache

    path = ROOT / "configs" / "quickstart.yaml"
    config = pipeline.load_config(path)
    run = pipeline.BuildingRun(config, base_dir=path.parent, cache=SceneCache())
    out = []
    with RasterRenderer() as r:
        for k in range(n):
            s = k % len(run.views)
            view = run.views[s][(k // len(run.views)) * 3 % len(run.views[s])]
            c = view.camera
            K = c.K.copy()
            K[0] *= 1920 / c.width
            K[1] *= 1080 / c.height
            cam = Camera(K, 1920, 1080, c.R, c.t, c.near, c.far)
            out.append(dict(r.render(run.survey_scene(s), cam).arrays))
    return out


def images(frame: dict[str, np.ndarray], kind: str) -> list[np.ndarray]:
    from rastergen.dataset.folder import INDEX_SETS, MASKS
    from rastergen.dataset.writer import depth_to_mm

    if kind == "rgb":
        return [frame["rgb"]]
    if kind == "label 8-bit":
        return [frame[n] for n in INDEX_SETS]
    if kind == "mask 0/1":
        return [(frame["damage"] == v).astype(np.uint8) for v in MASKS.values()]
    if kind == "instance 16-bit":
        return [frame["instance"].astype(np.uint16)]
    return [depth_to_mm(frame["depth"])]


def encode_table(data: list[dict[str, np.ndarray]], repeat: int) -> None:
    from rastergen.dataset.writer import PNG_FILTER

    print(f"{'kind':<17}{'setting':<26}{'ms/image':>9}{'KB/image':>10}{'time':>7}{'size':>7}")
    for kind, settings in KINDS.items():
        imgs = [im for f in data for im in images(f, kind)]
        base = None
        for name, encode in (
            settings + [ours(f) for f in OURS] + isal(PNG_FILTER[WRITER_KIND[kind]])
        ):
            times = []
            for _ in range(repeat):
                for im in imgs:
                    t = time.perf_counter()
                    encode(im)
                    times.append(time.perf_counter() - t)
            size = sum(len(encode(im)) for im in imgs)
            ms, kb = statistics.median(times) * 1000, size / len(imgs) / 1000
            base = base or (ms, kb)
            print(
                f"{kind:<17}{name:<26}{ms:>9.2f}{kb:>10.1f}{ms / base[0]:>6.2f}x"
                f"{kb / base[1]:>6.2f}x"
            )
        print()


def _libpng_write(path: Path, image: np.ndarray, kind: str = "label") -> None:
    """The PNG writer before issue 18: libpng at zlib level 1, filter per kind."""
    from rastergen.dataset.writer import atomic_write

    filt = {"rgb": "SUB", "instance": "UP", "depth": "UP"}.get(kind, "NONE")
    data = libpng(1, filt)[1](image)
    atomic_write(path, lambda tmp: tmp.write_bytes(data))


def writer_table(data: list[dict[str, np.ndarray]]) -> None:
    import rastergen.dataset.folder as folder
    from rastergen.cameras import Camera
    from rastergen.render.frame import Frame
    from rastergen.spec.dataset import DatasetOptions

    opts = DatasetOptions.model_validate({"surveys": [{"plan": {"kind": "ground", "views": 1}}]})
    cam = Camera.from_fov(1920, 1080, 60.0, np.eye(3), np.zeros(3))
    fr = [Frame(cam, dict(f), "raster") for f in data]
    ours = folder.write_png
    print(f"{'whole frames written (every file)':<40}{'ms/frame':>9}{'MB/frame':>10}")
    for name, write in (("libpng z1 encoder (before)", _libpng_write), ("rastergen", ours)):
        folder.write_png = write  # type: ignore[assignment]
        try:
            for threads in (1, 2):
                with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(threads) as pool:
                    t = time.perf_counter()
                    jobs = [
                        pool.submit(folder.write_frame_files, f, Path(tmp), f"f{k:03d}", opts)
                        for k, f in enumerate(fr * 2)
                    ]
                    for j in jobs:
                        j.result()
                    ms = (time.perf_counter() - t) / len(jobs) * 1000
                    mb = sum(p.stat().st_size for p in Path(tmp).rglob("*")) / len(jobs) / 1e6
                label = f"  {name}, {threads} thread{'s' if threads > 1 else ''}"
                print(f"{label:<40}{ms:>9.1f}{mb:>10.2f}")
        finally:
            folder.write_png = ours
    print("  (wall time per frame: RGB PNG, labels, masks, instance ids, depth, preview JPEG)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=6)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    data = frames(args.frames)
    print(f"{len(data)} quickstart frames at 1920x1080; time and size against the first row\n")
    encode_table(data, args.repeat)
    writer_table(data)


if __name__ == "__main__":
    main()
