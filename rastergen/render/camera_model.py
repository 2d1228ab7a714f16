"""The camera (sensor) model: what a real UAV camera does to the light before the JPEG.

Applied to the RGB image only, from the backend's linear radiance (``Frame.radiance``:
``RasterRenderer(linear_rgb=True)``, the Cycles backend always); labels, depth and
normals are untouched, so they stay exact and aligned (nothing here moves a label).
In order, on (H, W, 3) float32 linear radiance:

1. defocus (thin lens, from the depth pass): a disc blur of radius c / 2 per pixel,
   c = (f / N) f_px |Z - Z_f| / (Z (Z_f - f)) px; the sky is at infinity. Gathered from
   a few disc-blurred layers (radii 0, 0.5, 1, 2, 4, ...), interpolated by radius;
2. lateral chromatic aberration: red scaled by (1 + k) and blue by (1 - k) about the
   principal point, k = lateral_px / (distance to the farthest corner);
3. motion blur: the camera moves at ``speed_m_s`` along the flight (towards the next
   view) during ``exposure_s``; a static point at depth Z moves in the image by
   d = t (fx / Z) (-v_x + x v_z), t (fy / Z) (-v_y + y v_z) (v in camera axes, x, y
   the normalised coordinates), so sideways flight blurs by speed x exposure / GSD
   pixels with GSD = Z / f_px. Gathered along d with one tap per pixel of length;
4. vignetting: V = 1 - s (1 - cos^4 theta), cos theta = 1 / sqrt(1 + x^2 + y^2);
5. exposure: ``render.exposure x 2**ev``; auto exposure meters the luminance (Rec. 709
   weights) through the lens (after 1-4, every 4th pixel) as its geometric mean or a
   percentile and brings it to ``key``, clamped to [ev_min, ev_max], plus ``ev``;
6. sensor noise: linear 1.0 collects ``full_well_e`` electrons; shot noise is Poisson
   (exact below 64 e-, its normal approximation above, where they agree to a skew of
   1/8: there shot and read noise are one normal draw), read noise Gaussian in
   electrons; per channel (no Bayer mosaic);
7. white balance: gains on red and blue, times those of a camera that corrects for
   light of ``temperature_k`` (Planckian locus, Kim et al. 2002) in a render whose
   white is the 6504 K Planckian white (after the noise, which they amplify);
8. the tone curve of every backend (``tonemap_srgb8``: ACES, sRGB, 8 bits).

The JPEG encoding (``render.output``) is the dataset writer's. The settings of a frame
are drawn by ``draw_settings`` from the frame's own seed stream, one child stream per
setting; ``apply_camera_model`` returns the image and the record of what was drawn and
metered (the manifest's ``camera_model``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import cv2
import numpy as np

from rastergen.cameras import Camera
from rastergen.core.colour import tonemap_srgb8
from rastergen.render.frame import Frame, RenderError
from rastergen.seeding import Seeds
from rastergen.spec.camera_model import CameraModelSpec, Draw, OutputSpec
from rastergen.spec.render import RenderOptions

#: Rec. 709 luminance weights (metering)
LUMA = np.array([0.2126, 0.7152, 0.0722], np.float32)
#: below this many electrons shot noise is drawn exactly (Poisson), above it as normal
EXACT_POISSON_BELOW_E = 64.0
METER_STRIDE = 4  # auto exposure meters every 4th pixel of every 4th row
MAX_BLUR_TAPS = 128


@dataclass(frozen=True)
class CameraSettings:
    """The values drawn for one frame (None: that part of the model is off)."""

    mode: str  # exposure mode: "manual" | "auto"
    ev: float  # manual: the EV offset; auto: the compensation
    key: float
    metering: str
    percentile: float
    ev_min: float
    ev_max: float
    gain_r: float
    gain_b: float
    temperature_k: float | None  # the white balance's assumed colour temperature
    vignetting: float
    lateral_px: float
    speed_m_s: float | None  # motion blur
    exposure_s: float | None
    f_number: float | None  # defocus
    focus_m: float | None  # None: the centre pixel's depth
    focal_mm: float
    max_coc_px: float
    full_well_e: float | None  # noise
    read_noise_e: float | None
    noise_seeds: Seeds | None


def _draw(value: Draw | None, seeds: Seeds, name: str) -> float | None:
    """A fixed value as it is; a [min, max] range drawn uniformly from ``name``'s stream."""
    if value is None:
        return None
    if isinstance(value, list):
        lo, hi = value
        return float(seeds.child(name).rng().uniform(lo, hi)) if hi > lo else float(lo)
    return float(value)


def draw_settings(spec: CameraModelSpec, seeds: Seeds) -> CameraSettings:
    """The camera settings of one frame from its stream ``seeds`` (one child per setting,
    so adding a setting shifts no other)."""
    e, wb, mb = spec.exposure, spec.white_balance, spec.motion_blur
    df, nz = spec.defocus, spec.noise

    def d(value: Draw | None, name: str) -> float | None:
        return _draw(value, seeds, name)

    def f(value: Draw, name: str) -> float:
        out = _draw(value, seeds, name)
        assert out is not None
        return out

    return CameraSettings(
        mode=e.mode,
        ev=f(e.ev, "exposure.ev"),
        key=f(e.key, "exposure.key"),
        metering=e.metering,
        percentile=e.percentile,
        ev_min=e.ev_min,
        ev_max=e.ev_max,
        gain_r=f(wb.gain_r, "white_balance.gain_r"),
        gain_b=f(wb.gain_b, "white_balance.gain_b"),
        temperature_k=d(wb.temperature_k, "white_balance.temperature_k"),
        vignetting=f(spec.vignetting.strength, "vignetting.strength"),
        lateral_px=f(spec.chromatic_aberration.lateral_px, "chromatic_aberration.lateral_px"),
        speed_m_s=None if mb is None else d(mb.speed_m_s, "motion_blur.speed_m_s"),
        exposure_s=None if mb is None else d(mb.exposure_s, "motion_blur.exposure_s"),
        f_number=None if df is None else d(df.f_number, "defocus.f_number"),
        focus_m=None if df is None else d(df.focus_m, "defocus.focus_m"),
        focal_mm=3.61 if df is None else df.focal_mm,
        max_coc_px=24.0 if df is None else df.max_px,
        full_well_e=None if nz is None else d(nz.full_well_e, "noise.full_well_e"),
        read_noise_e=None if nz is None else d(nz.read_noise_e, "noise.read_noise_e"),
        noise_seeds=None if nz is None else seeds.child("noise"),
    )


def jpeg_quality(output: OutputSpec, seeds: Seeds) -> int | None:
    """The JPEG quality of one frame (None for PNG), from ``seeds``' own child stream."""
    if output.format != "jpg":
        return None
    q = output.jpeg_quality
    if isinstance(q, list):
        return int(seeds.child("jpeg_quality").rng().integers(q[0], q[1], endpoint=True))
    return int(q)


def flight_directions(centres: np.ndarray, kind: str) -> np.ndarray:
    """(N, 3) unit world directions of flight at each of a plan's N photos (towards the
    next photo; the last one along the leg that reached it); zero for a single photo,
    coincident photos and ground views (taken standing)."""
    centres = np.asarray(centres, np.float64).reshape(-1, 3)
    out = np.zeros_like(centres)
    if kind == "ground" or len(centres) < 2:
        return out
    legs = np.diff(centres, axis=0)
    steps = np.vstack([legs, legs[-1:]])
    norm = np.linalg.norm(steps, axis=1, keepdims=True)
    return np.where(norm > 1e-9, steps / np.maximum(norm, 1e-12), 0.0)


# -- the stages -------------------------------------------------------------------------


def _normalised(camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """(H, W) float32 normalised image coordinates x, y of every pixel centre."""
    (fx, s, cx), (_, fy, cy) = camera.K[0], camera.K[1]
    u = np.arange(camera.width, dtype=np.float64)
    v = np.arange(camera.height, dtype=np.float64)
    y = (v - cy) / fy
    x = (u[None, :] - cx - s * y[:, None]) / fx
    return x.astype(np.float32), np.broadcast_to(y[:, None], x.shape).astype(np.float32)


def vignetting(camera: Camera, strength: float) -> np.ndarray:
    """(H, W) float32 relative illumination 1 - strength (1 - cos^4 theta)."""
    x, y = _normalised(camera)
    cos4 = 1.0 / (1.0 + x * x + y * y) ** 2
    return (1.0 - strength * (1.0 - cos4)).astype(np.float32)


def _remap(channel: np.ndarray, mx: np.ndarray, my: np.ndarray) -> np.ndarray:
    return cv2.remap(channel, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def chromatic_aberration(img: np.ndarray, camera: Camera, lateral_px: float) -> np.ndarray:
    """Red magnified by (1 + k), blue by (1 - k) about the principal point."""
    h, w = img.shape[:2]
    cx, cy = camera.K[0, 2], camera.K[1, 2]
    corners = np.array([[0, 0], [w - 1, 0], [0, h - 1], [w - 1, h - 1]], np.float64)
    k = lateral_px / float(np.linalg.norm(corners - (cx, cy), axis=1).max())
    u, v = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    out = img.copy()
    for c, scale in ((0, 1 + k), (2, 1 - k)):
        mx = (cx + (u - cx) / scale).astype(np.float32)
        my = (cy + (v - cy) / scale).astype(np.float32)
        out[..., c] = _remap(np.ascontiguousarray(img[..., c]), mx, my)
    return out


def blur_field(camera: Camera, depth: np.ndarray, velocity_world: np.ndarray, t: float):
    """(H, W) float32 image displacement (du, dv) in px of each pixel's surface point
    during an exposure of ``t`` s with the camera moving at ``velocity_world`` (m/s);
    0 where there is no surface (the sky, at infinity)."""
    v = camera.R @ np.asarray(velocity_world, np.float64)  # camera velocity, camera axes
    x, y = _normalised(camera)
    fx, fy = camera.K[0, 0], camera.K[1, 1]
    inv_z = np.where(depth > 0, 1.0 / np.maximum(depth, 1e-6), 0.0).astype(np.float32)
    du = (t * fx) * inv_z * (-v[0] + x * v[2])
    dv = (t * fy) * inv_z * (-v[1] + y * v[2])
    return du.astype(np.float32), dv.astype(np.float32)


def motion_blur(img: np.ndarray, du: np.ndarray, dv: np.ndarray) -> np.ndarray:
    """Average of ``img`` along each pixel's segment (du, dv) centred on it: one tap per
    pixel of the longest segment (midpoint rule), at most ``MAX_BLUR_TAPS``."""
    length = float(np.sqrt(du * du + dv * dv).max(initial=0.0))
    if length < 1e-3:
        return img
    n = min(MAX_BLUR_TAPS, math.ceil(length) + 1)
    h, w = img.shape[:2]
    u, v = np.meshgrid(np.arange(w, dtype=np.float32), np.arange(h, dtype=np.float32))
    acc = np.zeros_like(img, dtype=np.float32)
    for k in range(n):
        s = np.float32((k + 0.5) / n - 0.5)
        acc += _remap(img, u + s * du, v + s * dv)
    return acc / np.float32(n)


def _disc(radius: float) -> np.ndarray:
    """A normalised disc kernel of ``radius`` px, its edge anti-aliased."""
    r = math.ceil(radius + 0.5)
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1].astype(np.float64)
    k = np.clip(radius + 0.5 - np.hypot(xx, yy), 0.0, 1.0)
    return (k / k.sum()).astype(np.float32)


def coc_radius(depth: np.ndarray, f_number: float, focus_m: float, focal_m: float, f_px: float):
    """(H, W) float32 circle-of-confusion radius in px (thin lens; depth 0 = infinity)."""
    aperture = focal_m / f_number
    z = np.where(depth > 0, depth, 1.0).astype(np.float64)
    rel = np.where(depth > 0, np.abs(z - focus_m) / z, 1.0)  # |Z - Z_f| / Z -> 1 at infinity
    return (0.5 * aperture * f_px * rel / max(focus_m - focal_m, 1e-6)).astype(np.float32)


def defocus(img: np.ndarray, radius: np.ndarray, max_px: float) -> np.ndarray:
    """Each pixel from the disc-blurred layers whose radii bracket its own."""
    radius = np.clip(radius, 0.0, max_px)
    top = float(radius.max(initial=0.0))
    if top < 0.25:
        return img
    levels = [0.0, 0.5]
    while levels[-1] < top:
        levels.append(min(levels[-1] * 2, max_px))
    out = np.zeros_like(img, dtype=np.float32)
    for k, r in enumerate(levels):  # hat weights: piecewise linear in the radius
        lo = levels[k - 1] if k else r
        hi = levels[k + 1] if k + 1 < len(levels) else r
        wgt = np.zeros_like(radius)
        if r > lo:
            m = (radius >= lo) & (radius <= r)
            wgt[m] = ((radius - lo) / (r - lo))[m]
        if hi > r:
            m = (radius > r) & (radius < hi)
            wgt[m] = ((hi - radius) / (hi - r))[m]
        wgt[radius == r] = 1.0
        if k + 1 == len(levels):
            wgt[radius > r] = 1.0
        if not wgt.any():
            continue
        layer = img if r == 0 else cv2.filter2D(img, -1, _disc(r), borderType=cv2.BORDER_REPLICATE)
        out += layer * wgt[..., None]
    return out


def metered_ev(img: np.ndarray, s: CameraSettings) -> tuple[float, float]:
    """Auto exposure: (EV change before compensation, metered luminance)."""
    y = img[::METER_STRIDE, ::METER_STRIDE] @ LUMA
    if s.metering == "percentile":
        lum = float(np.percentile(y, s.percentile))
    else:
        lum = float(np.exp(np.mean(np.log(np.maximum(y, 1e-6)))))
    ev = math.log2(s.key / max(lum, 1e-9))
    return float(np.clip(ev, s.ev_min, s.ev_max)), lum


def sensor_noise(x: np.ndarray, full_well_e: float, read_e: float, rng: np.random.Generator):
    """Poisson (shot) plus Gaussian (read) noise on linear ``x`` (1.0 = ``full_well_e``
    electrons): variance x / full_well_e + (read_e / full_well_e)^2 in linear units.
    Above ``EXACT_POISSON_BELOW_E`` electrons shot and read noise are one normal draw
    (variance lam + read^2); below it the shot noise is drawn exactly (Poisson)."""
    lam = np.maximum(x, 0).astype(np.float32) * np.float32(full_well_e)
    z = rng.standard_normal(lam.shape, dtype=np.float32)
    e = lam + np.sqrt(lam + np.float32(read_e * read_e)) * z
    small = lam < EXACT_POISSON_BELOW_E
    if small.any():
        k = int(small.sum())
        read = np.float32(read_e) * rng.standard_normal(k, dtype=np.float32)
        e[small] = rng.poisson(lam[small]).astype(np.float32) + read
    return e / np.float32(full_well_e)


#: linear sRGB from CIE XYZ (IEC 61966-2-1)
XYZ_TO_SRGB = np.array(
    [[3.2406, -1.5372, -0.4986], [-0.9689, 1.8758, 0.0415], [0.0557, -0.2040, 1.0570]]
)
#: the render's white: the Planckian white of this temperature gets gains 1
WHITE_K = 6504.0


def planckian_xy(temperature_k: float) -> tuple[float, float]:
    """CIE 1931 xy of a black body at ``temperature_k`` (1667-25000 K), from the cubic
    fits of Kim et al. (2002), within about 1e-3 of the Planckian locus."""
    t = float(temperature_k)
    if t <= 4000:
        x = -0.2661239e9 / t**3 - 0.2343589e6 / t**2 + 0.8776956e3 / t + 0.179910
    else:
        x = -3.0258469e9 / t**3 + 2.1070379e6 / t**2 + 0.2226347e3 / t + 0.240390
    if t <= 2222:
        y = -1.1063814 * x**3 - 1.34811020 * x**2 + 2.18555832 * x - 0.20219683
    elif t <= 4000:
        y = -0.9549476 * x**3 - 1.37418593 * x**2 + 2.09137015 * x - 0.16748867
    else:
        y = 3.0817580 * x**3 - 5.87338670 * x**2 + 3.75112997 * x - 0.37001483
    return x, y


def planckian_rgb(temperature_k: float) -> np.ndarray:
    """(3,) linear sRGB of a black body's white, green 1."""
    x, y = planckian_xy(temperature_k)
    rgb = XYZ_TO_SRGB @ np.array([x / y, 1.0, (1 - x - y) / y])
    return rgb / rgb[1]


def temperature_gains(temperature_k: float) -> np.ndarray:
    """(3,) gains of a camera that corrects for light of ``temperature_k`` in a render
    whose white is ``WHITE_K``: white(WHITE_K) / white(temperature_k), green 1."""
    return planckian_rgb(WHITE_K) / planckian_rgb(temperature_k)


# -- the whole model --------------------------------------------------------------------


def apply_camera_model(
    frame: Frame,
    s: CameraSettings,
    exposure: float,
    direction_world: np.ndarray | None = None,
) -> tuple[Frame, dict]:
    """``frame`` with its ``rgb`` made by the camera model from ``frame.radiance`` (every
    other pass as it was), and the record of the values used. ``exposure``: the scene's
    (``render.exposure``); ``direction_world``: the unit flight direction (None or zero:
    hovering)."""
    if frame.radiance is None:
        raise RenderError(
            "the camera model needs linear radiance: a renderer made with linear_rgb=True"
        )
    cam = frame.camera
    img = np.asarray(frame.radiance, np.float32)
    record: dict = {}
    needs_depth = s.f_number is not None or (s.speed_m_s or 0) * (s.exposure_s or 0) > 0
    if needs_depth and "depth" not in frame:
        raise RenderError("render.passes: the camera model's defocus and motion blur need 'depth'")
    if s.f_number is not None:
        depth = frame["depth"]
        focus = s.focus_m
        if focus is None:
            z = float(depth[cam.height // 2, cam.width // 2])
            focus = z if z > 0 else 1e5
        f_px = float(cam.K[0, 0] + cam.K[1, 1]) / 2
        radius = coc_radius(depth, s.f_number, focus, s.focal_mm / 1000.0, f_px)
        img = defocus(img, radius, s.max_coc_px)
        record["defocus"] = {
            "f_number": s.f_number,
            "focus_m": focus,
            "focal_mm": s.focal_mm,
            "max_radius_px": float(np.minimum(radius, s.max_coc_px).max(initial=0.0)),
        }
    if s.lateral_px != 0:
        img = chromatic_aberration(img, cam, s.lateral_px)
    record["chromatic_aberration"] = {"lateral_px": s.lateral_px}
    if s.speed_m_s is not None and s.exposure_s is not None:
        dirn = np.zeros(3) if direction_world is None else np.asarray(direction_world, float)
        du, dv = blur_field(cam, frame["depth"] if "depth" in frame else np.zeros(
            (cam.height, cam.width), np.float32), s.speed_m_s * dirn, s.exposure_s)  # fmt: skip
        img = motion_blur(img, du, dv)
        record["motion_blur"] = {
            "speed_m_s": s.speed_m_s,
            "exposure_s": s.exposure_s,
            "direction_world": [float(c) for c in dirn],
            "max_px": float(np.sqrt(du * du + dv * dv).max(initial=0.0)),
        }
    if s.vignetting != 0:
        img = img * vignetting(cam, s.vignetting)[..., None]
    record["vignetting"] = {"strength": s.vignetting}
    img = img * np.float32(exposure)
    ev, exp_record = s.ev, {"mode": s.mode, "ev": s.ev}
    if s.mode == "auto":
        auto, lum = metered_ev(img, s)
        ev = auto + s.ev
        exp_record = {"mode": "auto", "ev": ev, "metered_ev": auto, "compensation_ev": s.ev,
                      "key": s.key, "metering": s.metering, "metered_luminance": lum}  # fmt: skip
    if ev != 0:
        img = img * np.float32(2.0**ev)
    exp_record["scale"] = float(exposure * 2.0**ev)
    record["exposure"] = exp_record
    if s.full_well_e is not None and s.noise_seeds is not None:
        read = s.read_noise_e or 0.0
        img = sensor_noise(img, s.full_well_e, read, s.noise_seeds.rng())
        record["noise"] = {"full_well_e": s.full_well_e, "read_noise_e": read}
    gains = np.array([s.gain_r, 1.0, s.gain_b])
    wb: dict[str, Any] = {"gain_r": s.gain_r, "gain_b": s.gain_b}
    if s.temperature_k is not None:
        gains = gains * temperature_gains(s.temperature_k)
        wb.update(temperature_k=s.temperature_k, total_gains=[float(g) for g in gains])
    if (gains != 1).any():
        img = img * gains.astype(np.float32)
    record["white_balance"] = wb
    rgb = tonemap_srgb8(img, 1.0)
    return replace(frame, arrays={**frame.arrays, "rgb": rgb}), record


def camera_shot(
    frame: Frame,
    options: RenderOptions,
    seeds: Seeds,
    exposure: float,
    direction_world: np.ndarray | None = None,
) -> tuple[Frame, dict]:
    """One frame through ``options.camera_model`` (when on and the frame has RGB) with
    its settings drawn from ``seeds``, and its JPEG quality (``options.output``); returns
    the frame and its manifest fields (``camera_model``, ``jpeg_quality``; none when off)."""
    shot: dict = {}
    quality = jpeg_quality(options.output, seeds)
    if quality is not None:
        shot["jpeg_quality"] = quality
    spec = options.camera_model
    if spec is not None and "rgb" in frame:
        settings = draw_settings(spec, seeds)
        frame, shot["camera_model"] = apply_camera_model(frame, settings, exposure, direction_world)
    return frame, shot
