"""The dataset's PNG encoder, decoded by two independent readers (libpng through OpenCV,
and Pillow's own decoder): every pixel comes back, for every filter, sample type,
channel count and odd size."""

from __future__ import annotations

import hashlib
import io
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from PIL import Image

from rastergen.dataset.png import encode_png


def _cv2(data: bytes) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img.ndim == 3:  # OpenCV returns BGR(A)
        img = img[..., [2, 1, 0, 3][: img.shape[2]]]
    return img


def _pil(data: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(data)))


def _images(rng: np.random.Generator, h: int, w: int) -> list[np.ndarray]:
    return [
        rng.integers(0, 256, (h, w), dtype=np.uint8),
        rng.integers(0, 256, (h, w, 3), dtype=np.uint8),
        rng.integers(0, 256, (h, w, 4), dtype=np.uint8),
        rng.integers(0, 65536, (h, w), dtype=np.uint16),
        np.repeat(rng.integers(0, 13, (h, 1), dtype=np.uint8), w, 1),  # label-like runs
    ]


@pytest.mark.parametrize("filt", ["none", "sub", "up"])
@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (9, 1), (37, 53)])
def test_every_pixel_comes_back_through_two_independent_decoders(filt, shape):
    rng = np.random.default_rng(sum(shape))
    for image in _images(rng, *shape):
        data = encode_png(image, filt)
        for decode in (_cv2, _pil):
            back = decode(data).reshape(image.shape)
            assert back.dtype == image.dtype and np.array_equal(back, image), decode.__name__


def test_a_strided_view_is_written_as_its_pixels():
    rgb = np.random.default_rng(3).integers(0, 256, (20, 30, 3), dtype=np.uint8)
    view = rgb[::2, ::-1]  # not contiguous
    assert np.array_equal(_cv2(encode_png(view)), view)


def test_the_same_pixels_give_the_same_bytes():
    img = np.random.default_rng(4).integers(0, 256, (64, 64, 3), dtype=np.uint8)
    assert encode_png(img) == encode_png(img.copy())


_ENCODE_IN_ORDER = """
import hashlib, sys, threading
import numpy as np
from rastergen.dataset.png import encode_png
sys.path.insert(0, sys.argv[1])
from test_png import _frames
frames = _frames()
order = [int(k) for k in sys.argv[2].split(",")]
out = {}
def work(ks):
    for k in ks:
        out[k] = hashlib.sha256(encode_png(*frames[k])).hexdigest()
threads = [threading.Thread(target=work, args=(order[i::2],)) for i in range(2)]
[t.start() for t in threads]
[t.join() for t in threads]
print(" ".join(out[k] for k in range(len(frames))))
"""


def _frames() -> list[tuple[np.ndarray, str]]:
    """Frame-like images (smooth gradients, flat label regions, noise) large enough
    for many deflate blocks, with the filter the writer uses for each."""
    rng = np.random.default_rng(11)
    h, w = 360, 640
    yy, xx = np.mgrid[0:h, 0:w]
    rgb = np.stack([(xx // 3 + yy // 5) % 256, (yy // 2) % 256, (xx * yy // 97) % 256], -1)
    rgb = (rgb + rng.integers(0, 3, rgb.shape)).astype(np.uint8)
    label = ((xx // 57 + yy // 41) % 9).astype(np.uint8)
    mask = (((xx - 300) ** 2 + (yy - 180) ** 2) < 90**2).astype(np.uint8)
    depth = (4000 + xx * 3 + yy * 7).astype(np.uint16)
    return [(rgb, "up"), (label, "up"), (mask, "none"), (depth, "up"), (rgb[::-1], "sub")]


def test_other_processes_and_threads_write_the_same_bytes():
    """The encoder's bytes depend on the pixels alone: two fresh processes, each encoding
    the frames on two threads in another order, agree with this one, byte for byte
    (the deflate used before, ISA-L's, did not always; this test never caught it, the
    quickstart's in tests/test_determinism.py did, about one file of a thousand)."""
    here = [hashlib.sha256(encode_png(im, f)).hexdigest() for im, f in _frames()]
    for order in ("0,1,2,3,4", "4,2,3,0,1"):
        proc = subprocess.run(
            [sys.executable, "-c", _ENCODE_IN_ORDER, str(Path(__file__).parent), order],
            capture_output=True,
            text=True,
            timeout=120,
            check=True,
        )
        assert proc.stdout.split() == here, order


@pytest.mark.parametrize(
    ("image", "message"),
    [
        (np.zeros((4, 4), np.float32), "uint8 or uint16"),
        (np.zeros((4, 4, 2), np.uint8), "shape"),
        (np.zeros((4,), np.uint8), "shape"),
        (np.zeros((4, 4, 3), np.uint16), "one channel"),
    ],
)
def test_arrays_a_png_cannot_hold_are_refused_by_name(image, message):
    with pytest.raises((TypeError, ValueError), match=message):
        encode_png(image)
