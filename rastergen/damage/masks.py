"""Crack and spall masks from a component's FE fields (the paper's Figures 7-9).

All maps are images over the component's panel frame at its texel density
(``texel_mm`` millimetres per texel), row 0 at the top; the FE fields are resampled
to that size first.

Stochastic blob (Figure 7; the text gives no equations, this is rastergen's
reconstruction): a centre drawn with probability proportional to a response field
(the normalised plastic strain, Eq. 3's f); a radius along the circumference
``r(t) = R (1 + s c(t) / max|c|)`` where ``c`` is the cumulative integral of a
periodic function ``a1 sin(w t + p1) + a2 sin(2 w t + p2)`` with random amplitudes
and phases and ``w`` waves; the integral of a whole number of periods is zero, so
``r`` closes on itself, and ``s < 1`` keeps it positive: the blob is a closed,
star-shaped region about its centre.

Cracks (Figure 8): blur of the plastic-strain field (a Gaussian of a fraction of the
FE element size, so that edges follow the field, not the element grid; three box
filters of the same variance when wide), Canny edges of it (on its own 16-bit
gradients, thresholds relative to the component's strongest gradient), dilation to the
crack width converted from mm to texels, intersection with a blob whose radius follows
the crack length ratio L; repeated ``Nc`` times. A blob is centred on the dilated
edges, weighted by the strain there (the paper centres it by the strain alone, which
leaves blobs that cut no crack where edges are sparse). Widths below one texel still
mark the texel the edge runs through (the label is never lost), and the width map keeps
the true width in mm. Openings are left out of the blur (normalised convolution): the
edge of a hole is not a crack.

Spalls (Figure 9): a blob ``S_b`` of radius ``Rs`` times the panel's longer side,
centred by the compression damage; ``S_E`` = texels inside it whose compression damage
(blurred like the strain, so that spalls do not follow the element grid) exceeds the
blob's mean. The paper's spall is ``S_b & S_E``, but inside a blob the level sets of a
real FE field run in thin wings (spalls that read as stars or birds), so ``S_b & S_E``
says only where and how much: the spall is a compact patch of its area (``spall_outline``:
a smooth blob of three waves chipped by four octaves of piecewise-straight angular
noise, as broken concrete and plaster break) at the centroid of its part not spalled yet
(a blob that falls on a spall grows it along the crushed zone). Blobs are added until
the spalled share reaches the area ratio ``As`` (or a cap on tries). A spall's rim
(``spall_rim``, about ``RIM_MM`` wide) is where only the finish broke off: a flat ledge
``LEDGE_MM`` deep before the cavity.

Components with several faces (columns, beams) have one sheet per face: blobs are
centred over all sheets together, thresholds and normalisations are shared.

Exposed rebar: where a member's spall is deeper than the steel behind it (``Steel``,
from the bar layout), with the per-state probability deciding whether the spall
reaches the steel at all.

Depths: a crack's depth grows with the plastic strain under it,
``depth = max_depth sqrt(eps / eps_max)`` (a heuristic, as in the paper); a spall's
depth is the rim's ledge, then fractal (fBm, Musgrave-like) noise inside it, tapered
from the ledge over ``edge_mm`` and bounded by the cover (concrete members) or the brick
depth (walls).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from rastergen.damage.fragility import DamageParameters


@dataclass(frozen=True)
class Masks:
    """One sheet's masks and maps. A component's cracks share one width (Table 4's W),
    so the width map is made on request from the crack mask and ``width_mm``."""

    crack: np.ndarray  # (H, W) bool
    width_mm: float  # the crack width
    crack_depth_mm: np.ndarray  # (H, W) float32, 0 where no crack
    spall: np.ndarray  # (H, W) bool
    spall_depth_mm: np.ndarray  # (H, W) float32, 0 where no spall
    rebar: np.ndarray  # (H, W) bool, exposed steel: a subset of spall
    # (H, W) bool, the cracks' centre lines (the edge texels the crack mask widens to
    # W); None where not made
    crack_line: np.ndarray | None = None
    # (H, W) bool, the spalls' rims where only the finish broke off (a subset of spall,
    # ``spall_rim``); None where not made
    spall_rim: np.ndarray | None = None
    # (H, W) float32, the signed distance (texels, positive inside, within
    # +-FIELD_REACH) from each texel centre to the spalls' outline: ``spall`` is where it
    # is positive (``spall_field``); None where not made
    spall_field: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        return self.crack.shape

    @property
    def crack_width_mm(self) -> np.ndarray:
        """(H, W) float32 crack width in mm, 0 where no crack."""
        return np.where(self.crack, np.float32(self.width_mm), np.float32(0))


def resample(field: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """An FE field (rows top to bottom) resized to the texture (H, W), bilinear."""
    return cv2.resize(
        field.astype(np.float32), (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR
    )


def _angles(samples: int) -> np.ndarray:
    return np.linspace(0, 2 * np.pi, samples, endpoint=False)


def blob_radius(
    radius: float,
    rng: np.random.Generator,
    waves: int = 5,
    roughness: float = 0.35,
    samples: int = 256,
) -> np.ndarray:
    """(samples,) radius at angles ``2 pi k / samples`` (see the module docstring)."""
    t = _angles(samples)
    a1, a2 = rng.uniform(0.5, 1.0), rng.uniform(0.0, 0.5)
    p1, p2 = rng.uniform(0, 2 * np.pi, 2)
    f = a1 * np.sin(waves * t + p1) + a2 * np.sin(2 * waves * t + p2)
    c = np.cumsum(f) * (2 * np.pi / samples)
    c -= c.mean()
    return radius * (1 + roughness * c / max(np.abs(c).max(), 1e-12))


def blob_patch(
    shape: tuple[int, int],
    centre: tuple[float, float],
    radius: float,
    rng: np.random.Generator,
    waves: int = 5,
    roughness: float = 0.35,
    samples: int = 256,
) -> tuple[np.ndarray, tuple[int, int]]:
    """The blob of ``blob`` cropped to its bounding box inside the image: (mask, (row, col)
    of the crop's corner). Blobs are small beside a texture; every operation on one works
    on its crop. The fixed-point polygon is shifted by whole texels, so the crop holds
    exactly the texels of the full-image blob."""
    return polygon_patch(shape, centre, blob_radius(radius, rng, waves, roughness, samples))


def polygon_patch(
    shape: tuple[int, int], centre: tuple[float, float], r: np.ndarray
) -> tuple[np.ndarray, tuple[int, int]]:
    """The star-shaped region of radius ``r`` (at angles ``2 pi k / len(r)``) about
    ``centre`` (row, col), cropped as ``blob_patch``."""
    t = _angles(len(r))
    pts = np.stack([centre[1] + r * np.cos(t), centre[0] + r * np.sin(t)], -1)
    fixed = np.round(pts * 16).astype(np.int64)
    reach = int(np.ceil(r.max())) + 2
    r0, c0 = max(0, int(centre[0]) - reach), max(0, int(centre[1]) - reach)
    r1, c1 = min(shape[0], int(centre[0]) + reach + 1), min(shape[1], int(centre[1]) + reach + 1)
    mask = np.zeros((max(0, r1 - r0), max(0, c1 - c0)), np.uint8)
    if mask.size:
        local = (fixed - np.array([c0 * 16, r0 * 16])).astype(np.int32)
        cv2.fillPoly(mask, [local], 1, lineType=cv2.LINE_8, shift=4)
    return mask.astype(bool), (r0, c0)


def spall_outline(
    radius: float, rng: np.random.Generator, chips: float = 0.08, samples: int = 256
) -> np.ndarray:
    """(samples,) radius of a spall's outline at angles ``2 pi k / samples``: a compact
    blob (three waves, low roughness) chipped at four octaves of angular noise, each
    octave twice as many straight pieces as the one before (periodic piecewise-linear
    noise: broken edges run straight between corners) at ``chips`` x 0.6^o of the
    radius."""
    r = blob_radius(radius, rng, waves=3, roughness=0.18, samples=samples)
    t = _angles(samples) / (2 * np.pi)
    chipped = np.zeros(samples)
    for o in range(4):
        knots = 8 * 2**o
        values = rng.uniform(-1.0, 1.0, knots)
        x = t * knots
        k = np.floor(x).astype(np.int64)
        f = x - k
        chipped += chips * 0.6**o * ((1 - f) * values[k % knots] + f * values[(k + 1) % knots])
    return r * (1 + chipped)


def blob(
    shape: tuple[int, int],
    centre: tuple[float, float],
    radius: float,
    rng: np.random.Generator,
    waves: int = 5,
    roughness: float = 0.35,
    samples: int = 256,
) -> np.ndarray:
    """(H, W) bool closed star-shaped region about ``centre`` (row, col) in texels."""
    patch, (r0, c0) = blob_patch(shape, centre, radius, rng, waves, roughness, samples)
    out = np.zeros(shape, bool)
    out[r0 : r0 + patch.shape[0], c0 : c0 + patch.shape[1]] = patch
    return out


class CentreSampler:
    """Draws texels with probability proportional to a weight over the sheets of one
    component (Eq. 3's f), by inverting the cumulative weight with one uniform number,
    in two steps: the row from the cumulative row sums, then the texel from that row's
    cumulative weights with the same number's remainder (exactly the inversion over
    all texels, without a cumulative sum as large as the texture)."""

    def __init__(self, weights: list[np.ndarray]) -> None:
        self.weights = [np.clip(x.astype(np.float32), 0, None) for x in weights]
        sums = np.concatenate([x.sum(axis=1, dtype=np.float64) for x in self.weights])
        self.cdf = np.cumsum(sums)
        self.total = float(self.cdf[-1])
        self.row_start = np.cumsum([0] + [x.shape[0] for x in weights])

    def draw(self, rng: np.random.Generator) -> tuple[int, tuple[int, int]]:
        """(sheet index, (row, col)); uniform over all texels where every weight is 0."""
        x = rng.random()
        if self.total <= 0:
            n = sum(w.size for w in self.weights)
            k = min(int(x * n), n - 1)
            for i, w in enumerate(self.weights):
                if k < w.size:
                    return i, divmod(k, w.shape[1])
                k -= w.size
        target = x * self.total
        row = min(int(np.searchsorted(self.cdf, target, side="right")), len(self.cdf) - 1)
        while self.cdf[row] - (self.cdf[row - 1] if row else 0.0) <= 0:
            row -= 1  # a float tie at the end landed on an empty row
        i = int(np.searchsorted(self.row_start, row, side="right")) - 1
        r = row - int(self.row_start[i])
        line = np.cumsum(self.weights[i][r], dtype=np.float64)
        rest = target - (self.cdf[row - 1] if row else 0.0)
        col = min(int(np.searchsorted(line, rest, side="right")), len(line) - 1)
        while line[col] - (line[col - 1] if col else 0.0) <= 0 and col > 0:
            col -= 1
        return i, (r, col)


def width_texels(width_mm: float, texel_mm: float) -> int:
    """Dilation kernel size for a crack ``width_mm`` wide at ``texel_mm`` per texel."""
    return max(1, round(width_mm / texel_mm))


def crack_radius(params: DamageParameters, panel_shape: tuple[int, int]) -> float:
    """Radius (texels) of the blob that bounds one crack: half the crack length ratio L
    times the panel's half diagonal."""
    return max(2.0, 0.5 * params.crack_length_ratio * np.hypot(*panel_shape) / 2)


def spall_radius(params: DamageParameters, panel_shape: tuple[int, int]) -> float:
    """Radius (texels) of a spall blob: the spall radius ratio Rs times the panel's longer
    side (the paper does not say which length Rs is a ratio of; the longer side gives
    spalls of comparable size on a wall and on a column)."""
    return max(2.0, params.spall_radius_ratio * max(panel_shape))


def crack_mask(
    plastic: np.ndarray,
    params: DamageParameters,
    texel_mm: float,
    rng: np.random.Generator,
    blur_sigma: float = 2.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(crack bool, width mm float32) over the texture of ``plastic`` (H, W)."""
    radius = crack_radius(params, plastic.shape)
    crack = crack_sheets([plastic], params, texel_mm, rng, blur_sigma, radius)[0]
    return crack, np.where(crack, np.float32(params.crack_width_mm), np.float32(0))


def smooth(field: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur of ``sigma`` texels; a wide one as three box filters of the same
    variance (``n`` texels wide with ``3 (n^2 - 1) / 12 = sigma^2``), whose cost does not
    grow with the width and whose result is smooth (a piecewise-quadratic kernel, with
    continuous slope) and within a few per cent of the Gaussian."""
    f: np.ndarray = field.astype(np.float32)
    if sigma <= 3.0:
        return cv2.GaussianBlur(f, (0, 0), sigma)
    n = max(3, round(float(np.sqrt(4 * sigma**2 + 1))) | 1)  # odd: centred
    for _ in range(3):
        f = cv2.blur(f, (n, n), borderType=cv2.BORDER_REFLECT)
    return f


CANNY_LOW, CANNY_HIGH = 0.05, 0.15  # hysteresis thresholds, fractions of the largest gradient
_GRAD_UNITS = 16000.0  # the strongest gradient of a component in Canny's 16-bit input


def crack_edges(
    plastics: list[np.ndarray], blur_sigma: float, valid: list[np.ndarray] | None = None
) -> list[np.ndarray]:
    """Canny edges of each sheet's blurred plastic strain. Canny runs on the blurred
    field's own gradients (16-bit, not an 8-bit image, whose quantisation steps would
    show as terraces of parallel edges), with hysteresis thresholds relative to the
    strongest gradient of the whole component. Texels outside ``valid`` (an opening)
    are left out of the blur (normalised convolution), so the edge of a hole is not
    taken for a strain gradient, and carry no edges."""
    peak = max(float(p.max()) for p in plastics)
    blurred = []
    for k, p in enumerate(plastics):
        if valid is None or valid[k].all():
            blurred.append(smooth(p / peak, blur_sigma))
            continue
        inside = valid[k].astype(np.float32)
        weight = smooth(inside, blur_sigma)
        blurred.append(
            np.where(
                weight > 1e-3, smooth(p / peak * inside, blur_sigma) / np.maximum(weight, 1e-3), 0
            )
        )
    grads = [
        (cv2.Sobel(b, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(b, cv2.CV_32F, 0, 1, ksize=3))
        for b in blurred
    ]
    if valid is not None:  # no gradient in a hole (the ratio is unstable there)
        grads = [
            (np.where(v, gx, 0), np.where(v, gy, 0))
            for (gx, gy), v in zip(grads, valid, strict=True)
        ]
    top = max(max(float(np.abs(gx).max()), float(np.abs(gy).max())) for gx, gy in grads)
    if top <= 0:
        return [np.zeros(p.shape, bool) for p in plastics]
    scale = _GRAD_UNITS / top
    edges = [
        cv2.Canny(
            np.round(gx * scale).astype(np.int16),
            np.round(gy * scale).astype(np.int16),
            CANNY_LOW * _GRAD_UNITS,
            CANNY_HIGH * _GRAD_UNITS,
            L2gradient=True,
        )
        > 0
        for gx, gy in grads
    ]
    if valid is not None:
        edges = [e & v for e, v in zip(edges, valid, strict=True)]
    return edges


def crack_sheets(
    plastics: list[np.ndarray],
    params: DamageParameters,
    texel_mm: float,
    rng: np.random.Generator,
    blur_sigma: float,
    radius: float,
    valid: list[np.ndarray] | None = None,
    lines: list[np.ndarray] | None = None,
) -> list[np.ndarray]:
    """Cracks over the sheets (faces) of one component: ``Nc`` blobs of ``radius``
    texels, centred on the dilated edges of all sheets, cut the edges of the sheet they
    fall on. Returns a crack mask (bool) per sheet; ``lines``, if given, receives the
    undilated edges inside the blobs per sheet (the cracks' centre lines)."""
    out = [np.zeros(p.shape, bool) for p in plastics]
    centre_lines = [np.zeros(p.shape, bool) for p in plastics]
    if lines is not None:
        lines.extend(centre_lines)
    peak = max(float(p.max()) for p in plastics)
    if params.crack_count <= 0 or peak <= 0:
        return out
    edges = crack_edges(plastics, blur_sigma, valid)
    k = width_texels(params.crack_width_mm, texel_mm)
    kernel = np.ones((k, k), np.uint8)
    wide = [cv2.dilate(e.astype(np.uint8), kernel) > 0 for e in edges]
    if valid is not None:
        wide = [w & v for w, v in zip(wide, valid, strict=True)]
    # blob centres on the candidate lines, weighted by the strain there (Eq. 3's f on
    # the edge set): every blob then cuts a crack; the paper centres them by the strain
    # alone, which leaves blobs without a crack where the edges are sparse (narrow piers)
    on_edges = [np.where(w, p / peak, 0) for w, p in zip(wide, plastics, strict=True)]
    if not any(float(x.max()) > 0 for x in on_edges):
        return out
    sampler = CentreSampler(on_edges)
    for _ in range(params.crack_count):
        i, centre = sampler.draw(rng)
        patch, (r0, c0) = blob_patch(plastics[i].shape, centre, radius, rng)
        window = (slice(r0, r0 + patch.shape[0]), slice(c0, c0 + patch.shape[1]))
        out[i][window] |= wide[i][window] & patch
        centre_lines[i][window] |= edges[i][window] & patch
    return out


def spall_mask(
    compression: np.ndarray,
    plastic: np.ndarray,
    params: DamageParameters,
    rng: np.random.Generator,
    max_tries: int = 64,
    blobs: list[tuple[np.ndarray, float]] | None = None,
) -> np.ndarray:
    """(H, W) bool spalled texels; ``blobs``, if given, collects each ``(S_b, threshold)``
    (S_b as a full-image mask) so that a caller can check the construction."""
    radius = spall_radius(params, compression.shape)
    found: list[SpallBlob] | None = None if blobs is None else []
    spall = spall_sheets([compression], [plastic], params, rng, radius, max_tries, found)[0]
    if blobs is not None and found is not None:
        for _, patch, (r0, c0), threshold, _ in found:
            full = np.zeros(compression.shape, bool)
            full[r0 : r0 + patch.shape[0], c0 : c0 + patch.shape[1]] = patch
            blobs.append((full, threshold))
    return spall


#: one blob of ``spall_sheets``: (sheet, its spall crop (h, w) bool, the crop's corner
#: (row, col), its S_b's threshold, its outline (N, 2) float64 texel (x = col, y = row))
SpallBlob = tuple[int, np.ndarray, tuple[int, int], float, np.ndarray]


def spall_sheets(
    compressions: list[np.ndarray],
    plastics: list[np.ndarray],
    params: DamageParameters,
    rng: np.random.Generator,
    radius: float,
    max_tries: int = 64,
    blobs: list[SpallBlob] | None = None,
    valid: list[np.ndarray] | None = None,
) -> list[np.ndarray]:
    """Spalls over the sheets of one component (Figure 9): blobs ``S_b`` centred by the
    compression damage of all sheets; on the sheet a blob falls on, ``S_E`` = texels of
    the blob whose compression damage exceeds the blob's mean; the spall is the union of
    ``S_b & S_E``, grown until the spalled share of all sheets reaches ``As`` (or
    ``max_tries`` blobs). A blob covers material only (``valid``: not an opening).
    ``blobs`` collects ``SpallBlob`` records."""
    spall = [np.zeros(c.shape, bool) for c in compressions]
    if params.state == 0 or max(float(c.max()) for c in compressions) <= 0:
        return spall
    peak = max(max(float(p.max()) for p in plastics), 1e-12)
    weights = [c + 1e-3 * (p / peak) for c, p in zip(compressions, plastics, strict=True)]
    if valid is not None:
        weights = [np.where(v, w, 0) for w, v in zip(weights, valid, strict=True)]
    sampler = CentreSampler(weights)
    total = sum(c.size for c in compressions)
    spalled = 0
    for _ in range(max_tries):
        if spalled >= params.spall_area_ratio * total:
            break
        i, centre = sampler.draw(rng)
        shape = compressions[i].shape
        s_b, (r0, c0) = blob_patch(shape, centre, radius, rng)
        window = (slice(r0, r0 + s_b.shape[0]), slice(c0, c0 + s_b.shape[1]))
        if valid is not None:
            s_b &= valid[i][window]
        if not s_b.any():
            continue
        comp = compressions[i][window]
        threshold = comp[s_b].mean()
        s_e = s_b & (comp > threshold)
        if not s_e.any():
            continue
        # S_b & S_E says where and how much: a compact chipped spall of its area at the
        # centroid of its part not spalled yet, so that blobs that fall on a spall grow
        # it along the crushed zone (S_b & S_E itself follows the field's level sets into
        # thin wings)
        fresh = s_e & ~spall[i][window]
        rows, cols = np.nonzero(fresh if fresh.any() else s_e)
        at = (r0 + float(rows.mean()), c0 + float(cols.mean()))
        outline = spall_outline(float(np.sqrt(s_e.sum() / np.pi)), rng)
        patch, (q0, p0) = polygon_patch(shape, at, outline)
        here = (slice(q0, q0 + patch.shape[0]), slice(p0, p0 + patch.shape[1]))
        if valid is not None:
            patch &= valid[i][here]
        before = int(spall[i][here].sum())
        spall[i][here] |= patch
        spalled += int(spall[i][here].sum()) - before
        if blobs is not None:
            t = _angles(len(outline))
            points = np.stack([at[1] + outline * np.cos(t), at[0] + outline * np.sin(t)], -1)
            blobs.append((i, patch, (q0, p0), threshold, points))
    return spall


#: the spall distance field's reach (texels each side of the outline) and the
#: supersampling of the outline it is measured on
FIELD_REACH, FIELD_SCALE = 2.0, 8


def spall_field(
    shape: tuple[int, int],
    outlines: list[np.ndarray],
    valid: np.ndarray | None = None,
    scale: int = FIELD_SCALE,
    fill_below: float = 0.0,
) -> np.ndarray:
    """(H, W) float32 signed distance (texels, positive inside) from each texel centre to
    the outline of the union of the polygons ``outlines`` ((N, 2) texel x, y each),
    clipped to ``valid`` (material, not an opening), within ``FIELD_REACH`` (clamped
    beyond): the spall's boundary below a texel. The polygons are filled ``scale`` times
    finer, the distance measured there (both sides) and averaged over each texel (the
    value at its centre, where the field is linear). Islands of intact finish enclosed
    by the union and smaller than ``fill_below`` texels in area spall too (a finish
    does not survive as a small patch inside a broken area)."""
    out = np.full(shape, -FIELD_REACH, np.float32)
    if not outlines:
        return out
    pts = np.concatenate(outlines)
    pad = int(np.ceil(FIELD_REACH)) + 2
    r0, c0 = max(0, int(pts[:, 1].min()) - pad), max(0, int(pts[:, 0].min()) - pad)
    r1 = min(shape[0], int(np.ceil(pts[:, 1].max())) + pad + 1)
    c1 = min(shape[1], int(np.ceil(pts[:, 0].max())) + pad + 1)
    if r1 <= r0 or c1 <= c0:
        return out
    fine = np.zeros(((r1 - r0) * scale, (c1 - c0) * scale), np.uint8)
    for p in outlines:  # texel x maps to fine pixel x * scale (their corners coincide)
        local = (p - np.array([c0, r0])) * scale * 16
        cv2.fillPoly(fine, [np.round(local).astype(np.int32)], 1, lineType=cv2.LINE_8, shift=4)
    if fill_below > 0:
        _, found, stats, _ = cv2.connectedComponentsWithStats(1 - fine, connectivity=4)
        islands = np.asarray(found, np.intp)
        edge = np.unique(np.r_[islands[0], islands[-1], islands[:, 0], islands[:, -1]])
        small = stats[:, cv2.CC_STAT_AREA] < fill_below * scale**2
        small[edge] = False
        fine[small[islands]] = 1
    if valid is not None:
        inside = np.repeat(np.repeat(valid[r0:r1, c0:c1], scale, 0), scale, 1)
        fine &= inside.astype(np.uint8)
    d_in = cv2.distanceTransform(np.pad(fine, 1, constant_values=1), cv2.DIST_L2, 5)[1:-1, 1:-1]
    d_out = cv2.distanceTransform(1 - fine, cv2.DIST_L2, 5)
    signed = (np.where(fine > 0, d_in - 0.5, 0.5 - d_out) / scale).astype(np.float32)
    block = cv2.resize(signed, (c1 - c0, r1 - r0), interpolation=cv2.INTER_AREA)
    out[r0:r1, c0:c1] = np.clip(block, -FIELD_REACH, FIELD_REACH)
    return out


def fbm_noise(
    shape: tuple[int, int],
    rng: np.random.Generator,
    octaves: int = 5,
    base_cells: int = 4,
    gain: float = 0.5,
    work: int = 512,
) -> np.ndarray:
    """(H, W) float32 fractal noise in [0, 1]: octaves of smooth value noise. The finest
    octave has ``base_cells 2^(octaves - 1)`` cells across, so the sum is built at no more
    than ``work`` texels across and brought to ``shape`` by one bicubic resize."""
    h, w = shape
    scale = min(1.0, work / max(h, w))
    wh = (max(2, round(w * scale)), max(2, round(h * scale)))
    total: np.ndarray = np.zeros((wh[1], wh[0]), np.float32)
    amp, norm = 1.0, 0.0
    for o in range(octaves):
        cells = base_cells * 2**o
        coarse = rng.random(
            (max(2, round(cells * h / max(h, w))) + 1, max(2, round(cells * w / max(h, w))) + 1)
        ).astype(np.float32)
        total += amp * cv2.resize(coarse, wh, interpolation=cv2.INTER_CUBIC)
        norm += amp
        amp *= gain
    if wh != (w, h):
        total = cv2.resize(total, (w, h), interpolation=cv2.INTER_CUBIC)
    total /= norm
    lo, hi = float(total.min()), float(total.max())
    return (total - lo) / max(hi - lo, 1e-12)


def crack_depth(
    crack: np.ndarray, plastic: np.ndarray, max_depth_mm: float, peak: float | None = None
) -> np.ndarray:
    """(H, W) float32 mm: ``max_depth sqrt(eps / eps_max)`` on cracks, 0 elsewhere;
    ``eps_max`` the largest strain under the component's cracks (``peak``, default this
    sheet's)."""
    if peak is None:
        peak = float(plastic[crack].max()) if crack.any() else 0.0
    if peak <= 0:
        return np.zeros(crack.shape, np.float32)
    depth = max_depth_mm * np.sqrt(np.clip(plastic, 0, None) / peak)
    return np.where(crack, np.minimum(depth, max_depth_mm), 0).astype(np.float32)


#: the finish's step at a spall's rim: paint and the outer plaster (or the cover's skin)
#: break off over a ring ``RIM_MM`` wide (about, drawn per texel) at ``LEDGE_MM`` deep
LEDGE_MM, RIM_MM = 4.0, 20.0


def spall_rim(
    spall: np.ndarray, texel_mm: float, rng: np.random.Generator, rim_mm: float = RIM_MM
) -> np.ndarray:
    """(H, W) bool: the ring of a spall, inside it, where only the finish broke off; its
    width varies between half and one and a half ``rim_mm`` (fractal noise), at most a
    third of the depth of the spall's inside (the largest distance from its edge: a
    small spall keeps a cavity), and it always holds the spall's outermost texels."""
    if not spall.any():
        return np.zeros(spall.shape, bool)
    inside = cv2.distanceTransform(np.pad(spall, 1).astype(np.uint8), cv2.DIST_L2, 3)[1:-1, 1:-1]
    regions = np.asarray(cv2.connectedComponents(spall.astype(np.uint8))[1], np.int64)
    deepest = np.zeros(int(regions.max()) + 1, np.float32)
    np.maximum.at(deepest, regions, inside)
    width = rim_mm * (0.5 + fbm_noise(spall.shape, rng, octaves=4, base_cells=8)) / texel_mm
    return spall & (inside <= np.maximum(np.minimum(width, deepest[regions] / 3), 1.0))


def spall_depth(
    spall: np.ndarray,
    max_depth_mm: float,
    texel_mm: float,
    rng: np.random.Generator,
    edge_mm: float = 15.0,
    rim: np.ndarray | None = None,
    ledge_mm: float = LEDGE_MM,
) -> np.ndarray:
    """(H, W) float32 mm: fractal depth inside the spall, tapered at its edge; with
    ``rim`` (``spall_rim``) the rim is a flat ledge ``ledge_mm`` deep (at most the
    bound) and the cavity inside it starts below the ledge and tapers from there."""
    if not spall.any():
        return np.zeros(spall.shape, np.float32)
    cavity = spall if rim is None else spall & ~rim
    ledge = 0.0 if rim is None else min(ledge_mm, max_depth_mm)
    inside = cv2.distanceTransform(cavity.astype(np.uint8), cv2.DIST_L2, 3)
    inside = np.minimum(inside, 1e6) * texel_mm  # a sheet spalled all over has no edge
    taper = np.clip(inside / edge_mm, 0, 1)
    noise = 0.35 + 0.65 * fbm_noise(spall.shape, rng)
    deep = ledge + (max_depth_mm - ledge) * taper * noise
    out = np.where(cavity, deep, 0)
    if rim is not None:
        out = np.where(rim, ledge, out)
    return out.astype(np.float32)


@dataclass(frozen=True)
class Steel:
    """The reinforcement behind one sheet: where steel lies (bool) and how deep its
    surface is below the face (mm, where it lies)."""

    mask: np.ndarray  # (H, W) bool
    depth_mm: np.ndarray  # (H, W) float32

    @property
    def shallowest_mm(self) -> float:
        return float(self.depth_mm[self.mask].min()) if self.mask.any() else np.inf


def sheet_masks(
    fields: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
    params: DamageParameters,
    texel_mm: float,
    rng: np.random.Generator,
    panel_shape: tuple[int, int],
    max_depth_mm: float,
    blur_sigma: float = 2.0,
    steel: list[Steel] | None = None,
    cover_mm: float | None = None,
    valid: list[np.ndarray] | None = None,
) -> list[Masks]:
    """All masks of one component over its sheets (faces), from each sheet's FE fields
    (d+, d-, eps_p) at texture resolution; ``panel_shape`` (texels) of its principal face
    sizes the blobs. Without ``steel`` (masonry) spalls reach ``max_depth_mm`` (the brick
    depth). With it: a component drawn with exposed rebar spalls down to the bar centres
    (``cover_mm``) and its rebar mask is the steel whose surface lies above the spall's
    bottom; any other spalls stop 1 mm short of the shallowest steel, so that no bar
    shows. ``valid`` (per sheet, bool) marks the texels that are material (not an
    opening): masks never cover the others."""
    plastics = [f[2] for f in fields]
    lines: list[np.ndarray] = []
    cracks = crack_sheets(
        plastics,
        params,
        texel_mm,
        rng,
        blur_sigma,
        crack_radius(params, panel_shape),
        valid,
        lines,
    )
    # S_E on the compression damage blurred over about one FE element: its level sets
    # then follow the field, not the element blocks
    compressions = [smooth(f[1], 2 * blur_sigma) for f in fields]
    blobs: list[SpallBlob] = []
    spall_sheets(
        compressions,
        plastics,
        params,
        rng,
        spall_radius(params, panel_shape),
        blobs=blobs,
        valid=valid,
    )
    # the spalls' outlines below a texel: their signed distance field, and the texels
    # whose centres it puts inside (the label, the cut and the relief all follow it)
    islands = 0.15 * np.pi * spall_radius(params, panel_shape) ** 2  # below: filled
    distance = [
        spall_field(
            p.shape,
            [b[4] for b in blobs if b[0] == k],
            None if valid is None else valid[k],
            fill_below=islands,
        )
        for k, p in enumerate(plastics)
    ]
    spalls = [f > 0 for f in distance]
    peak = max(
        (float(p[c].max()) for p, c in zip(plastics, cracks, strict=True) if c.any()),
        default=0.0,
    )
    depth_bound = max_depth_mm
    if steel is not None:
        if params.exposed_rebar and cover_mm is not None:
            depth_bound = cover_mm
        else:
            depth_bound = max(0.0, min(s.shallowest_mm for s in steel) - 1.0)
            depth_bound = min(depth_bound, max_depth_mm)
    out = []
    for k, (crack, spall) in enumerate(zip(cracks, spalls, strict=True)):
        crack &= ~spall  # a spalled texel shows the spall
        rim = spall_rim(spall, texel_mm, rng)
        sd = spall_depth(spall, depth_bound, texel_mm, rng, rim=rim)
        rebar = np.zeros(spall.shape, bool)
        if steel is not None and params.exposed_rebar:
            rebar = spall & steel[k].mask & (sd > steel[k].depth_mm)
        out.append(
            Masks(
                crack,
                float(params.crack_width_mm),
                crack_depth(crack, plastics[k], max_depth_mm, peak),
                spall,
                sd,
                rebar,
                lines[k] & crack,
                rim,
                distance[k],
            )
        )
    return out


def component_masks(
    tension: np.ndarray,
    compression: np.ndarray,
    plastic: np.ndarray,
    params: DamageParameters,
    texel_mm: float,
    shape: tuple[int, int],
    rng: np.random.Generator,
    max_depth_mm: float = 40.0,
    blur_mm: float | None = None,
) -> Masks:
    """All masks of a one-face component (a wall) from its FE fields at its story drift,
    resampled to ``shape``; ``max_depth_mm`` bounds crack and spall depths (the brick
    depth); ``blur_mm`` is the Gaussian kernel of the crack pipeline (Figure 8's g), a
    fifth of the FE element size, enough that edges follow the strain field, not the
    element grid (None: two texels)."""
    fields = (resample(tension, shape), resample(compression, shape), resample(plastic, shape))
    return sheet_masks(
        [fields], params, texel_mm, rng, shape, max_depth_mm, blur_sigma(blur_mm, texel_mm)
    )[0]


def blur_sigma(blur_mm: float | None, texel_mm: float) -> float:
    return 2.0 if blur_mm is None else max(1.0, blur_mm / texel_mm)
