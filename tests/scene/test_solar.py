"""The sun's position against published values and an independent almanac algorithm."""

import datetime as dt
import json
import math

import numpy as np
import pytest
from pydantic import ValidationError

from rastergen.core.sky import Sun
from rastergen.scene.solar import (
    Lighting,
    daylight,
    daylight_at,
    random_lighting,
    solar_position,
    sun_direction,
)
from rastergen.spec.lighting import LightingSpec

UTC = dt.UTC
MEXICO_CITY = (19.4326, -99.1332)


def tz(hours):
    return dt.timezone(dt.timedelta(hours=hours))


# -- an independent reference: the Astronomical Almanac's low-precision sun ---------------
# (Astronomical Almanac, section C "Sun: low precision formulas", as used by Michalsky 1988,
# Solar Energy 40(3), 227-235), good to ~0.01 deg in declination for 1950-2050; refraction
# by Saemundsson's formula (Meeus, Astronomical Algorithms, eq. 16.4). Test-only code.


def almanac_position(lat, lon, when):
    n = (when.astimezone(UTC) - dt.datetime(2000, 1, 1, 12, tzinfo=UTC)).total_seconds() / 86400
    mean_long = (280.460 + 0.9856474 * n) % 360
    g = math.radians((357.528 + 0.9856003 * n) % 360)
    ecl_long = math.radians(mean_long + 1.915 * math.sin(g) + 0.020 * math.sin(2 * g))
    eps = math.radians(23.439 - 0.0000004 * n)
    ra = math.degrees(math.atan2(math.cos(eps) * math.sin(ecl_long), math.cos(ecl_long)))
    dec = math.asin(math.sin(eps) * math.sin(ecl_long))
    gmst_h = (18.697374558 + 24.06570982441908 * n) % 24
    ha = math.radians((gmst_h * 15 + lon - ra + 180) % 360 - 180)
    la = math.radians(lat)
    h = math.asin(math.sin(la) * math.sin(dec) + math.cos(la) * math.cos(dec) * math.cos(ha))
    az = math.atan2(-math.sin(ha), math.tan(dec) * math.cos(la) - math.sin(la) * math.cos(ha))
    h_deg = math.degrees(h)
    refraction = 1.02 / math.tan(math.radians(h_deg + 10.3 / (h_deg + 5.11))) / 60
    return math.degrees(az) % 360, h_deg + refraction


def angle_between(az1, el1, az2, el2):
    a, b = sun_direction(az1, el1), sun_direction(az2, el2)
    return math.degrees(math.acos(min(1.0, float(a @ b))))


# -- published values --------------------------------------------------------------------

REFERENCES = [
    # NOAA Solar Position Calculator (srrb.noaa.gov/highlights/sunrise/azel.html) values
    # quoted in ESA BEAM/s1tbx SunPositionCalculatorTest: 55 N, 10 E.
    (55.0, 10.0, dt.datetime(2002, 7, 1, 12, 0, 0, tzinfo=UTC), 195.57, 90 - 32.59),
    (55.0, 10.0, dt.datetime(2004, 9, 1, 14, 0, 0, tzinfo=UTC), 229.67, 90 - 56.69),
    # NREL SPA example (Reda & Andreas 2004, NREL/TP-560-34302, table A4.1): Golden, CO,
    # 2003-10-17 12:30:30 at UTC-7, topocentric zenith 50.11162, azimuth 194.34024.
    (
        39.742476,
        -105.1786,
        dt.datetime(2003, 10, 17, 12, 30, 30, tzinfo=tz(-7)),
        194.34024,
        90 - 50.11162,
    ),
]


@pytest.mark.parametrize("lat, lon, when, azimuth, elevation", REFERENCES)
def test_published_solar_positions(lat, lon, when, azimuth, elevation):
    az, el = solar_position(lat, lon, when)
    assert az == pytest.approx(azimuth, abs=0.1)
    assert el == pytest.approx(elevation, abs=0.1)


def test_matches_the_almanac_algorithm_over_places_and_times():
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(400):
        lat, lon = rng.uniform(-65, 65), rng.uniform(-180, 180)
        when = dt.datetime(2000, 1, 1, tzinfo=UTC) + dt.timedelta(
            seconds=float(rng.uniform(0, 40 * 365.25 * 86400))
        )
        ref_az, ref_el = almanac_position(lat, lon, when)
        if ref_el < 5:
            continue
        az, el = solar_position(lat, lon, when)
        assert el == pytest.approx(ref_el, abs=0.1), (lat, lon, when)
        assert angle_between(az, el, ref_az, ref_el) < 0.1, (lat, lon, when)
        checked += 1
    assert checked > 100


def _noon(lat, lon, day):
    """Highest sun, minute by minute, within 20 min of the longitude's mean solar noon."""
    mean_noon = dt.datetime(day.year, day.month, day.day, 12, tzinfo=UTC) - dt.timedelta(
        minutes=4 * lon
    )
    best = None
    for minute in range(-20, 21):
        when = mean_noon + dt.timedelta(minutes=minute)
        az, el = solar_position(lat, lon, when)
        if best is None or el > best[1]:
            best = (az, el, minute)
    return best


@pytest.mark.parametrize("lat, lon", [(40.0, -75.0), (51.5, 0.0), (35.7, 139.7)])
def test_equinox_noon_elevation_is_the_colatitude_with_the_sun_due_south(lat, lon):
    az, el, minute = _noon(lat, lon, dt.date(2021, 3, 20))
    assert abs(minute) <= 16  # the equation of time
    assert el == pytest.approx(90 - abs(lat), abs=0.5)
    assert az == pytest.approx(180, abs=1.0)


def test_southern_equinox_noon_sun_is_due_north():
    az, el, _ = _noon(-33.9, 18.4, dt.date(2021, 9, 22))
    assert el == pytest.approx(90 - 33.9, abs=0.5)
    assert min(az, 360 - az) < 1.0


def test_june_solstice_noon_in_mexico_city_is_north_of_the_zenith():
    lat, lon = MEXICO_CITY
    az, el, _ = _noon(lat, lon, dt.date(2017, 6, 21))
    assert el == pytest.approx(90 - abs(lat - 23.44), abs=0.3)
    assert min(az, 360 - az) < 2.0  # the sun is north of the zenith in the tropics


def test_sun_direction_axes():
    np.testing.assert_allclose(sun_direction(90, 0), [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(sun_direction(0, 0), [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(sun_direction(180, 0), [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(sun_direction(123, 90), [0, 0, 1], atol=1e-12)
    d = sun_direction(37, 21)
    assert np.linalg.norm(d) == pytest.approx(1)
    assert math.degrees(math.asin(d[2])) == pytest.approx(21)


def test_morning_sun_is_in_the_east():
    sun, _ = daylight(*MEXICO_CITY, dt.datetime(2017, 3, 21, 8, 30, tzinfo=tz(-6)), False)
    assert sun.direction[0] > 0.5 and sun.direction[2] > 0


# -- sun and sky -----------------------------------------------------------------------


def test_clear_sun_at_60_degrees_is_the_default_sun():
    sun, sky = daylight_at(200.0, 60.0, overcast=False)
    np.testing.assert_allclose(sun.radiance, Sun().radiance, rtol=0.02)
    assert not sky.overcast


def test_a_low_sun_is_weaker_and_warmer():
    high, _ = daylight_at(180.0, 60.0, False)
    low, _ = daylight_at(180.0, 8.0, False)
    h, lo = np.asarray(high.radiance), np.asarray(low.radiance)
    assert np.all(lo < h)
    assert lo[0] / lo[2] > 1.3 * h[0] / h[2]
    # the same through daylight(): morning against noon in Mexico City
    morning, _ = daylight(*MEXICO_CITY, dt.datetime(2017, 2, 1, 8, 0, tzinfo=tz(-6)), False)
    noon, _ = daylight(*MEXICO_CITY, dt.datetime(2017, 2, 1, 12, 30, tzinfo=tz(-6)), False)
    m, n = np.asarray(morning.radiance), np.asarray(noon.radiance)
    assert m.sum() < n.sum() and m[0] / m[2] > n[0] / n[2]


def test_overcast_dims_the_sun_and_greys_the_sky():
    clear_sun, clear_sky = daylight_at(180.0, 50.0, False)
    grey_sun, grey_sky = daylight_at(180.0, 50.0, True)
    assert grey_sky.overcast and not clear_sky.overcast
    assert np.all(np.asarray(grey_sun.radiance) <= 0.2 * np.asarray(clear_sun.radiance))
    spread = lambda c: (max(c) - min(c)) / max(c)  # noqa: E731
    assert spread(grey_sky.zenith) < 0.5 * spread(clear_sky.zenith)
    assert grey_sun.direction == clear_sun.direction


def test_naive_datetime_is_an_error_naming_when():
    with pytest.raises(ValueError, match="when"):
        solar_position(*MEXICO_CITY, dt.datetime(2017, 9, 19, 13, 14))
    with pytest.raises(ValueError, match="when"):
        daylight(*MEXICO_CITY, dt.datetime(2017, 9, 19, 13, 14), False)


def test_a_sun_below_the_horizon_is_an_error():
    with pytest.raises(ValueError, match="below the horizon"):
        daylight(*MEXICO_CITY, dt.datetime(2017, 9, 19, 23, 30, tzinfo=tz(-6)), False)
    with pytest.raises(ValueError, match="below the horizon"):
        daylight_at(90.0, -3.0, False)


def test_utc_and_local_times_of_the_same_instant_agree():
    local = dt.datetime(2017, 9, 19, 13, 14, tzinfo=tz(-5))
    assert solar_position(*MEXICO_CITY, local) == pytest.approx(
        solar_position(*MEXICO_CITY, local.astimezone(UTC))
    )


# -- random lighting -------------------------------------------------------------------


def test_random_lighting_is_deterministic_per_seed():
    spec = LightingSpec()
    a = random_lighting(spec, np.random.default_rng(3))
    b = random_lighting(spec, np.random.default_rng(3))
    c = random_lighting(spec, np.random.default_rng(4))
    assert a == b
    assert a.to_json() != c.to_json()


def test_random_lighting_respects_ranges_and_min_elevation():
    spec = LightingSpec(
        date_range=["2017-11-01", "2018-01-31"], hour_range=[7.0, 10.0], min_elevation_deg=20
    )
    rng = np.random.default_rng(11)
    first, last = dt.date(2017, 11, 1), dt.date(2018, 1, 31)
    for _ in range(300):
        light = random_lighting(spec, rng)
        local = light.when.astimezone(tz(-6))
        assert light.when.utcoffset() == dt.timedelta(hours=-6)
        assert first <= local.date() <= last
        assert 7.0 <= local.hour + local.minute / 60 + local.second / 3600 <= 10.0
        assert light.elevation_deg >= 20
        az, el = solar_position(light.latitude, light.longitude, light.when)
        assert (az, el) == pytest.approx((light.azimuth_deg, light.elevation_deg))
        np.testing.assert_allclose(light.sun.direction, sun_direction(az, el))


def test_random_lighting_overcast_probability():
    spec = LightingSpec(overcast_probability=0.3)
    rng = np.random.default_rng(5)
    n = 2000
    k = sum(random_lighting(spec, rng).overcast for _ in range(n))
    assert abs(k - 0.3 * n) < 4 * math.sqrt(n * 0.3 * 0.7)
    assert not any(
        random_lighting(LightingSpec(overcast_probability=0.0), rng).overcast for _ in range(50)
    )


def test_an_unreachable_min_elevation_is_an_error():
    # at 60 N in December the sun never reaches 40 deg
    spec = LightingSpec(
        latitude=60.0,
        longitude=10.0,
        utc_offset_hours=1.0,
        min_elevation_deg=40.0,
        date_range=["2017-12-01", "2017-12-31"],
    )
    with pytest.raises(ValueError, match="min_elevation_deg"):
        random_lighting(spec, np.random.default_rng(0))


def test_a_fixed_when_overrides_the_draw():
    spec = LightingSpec(when="2017-09-19T13:14:40-05:00", overcast_probability=0.0)
    light = random_lighting(spec, np.random.default_rng(0))
    assert light.when == dt.datetime(2017, 9, 19, 18, 14, 40, tzinfo=UTC)
    assert not light.overcast
    assert light.elevation_deg > 60
    record = json.loads(json.dumps(light.to_json()))
    assert record["when"] == "2017-09-19T13:14:40-05:00"
    assert record["sun"]["direction"] == pytest.approx(list(light.sun.direction))
    assert isinstance(light, Lighting)


# -- the spec --------------------------------------------------------------------------


def test_spec_defaults():
    spec = LightingSpec()
    assert (spec.latitude, spec.longitude, spec.utc_offset_hours) == (19.4326, -99.1332, -6.0)
    assert spec.days() == (dt.date(2017, 1, 1), dt.date(2017, 12, 31))
    assert spec.hour_range == [9.0, 17.0]
    assert spec.fixed_when() is None


def test_spec_accepts_yaml_dates():
    # PyYAML reads unquoted ISO dates and timestamps as date / datetime objects
    spec = LightingSpec.model_validate(
        {
            "date_range": [dt.date(2017, 9, 1), dt.date(2017, 9, 30)],
            "when": dt.datetime(2017, 9, 19, 13, 14, tzinfo=tz(-5)),
        }
    )
    assert spec.date_range == ["2017-09-01", "2017-09-30"]
    assert spec.fixed_when() == dt.datetime(2017, 9, 19, 18, 14, tzinfo=UTC)


@pytest.mark.parametrize(
    "fields, name",
    [
        ({"date_range": ["2017-13-01", "2017-12-31"]}, "date_range"),
        ({"date_range": ["2017-02-30", "2017-12-31"]}, "date_range"),
        ({"date_range": ["19-09-2017", "2017-12-31"]}, "date_range"),
        ({"date_range": ["2017-12-31", "2017-01-01"]}, "date_range"),
        ({"date_range": ["2017-01-01"]}, "date_range"),
        ({"hour_range": [17.0, 9.0]}, "hour_range"),
        ({"hour_range": [9.0, 25.0]}, "hour_range"),
        ({"latitude": 95.0}, "latitude"),
        ({"longitude": -181.0}, "longitude"),
        ({"overcast_probability": 1.5}, "overcast_probability"),
        ({"min_elevation_deg": -1.0}, "min_elevation_deg"),
        ({"when": "2017-09-19T13:14:00"}, "when"),
        ({"when": "yesterday"}, "when"),
        ({"sunshine": True}, "sunshine"),
    ],
)
def test_spec_errors_name_the_field(fields, name):
    with pytest.raises(ValidationError, match=name):
        LightingSpec(**fields)
