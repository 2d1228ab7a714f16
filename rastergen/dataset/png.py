"""A PNG encoder for the dataset's images: NumPy filters and zlib-ng's deflate.

libpng with zlib level 1 (OpenCV's ``imwrite``) spent most of a 1080p frame's writing
time in zlib's deflate: 40-58 ms for the RGB image, 4 ms per 8-bit label image, 11-13
ms for the 16-bit depth (``tools/bench_writer.py``). Here each scanline is filtered
with one fixed PNG filter in NumPy (whole-image array operations, which release the
GIL) and the filtered bytes are deflated by zlib-ng (``zlib-ng``, the maintained zlib
fork with SIMD match finding; zlib-format output at level 2, which releases the GIL
too), in one IDAT chunk. The file is a standard PNG (8-bit grey, RGB or RGBA, 16-bit
grey; no interlace) that every reader decodes to the same pixels.

The bytes depend only on the pixels, the filter and zlib-ng's version, so the same
frame gives the same file in every process (zlib-ng picks its code path by the CPU:
another CPU may write other, equally valid bytes; the decoded pixels are the same).
ISA-L's deflate (``isal``), 2-3x faster still, was used first and dropped for this: in
about one file of a thousand it wrote other bytes for the same pixels in another process
(``rastergen generate`` twice, concurrently; docs/benchmarks.md, "Throughput").
"""

from __future__ import annotations

import struct
import zlib
from typing import Literal

import numpy as np
from zlib_ng import zlib_ng

Filter = Literal["none", "sub", "up"]
_FILTER_BYTE = {"none": 0, "sub": 1, "up": 2}
_COLOUR_TYPE = {1: 0, 3: 2, 4: 6}  # channels -> PNG colour type (grey, RGB, RGBA)
_SIGNATURE = b"\x89PNG\r\n\x1a\n"
LEVEL = 2  # zlib-ng level: 1 (its "quick" strategy) writes 1.4-2.8x the bytes, 3 costs 1.8x


def _chunk(kind: bytes, data: bytes) -> bytes:
    crc = zlib.crc32(data, zlib.crc32(kind))
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)


def filtered(image: np.ndarray, filt: Filter) -> np.ndarray:
    """The (H, 1 + row bytes) uint8 filtered scanlines of ``image`` (PNG section 9):
    each row's filter type byte, then its bytes filtered with ``filt``."""
    h = image.shape[0]
    if image.dtype == np.uint16:
        raw = image.astype(">u2").view(np.uint8).reshape(h, -1)  # big-endian samples
    else:
        raw = image.reshape(h, -1)
    bpp = image.itemsize * (1 if image.ndim == 2 else image.shape[2])
    out = np.zeros((h, raw.shape[1] + 1), np.uint8)
    out[:, 0] = _FILTER_BYTE[filt]
    if filt == "none":
        out[:, 1:] = raw
    elif filt == "sub":  # byte minus the byte one pixel to the left (modulo 256)
        out[:, 1 : bpp + 1] = raw[:, :bpp]
        np.subtract(raw[:, bpp:], raw[:, :-bpp], out=out[:, bpp + 1 :])
    else:  # up: byte minus the byte above
        out[0, 1:] = raw[0]
        np.subtract(raw[1:], raw[:-1], out=out[1:, 1:])
    return out


def encode_png(image: np.ndarray, filt: Filter = "up") -> bytes:
    """PNG bytes of ``image``: (H, W) uint8 or uint16, or (H, W, 3|4) uint8 (RGB order,
    as PNG stores it), every row filtered with ``filt``."""
    if image.dtype not in (np.uint8, np.uint16):
        raise TypeError(f"PNG samples must be uint8 or uint16, not {image.dtype}")
    channels = image.shape[2] if image.ndim == 3 else 1
    if image.ndim not in (2, 3) or channels not in _COLOUR_TYPE:
        raise ValueError(f"cannot write an array of shape {image.shape} as a PNG")
    if image.dtype == np.uint16 and channels != 1:
        raise ValueError("16-bit PNGs are written as one channel only")
    image = np.ascontiguousarray(image)
    return container(image, zlib_ng.compress(filtered(image, filt).data, LEVEL))


def container(image: np.ndarray, idat: bytes) -> bytes:
    """The PNG file of ``image`` (checked by ``encode_png``) around its zlib stream."""
    h, w = image.shape[:2]
    channels = image.shape[2] if image.ndim == 3 else 1
    header = struct.pack(">IIBBBBB", w, h, image.itemsize * 8, _COLOUR_TYPE[channels], 0, 0, 0)
    return _SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", idat) + _chunk(b"IEND", b"")
