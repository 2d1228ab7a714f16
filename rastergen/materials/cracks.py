"""Cracks that stay sharp below the texel size: vector distance fields to their centre lines.

The damage model's crack mask is at the texture's resolution (5 mm by default), but a
crack is typically 1 to 5 mm wide (Table 4's W). Drawn as whole texels a 1 mm crack
would read, and be labelled, 5 mm wide. Instead, every texel stores the vector from
its centre to the nearest point of the crack's centre line (``CrackMap``); a surface
point lies in the crack when the bilinear interpolation of the four surrounding
vectors is shorter than the crack's half width. For a centre line that is straight
across a texel cell the nearest-point offset is an affine function of position, so the
interpolation is exact there and the crack keeps its width in millimetres at any
texel size; where the line bends inside a cell the error stays below a fraction of a
texel. Across the medial axis between two cracks the vectors flip and their
interpolation can shrink to zero; a point therefore also needs a cell corner within
``half_width + CORNER_SLACK`` texels of a line (any point of a crack has one: the
nearest corner is at most sqrt(2)/2 texel away) and the four corners' nearest points
on the centre line (their feet) within ``FOOT_SPREAD`` texels of each other (the feet
of one straight line seen from a cell span at most sqrt(2)); so two cracks closer
than about 1.6 texels may merge, and any farther apart stay apart.

The centre line is the damage model's crack line (``Masks.crack_line``: the Canny
edges inside the crack blobs, which the crack mask widens to W), thinned to one texel
(Guo-Hall, OpenCV ``ximgproc.thinning``: Canny's 4-connected corners), each skeleton
texel moved to
the mean position of the skeleton texels in its 5 x 5 window (the staircase of a
rasterised slanted line becomes the line; chain ends keep their place, and their
neighbours take a 3 x 3 window, so cracks keep their length), and the centre line is
the polyline between 8-connected skeleton texels. Offsets are stored in 8 bits per
axis in units of a per-component ``range`` (>= 2 texels and >= the half width + 1.5,
so that every cell that touches the crack is unclipped): a quantisation step of
range / 127 texels (0.08 mm at 5 mm texels for range 2). ``CORNER_SLACK``,
``FOOT_SPREAD`` and the encoding (``CRACK_ZERO``, ``CRACK_STEPS``) are defined once in
``rastergen.constants``, which hands them to the shaders and the Cycles worker.

The label pass and the image shader evaluate the same function
(``shaders/common/crack.glsl``; ``crack_at`` is its numpy twin): the label is the test
at the pixel centre, exact; the image darkens the pixel by the crack's coverage of its
footprint (a box filter across the line), so only RGB is anti-aliased.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from rastergen.constants import (
    CORNER_SLACK,
    CRACK_FAR,
    CRACK_LIP,
    CRACK_STEPS,
    CRACK_WIDTH_MAX,
    CRACK_WIDTH_STEPS,
    CRACK_WIDTH_TIP,
    CRACK_ZERO,
    FOOT_SPREAD,
)
from rastergen.core.scene import CrackMap

_WINDOW = 5  # skeleton smoothing window, texels
# the width along a crack: log-normal, a smooth undulation (correlation length in mm)
# plus a rough one a few texels long (the ragged lips), and a tip opening that grows as
# the square root of the distance from the tip (a linear-elastic crack's) over _TIP_MM
_UNDULATION_MM, _UNDULATION = 60.0, 0.3
_ROUGH_TEXELS, _ROUGH = 1.0, 0.15
_TIP_MM = 40.0
_NEIGHBOURS = [(dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx]


def crack_range(half_width: float) -> float:
    """The offset range (texels) for a crack of sampled ``half_width`` texels: every
    cell that touches the crack at its widest, or its lips, is unclipped."""
    widest = half_width * CRACK_WIDTH_MAX * (1 + CRACK_LIP * CRACK_WIDTH_MAX)
    return max(2.0, widest + 1.5)


def centre_line(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(skeleton (H, W) bool, vertex positions (H, W, 2) float32 as (x, y) texel
    coordinates, meaningful on the skeleton) of a crack mask."""
    # Guo-Hall: Zhang-Suen erases two-texel-thick diagonal runs whole
    guo_hall = cv2.ximgproc.THINNING_GUOHALL
    skel = cv2.ximgproc.thinning(mask.astype(np.uint8) * 255, thinningType=guo_hall) > 0
    h, w = mask.shape
    s = skel.astype(np.float32)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)

    def mean(k: int) -> np.ndarray:
        def box(x: np.ndarray) -> np.ndarray:
            return cv2.boxFilter(x, -1, (k, k), normalize=False, borderType=cv2.BORDER_CONSTANT)

        count = np.maximum(box(s), 1.0)
        sums = [box(s * c) for c in (xx, yy)]
        return np.stack(sums, -1) / count[..., None]

    # a window centred on a chain end sees the chain on one side only: ends keep their
    # own position, their neighbours take the 3 x 3 mean, the rest the 5 x 5 mean
    neighbours = cv2.boxFilter(s, -1, (3, 3), normalize=False, borderType=cv2.BORDER_CONSTANT)
    end = skel & (neighbours <= 2)  # itself and at most one neighbour
    near_end = skel & (cv2.dilate(end.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)
    vertex = np.where(near_end[..., None], mean(3), mean(_WINDOW))
    vertex = np.where(end[..., None], np.stack([xx, yy], -1), vertex)
    return skel, vertex


def _chain_ends(skel: np.ndarray) -> np.ndarray:
    s = skel.astype(np.float32)
    neighbours = cv2.boxFilter(s, -1, (3, 3), normalize=False, borderType=cv2.BORDER_CONSTANT)
    return skel & (neighbours <= 2)  # itself and at most one neighbour


def _from_tips(skel: np.ndarray) -> np.ndarray:
    """(H, W) float64 distance (texels) along the skeleton to its nearest chain end
    (inf on a closed loop and off the skeleton)."""
    h, w = skel.shape
    sy, sx = np.nonzero(skel)
    n = len(sy)
    index = np.full((h, w), -1, np.int64)
    index[sy, sx] = np.arange(n)
    rows, cols, lengths = [], [], []
    for dy, dx in ((0, 1), (1, -1), (1, 0), (1, 1)):  # each 8-neighbour pair once
        qy, qx = sy + dy, sx + dx
        ok = (qy < h) & (qx >= 0) & (qx < w)
        ok[ok] = skel[qy[ok], qx[ok]]
        rows.append(np.nonzero(ok)[0])
        cols.append(index[qy[ok], qx[ok]])
        lengths.append(np.full(int(ok.sum()), np.hypot(dy, dx)))
    graph = csr_matrix(
        (np.concatenate(lengths), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    )
    out = np.full((h, w), np.inf)
    ends = index[_chain_ends(skel)]
    if len(ends):
        out[sy, sx] = dijkstra(graph, directed=False, indices=ends, min_only=True)
    return out


def width_factors(skel: np.ndarray, texel_mm: float, rng: np.random.Generator) -> np.ndarray:
    """(H, W) float32 factor of the sampled width at each skeleton texel (0 elsewhere):
    log-normal along the crack (``_UNDULATION`` over ``_UNDULATION_MM``, ``_ROUGH``
    over ``_ROUGH_TEXELS``: a smooth random field sampled on the line, so smooth along
    it), tapered to ``CRACK_WIDTH_TIP`` at the chain ends, at most ``CRACK_WIDTH_MAX``,
    with a mean of 1 over the skeleton: the crack's mean width is the sampled W."""
    h, w = skel.shape

    def field(sigma: float) -> np.ndarray:  # unit variance: white noise x a unit Gaussian
        noise = rng.standard_normal((h, w)).astype(np.float32)
        blurred = cv2.GaussianBlur(noise, (0, 0), sigma, borderType=cv2.BORDER_REFLECT)
        return blurred * np.float32(2 * np.sqrt(np.pi) * sigma)

    log = _UNDULATION * field(max(2.0, _UNDULATION_MM / texel_mm))
    log += _ROUGH * field(_ROUGH_TEXELS)
    tip = np.sqrt(_from_tips(skel)[skel] / max(3.0, _TIP_MM / texel_mm))
    f = np.exp(log[skel].astype(np.float64)) * np.clip(tip, CRACK_WIDTH_TIP, 1.0)
    for _ in range(6):  # a mean of 1 within the bounds
        f = np.clip(f / f.mean(), 1.0 / CRACK_WIDTH_STEPS, CRACK_WIDTH_MAX)
    out = np.zeros((h, w), np.float32)
    out[skel] = f
    return out


def crack_offsets(mask: np.ndarray, reach: float) -> np.ndarray:
    """(H, W, 2) float32 vector (texels, x along columns, y along rows) from each texel
    centre to the nearest point of the centre line of ``mask``; vectors longer than
    ``reach`` are shortened to it (their direction kept). ``mask`` must hold a crack."""
    skel, vertex = centre_line(mask)
    return _field(skel, vertex, reach, skel.astype(np.float32))[0]


def _field(
    skel: np.ndarray, vertex: np.ndarray, reach: float, factor: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(offsets (H, W, 2) float32 as ``crack_offsets``, the width factor (H, W) float32
    at each texel's foot: ``factor`` of the skeleton, linear along its segments)."""
    h, w = skel.shape
    dist, found = cv2.distanceTransformWithLabels(
        (~skel).astype(np.uint8), cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_PIXEL
    )
    labels = np.asarray(found, np.intp)
    sy, sx = np.nonzero(skel)
    of_label = np.zeros((int(labels.max()) + 1, 2), np.int64)
    of_label[labels[sy, sx]] = np.stack([sy, sx], -1)
    near = of_label[labels]  # (H, W, 2) row, col of the nearest skeleton texel
    yy, xx = np.mgrid[0:h, 0:w]
    centre = np.stack([xx, yy], -1).astype(np.float32)
    ey, ex = near[..., 0], near[..., 1]
    best = vertex[ey, ex] - centre  # to the nearest skeleton vertex
    foot = factor[ey, ex]
    # within reach: the nearest point on the segments to the skeleton neighbours
    band = dist <= reach + 1.5
    by, bx = np.nonzero(band)
    if len(by):
        c = centre[by, bx]
        ny, nx = ey[by, bx], ex[by, bx]
        a, fa = vertex[ny, nx], factor[ny, nx]
        out, out_f = a - c, fa.copy()
        length = np.linalg.norm(out, axis=-1)
        for dy, dx in _NEIGHBOURS:
            qy, qx = ny + dy, nx + dx
            inside = (qy >= 0) & (qy < h) & (qx >= 0) & (qx < w)
            qy, qx = np.clip(qy, 0, h - 1), np.clip(qx, 0, w - 1)
            use = inside & skel[qy, qx]
            if not use.any():
                continue
            b = vertex[qy, qx]
            ab = b - a
            t = np.clip(((c - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0, 1)
            o = a + t[:, None] * ab - c
            ol = np.linalg.norm(o, axis=-1)
            better = use & (ol < length)
            out[better], length[better] = o[better], ol[better]
            fb = factor[qy, qx]
            out_f[better] = (fa + t * (fb - fa))[better]
        best[by, bx], foot[by, bx] = out, out_f
    length = np.linalg.norm(best, axis=-1, keepdims=True)
    clipped = np.where(length > reach, best * (reach / np.maximum(length, 1e-12)), best)
    return clipped.astype(np.float32), foot.astype(np.float32)


def encode(offsets: np.ndarray, reach: float) -> np.ndarray:
    """Offsets (texels) to the 8-bit storage: ``round(o / reach * 127) + 128``
    (``CRACK_STEPS``, ``CRACK_ZERO``)."""
    steps = np.round(offsets / reach * CRACK_STEPS)
    return (np.clip(steps, -CRACK_STEPS, CRACK_STEPS) + CRACK_ZERO).astype(np.uint8)


def decode(stored: np.ndarray, reach: float) -> np.ndarray:
    """The offsets (texels) of stored texels (..., >= 2): their first two channels."""
    return (stored[..., :2].astype(np.float32) - CRACK_ZERO) / CRACK_STEPS * reach


def decode_width(stored: np.ndarray) -> np.ndarray:
    """The width factor of stored texels (..., 3): ``blue / CRACK_WIDTH_STEPS``."""
    return stored[..., 2].astype(np.float32) / CRACK_WIDTH_STEPS


#: a texel with no crack near: offsets at + range, width factor 1
CRACK_FILL = (CRACK_FAR, CRACK_FAR, CRACK_WIDTH_STEPS)


def crack_map(
    sheets: list[tuple[np.ndarray, tuple[int, int]]],
    atlas_size: tuple[int, int],
    width_mm: float,
    texel_mm: float,
    rng: np.random.Generator | None = None,
) -> CrackMap | None:
    """The ``CrackMap`` of a component from its sheets' crack lines in atlas orientation
    (row = v texel) and their atlas offsets; None without cracks. With ``rng`` the
    width varies along the cracks (``width_factors``, drawn sheet by sheet in order);
    without it every crack is ``width_mm`` wide everywhere."""
    if not any(m.any() for m, _ in sheets):
        return None
    half = width_mm / 2 / texel_mm
    reach = crack_range(half)
    w, h = atlas_size
    stored = np.zeros((h, w, 3), np.uint8)
    stored[:] = CRACK_FILL  # no crack near
    for mask, (x, y) in sheets:
        if not mask.any():
            continue
        rows, cols = np.nonzero(mask.any(axis=1))[0], np.nonzero(mask.any(axis=0))[0]
        m = int(np.ceil(reach)) + 3  # the band's margin around the cracks
        r0, r1 = max(rows[0] - m, 0), min(rows[-1] + m + 1, mask.shape[0])
        c0, c1 = max(cols[0] - m, 0), min(cols[-1] + m + 1, mask.shape[1])
        skel, vertex = centre_line(mask[r0:r1, c0:c1])
        factor = skel.astype(np.float32) if rng is None else width_factors(skel, texel_mm, rng)
        offsets, foot = _field(skel, vertex, reach, factor)
        texels = stored[y + r0 : y + r1, x + c0 : x + c1]
        texels[..., :2] = encode(offsets, reach)
        texels[..., 2] = np.clip(np.round(foot * CRACK_WIDTH_STEPS), 1, 255).astype(np.uint8)
    # stored as an image like every texture of a scene: row 0 at the top (v = 1); the
    # vectors keep their (+u, +v) components
    return CrackMap(stored[::-1].copy(), half, reach)


def crack_at(cmap: CrackMap, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(in the crack (N,) bool, distance to the centre line in texels (N,)) at ``uv``
    (N, 2): the numpy twin of ``shaders/common/crack.glsl``."""
    inside, d, _ = crack_sample(cmap, uv)
    return inside, d


def crack_sample(cmap: CrackMap, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``crack_at`` and the crack's local half width (N,) texels at ``uv``: the sampled
    half width times the bilinear interpolation of the cell's four width factors."""
    stored = cmap.offsets[::-1]  # row = v texel
    h, w = stored.shape[:2]
    st = uv.astype(np.float64) * (w, h) - 0.5
    i0 = np.floor(st).astype(np.int64)
    f = st - i0
    corners, widths = [], []
    for dy in (0, 1):
        for dx in (0, 1):
            x = np.clip(i0[:, 0] + dx, 0, w - 1)
            y = np.clip(i0[:, 1] + dy, 0, h - 1)
            corners.append(decode(stored[y, x], cmap.range))
            widths.append(decode_width(stored[y, x]))
    o00, o10, o01, o11 = corners
    w00, w10, w01, w11 = widths
    # the shader's early answer: the nearest texel (a corner of the cell) is too far
    nx = np.clip(np.floor(uv[:, 0] * w).astype(np.int64), 0, w - 1)
    ny = np.clip(np.floor(uv[:, 1] * h).astype(np.int64), 0, h - 1)
    near_far = np.linalg.norm(decode(stored[ny, nx], cmap.range), axis=-1) > (
        cmap.half_width * CRACK_WIDTH_MAX + CORNER_SLACK
    )
    fx, fy = f[:, :1], f[:, 1:]
    o = (o00 * (1 - fx) + o10 * fx) * (1 - fy) + (o01 * (1 - fx) + o11 * fx) * fy
    fx1, fy1 = fx[:, 0], fy[:, 0]
    factor = (w00 * (1 - fx1) + w10 * fx1) * (1 - fy1) + (w01 * (1 - fx1) + w11 * fx1) * fy1
    half = cmap.half_width * factor
    d = np.linalg.norm(o, axis=-1)
    nearest = np.min([np.linalg.norm(c, axis=-1) for c in corners], axis=0)
    corner = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], np.float32)[:, None]
    feet = np.stack([o00, o10, o01, o11]) + corner
    spread = np.linalg.norm(feet.max(axis=0) - feet.min(axis=0), axis=-1)
    inside = (d < half) & (nearest < half + CORNER_SLACK)
    inside &= (spread < FOOT_SPREAD) & ~near_far
    return inside & (cmap.half_width > 0), d, half
