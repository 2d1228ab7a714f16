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

Cracks (Figure 8): Gaussian blur of the plastic-strain field, Canny edges, dilation
to the crack width converted from mm to texels, intersection with a blob whose radius
follows the crack length ratio L; repeated ``Nc`` times. Widths below one texel still
mark the texel the edge runs through (the label is never lost), and the width map
keeps the true width in mm.

Spalls (Figure 9): a blob ``S_b`` of radius ``Rs`` (times the panel's smaller side);
``S_E`` = texels inside it whose compression damage exceeds the blob's mean; the
spall is ``S_b & S_E``; blobs are added until the spalled share reaches the area
ratio ``As`` (or a cap on tries).

Depths: a crack's depth grows with the plastic strain under it,
``depth = max_depth sqrt(eps / eps_max)`` (a heuristic, as in the paper); a spall's
depth is fractal (fBm, Musgrave-like) noise, tapered to zero at the spall's edge over
``edge_mm`` and bounded by the cover (concrete members) or the brick depth (walls).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from rastergen.damage.fragility import DamageParameters


@dataclass(frozen=True)
class Masks:
    crack: np.ndarray  # (H, W) bool
    crack_width_mm: np.ndarray  # (H, W) float32, 0 where no crack
    crack_depth_mm: np.ndarray  # (H, W) float32, 0 where no crack
    spall: np.ndarray  # (H, W) bool
    spall_depth_mm: np.ndarray  # (H, W) float32, 0 where no spall

    @property
    def shape(self) -> tuple[int, int]:
        return self.crack.shape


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
    r = blob_radius(radius, rng, waves, roughness, samples)
    t = _angles(samples)
    pts = np.stack([centre[1] + r * np.cos(t), centre[0] + r * np.sin(t)], -1)
    mask = np.zeros(shape, np.uint8)
    cv2.fillPoly(mask, [np.round(pts * 16).astype(np.int32)], 1, lineType=cv2.LINE_8, shift=4)
    return mask.astype(bool)


def sample_centre(weight: np.ndarray, rng: np.random.Generator) -> tuple[int, int]:
    """A texel drawn with probability proportional to ``weight`` (Eq. 3's f)."""
    w = np.clip(weight.astype(np.float64), 0, None).ravel()
    total = w.sum()
    p = w / total if total > 0 else None
    k = int(rng.choice(w.size, p=p))
    return divmod(k, weight.shape[1])


def width_texels(width_mm: float, texel_mm: float) -> int:
    """Dilation kernel size for a crack ``width_mm`` wide at ``texel_mm`` per texel."""
    return max(1, round(width_mm / texel_mm))


def crack_mask(
    plastic: np.ndarray,
    params: DamageParameters,
    texel_mm: float,
    rng: np.random.Generator,
    blur_sigma: float = 2.0,
) -> tuple[np.ndarray, np.ndarray]:
    """(crack bool, width mm float32) over the texture of ``plastic`` (H, W)."""
    h, w = plastic.shape
    crack = np.zeros((h, w), bool)
    width_map = np.zeros((h, w), np.float32)
    if params.crack_count <= 0 or plastic.max() <= 0:
        return crack, width_map
    norm = plastic / plastic.max()
    blurred = cv2.GaussianBlur(norm.astype(np.float32), (0, 0), blur_sigma)
    blurred /= max(float(blurred.max()), 1e-12)  # re-stretched: edges of a smooth field
    # Canny on the blurred strain: thresholds relative to its strongest gradient
    grad = np.hypot(cv2.Sobel(blurred, cv2.CV_32F, 1, 0), cv2.Sobel(blurred, cv2.CV_32F, 0, 1))
    scale = 255.0  # Canny sees the 8-bit image: its gradients are 255 times larger
    edges = (
        cv2.Canny(
            np.clip(blurred * 255, 0, 255).astype(np.uint8),
            0.05 * grad.max() * scale,
            0.15 * grad.max() * scale,
        )
        > 0
    )
    k = width_texels(params.crack_width_mm, texel_mm)
    wide = cv2.dilate(edges.astype(np.uint8), np.ones((k, k), np.uint8)) > 0
    radius = max(2.0, 0.5 * params.crack_length_ratio * np.hypot(h, w) / 2)
    for _ in range(params.crack_count):
        region = blob((h, w), sample_centre(norm, rng), radius, rng)
        crack |= wide & region
    width_map[crack] = params.crack_width_mm
    return crack, width_map


def spall_mask(
    compression: np.ndarray,
    plastic: np.ndarray,
    params: DamageParameters,
    rng: np.random.Generator,
    max_tries: int = 24,
    blobs: list | None = None,
) -> np.ndarray:
    """(H, W) bool spalled texels; ``blobs``, if given, collects each ``(S_b, threshold)``
    so that a caller can check the construction."""
    h, w = compression.shape
    spall = np.zeros((h, w), bool)
    if params.state == 0 or compression.max() <= 0:
        return spall
    radius = max(2.0, params.spall_radius_ratio * min(h, w))
    weight = compression + 1e-3 * (plastic / max(plastic.max(), 1e-12))
    for _ in range(max_tries):
        if spall.mean() >= params.spall_area_ratio:
            break
        s_b = blob((h, w), sample_centre(weight, rng), radius, rng)
        if not s_b.any():
            continue
        threshold = compression[s_b].mean()
        spall |= s_b & (compression > threshold)
        if blobs is not None:
            blobs.append((s_b, threshold))
    return spall


def fbm_noise(
    shape: tuple[int, int],
    rng: np.random.Generator,
    octaves: int = 5,
    base_cells: int = 4,
    gain: float = 0.5,
) -> np.ndarray:
    """(H, W) float32 fractal noise in [0, 1]: octaves of smooth value noise."""
    h, w = shape
    total = np.zeros(shape, np.float32)
    amp, norm = 1.0, 0.0
    for o in range(octaves):
        cells = base_cells * 2**o
        coarse = rng.random(
            (max(2, round(cells * h / max(h, w))) + 1, max(2, round(cells * w / max(h, w))) + 1)
        ).astype(np.float32)
        total += amp * cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)
        norm += amp
        amp *= gain
    total /= norm
    lo, hi = float(total.min()), float(total.max())
    return (total - lo) / max(hi - lo, 1e-12)


def crack_depth(crack: np.ndarray, plastic: np.ndarray, max_depth_mm: float) -> np.ndarray:
    """(H, W) float32 mm: ``max_depth sqrt(eps / eps_max)`` on cracks, 0 elsewhere."""
    peak = float(plastic[crack].max()) if crack.any() else 0.0
    if peak <= 0:
        return np.zeros(crack.shape, np.float32)
    depth = max_depth_mm * np.sqrt(np.clip(plastic, 0, None) / peak)
    return np.where(crack, depth, 0).astype(np.float32)


def spall_depth(
    spall: np.ndarray,
    max_depth_mm: float,
    texel_mm: float,
    rng: np.random.Generator,
    edge_mm: float = 15.0,
) -> np.ndarray:
    """(H, W) float32 mm: fractal depth inside the spall, tapered at its edge."""
    if not spall.any():
        return np.zeros(spall.shape, np.float32)
    inside = cv2.distanceTransform(spall.astype(np.uint8), cv2.DIST_L2, 3) * texel_mm
    taper = np.clip(inside / edge_mm, 0, 1)
    noise = 0.35 + 0.65 * fbm_noise(spall.shape, rng)
    return np.where(spall, max_depth_mm * taper * noise, 0).astype(np.float32)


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
    """All masks of one component from its FE fields at its story drift;
    ``max_depth_mm`` bounds crack and spall depths (the cover, or the brick depth);
    ``blur_mm`` is the Gaussian kernel of the crack pipeline (Figure 8's g), a fifth of the
    FE element size, enough that edges follow the strain field, not the element grid
    (None: two texels)."""
    comp = resample(compression, shape)
    plas = resample(plastic, shape)
    sigma = 2.0 if blur_mm is None else max(1.0, blur_mm / texel_mm)
    crack, width = crack_mask(plas, params, texel_mm, rng, blur_sigma=sigma)
    spall = spall_mask(comp, plas, params, rng)
    crack &= ~spall  # a spalled texel shows the spall
    return Masks(
        crack,
        np.where(crack, width, 0).astype(np.float32),
        crack_depth(crack, plas, max_depth_mm),
        spall,
        spall_depth(spall, max_depth_mm, texel_mm, rng),
    )
