"""The analytic sky's SH irradiance against direct numerical integration."""

import numpy as np
import pytest

from rastergen.core.sky import Sky, Sun, eval_sh, sh_irradiance, sky_radiance


def _irradiance(sky, sun, normal, n=400):
    """E(n) = integral of L(w) max(n.w, 0) dw by a fine latitude-longitude quadrature."""
    theta = (np.arange(n) + 0.5) / n * np.pi
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * np.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    w = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    cos = np.maximum(w @ normal, 0)
    dw = np.sin(t) * (np.pi / n) ** 2
    return np.einsum("ijc,ij->c", sky_radiance(sky, sun, w), cos * dw)


@pytest.mark.parametrize("overcast", [False, True])
def test_sh_irradiance_matches_the_integral(overcast):
    sky, sun = Sky(overcast=overcast), Sun()
    coeffs = sh_irradiance(sky, sun)
    for normal in ([0, 0, 1.0], [1.0, 0, 0], [0, -1.0, 0], [0.3, 0.4, -0.866]):
        n = np.asarray(normal) / np.linalg.norm(normal)
        exact = _irradiance(sky, sun, n)
        # 9 SH coefficients reproduce irradiance to a few percent (Ramamoorthi & Hanrahan)
        np.testing.assert_allclose(eval_sh(coeffs, n[None])[0], exact, rtol=0.06)


def test_the_clear_sky_is_brightest_near_the_sun_and_blue_at_the_zenith():
    sky, sun = Sky(), Sun()
    s = sun.unit()
    away = np.array([-s[0], -s[1], s[2]])
    near, far = sky_radiance(sky, sun, np.stack([s * 0.98 + [0, 0, 0.02], away]))
    assert near.sum() > 2 * far.sum()
    zen = sky_radiance(sky, sun, np.array([[0, 0, 1.0]]))[0]
    assert zen[2] > zen[1] > zen[0]
