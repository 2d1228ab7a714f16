"""Writing one rendered frame to disk: images, index labels, depth, previews, camera.

Files for a frame with stem ``S`` (only for the passes rendered):

=============================  ==========================================================
``S_rgb.png``                  8-bit sRGB image (``S_rgb.jpg`` with ``render.output``
                               ``format: jpg``)
``S_<label>.png``              index PNG of ``component_class``, ``component``,
                               ``damage_state``, ``damage``, ``scene`` (8-bit) and
                               ``instance`` (16-bit)
``S_depth_mm.png``             16-bit depth in millimetres: 0 = no surface, 65535 = 65.535 m
                               or farther (saturated); the float file has the full range
``S_depth.npy``                float32 depth in metres (z along the optical axis), 0 = none
``S_normals.npy``              float32 (H, W, 3) world normals
``S_camera.json``              K, distortion, pose, image size, conventions
``preview/S_<pass>.png``       colourised previews (label palettes, depth in turbo)
=============================  ==========================================================

PNGs come from ``rastergen.dataset.png`` (NumPy filters, ISA-L deflate), one fixed
filter per output kind (``PNG_FILTER``), chosen by ``tools/bench_writer.py`` on
quickstart frames at 1080p: NONE for the 0/1 masks, UP for everything else (the
smallest files, at the same speed). The RGB image takes about 9 ms of one core,
an 8-bit label image 0.5 ms, depth 2-3 ms (libpng at zlib level 1: 40-58, 4 and
11-13 ms).
"""

from __future__ import annotations

import functools
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from rastergen.dataset.png import Filter, encode_png
from rastergen.errors import RastergenError
from rastergen.labels import COMPONENT, COMPONENT_CLASS, DAMAGE, DAMAGE_STATE, SCENE
from rastergen.render.frame import Frame

INDEX_LABELS = {
    "component_class": COMPONENT_CLASS,
    "component": COMPONENT,
    "damage_state": DAMAGE_STATE,
    "damage": DAMAGE,
    "scene": SCENE,
}
DEPTH_SATURATED_MM = 65535


def atomic_write(path: Path, write: Callable[[Path], object]) -> None:
    """``write`` into a temporary sibling (a dot name), then rename it to ``path``: a
    reader never sees a half-written file (what ``write`` returns is ignored)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}{path.suffix}")
    write(tmp)
    os.replace(tmp, path)


PNG_FILTER: dict[str, Filter] = {
    "rgb": "up",
    "label": "up",
    "mask": "none",
    "instance": "up",
    "depth": "up",
    "preview": "up",
}


def write_png(path: Path, image: np.ndarray, kind: str = "label") -> None:
    """``image`` (RGB order for colour) as a PNG with the filter of output ``kind``
    (``PNG_FILTER``), atomically."""
    data = encode_png(image, PNG_FILTER[kind])
    atomic_write(path, lambda tmp: tmp.write_bytes(data))


def write_jpeg(path: Path, image: np.ndarray, quality: int) -> None:
    """A baseline JPEG (BGR ``image``) at ``quality`` (1-100), atomically; UAV cameras
    write JPEG, and at 1080p it encodes several times faster than the PNG."""
    params = [cv2.IMWRITE_JPEG_QUALITY, int(quality)]

    def write(tmp: Path) -> None:
        if not cv2.imwrite(str(tmp), image, params):
            raise RastergenError(f"could not write {path}")

    atomic_write(path, write)


def write_rgb(stem: Path, rgb: np.ndarray, jpeg_quality: int | None = None) -> Path:
    """The (H, W, 3) uint8 RGB image as ``<stem>.png`` or, with ``jpeg_quality``,
    ``<stem>.jpg``; returns the path written."""
    if jpeg_quality is None:
        path = stem.with_name(stem.name + ".png")
        write_png(path, rgb, "rgb")
    else:
        path = stem.with_name(stem.name + ".jpg")
        write_jpeg(path, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), jpeg_quality)
    return path


def depth_to_mm(depth: np.ndarray) -> np.ndarray:
    """(H, W) float32 metres -> uint16 millimetres; 0 stays 0, far values saturate."""
    mm = depth.astype(np.float64)  # in place from here: four passes, one buffer
    mm *= 1000.0
    np.rint(mm, out=mm)
    np.clip(mm, 0, DEPTH_SATURATED_MM, out=mm)
    return mm.astype(np.uint16)


@functools.cache
def _bgr_lut(name: str) -> np.ndarray:
    """(256, 3) BGR colours of index label set ``name``, one per id; ids past its last
    label take the last label's colour."""
    palette = np.asarray(INDEX_LABELS[name].palette(), np.uint8)[:, ::-1]
    return np.ascontiguousarray(palette[np.minimum(np.arange(256), len(palette) - 1)])


def colourise(name: str, array: np.ndarray) -> np.ndarray:
    """A BGR preview image of one pass."""
    if name in INDEX_LABELS:  # one table lookup (fancy indexing cost 6x as much)
        ids = array if array.dtype == np.uint8 else np.minimum(array, 255)
        return np.take(_bgr_lut(name), ids, axis=0)
    if name == "instance":
        # a fixed pseudo-random colour per id (golden-ratio hue walk); 0 stays black
        hue = ((array.astype(np.float64) * 0.618033988749895) % 1.0 * 179).astype(np.uint8)
        hsv = np.stack(
            [hue, np.full_like(hue, 200), np.where(array > 0, 230, 0).astype(np.uint8)], -1
        )
        return cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)
    if name == "depth":
        valid = array > 0
        if not valid.any():
            return np.zeros((*array.shape, 3), np.uint8)
        lo, hi = np.percentile(array[valid], [1, 99])
        norm = np.clip((array - lo) / max(hi - lo, 1e-6), 0, 1)
        img = cv2.applyColorMap((norm * 255).astype(np.uint8), cv2.COLORMAP_TURBO)
        img[~valid] = 0
        return img
    if name == "normals":
        return (np.clip(array * 0.5 + 0.5, 0, 1) * 255).astype(np.uint8)[..., ::-1]
    raise KeyError(name)


def write_frame(
    frame: Frame,
    folder: Path,
    stem: str = "frame",
    previews: bool = True,
    jpeg_quality: int | None = None,
    shot: dict[str, Any] | None = None,
) -> list[Path]:
    """Write every pass of ``frame`` into ``folder`` (RGB as JPEG at ``jpeg_quality``
    where given; ``shot``, the camera model's record, into the camera file); returns the
    paths written."""
    folder.mkdir(parents=True, exist_ok=True)
    out = []

    def emit(name: str) -> Path:
        p = folder / name
        out.append(p)
        return p

    for name, arr in frame.arrays.items():
        if name == "rgb":
            out.append(write_rgb(folder / f"{stem}_rgb", arr, jpeg_quality))
        elif name in INDEX_LABELS:
            write_png(emit(f"{stem}_{name}.png"), arr)
        elif name == "instance":
            write_png(emit(f"{stem}_instance.png"), arr.astype(np.uint16), "instance")
        elif name == "depth":
            write_png(emit(f"{stem}_depth_mm.png"), depth_to_mm(arr), "depth")
            np.save(emit(f"{stem}_depth.npy"), arr.astype(np.float32))
        elif name == "normals":
            np.save(emit(f"{stem}_normals.npy"), arr.astype(np.float32))
        if previews and name != "rgb":
            (folder / "preview").mkdir(exist_ok=True)
            bgr = colourise(name, arr)
            write_png(emit(f"preview/{stem}_{name}.png"), bgr[..., ::-1], "preview")
    camera = {**frame.camera.to_json(), "backend": frame.backend, **(shot or {})}
    emit(f"{stem}_camera.json").write_text(json.dumps(camera, indent=2) + "\n")
    return out
