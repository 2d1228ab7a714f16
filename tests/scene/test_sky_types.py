"""The CIE general skies, the cloud layer and the per-survey sky draw: relative luminance
against the standard's closed form, cloud cover, determinism per seed, the sun under
each sky type, and the lighting config's errors (the CLI exits 2 naming the field)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rastergen.core.sky import (
    Sky,
    Sun,
    cie_relative,
    cloud_noise,
    cloud_threshold,
    eval_sh,
    sh_irradiance,
    sky_radiance,
)
from rastergen.scene.solar import Weather, daylight_at, random_lighting
from rastergen.spec.lighting import LightingSpec

REPO = Path(__file__).resolve().parents[2]
LUMA = np.array([0.2126, 0.7152, 0.0722])  # Rec. 709 luminance

# ISO 15469:2004 / CIE S 011/E:2003, written out here by group (not the module's table):
# gradation groups I-VI (a, b), indicatrix groups 1-6 (c, d, e), and each type's groups.
GRADATION = {
    "I": (4.0, -0.70),
    "II": (1.1, -0.8),
    "III": (0.0, -1.0),
    "IV": (-1.0, -0.55),
    "V": (-1.0, -0.32),
    "VI": (-1.0, -0.15),
}
INDICATRIX = {
    1: (0.0, -1.0, 0.0),
    2: (2.0, -1.5, 0.15),
    3: (5.0, -2.5, 0.30),
    4: (10.0, -3.0, 0.45),
    5: (16.0, -3.0, 0.30),
    6: (24.0, -2.8, 0.15),
}
TYPE_GROUPS = {
    1: ("I", 1),
    2: ("I", 2),
    3: ("II", 1),
    4: ("II", 2),
    5: ("III", 1),
    6: ("III", 2),
    7: ("III", 3),
    8: ("III", 4),
    9: ("IV", 2),
    10: ("IV", 3),
    11: ("IV", 4),
    12: ("V", 4),
    13: ("V", 5),
    14: ("VI", 5),
    15: ("VI", 6),
}
SUN_ZENITH = math.radians(40.0)  # the sun at 40 deg zenith, azimuth 0
VIEWS = [(z, az) for z in (0.0, 20.0, 45.0, 70.0, 85.0) for az in (0.0, 60.0, 135.0, 180.0)]


def _angle_to_sun(zen_deg: float, az_deg: float) -> float:
    z, a = math.radians(zen_deg), math.radians(az_deg)
    c = math.cos(z) * math.cos(SUN_ZENITH) + math.sin(z) * math.sin(SUN_ZENITH) * math.cos(a)
    return math.acos(max(-1.0, min(1.0, c)))


def _standard(cie_type: int, zen_deg: float, az_deg: float) -> float:
    """L / L_z = phi(Z) f(gamma) / (phi(0) f(Z_s)) from the standard's equations."""
    grad, ind = TYPE_GROUPS[cie_type]
    a, b = GRADATION[grad]
    c, d, e = INDICATRIX[ind]
    z = math.radians(zen_deg)
    g = _angle_to_sun(zen_deg, az_deg)

    def phi(zen: float) -> float:
        return 1 + a * math.exp(b / math.cos(zen)) if zen < math.pi / 2 else 1.0

    def f(x: float) -> float:
        return 1 + c * (math.exp(d * x) - math.exp(d * math.pi / 2)) + e * math.cos(x) ** 2

    return phi(z) * f(g) / (phi(0.0) * f(SUN_ZENITH))


def _module(cie_type: int, zen_deg: float, az_deg: float) -> float:
    cos_t = np.array([math.cos(math.radians(zen_deg))])
    gamma = np.array([_angle_to_sun(zen_deg, az_deg)])
    return float(cie_relative(cie_type, cos_t, gamma, SUN_ZENITH)[0])


@pytest.mark.parametrize("cie_type", range(1, 16))
def test_each_cie_type_is_the_standards_relative_luminance(cie_type):
    for zen, az in VIEWS:
        assert _module(cie_type, zen, az) == pytest.approx(_standard(cie_type, zen, az), rel=1e-9)
    assert _module(cie_type, 0.0, 0.0) == pytest.approx(1.0)  # L_z / L_z


def test_known_values_of_the_standard_skies():
    # type 1, the CIE standard overcast sky, approximates Moon & Spencer's (1 + 2 sin h) / 3
    # to 4 % from 30 deg up (it is darker lower down) with the same horizon / zenith, 1 / 3
    for h in (30.0, 45.0, 60.0, 80.0):
        moon_spencer = (1 + 2 * math.sin(math.radians(h))) / 3
        assert _module(1, 90.0 - h, 77.0) == pytest.approx(moon_spencer, rel=0.04)
    assert _module(1, 89.999, 77.0) == pytest.approx(1 / 3, rel=0.01)
    # type 5 is the sky of uniform luminance
    assert all(_module(5, z, az) == pytest.approx(1.0) for z, az in VIEWS)
    # types of indicatrix group 1 do not depend on azimuth; horizon / zenith = 1 / phi(0)
    for t, a, b in ((1, 4.0, -0.7), (3, 1.1, -0.8)):
        assert _module(t, 60.0, 0.0) == pytest.approx(_module(t, 60.0, 180.0))
        assert _module(t, 89.99, 30.0) == pytest.approx(1 / (1 + a * math.exp(b)), rel=1e-3)
    # type 12 is the CIE clear sky of 1973 (Kittler): (0.91 + 10 e^-3g + 0.45 cos^2 g)
    # (1 - e^(-0.32 / cos Z)) over the same at the zenith
    for zen, az in VIEWS:
        g = _angle_to_sun(zen, az)
        kittler = (0.91 + 10 * math.exp(-3 * g) + 0.45 * math.cos(g) ** 2) * (
            1 - math.exp(-0.32 / math.cos(math.radians(zen)))
        )
        zenith = (0.91 + 10 * math.exp(-3 * SUN_ZENITH) + 0.45 * math.cos(SUN_ZENITH) ** 2) * (
            1 - math.exp(-0.32)
        )
        assert _module(12, zen, az) == pytest.approx(kittler / zenith, rel=2e-3)


def test_the_default_skies_are_types_12_and_1():
    assert Sky().cie_type == 12 and not Sky().overcast
    assert Sky(overcast=True).cie_type == 1
    assert Sky(cie_type=4).overcast and not Sky(cie_type=6).overcast
    with pytest.raises(ValueError, match="cie_type"):
        Sky(cie_type=16)


# -- the cloud layer -------------------------------------------------------------------


@pytest.mark.parametrize("cover", [0.1, 0.35, 0.5, 0.8])
def test_the_cloud_layer_covers_the_configured_share(cover):
    """On a part of the plane the threshold was not computed from."""
    x = (np.arange(300) + 0.5) * 0.5 + 3000.0  # 150 x 150 feature sizes
    n = cloud_noise(np.stack(np.meshgrid(x, x + 517.0), -1))
    thresh, _ = cloud_threshold(cover)
    assert (n > thresh).mean() == pytest.approx(cover, abs=0.04)


def test_the_cloud_noise_is_fixed_and_in_range():
    p = np.array([[0.25, 0.5], [-3.7, 12.1], [1000.5, -2000.25]])
    a, b = cloud_noise(p), cloud_noise(p.copy())
    assert np.array_equal(a, b) and ((a >= 0) & (a < 1)).all()
    # continuous across lattice cells (the fade is C2): no jump at an integer coordinate
    eps = 1e-7
    edge = np.array([[3.0 - eps, 0.4], [3.0 + eps, 0.4]])
    lo, hi = cloud_noise(edge)
    assert abs(lo - hi) < 1e-5


def _cloudy_lighting(seed: int, **kw):
    spec = LightingSpec(sky_types="partly_cloudy", **kw)
    return random_lighting(spec, np.random.default_rng(seed))


def test_clouds_are_fixed_by_the_seed_and_differ_between_seeds():
    a, b, c = _cloudy_lighting(7), _cloudy_lighting(7), _cloudy_lighting(8)
    assert a == b
    assert a.sky.cloud_offset != c.sky.cloud_offset
    dirs = np.array([[0.1, 0.2, 0.97], [0.5, -0.3, 0.8], [-0.6, 0.1, 0.5]])
    assert np.array_equal(sky_radiance(a.sky, a.sun, dirs), sky_radiance(b.sky, b.sun, dirs))
    assert 6 <= a.sky.cie_type <= 10 and 0.2 <= a.sky.cloud_cover <= 0.7


def test_the_sky_draw_does_not_shift_the_date_hour_and_overcast_draws():
    for seed in range(5):
        plain = random_lighting(LightingSpec(), np.random.default_rng(seed))
        cloudy = random_lighting(
            LightingSpec(sky_types="all", cloud_cover=[0.1, 0.9]), np.random.default_rng(seed)
        )
        assert plain.when == cloudy.when and plain.elevation_deg == cloudy.elevation_deg
        assert plain.sky.cie_type in (1, 12) and plain.sky.cloud_cover == 0.0  # as before


def test_sky_types_are_drawn_from_the_configured_ones():
    spec = LightingSpec(sky_types=[2, "11-13"], cloud_cover=[0.3, 0.3])
    assert spec.allowed_sky_types() == (2, 11, 12, 13)
    rng = np.random.default_rng(1)
    lights = [random_lighting(spec, rng) for _ in range(200)]
    assert {li.sky.cie_type for li in lights} == {2, 11, 12, 13}
    assert all(li.overcast == (li.sky.cie_type == 2) for li in lights)
    assert all(li.sky.cloud_cover == 0.3 for li in lights)
    record = lights[0].to_json()["sky"]
    assert record["cie_type"] == lights[0].sky.cie_type and record["cloud_cover"] == 0.3


def test_the_sh_irradiance_includes_the_clouds():
    sun = Sun()
    clear = Sky(cie_type=8)
    cloudy = Sky(cie_type=8, cloud_cover=0.6, cloud_offset=(11.0, 5.0))
    n, up = 400, np.array([0.0, 0.0, 1.0])
    theta = (np.arange(n) + 0.5) / n * np.pi
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * np.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    w = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    dw = np.sin(t) * (np.pi / n) ** 2
    for normal in (up, np.array([1.0, 0.0, 0.0]), np.array([0.0, -0.6, 0.8])):
        cos = np.maximum(w @ normal, 0)
        exact = np.einsum("ijc,ij->c", sky_radiance(cloudy, sun, w), cos * dw)
        sh = eval_sh(sh_irradiance(cloudy, sun), normal[None])[0]
        np.testing.assert_allclose(sh, exact, rtol=0.06)
    e_clear = eval_sh(sh_irradiance(clear, sun), up[None])[0]
    e_cloudy = eval_sh(sh_irradiance(cloudy, sun), up[None])[0]
    assert np.abs(e_cloudy - e_clear).max() > 0.05 * e_clear.max()


# -- the sun and the absolute level under each type ------------------------------------


def _diffuse_horizontal(sky: Sky, sun: Sun, n: int = 96) -> np.ndarray:
    theta = (np.arange(n) + 0.5) / n * (np.pi / 2)
    phi = (np.arange(4 * n) + 0.5) / (4 * n) * 2 * np.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    w = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    dw = np.sin(t) * (np.pi / 2 / n) * (2 * np.pi / (4 * n))
    return np.einsum("ijc,ij->c", sky_radiance(sky, sun, w), np.cos(t) * dw)


def test_the_direct_sun_drops_from_clear_to_overcast_skies():
    az, el = 200.0, 50.0
    ref_sun, _ = daylight_at(az, el, False)
    ref = np.asarray(ref_sun.radiance)
    share = {}
    for t in range(1, 16):
        sun, sky = daylight_at(az, el, False, Weather(cie_type=t))
        share[t] = float(np.asarray(sun.radiance).sum() / ref.sum())
        direct_h = LUMA @ np.asarray(sun.radiance) * math.sin(math.radians(el))
        diffuse_h = LUMA @ _diffuse_horizontal(sky, sun)
        if t <= 5:  # overcast: little direct sun, the light is diffuse
            assert share[t] <= 0.1 + 1e-9 and diffuse_h > 2 * direct_h, t
        if t == 12:  # the clear sky: the sun dominates
            assert share[t] == pytest.approx(1.0) and direct_h > 2 * diffuse_h
        assert sky.cie_type == t and sky.overcast == (t <= 5)
    assert min(share[t] for t in range(11, 16)) > max(share[t] for t in range(1, 6))
    assert min(share[t] for t in range(6, 11)) > max(share[t] for t in range(1, 6))


def test_a_cloud_in_front_of_the_sun_dims_it():
    az, el = 200.0, 50.0
    free = daylight_at(az, el, False, Weather(cie_type=8))[0]
    covered = daylight_at(az, el, False, Weather(cie_type=8, cloud_cover=1.0))[0]
    assert np.asarray(covered.radiance).sum() < 0.2 * np.asarray(free.radiance).sum()


# -- config errors ---------------------------------------------------------------------

BAD = {
    "unknown type": ("sky_types: 16", "scene.lighting.sky_types"),
    "unknown name": ("sky_types: [3, cloudy]", "scene.lighting.sky_types.1"),
    "bad range": ("sky_types: '10-4'", "scene.lighting.sky_types"),
    "cover min > max": ("cloud_cover: [0.8, 0.2]", "scene.lighting.cloud_cover"),
    "cover > 1": ("cloud_cover: [0.2, 1.5]", "scene.lighting.cloud_cover.1"),
    "both ways": (
        "{sky_types: clear, overcast_probability: 0.5}",
        "scene.lighting.overcast_probability",
    ),
}


@pytest.mark.parametrize("case", BAD, ids=list(BAD))
def test_bad_sky_config_exits_2_naming_the_field(tmp_path, case):
    text, field = BAD[case]
    body = text if text.startswith("{") else "{" + text + "}"
    cfg = tmp_path / "bad.yaml"
    cfg.write_text(f"building: {{stories: 2}}\nscene: {{lighting: {body}}}\n")
    out = subprocess.run(
        [sys.executable, "-m", "rastergen", "building", str(cfg), "--out", str(tmp_path / "o")],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2, out.stderr
    assert field in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "o").exists()


def _survey_config(tmp_path, lighting: str):
    from rastergen import pipeline

    path = tmp_path / f"config_{len(list(tmp_path.iterdir()))}.yaml"
    path.write_text(
        "seed: 5\nbuilding: {stories: 2}\n"
        f"scene: {{lighting: {lighting}}}\n"
        "dataset:\n  surveys:\n"
        "    - plan: {kind: uav_survey, rings: 1, views_per_ring: 3, standoff_m: 8}\n"
        "    - plan: {kind: ground, views: 2}\n"
    )
    return pipeline.load_config(path)


def test_each_survey_draws_its_own_sky_from_its_lighting_stream(tmp_path):
    from rastergen import pipeline

    cloudy = _survey_config(tmp_path, "{sky_types: [7, 8, 9, 10], cloud_cover: [0.3, 0.8]}")
    first, again = pipeline.survey_lighting(cloudy), pipeline.survey_lighting(cloudy)
    assert first == again  # fixed by the seed
    a, b = first
    assert a.sky.cloud_offset != b.sky.cloud_offset  # each survey its own stream
    assert all(7 <= li.sky.cie_type <= 10 and 0.3 <= li.sky.cloud_cover <= 0.8 for li in first)
    plain = pipeline.survey_lighting(_survey_config(tmp_path, "{}"))
    # the sky draw is a child stream: the date and hour of each survey do not move
    assert [li.when for li in plain] == [li.when for li in first]
    assert all(li.sky.cloud_cover == 0.0 and li.sky.cie_type in (1, 12) for li in plain)


def test_the_ground_below_the_horizon_sees_the_share_of_sky_its_bake_leaves_open():
    """With the ground's open share of sky (the raster backend's bake), the ground below
    the horizon is its albedo times the sun's light on it and that share of the sky's
    irradiance on open ground / pi: under an overcast CIE type 1 sky (no indicatrix:
    the same in every azimuth) the sky's part is 2 L_z times the integral of its
    gradation phi(Z) / phi(0) cos Z sin Z over Z (a one-dimensional quadrature here),
    0.78 of the zenith's radiance that the ground takes without a share (the brightest
    of an overcast sky)."""
    from rastergen.core.sky import CIE_TYPES, ground_radiance

    a, b = CIE_TYPES[1][:2]
    zenith = (0.3, 0.32, 0.35)
    sky = Sky(zenith=zenith, horizon=(1.0, 1.0, 1.0), overcast=True, cie_type=1)
    e = math.radians(30.0)
    sun = Sun((0.0, -math.cos(e), math.sin(e)), (3.0, 2.0, 1.0))
    z = (np.arange(20000) + 0.5) / 20000 * (np.pi / 2)
    gradation = (1 + a * np.exp(b / np.cos(z))) / (1 + a * np.exp(b))
    open_ground = 2 * np.sum(gradation * np.cos(z) * np.sin(z)) * (np.pi / 2 / len(z))
    assert 0.7 < open_ground < 0.85
    albedo = (0.2, 0.15, 0.1)
    for share in (1.0, 0.6):
        got = ground_radiance(sky, sun, albedo, sky_open=share)
        want = np.asarray(albedo) * (
            np.asarray(sun.radiance) * math.sin(e) / math.pi
            + share * open_ground * np.asarray(zenith)
        )
        assert np.allclose(got, want, rtol=0.01), (share, got, want)
    plain = ground_radiance(sky, sun, albedo)  # without a share: the zenith's radiance
    want = np.asarray(albedo) * (np.asarray(sun.radiance) * math.sin(e) / math.pi + zenith)
    assert np.allclose(plain, want)
