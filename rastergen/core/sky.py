"""The analytic sky: radiance per direction, and its irradiance as 9 SH coefficients.

No HDRI files are available here, so the sky is analytic: relative luminance from
the CIE standard clear sky (ISO 15469 / CIE S 011, type 12: a=-1, b=-0.32, c=10,
d=-3, e=0.45) or the CIE overcast sky ((1 + 2 sin h) / 3), coloured by a blend from
a horizon tint to the zenith colour. ``shaders/common/sky.glsl`` is the GPU twin of
``sky_radiance``; the diffuse ambient light is the SH projection of this radiance,
convolved with the cosine lobe (Ramamoorthi & Hanrahan 2001).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Sky:
    zenith: tuple[float, float, float] = (0.13, 0.2, 0.38)  # linear RGB radiance at zenith
    horizon: tuple[float, float, float] = (0.95, 0.92, 0.85)  # relative tint at the horizon
    overcast: bool = False


@dataclass(frozen=True)
class Sun:
    direction: tuple[float, float, float] = (-0.45, -0.55, 0.70)  # towards the sun, Z up
    radiance: tuple[float, float, float] = (3.2, 3.0, 2.7)  # irradiance facing the sun

    def unit(self) -> np.ndarray:
        d = np.asarray(self.direction, float)
        return d / np.linalg.norm(d)


def _cie_clear(cos_theta: np.ndarray, gamma: np.ndarray, sun_zenith: float) -> np.ndarray:
    """CIE clear-sky relative luminance of view directions (``cos_theta``, ``gamma``:
    (...) the cosine of their zenith angle and their angle to the sun)."""
    a, b, c, d, e = -1.0, -0.32, 10.0, -3.0, 0.45
    ct = np.maximum(cos_theta, 0.01)
    f_view = (1 + a * np.exp(b / ct)) * (
        1 + c * (np.exp(d * gamma) - np.exp(d * np.pi / 2)) + e * np.cos(gamma) ** 2
    )
    f_zen = (1 + a * np.exp(b)) * (
        1 + c * (np.exp(d * sun_zenith) - np.exp(d * np.pi / 2)) + e * np.cos(sun_zenith) ** 2
    )
    return f_view / f_zen


def sky_radiance(sky: Sky, sun: Sun, dirs: np.ndarray) -> np.ndarray:
    """(..., 3) unit directions -> (..., 3) linear RGB radiance."""
    d = dirs / np.linalg.norm(dirs, axis=-1, keepdims=True)
    up = np.maximum(d[..., 2], 0.0)
    s = sun.unit()
    if sky.overcast:
        rel = (1 + 2 * up) / 3
    else:
        gamma = np.arccos(np.clip(d @ s, -1, 1))
        rel = _cie_clear(up, gamma, np.arccos(np.clip(s[2], -1, 1)))
    tint = np.asarray(sky.horizon) + (1 - np.asarray(sky.horizon)) * np.sqrt(up)[..., None]
    above = np.asarray(sky.zenith) * tint * rel[..., None]
    # below the horizon: light reflected by a ground of albedo 0.15 lit by sun and sky
    ground = 0.15 * (np.asarray(sun.radiance) * max(s[2], 0.0) / np.pi + np.asarray(sky.zenith))
    below = ground * np.ones_like(above)
    return np.where((d[..., 2] >= 0)[..., None], above, below)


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


def sh_irradiance(sky: Sky, sun: Sun, n: int = 128) -> np.ndarray:
    """(9, 3) SH coefficients of irradiance (cosine-convolved), by quadrature over the sphere."""
    theta = (np.arange(n) + 0.5) / n * np.pi
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * np.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    d = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    weight = np.sin(t) * (np.pi / n) * (np.pi / n)  # solid angle per sample
    basis = _sh_basis(d)
    coeffs = np.einsum("ijk,ijc,ij->kc", basis, sky_radiance(sky, sun, d), weight)
    band = np.array([np.pi] + [2 * np.pi / 3] * 3 + [np.pi / 4] * 5)
    return coeffs * band[:, None]


def eval_sh(coeffs: np.ndarray, normals: np.ndarray) -> np.ndarray:
    return _sh_basis(normals) @ coeffs
