"""The sun's real position, and the sun and sky it gives, for a place and a time.

``solar_position`` is the algorithm of the NOAA solar calculator (NOAA Global Monitoring
Laboratory, NOAA_Solar_Calculations_day.xls, after Meeus, "Astronomical Algorithms"):
the sun's apparent longitude and the obliquity give the declination, the equation of
time gives true solar time and so the hour angle, and the calculator's piecewise
refraction correction lifts the elevation. It is good to ~0.01 deg for 1800-2100
(NOAA); Spencer's (1971) day-of-year series in NOAA's "General Solar Position
Calculations" is simpler but errs by up to ~0.4 deg in declination in leap years.

``daylight`` scales and tints the direct sun by the air mass (Kasten & Young 1989)
with an exponential extinction per RGB channel, calibrated so that at an elevation
of 60 degrees the clear-sky sun is the default ``Sun().radiance``; a low sun is
weaker and warmer. Overcast leaves a tenth of the direct sun and a grey sky.
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from rastergen.core.sky import Sky, Sun
from rastergen.spec.lighting import LightingSpec

#: per-channel optical depth (R, G, B) of a clear atmosphere: Rayleigh + a little aerosol
TAU_RGB = np.array([0.11, 0.16, 0.26])
#: the elevation at which the clear sun has the default radiance
REFERENCE_ELEVATION_DEG = 60.0
#: the share of the direct sun that gets through an overcast sky
OVERCAST_SUN = 0.1
#: linear RGB zenith radiance of the overcast sky at the reference elevation
OVERCAST_ZENITH = (0.34, 0.35, 0.37)
OVERCAST_HORIZON = (0.97, 0.97, 0.97)
#: draws of (date, hour) before ``random_lighting`` gives up on ``min_elevation_deg``
MAX_TRIES = 1000
_J2000 = dt.datetime(2000, 1, 1, 12, tzinfo=dt.UTC)


def _aware_utc(when: dt.datetime, name: str = "when") -> dt.datetime:
    if not isinstance(when, dt.datetime):
        raise TypeError(f"{name}: {when!r} is not a datetime.datetime")
    if when.tzinfo is None or when.utcoffset() is None:
        raise ValueError(
            f"{name}: {when.isoformat()} is a naive datetime; give a timezone-aware one "
            "(e.g. tzinfo=datetime.timezone(datetime.timedelta(hours=-6)))"
        )
    return when.astimezone(dt.UTC)


def refraction_deg(elevation_deg: float) -> float:
    """Atmospheric refraction (deg) at a true elevation, NOAA solar calculator formula."""
    e = elevation_deg
    if e > 85.0:
        return 0.0
    t = math.tan(math.radians(e))
    if e > 5.0:
        arcsec = 58.1 / t - 0.07 / t**3 + 0.000086 / t**5
    elif e > -0.575:
        arcsec = 1735.0 + e * (-518.2 + e * (103.4 + e * (-12.79 + e * 0.711)))
    else:
        arcsec = -20.772 / t
    return arcsec / 3600.0


def solar_position(
    latitude_deg: float, longitude_deg: float, when: dt.datetime
) -> tuple[float, float]:
    """(azimuth clockwise from north, apparent elevation incl. refraction), degrees.

    ``when`` must be timezone-aware; longitude is east positive.
    """
    if not -90.0 <= latitude_deg <= 90.0:
        raise ValueError(f"latitude_deg: {latitude_deg}; allowed: -90..90")
    utc = _aware_utc(when)
    jc = (utc - _J2000).total_seconds() / (86400.0 * 36525.0)  # Julian centuries from J2000.0
    mean_long = (280.46646 + jc * (36000.76983 + jc * 0.0003032)) % 360.0
    anomaly = math.radians(357.52911 + jc * (35999.05029 - 0.0001537 * jc))
    ecc = 0.016708634 - jc * (0.000042037 + 0.0000001267 * jc)
    centre = (
        math.sin(anomaly) * (1.914602 - jc * (0.004817 + 0.000014 * jc))
        + math.sin(2 * anomaly) * (0.019993 - 0.000101 * jc)
        + math.sin(3 * anomaly) * 0.000289
    )
    omega = math.radians(125.04 - 1934.136 * jc)
    app_long = math.radians(mean_long + centre - 0.00569 - 0.00478 * math.sin(omega))
    mean_obliq = 23.0 + (26.0 + (21.448 - jc * (46.815 + jc * (0.00059 - jc * 0.001813))) / 60) / 60
    obliq = math.radians(mean_obliq + 0.00256 * math.cos(omega))
    decl = math.asin(math.sin(obliq) * math.sin(app_long))  # radians
    y = math.tan(obliq / 2) ** 2
    l0 = math.radians(mean_long)
    eqtime = 4 * math.degrees(
        y * math.sin(2 * l0)
        - 2 * ecc * math.sin(anomaly)
        + 4 * ecc * y * math.sin(anomaly) * math.cos(2 * l0)
        - 0.5 * y * y * math.sin(4 * l0)
        - 1.25 * ecc * ecc * math.sin(2 * anomaly)
    )  # minutes
    hour = utc.hour + utc.minute / 60 + (utc.second + utc.microsecond * 1e-6) / 3600
    true_solar_min = hour * 60 + eqtime + 4 * longitude_deg
    ha = math.radians(true_solar_min / 4 - 180)
    lat = math.radians(latitude_deg)
    cos_zen = math.sin(lat) * math.sin(decl) + math.cos(lat) * math.cos(decl) * math.cos(ha)
    elevation = math.degrees(math.asin(max(-1.0, min(1.0, cos_zen))))
    # azimuth from south, westwards positive, then from north clockwise
    az_south = math.atan2(
        math.sin(ha), math.cos(ha) * math.sin(lat) - math.tan(decl) * math.cos(lat)
    )
    azimuth = (math.degrees(az_south) + 180.0) % 360.0
    return azimuth, elevation + refraction_deg(elevation)


def sun_direction(azimuth_deg: float, elevation_deg: float) -> np.ndarray:
    """(3,) unit vector towards the sun: +x east, +y north, +z up."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    return np.array([math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el)])


def air_mass(elevation_deg: float) -> float:
    """Relative optical air mass, Kasten & Young (1989); 1 at the zenith."""
    zen = 90.0 - elevation_deg
    return 1.0 / (math.cos(math.radians(zen)) + 0.50572 * (96.07995 - zen) ** -1.6364)


def _transmittance(elevation_deg: float) -> np.ndarray:
    return np.exp(-TAU_RGB * air_mass(elevation_deg))


#: extra-atmospheric radiance such that the reference elevation gives ``Sun().radiance``
_SUN_TOP = np.asarray(Sun().radiance) / _transmittance(REFERENCE_ELEVATION_DEG)


def _sky_scale(elevation_deg: float) -> float:
    """Zenith brightness relative to the reference elevation: dimmer with a low sun."""
    ratio = math.sin(math.radians(elevation_deg)) / math.sin(math.radians(REFERENCE_ELEVATION_DEG))
    return float(np.clip(ratio, 0.0, 1.2) ** 0.5)


def daylight_at(azimuth_deg: float, elevation_deg: float, overcast: bool) -> tuple[Sun, Sky]:
    """Sun and sky for a solar position (apparent elevation, degrees, above the horizon)."""
    if not elevation_deg > 0.0:
        raise ValueError(
            f"elevation_deg: the sun is {elevation_deg:.2f} deg, below the horizon; "
            "frames are daytime, choose another time"
        )
    direction = _vec3(sun_direction(azimuth_deg, elevation_deg))
    trans = _transmittance(elevation_deg)
    radiance = _SUN_TOP * trans
    scale = _sky_scale(elevation_deg)
    if overcast:
        radiance = radiance * OVERCAST_SUN
        sky = Sky(
            zenith=_vec3(float(v) * scale for v in OVERCAST_ZENITH),
            horizon=OVERCAST_HORIZON,
            overcast=True,
        )
    else:
        # the horizon takes a little of the sun's warmth when it is low
        default = Sky()
        warm = (trans / _transmittance(REFERENCE_ELEVATION_DEG)) ** 0.25
        horizon = np.clip(np.asarray(default.horizon) * warm / warm.mean(), 0.0, 1.0)
        sky = Sky(
            zenith=_vec3(float(v) * scale for v in default.zenith),
            horizon=_vec3(horizon),
            overcast=False,
        )
    return Sun(direction=direction, radiance=_vec3(radiance)), sky


def _vec3(values: Iterable[float]) -> tuple[float, float, float]:
    """Three numbers (an RGB colour, a direction) as plain floats."""
    x, y, z = (float(v) for v in values)
    return x, y, z


def daylight(
    latitude_deg: float, longitude_deg: float, when: dt.datetime, overcast: bool
) -> tuple[Sun, Sky]:
    """Sun and sky at a place and an aware time; a sun below the horizon is an error."""
    light = lighting_at(latitude_deg, longitude_deg, when, overcast)
    return light.sun, light.sky


@dataclass(frozen=True)
class Lighting:
    """The light of one frame, and where and when it comes from."""

    sun: Sun
    sky: Sky
    when: dt.datetime
    latitude: float
    longitude: float
    azimuth_deg: float
    elevation_deg: float
    overcast: bool

    def to_json(self) -> dict[str, Any]:
        """Plain types only, for a dataset manifest."""
        return {
            "when": self.when.isoformat(),
            "latitude": float(self.latitude),
            "longitude": float(self.longitude),
            "azimuth_deg": float(self.azimuth_deg),
            "elevation_deg": float(self.elevation_deg),
            "overcast": bool(self.overcast),
            "sun": {
                "direction": [float(v) for v in self.sun.direction],
                "radiance": [float(v) for v in self.sun.radiance],
            },
            "sky": {
                "zenith": [float(v) for v in self.sky.zenith],
                "horizon": [float(v) for v in self.sky.horizon],
                "overcast": bool(self.sky.overcast),
            },
        }


def lighting_at(latitude: float, longitude: float, when: dt.datetime, overcast: bool) -> Lighting:
    azimuth, elevation = solar_position(latitude, longitude, when)
    if elevation <= 0.0:
        raise ValueError(
            f"when: at {when.isoformat()} the sun is {elevation:.2f} deg, below the horizon "
            f"at ({latitude}, {longitude}); frames are daytime"
        )
    sun, sky = daylight_at(azimuth, elevation, overcast)
    return Lighting(sun, sky, when, latitude, longitude, azimuth, elevation, overcast)


def random_lighting(spec: LightingSpec, rng: np.random.Generator) -> Lighting:
    """Draw a date, a local hour and the cloud cover; redraw while the sun is too low.

    A fixed ``spec.when`` replaces the date and hour (the cloud cover is still drawn);
    it is an error if its sun is below ``min_elevation_deg``.
    """
    fixed = spec.fixed_when()
    if fixed is not None:
        overcast = bool(rng.random() < spec.overcast_probability)
        light = lighting_at(spec.latitude, spec.longitude, fixed, overcast)
        if light.elevation_deg < spec.min_elevation_deg:
            raise ValueError(
                f"when: at {spec.when} the sun is {light.elevation_deg:.2f} deg high, under "
                f"min_elevation_deg {spec.min_elevation_deg}"
            )
        return light
    first, last = spec.days()
    n_days = (last - first).days + 1
    h0, h1 = spec.hour_range
    tz = spec.tz()
    for _ in range(MAX_TRIES):
        day = first + dt.timedelta(days=int(rng.integers(n_days)))
        hour = float(rng.uniform(h0, h1)) if h1 > h0 else float(h0)
        overcast = bool(rng.random() < spec.overcast_probability)
        midnight = dt.datetime(day.year, day.month, day.day, tzinfo=tz)
        when = midnight + dt.timedelta(seconds=round(hour * 3600))
        azimuth, elevation = solar_position(spec.latitude, spec.longitude, when)
        if elevation >= spec.min_elevation_deg and elevation > 0.0:
            sun, sky = daylight_at(azimuth, elevation, overcast)
            return Lighting(
                sun, sky, when, spec.latitude, spec.longitude, azimuth, elevation, overcast
            )
    raise ValueError(
        f"min_elevation_deg: no sun at or above {spec.min_elevation_deg} deg in {MAX_TRIES} "
        f"draws of date_range {spec.date_range} and hour_range {spec.hour_range} at "
        f"({spec.latitude}, {spec.longitude}); lower it or widen the ranges"
    )
