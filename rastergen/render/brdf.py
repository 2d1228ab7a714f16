"""The split-sum environment BRDF of the image pass (``shaders/common/brdf.glsl``).

A surface lit by the sky reflects ``f0 * A + B`` of the light its lobe gathers, where
A and B integrate the GGX lobe (height-correlated Smith visibility, Schlick Fresnel:
the BRDF of ``brdf.glsl`` and of Blender's Principled BSDF) over the hemisphere, as a
function of n . v and the roughness (Karis 2013, "Real shading in Unreal Engine 4").
``env_brdf_table`` integrates them by importance sampling; the image pass looks them up
in a small float texture, one bilinear fetch per pixel.

Karis' analytic mobile fit, which this table replaces, is 15-20 % low for rough lobes
(A at roughness 0.5, n . v 0.73: 0.72 against 0.89) and misses most of the grazing
sheen of rough dielectrics (f0 A + B at roughness 0.9, n . v 0.1, f0 0.04: 0.02
against 0.06), which is as bright as the diffuse light of dark asphalt seen from a
street. The shader also scales the lobe by 1 + f0 (1 / (A + B) - 1), the light that
bounces more than once between microfacets (Fdez-Aguera 2019), as Cycles' multiscatter
GGX keeps it.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

#: texels along n . v and along roughness
ENV_BRDF_SIZE = 32
#: GGX samples per texel (a stratified Hammersley set)
ENV_BRDF_SAMPLES = 1024


def _radical_inverse(i: np.ndarray, bits: int) -> np.ndarray:
    """Van der Corput's radical inverse in base 2 of ``i`` over ``bits`` bits."""
    out = np.zeros(i.shape, np.float64)
    scale = 0.5
    for b in range(bits):
        out += ((i >> b) & 1) * scale
        scale *= 0.5
    return out


def env_brdf_terms(roughness: np.ndarray, nov: np.ndarray, samples: int = ENV_BRDF_SAMPLES):
    """(A, B) of the split sum at each (roughness, n . v) pair (same shapes), by
    importance sampling the GGX half-vector distribution."""
    r = np.asarray(roughness, np.float64)[..., None]
    c = np.clip(np.asarray(nov, np.float64), 1e-4, 1.0)[..., None]
    k = np.arange(samples)
    u1 = (k + 0.5) / samples
    u2 = _radical_inverse(k, max(1, int(np.ceil(np.log2(samples)))))
    a2 = (r * r) ** 2  # alpha = roughness^2, as the shader
    cos_h = np.sqrt((1 - u2) / (1 + (a2 - 1) * u2))
    sin_h = np.sqrt(1 - cos_h * cos_h)
    phi = 2 * np.pi * u1
    # v in the x-z plane, n = z: v . h and the reflected light's n . l
    s = np.sqrt(1 - c * c)
    voh = s * sin_h * np.cos(phi) + c * cos_h
    nol = 2 * voh * cos_h - c
    gv = nol * np.sqrt(c * c * (1 - a2) + a2)
    gl = c * np.sqrt(nol * nol * (1 - a2) + a2)
    vis = 0.5 / np.maximum(gv + gl, 1e-12)
    weight = np.where(nol > 0, vis * 4 * nol * voh / cos_h, 0.0)
    fc = (1 - np.clip(voh, 0, 1)) ** 5
    return (weight * (1 - fc)).mean(-1), (weight * fc).mean(-1)


@lru_cache(maxsize=1)
def env_brdf_table(size: int = ENV_BRDF_SIZE) -> np.ndarray:
    """(size, size, 2) float32 (A, B): row i at roughness i / (size - 1), column j at
    n . v j / (size - 1) (GL orientation: row 0 at t = 0). The same on every run."""
    t = np.arange(size) / (size - 1)
    rough, nov = np.meshgrid(t, t, indexing="ij")
    a, b = env_brdf_terms(np.maximum(rough, 0.03), nov)  # the shader's lowest roughness
    table = np.stack([a, b], -1).astype(np.float32)
    table.setflags(write=False)
    return table
