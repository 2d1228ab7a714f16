"""Texture pages: many meshes' textures packed into a few large textures.

A damaged building has a few hundred components, each with its own maps; drawn one
by one that is hundreds of draw calls per pass, and on llvmpipe every draw costs
state changes and a thread synchronisation. The raster backend therefore packs the
maps of every mesh whose maps share one size (and whose UVs stay in [0, 1]) into
shared pages, remaps those meshes' UVs into their rectangle, and draws everything
that shares a page and a program variant in one call.

Rectangles are padded by ``PAD`` texels copied from the map's edge (clamp-to-edge
sampling, as a texture of its own would have) and start and end on multiples of
``ALIGN`` texels, so the first ``log2(ALIGN)`` mipmap levels of one rectangle never
mix with its neighbours'; coarser levels average across the padding, which is seen
only from far enough that a texel covers several centimetres. Integer maps (damage
labels) are fetched at level 0 with ``texelFetch`` and unaffected: ``floor(u' W')`` on
the page is the original texel plus an integer offset.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

PAD = 8
ALIGN = 16


def _up(n: int, k: int = ALIGN) -> int:
    return -(-n // k) * k


@dataclass(frozen=True)
class Placement:
    page: int
    x: int  # the map's first column on the page (after padding)
    y: int  # the map's first row on the page, GL orientation (row 0 at v = 0)
    width: int
    height: int

    def remap(self, uv: np.ndarray, page_size: tuple[int, int]) -> np.ndarray:
        """UVs of the map to UVs on its page."""
        pw, ph = page_size
        out = np.empty_like(uv, dtype=np.float32)
        out[:, 0] = (self.x + uv[:, 0] * self.width) / pw
        out[:, 1] = (self.y + uv[:, 1] * self.height) / ph
        return out


def pack(sizes: list[tuple[int, int]], max_width: int) -> tuple[list[tuple[int, int]], list]:
    """Skyline bottom-left packing of ``(width, height)`` maps (tallest first) into pages
    at most ``max_width`` square: each map goes where its cell's bottom is lowest.
    Returns the pages' ``(width, height)`` and a ``Placement`` per map (None for a map
    too large for a page: it keeps a texture of its own)."""
    cells = [(_up(w + 2 * PAD), _up(h + 2 * PAD)) for w, h in sizes]
    fits = [cw <= max_width and ch <= max_width for cw, ch in cells]
    area = sum(cw * ch for (cw, ch), f in zip(cells, fits, strict=True) if f)
    widest = max((cw for (cw, _), f in zip(cells, fits, strict=True) if f), default=ALIGN)
    width = min(max_width, max(widest, _up(int(np.sqrt(area) * 1.05))))
    order = sorted(
        (i for i in range(len(sizes)) if fits[i]), key=lambda i: (-cells[i][1], -cells[i][0])
    )
    places: list = [None] * len(sizes)
    heights: list[int] = []
    sky: list[list[int]] = []  # the current page's skyline: [x, y, width] left to right
    for i in order:
        cw, ch = cells[i]
        spot = _lowest(sky, cw, width) if heights else None
        if spot is None or spot[1] + ch > max_width:  # a new page
            heights.append(0)
            sky = [[0, 0, width]]
            spot = (0, 0)
        x, y = spot
        places[i] = Placement(len(heights) - 1, x + PAD, y + PAD, *sizes[i])
        heights[-1] = max(heights[-1], y + ch)
        _raise(sky, x, cw, y + ch)
    return [(width, h) for h in heights], places


def _lowest(sky: list[list[int]], cw: int, width: int) -> tuple[int, int] | None:
    """(x, y) of the lowest (then leftmost) place for a cell ``cw`` wide on ``sky``."""
    best = None
    for k, (x, _, _) in enumerate(sky):
        if x + cw > width:
            break
        y, j = 0, k
        while j < len(sky) and sky[j][0] < x + cw:
            y = max(y, sky[j][1])
            j += 1
        if best is None or y < best[1]:
            best = (x, y)
    return best


def _raise(sky: list[list[int]], x: int, cw: int, top: int) -> None:
    """Raise the skyline over [x, x + cw) to ``top``."""
    out = []
    for sx, sy, sw in sky:
        if sx + sw <= x or sx >= x + cw:
            out.append([sx, sy, sw])
            continue
        if sx < x:
            out.append([sx, sy, x - sx])
        if sx + sw > x + cw:
            out.append([x + cw, sy, sx + sw - x - cw])
    out.append([x, top, cw])
    out.sort()
    merged = [out[0]]
    for seg in out[1:]:
        if seg[1] == merged[-1][1] and merged[-1][0] + merged[-1][2] == seg[0]:
            merged[-1][2] += seg[2]
        else:
            merged.append(seg)
    sky[:] = merged


def paste(page: np.ndarray, place: Placement, image: np.ndarray) -> None:
    """Write ``image`` (GL orientation, row 0 at v = 0) and its edge padding into
    ``page`` at ``place``."""
    padded = cv2.copyMakeBorder(image, PAD, PAD, PAD, PAD, cv2.BORDER_REPLICATE)
    if padded.ndim == 2 and page.ndim == 3:
        padded = padded[..., None]
    y, x = place.y - PAD, place.x - PAD
    page[y : y + padded.shape[0], x : x + padded.shape[1]] = padded.reshape(
        padded.shape[0], padded.shape[1], *page.shape[2:]
    )
