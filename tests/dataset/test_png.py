"""The dataset's PNG encoder, decoded by two independent readers (libpng through OpenCV,
and Pillow's own decoder): every pixel comes back, for every filter, sample type,
channel count and odd size."""

from __future__ import annotations

import io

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
