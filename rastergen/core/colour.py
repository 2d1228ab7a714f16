"""Colour transforms: the sRGB transfer function, once (IEC 61966-2-1), and the output
transform of every backend (exposure, ACES filmic curve, sRGB, 8 bits).

The GLSL twins are ``shaders/common/color.glsl`` and ``shaders/common/tonemap.glsl``;
the Cycles worker runs in Blender's own Python and gets colours already converted."""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rastergen.constants import ACES_A, ACES_B, ACES_C, ACES_D, ACES_E


def srgb_to_linear(c: ArrayLike) -> NDArray[np.float64]:
    """sRGB-encoded values in [0, 1] -> linear."""
    c = np.asarray(c, np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: ArrayLike) -> NDArray[np.float64]:
    """Linear values in [0, 1] -> sRGB-encoded."""
    c = np.asarray(c, np.float64)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def hex_to_linear(colour: str) -> NDArray[np.float64]:
    """``#rrggbb`` -> (3,) linear RGB."""
    return srgb_to_linear([int(colour[i : i + 2], 16) / 255.0 for i in (1, 3, 5)])


def hex_to_linear_rgba(colour: str) -> tuple[float, float, float, float]:
    """``#rrggbb`` -> a linear RGBA tuple with alpha 1 (``Material.base_color``)."""
    r, g, b = (float(x) for x in hex_to_linear(colour))
    return (r, g, b, 1.0)


_SRGB8_LUT = np.round(255 * linear_to_srgb(np.linspace(0, 1, 4096))).astype(np.uint8)


def linear_to_srgb8(rgb: ArrayLike) -> NDArray[np.uint8]:
    """Linear [0, 1] to 8-bit sRGB through a 4096-entry table (within one 8-bit step of
    the exact transfer function)."""
    rgb = np.asarray(rgb)
    return _SRGB8_LUT[np.clip(np.round(rgb * 4095), 0, 4095).astype(np.int32)]


def _tonemap_exact(radiance: ArrayLike, exposure: float = 1.0) -> NDArray[np.uint8]:
    """``tonemap_srgb8`` computed directly (every pixel through the curve)."""
    # clamped far above white (ACES is 1 there) so that x * x cannot overflow
    x = np.clip(np.asarray(radiance) * exposure, 0, 1e6)
    y = np.clip((x * (ACES_A * x + ACES_B)) / (x * (ACES_C * x + ACES_D) + ACES_E), 0, 1)
    s = linear_to_srgb(y)
    return np.round(np.clip(s, 0, 1) * 255).astype(np.uint8)


_TONE_SHIFT = 12  # float32 bit patterns >> 12: bins of 2^11 floats (relative width 2^-12)
_TONE_BINS = (0x7F800000 >> _TONE_SHIFT) + 1  # +0 ... +inf


@functools.cache
def _tone_table() -> tuple[NDArray[np.uint8], NDArray[np.bool_]]:
    """Per bin of non-negative float32 values: the 8-bit value at its lowest float, and
    whether its highest float maps elsewhere (the ~256 bins holding a step)."""
    k = np.arange(_TONE_BINS, dtype=np.int64)
    lo = (k << _TONE_SHIFT).astype(np.int32).view(np.float32)
    hi = np.minimum((k + 1 << _TONE_SHIFT) - 1, 0x7F7FFFFF).astype(np.int32).view(np.float32)
    a, b = _tonemap_exact(lo), _tonemap_exact(hi)
    return a, a != b


def tonemap_srgb8(radiance: ArrayLike, exposure: float = 1.0) -> NDArray[np.uint8]:
    """Linear radiance (..., 3) -> 8-bit sRGB: ``radiance x exposure``, the ACES filmic
    curve (Narkowicz 2015 fit), the exact sRGB encoding, rounded; the Python twin of
    ``shaders/common/tonemap.glsl`` (the Cycles backend and the camera model use it).

    The curve is monotonic, so float32 input is looked up per bin of bit patterns and
    only the pixels in a bin that holds a step (about 1 %) are computed: the same bytes
    as computing every pixel, about 20 times faster at 1080p."""
    r = np.asarray(radiance)
    if r.dtype != np.float32:
        return _tonemap_exact(r, exposure)
    x = np.maximum(r * np.float32(exposure), np.float32(0))
    idx = x.view(np.int32) >> _TONE_SHIFT
    np.clip(idx, 0, _TONE_BINS - 1, out=idx)  # -0.0 to the first bin, NaN to the last
    table, steps = _tone_table()
    out = table[idx]
    ambiguous = steps[idx]
    if ambiguous.any():
        out[ambiguous] = _tonemap_exact(x[ambiguous])
    return out
