"""The analytic sky: radiance per direction, and its irradiance as 9 SH coefficients.

No HDRI files are available here, so the sky is analytic, in two layers:

* the clear part: the relative luminance of one of the 15 CIE general skies (ISO
  15469:2004 / CIE S 011/E:2003, ``CIE_TYPES``: gradation a, b and indicatrix c, d, e;
  types 1-5 overcast, 6-10 partly cloudy, 11-15 clear), scaled by the zenith radiance
  and coloured by a blend from a horizon tint to the zenith colour;
* a cloud layer: fBm value noise (``CLOUD_OCTAVES`` octaves from an integer hash, exact
  in numpy's uint32 and GLSL's uint arithmetic) on a plane ``cloud_height_m`` above the
  camera, cut at the noise quantile that covers ``cloud_cover`` of the plane, with
  soft edges, darker thick parts and a brighter rim towards the sun; towards the
  horizon the layer fades to its mean cover (far clouds merge, and the noise would
  alias).

``shaders/common/sky.glsl`` is the GPU twin of ``sky_radiance`` (within float32
rounding); every number it needs comes from ``sky_uniforms``. The diffuse ambient light
is the SH projection of the whole radiance (clouds included), convolved with the cosine
lobe (Ramamoorthi & Hanrahan 2001); the Cycles backend bakes the same radiance into its
environment image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache, lru_cache

import numpy as np

from rastergen.constants import CLOUD_OCTAVES, SKY_LOW_Z

#: CIE general sky types (ISO 15469:2004 Table 1): type -> (a, b, c, d, e). Gradation
#: groups I-VI (a, b) and indicatrix groups 1-6 (c, d, e).
CIE_TYPES: dict[int, tuple[float, float, float, float, float]] = {
    1: (4.0, -0.70, 0.0, -1.0, 0.00),  # overcast, steep gradation, azimuthal uniformity
    2: (4.0, -0.70, 2.0, -1.5, 0.15),  # overcast, steep gradation, slight brightening to sun
    3: (1.1, -0.80, 0.0, -1.0, 0.00),  # overcast, moderate gradation, azimuthal uniformity
    4: (1.1, -0.80, 2.0, -1.5, 0.15),  # overcast, moderate gradation, brightening to sun
    5: (0.0, -1.00, 0.0, -1.0, 0.00),  # sky of uniform luminance
    6: (0.0, -1.00, 2.0, -1.5, 0.15),  # partly cloudy, no gradation, slight brightening
    7: (0.0, -1.00, 5.0, -2.5, 0.30),  # partly cloudy, no gradation, brighter circumsolar
    8: (0.0, -1.00, 10.0, -3.0, 0.45),  # partly cloudy, no gradation, distinct corona
    9: (-1.0, -0.55, 2.0, -1.5, 0.15),  # partly cloudy, the sun obscured
    10: (-1.0, -0.55, 5.0, -2.5, 0.30),  # partly cloudy, brighter circumsolar region
    11: (-1.0, -0.55, 10.0, -3.0, 0.45),  # white-blue sky, distinct solar corona
    12: (-1.0, -0.32, 10.0, -3.0, 0.45),  # CIE standard clear sky, low turbidity
    13: (-1.0, -0.32, 16.0, -3.0, 0.30),  # CIE standard clear sky, polluted atmosphere
    14: (-1.0, -0.15, 16.0, -3.0, 0.30),  # cloudless turbid sky, broad solar corona
    15: (-1.0, -0.15, 24.0, -2.8, 0.15),  # white-blue turbid sky, broad solar corona
}
#: the type groups by name, as the lighting config may name them
CIE_GROUPS: dict[str, tuple[int, ...]] = {
    "overcast": (1, 2, 3, 4, 5),
    "partly_cloudy": (6, 7, 8, 9, 10),
    "clear": (11, 12, 13, 14, 15),
}
OVERCAST_TYPES = CIE_GROUPS["overcast"]
#: the type of ``Sky()`` and of ``Sky(overcast=True)``
CLEAR_TYPE, OVERCAST_TYPE = 12, 1

# fBm octaves of the cloud noise (each one rotated by ``CLOUD_ROTATION`` and doubled):
# ``rastergen.constants.CLOUD_OCTAVES``, a #define in GLSL
#: octave k+1 samples at (1.6 x + 1.2 y, -1.2 x + 1.6 y) of octave k: x2, rotated 36.9 deg
CLOUD_ROTATION = ((1.6, 1.2), (-1.2, 1.6))
#: the sky's up component below which the plane is sampled at this height (no infinity)
CLOUD_ZMIN = 0.02
#: the layer fades to its mean cover between these up components (towards the horizon)
CLOUD_FADE = (0.03, 0.2)
#: a thick cloud's core is this much darker than its edges
CLOUD_DARK = 0.45
#: thin cloud near the sun is brighter by up to this factor - 1 (forward scattering) ...
CLOUD_SILVER = 0.8
#: ... falling off as exp(-angle to the sun / this) (radians)
CLOUD_SILVER_WIDTH = 0.3
#: a lit cloud's radiance: this share of the sun's horizontal irradiance (/ pi: a grey
#: diffuser) plus this share of the zenith luminance (the skylight it scatters)
CLOUD_SUN, CLOUD_SKY = 0.8, 0.9
#: the share of the direct sun that a cloud (alpha 1) at the sun's direction blocks
CLOUD_SUN_BLOCK = 0.85


@dataclass(frozen=True)
class Sky:
    """A CIE general sky with an optional cloud layer.

    ``cie_type`` 0 means "from ``overcast``": type 1 if overcast, else type 12; a type
    given sets ``overcast`` (types 1-5). ``cloud_cover`` is the share of the cloud plane
    covered (0: no clouds), ``cloud_softness`` the width of the cloud edges (in standard
    deviations of the noise), ``cloud_offset`` where the plane's noise starts (in cloud
    feature sizes: the survey's draw), ``cloud_size_m`` the size of the largest cloud
    features and ``cloud_height_m`` the layer's height above the camera."""

    zenith: tuple[float, float, float] = (0.13, 0.2, 0.38)  # linear RGB radiance at zenith
    horizon: tuple[float, float, float] = (0.95, 0.92, 0.85)  # relative tint at the horizon
    overcast: bool = False
    cie_type: int = 0
    cloud_cover: float = 0.0
    cloud_softness: float = 0.5
    cloud_offset: tuple[float, float] = (0.0, 0.0)
    cloud_size_m: float = 1000.0
    cloud_height_m: float = 1500.0

    def __post_init__(self) -> None:
        if self.cie_type == 0:
            object.__setattr__(self, "cie_type", OVERCAST_TYPE if self.overcast else CLEAR_TYPE)
        if self.cie_type not in CIE_TYPES:
            raise ValueError(f"cie_type: {self.cie_type!r}; allowed: 1..15 (0: from overcast)")
        object.__setattr__(self, "overcast", self.cie_type in OVERCAST_TYPES)
        if not 0.0 <= self.cloud_cover <= 1.0:
            raise ValueError(f"cloud_cover: {self.cloud_cover!r}; allowed: 0..1")


@dataclass(frozen=True)
class Sun:
    direction: tuple[float, float, float] = (-0.45, -0.55, 0.70)  # towards the sun, Z up
    radiance: tuple[float, float, float] = (3.2, 3.0, 2.7)  # irradiance facing the sun

    def unit(self) -> np.ndarray:
        d = np.asarray(self.direction, float)
        return d / np.linalg.norm(d)


def cie_relative(
    cie_type: int, cos_theta: np.ndarray, gamma: np.ndarray, sun_zenith: float
) -> np.ndarray:
    """L / L_zenith of a CIE general sky for view directions (``cos_theta``, ``gamma``:
    (...) the cosine of their zenith angle and their angle to the sun, radians):
    phi(Z) f(gamma) / (phi(0) f(Z_s)), phi(Z) = 1 + a exp(b / cos Z),
    f(g) = 1 + c (exp(d g) - exp(d pi / 2)) + e cos^2 g."""
    a, b, *_ = CIE_TYPES[cie_type]
    ct = np.maximum(cos_theta, 0.01)
    f_view = (1 + a * np.exp(b / ct)) * indicatrix(cie_type, gamma)
    f_zen = (1 + a * np.exp(b)) * indicatrix(cie_type, np.asarray(sun_zenith))
    return f_view / f_zen


def indicatrix(cie_type: int, gamma: np.ndarray) -> np.ndarray:
    """The scattering indicatrix f(gamma) = 1 + c (exp(d gamma) - exp(d pi / 2)) +
    e cos^2 gamma of a CIE general sky (1 at 90 degrees from the sun: the part above 1
    is the light the sun scatters towards it)."""
    _, _, c, d, e = CIE_TYPES[cie_type]
    return 1 + c * (np.exp(d * gamma) - np.exp(d * np.pi / 2)) + e * np.cos(gamma) ** 2


#: the albedo of the ground that ``clear_radiance`` puts below the horizon
GROUND_ALBEDO = 0.15


def clear_radiance(
    sky: Sky, sun: Sun, dirs: np.ndarray, ground_albedo: float | tuple = GROUND_ALBEDO
) -> np.ndarray:
    """(..., 3) unit directions -> (..., 3) linear RGB radiance of the sky without clouds
    (below the horizon: light reflected by a ground of ``ground_albedo``, a grey or an
    RGB triple, lit by sun and sky)."""
    d = dirs / np.linalg.norm(dirs, axis=-1, keepdims=True)
    up = np.maximum(d[..., 2], 0.0)
    s = sun.unit()
    gamma = np.arccos(np.clip(d @ s, -1, 1))
    rel = cie_relative(sky.cie_type, up, gamma, float(np.arccos(np.clip(s[2], -1, 1))))
    tint = np.asarray(sky.horizon) + (1 - np.asarray(sky.horizon)) * np.sqrt(up)[..., None]
    above = np.asarray(sky.zenith) * tint * rel[..., None]
    below = ground_radiance(sky, sun, ground_albedo) * np.ones_like(above)
    return np.where((d[..., 2] >= 0)[..., None], above, below)


def ground_radiance(
    sky: Sky, sun: Sun, ground_albedo: float | tuple = GROUND_ALBEDO, sky_open: float | None = None
) -> np.ndarray:
    """(3,) the radiance that ``clear_radiance`` puts below the horizon, the same in
    every direction: a ground of ``ground_albedo`` lit by the sun and the sky (the sky
    as its zenith's radiance; given ``sky_open``, the open share of the ground's sky,
    as the sky's irradiance on open ground / pi, clouds included, times that share)."""
    sun_light = np.asarray(sun.radiance) * max(sun.unit()[2], 0.0) / np.pi
    if sky_open is None:
        sky_light = np.asarray(sky.zenith, np.float64)
    elif sky_open > 0.0:
        sky_light = sky_open * _open_ground_light(sky, sun)
    else:  # none of the sky
        sky_light = np.zeros(3)
    return np.asarray(ground_albedo, np.float64) * (sun_light + sky_light)


def _open_ground_light(sky: Sky, sun: Sun, n: int = 48) -> np.ndarray:
    """(3,) the irradiance / pi of an upward face under the sky (clouds included)."""
    theta = (np.arange(n) + 0.5) / n * (np.pi / 2)
    phi = (np.arange(4 * n) + 0.5) / (4 * n) * 2 * np.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    d = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    weight = np.sin(t) * np.cos(t) * (np.pi / 2 / n) * (2 * np.pi / (4 * n))
    light = sky_radiance(sky, sun, d)
    return (weight[..., None] * light).sum((0, 1)) / np.pi


def sky_radiance(
    sky: Sky, sun: Sun, dirs: np.ndarray, ground_albedo: float | tuple = GROUND_ALBEDO
) -> np.ndarray:
    """(..., 3) unit directions -> (..., 3) linear RGB radiance, clouds included (the
    ground below the horizon: ``clear_radiance``)."""
    d = dirs / np.linalg.norm(dirs, axis=-1, keepdims=True)
    clear = clear_radiance(sky, sun, d, ground_albedo)
    if sky.cloud_cover <= 0.0:
        return clear
    alpha, shade = _cloud_alpha_shade(sky, d)
    gamma = np.arccos(np.clip(d @ sun.unit(), -1, 1))
    silver = 1 + CLOUD_SILVER * np.exp(-gamma / CLOUD_SILVER_WIDTH) * (1 - shade)
    cloud = np.asarray(cloud_light(sky, sun)) * ((1 - CLOUD_DARK * shade) * silver)[..., None]
    return clear + (cloud - clear) * alpha[..., None]


# --- the cloud layer -------------------------------------------------------------------


def _hash(x: np.ndarray) -> np.ndarray:
    """uint32 -> uint32, "lowbias32" (C. Wellons, 2018); the same bits as GLSL uint."""
    x = np.asarray(x, np.uint32)
    x = x ^ (x >> np.uint32(16))
    x = x * np.uint32(0x7FEB352D)
    x = x ^ (x >> np.uint32(15))
    x = x * np.uint32(0x846CA68B)
    return x ^ (x >> np.uint32(16))


def _lattice_rows(iy: np.ndarray, octave: int) -> np.ndarray:
    """The inner hash of lattice rows (int64 array) of one octave."""
    uy = (iy & 0xFFFFFFFF).astype(np.uint32)  # two's complement, as GLSL's uint(int)
    return _hash(uy + np.uint32(octave))


def _lattice(ix: np.ndarray, row_hash: np.ndarray) -> np.ndarray:
    """Value in [0, 1) at integer lattice points (int64 ``ix`` on rows of ``row_hash``):
    the top 24 bits of the hash, exact in float32."""
    h = _hash((ix & 0xFFFFFFFF).astype(np.uint32) ^ row_hash)
    return (h >> np.uint32(8)).astype(np.float64) * 2.0**-24


def value_noise(p: np.ndarray, octave: int = 0) -> np.ndarray:
    """(..., 2) points -> (...) value noise in [0, 1): lattice values blended by the
    quintic fade 6t^5 - 15t^4 + 10t^3 (C2 across cells, so the cell a point falls in
    under float rounding does not matter)."""
    f = np.floor(p)
    i = f.astype(np.int64)
    t = p - f
    u = t * t * t * (t * (t * 6 - 15) + 10)
    ix, iy = i[..., 0], i[..., 1]
    row0, row1 = _lattice_rows(iy, octave), _lattice_rows(iy + 1, octave)
    v00, v10 = _lattice(ix, row0), _lattice(ix + 1, row0)
    v01, v11 = _lattice(ix, row1), _lattice(ix + 1, row1)
    ux, uy = u[..., 0], u[..., 1]
    lo, hi = v00 + (v10 - v00) * ux, v01 + (v11 - v01) * ux
    return lo + (hi - lo) * uy


def cloud_noise(p: np.ndarray) -> np.ndarray:
    """(..., 2) points on the cloud plane (in cloud feature sizes) -> (...) fBm in [0, 1)."""
    (r00, r01), (r10, r11) = CLOUD_ROTATION
    p = np.asarray(p, float)
    q = p.reshape(-1, 2)  # arrays, never numpy scalars: uint32 wraps silently only in arrays
    total = np.zeros(len(q))
    amp, norm = 1.0, 0.0
    for k in range(CLOUD_OCTAVES):
        total = total + amp * value_noise(q, k)
        norm += amp
        amp *= 0.5
        q = np.stack([r00 * q[:, 0] + r01 * q[:, 1], r10 * q[:, 0] + r11 * q[:, 1]], -1)
    return (total / norm).reshape(p.shape[:-1])


@cache
def _noise_sample() -> np.ndarray:
    """Sorted fBm values on a fixed 512 x 512 grid over 192 x 192 feature sizes: the
    noise's distribution, for the threshold that gives a cover."""
    x = (np.arange(512) + 0.5) * (192 / 512) + 1000.0
    p = np.stack(np.meshgrid(x, x), -1)
    return np.sort(cloud_noise(p).ravel())


@cache
def cloud_threshold(cover: float) -> tuple[float, float]:
    """(threshold, standard deviation) of the noise: a share ``cover`` of the plane has
    noise above the threshold."""
    values = _noise_sample()
    sigma = float(values.std())
    if cover >= 1.0:
        return -1.0, sigma
    return float(np.quantile(values, 1.0 - cover)), sigma


def cloud_plane(sky: Sky, dirs: np.ndarray) -> np.ndarray:
    """(..., 3) unit directions -> (..., 2) where they meet the cloud plane, in feature
    sizes, from the survey's offset."""
    z = np.maximum(dirs[..., 2], CLOUD_ZMIN)
    k = sky.cloud_height_m / sky.cloud_size_m
    return dirs[..., :2] / z[..., None] * k + np.asarray(sky.cloud_offset)


def _smoothstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def _cloud_alpha_shade(sky: Sky, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(...) cloud opacity and thickness in 0..1 of unit directions (..., 3)."""
    thresh, sigma = cloud_threshold(sky.cloud_cover)
    band = max(sky.cloud_softness, 0.02) * sigma
    above = d[..., 2] >= 0
    n = np.zeros(d.shape[:-1])
    n[above] = cloud_noise(cloud_plane(sky, d[above]))  # none below the horizon
    alpha = _smoothstep(thresh - band, thresh + band, n)
    shade = np.clip((n - thresh) / (3 * sigma), 0.0, 1.0)
    fade = _smoothstep(CLOUD_FADE[0], CLOUD_FADE[1], d[..., 2])
    alpha = sky.cloud_cover + (alpha - sky.cloud_cover) * fade
    return np.where(above, alpha, 0.0), shade * fade


def cloud_alpha(sky: Sky, dirs: np.ndarray) -> np.ndarray:
    """(..., 3) directions -> (...) cloud opacity (0 with no clouds or below the horizon)."""
    d = dirs / np.linalg.norm(dirs, axis=-1, keepdims=True)
    if sky.cloud_cover <= 0.0:
        return np.zeros(d.shape[:-1])
    return _cloud_alpha_shade(sky, d)[0]


def cloud_light(sky: Sky, sun: Sun) -> tuple[float, float, float]:
    """Linear RGB radiance of a lit cloud's edge: a grey diffuser under the sun plus the
    skylight it scatters (the zenith's luminance, uncoloured)."""
    zenith_y = float(np.dot(sky.zenith, (0.2126, 0.7152, 0.0722)))
    s = sun.unit()
    rgb = CLOUD_SUN * np.asarray(sun.radiance) * max(s[2], 0.0) / math.pi + CLOUD_SKY * zenith_y
    return float(rgb[0]), float(rgb[1]), float(rgb[2])


@lru_cache(maxsize=64)
def sky_uniforms(sky: Sky, sun: Sun) -> tuple[tuple[str, float | int | tuple[float, ...]], ...]:
    """Every uniform of ``shaders/common/sky.glsl``: (name, value) pairs (cached: a frame
    sets them for each of its draws)."""
    a, b, c, d, e = CIE_TYPES[sky.cie_type]
    thresh, sigma = cloud_threshold(sky.cloud_cover)
    k = sky.cloud_height_m / sky.cloud_size_m
    values: dict[str, float | int | tuple[float, ...]] = {
        "u_sun_dir": tuple(float(v) for v in sun.unit()),
        "u_sun_radiance": tuple(float(v) for v in sun.radiance),
        "u_sky_zenith": tuple(float(v) for v in sky.zenith),
        "u_sky_horizon": tuple(float(v) for v in sky.horizon),
        "u_cie_abcd": (a, b, c, d),
        "u_cie_e": e,
        "u_cloud": (thresh, max(sky.cloud_softness, 0.02) * sigma, sigma, sky.cloud_cover),
        "u_cloud_plane": (k, *(float(v) for v in sky.cloud_offset)),
        "u_cloud_light": cloud_light(sky, sun),
        "u_cloud_shape": (CLOUD_DARK, CLOUD_SILVER, CLOUD_SILVER_WIDTH, CLOUD_ZMIN),
        "u_cloud_fade": CLOUD_FADE,
        "u_cloud_rot": tuple(v for row in CLOUD_ROTATION for v in row),
    }
    return tuple(values.items())


# --- irradiance ------------------------------------------------------------------------


def _sh_basis(d: np.ndarray) -> np.ndarray:
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack(
        [
            0.282095 * np.ones_like(x),
            0.488603 * y,
            0.488603 * z,
            0.488603 * x,
            1.092548 * x * y,
            1.092548 * y * z,
            0.315392 * (3 * z * z - 1),
            1.092548 * x * z,
            0.546274 * (x * x - y * y),
        ],
        -1,
    )


#: the cosine lobe's convolution of SH bands 0, 1 and 2 (Ramamoorthi and Hanrahan 2001)
_COSINE_BANDS = np.array([np.pi] + [2 * np.pi / 3] * 3 + [np.pi / 4] * 5)


def sh_cosine(dirs: np.ndarray, weight: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(9, C) cosine-convolved SH coefficients (as ``sh_irradiance``: ``eval_sh`` of them
    at a normal is the irradiance) of ``values`` (..., C) over unit ``dirs`` (..., 3)
    with solid angles ``weight`` (...)."""
    basis = _sh_basis(dirs) * weight[..., None]
    flat = basis.reshape(-1, 9)
    return (flat.T @ values.reshape(len(flat), -1)) * _COSINE_BANDS[:, None]


#: the sky around the sun, in degrees from it: all of it within the first angle, none
#: beyond the second (smoothstep between); ``around_sun``
AROUND_SUN_DEG = (10.0, 35.0)


def around_sun(sky: Sky, sun: Sun, dirs: np.ndarray) -> np.ndarray:
    """(...) the share of the sky's radiance in each unit direction that the sun puts
    there and that a shadow caster takes away with it: the indicatrix's excess over its
    value far from the sun, (f - 1) / f, within ``AROUND_SUN_DEG`` of the sun. None in
    an overcast sky (f = 1). The raster backend's image pass removes it where the sun is
    shadowed: the caster (a building across the street under a low sun) hides the sky
    around the sun too, and that sky is the brightest. Casters narrower than the window
    hide less of it than this removes."""
    gamma = np.arccos(np.clip(dirs @ sun.unit(), -1, 1))
    f = indicatrix(sky.cie_type, gamma)
    window = 1.0 - _smoothstep(*AROUND_SUN_DEG, np.degrees(gamma))
    return np.clip((f - 1) / f, 0.0, 1.0) * window


def sh_irradiance(sky: Sky, sun: Sun, n: int = 128, around: bool = False) -> np.ndarray:
    """(9, 3) SH coefficients of irradiance (cosine-convolved), by quadrature over the
    sphere; ``around``: of the sky around the sun alone (``around_sun``), the part that a
    shadow caster takes away with the sun (the raster backend's image pass)."""
    return sh_irradiance_parts(sky, sun, n, around)[-1]


def sh_irradiance_parts(
    sky: Sky,
    sun: Sun,
    n: int = 128,
    around: bool = True,
    ground_albedo: float | tuple = GROUND_ALBEDO,
    low_band: bool = False,
    ground_light: np.ndarray | None = None,
) -> tuple[np.ndarray, ...]:
    """``sh_irradiance`` of the whole sky and, with ``around``, of the sky around the
    sun: ((9, 3), (9, 3)), from one evaluation of the sky over the quadrature grid
    (the ground below the horizon of ``ground_albedo``: ``clear_radiance``). With
    ``low_band`` two more: of the sky's low band alone (up components in [0,
    ``SKY_LOW_Z``): ``rastergen.constants``) and of the sky around the sun in it."""
    theta = (np.arange(n) + 0.5) / n * np.pi
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * np.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    d = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    weight = np.sin(t) * (np.pi / n) * (np.pi / n)  # solid angle per sample
    light = sky_radiance(sky, sun, d, ground_albedo)
    if ground_light is not None:  # another radiance below the horizon
        light = np.where((d[..., 2] >= 0)[..., None], light, np.asarray(ground_light))
    parts = [weight]
    if around:
        parts.append(weight * around_sun(sky, sun, d) * (d[..., 2] > 0))
    if low_band:
        low = (d[..., 2] >= 0) & (d[..., 2] < SKY_LOW_Z)
        parts.append(weight * low)
        if around:
            parts.append(parts[1] * low)
    return tuple(sh_cosine(d, w, light) for w in parts)


def eval_sh(coeffs: np.ndarray, normals: np.ndarray) -> np.ndarray:
    return _sh_basis(normals) @ coeffs
