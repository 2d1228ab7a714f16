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
weaker and warmer.

The sky is one of the 15 CIE general skies (``rastergen.core.sky.CIE_TYPES``) under an
optional cloud layer (``Weather``). The standard gives only the relative luminance;
the absolute level and colour come from two anchors, today's defaults: type 12 (clear:
blue zenith ``Sky().zenith``, dimmer with a low sun) and type 1 (overcast: grey zenith
``OVERCAST_ZENITH``). Each type has a cloudiness w (``SKY_TYPE_LIGHT``, 0 clear .. 1
overcast): its diffuse horizontal irradiance D = (1 - w) D_clear + w D_overcast (each
anchor's zenith luminance times the integral of its distribution times cos), its zenith
luminance D / (its own integral), its colour the anchors' blend by w. Its direct sun is
a share of the clear-sky sun (``SKY_TYPE_LIGHT``: 0.1 for overcast types 1-5, as before;
1 for type 12; turbid and partly cloudy types between), and a cloud in front of the sun
blocks ``CLOUD_SUN_BLOCK`` of what is left. These shares are this project's choice
(the standard gives none); types 1 and 12 are exactly the sky of earlier versions.
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from rastergen.core.sky import (
    CIE_GROUPS,
    CLEAR_TYPE,
    CLOUD_SUN_BLOCK,
    OVERCAST_TYPE,
    Sky,
    Sun,
    cie_relative,
    cloud_alpha,
)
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
#: per CIE type: (share of the clear-sky direct sun, cloudiness w: 0 clear .. 1 overcast)
SKY_TYPE_LIGHT: dict[int, tuple[float, float]] = {
    1: (OVERCAST_SUN, 1.0),
    2: (OVERCAST_SUN, 1.0),
    3: (OVERCAST_SUN, 1.0),
    4: (OVERCAST_SUN, 1.0),
    5: (OVERCAST_SUN, 1.0),
    6: (0.45, 0.6),
    7: (0.55, 0.55),
    8: (0.65, 0.5),
    9: (0.2, 0.6),  # partly cloudy with the sun obscured
    10: (0.65, 0.4),
    11: (0.9, 0.2),  # white-blue sky
    12: (1.0, 0.0),
    13: (0.85, 0.1),  # polluted
    14: (0.75, 0.25),  # turbid
    15: (0.65, 0.35),  # white-blue turbid
}
#: cloud cover [min, max] drawn when the config gives none, per type group: the CIE
#: overcast and clear distributions already are the whole sky; partly cloudy gets clouds
DEFAULT_CLOUD_COVER: dict[str, tuple[float, float]] = {
    "overcast": (0.0, 0.0),
    "partly_cloudy": (0.2, 0.7),
    "clear": (0.0, 0.0),
}
#: cloud offsets are drawn in [0, this) feature sizes (small: float32 keeps its detail)
CLOUD_OFFSET_RANGE = 256.0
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


@dataclass(frozen=True)
class Weather:
    """A survey's sky: CIE type (0: from ``overcast``) and its cloud layer."""

    cie_type: int = 0
    cloud_cover: float = 0.0
    cloud_offset: tuple[float, float] = (0.0, 0.0)
    cloud_softness: float = 0.5
    cloud_size_m: float = 1000.0
    cloud_height_m: float = 1500.0


def _hemisphere_integral(cie_type: int, sun_dir: np.ndarray, n: int = 48) -> float:
    """Integral of a CIE type's L / L_zenith times cos(zenith) over the sky (sr)."""
    theta = (np.arange(n) + 0.5) / n * (np.pi / 2)
    phi = (np.arange(4 * n) + 0.5) / (4 * n) * 2 * np.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    d = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    gamma = np.arccos(np.clip(d @ sun_dir, -1, 1))
    rel = cie_relative(cie_type, np.cos(t), gamma, float(np.arccos(np.clip(sun_dir[2], -1, 1))))
    dw = np.sin(t) * (np.pi / 2 / n) * (2 * np.pi / (4 * n))
    return float((rel * np.cos(t) * dw).sum())


_LUMA = np.array([0.2126, 0.7152, 0.0722])


def _type_sky(cie_type: int, clear: Sky, grey: Sky, sun_dir: np.ndarray) -> Sky:
    """A CIE type's sky between the clear and the overcast anchor (module docstring)."""
    if cie_type == CLEAR_TYPE:
        return clear
    if cie_type == OVERCAST_TYPE:
        return grey
    w = SKY_TYPE_LIGHT[cie_type][1]
    zc, zo = np.asarray(clear.zenith), np.asarray(grey.zenith)
    yc, yo = float(zc @ _LUMA), float(zo @ _LUMA)
    diffuse = (1 - w) * yc * _hemisphere_integral(CLEAR_TYPE, sun_dir) + w * yo * (
        _hemisphere_integral(OVERCAST_TYPE, sun_dir)
    )
    lz = diffuse / _hemisphere_integral(cie_type, sun_dir)
    chroma = (1 - w) * zc / yc + w * zo / yo
    zenith = chroma * lz / float(chroma @ _LUMA)
    horizon = (1 - w) * np.asarray(clear.horizon) + w * np.asarray(grey.horizon)
    return Sky(zenith=_vec3(zenith), horizon=_vec3(horizon), cie_type=cie_type)


def daylight_at(
    azimuth_deg: float, elevation_deg: float, overcast: bool, weather: Weather | None = None
) -> tuple[Sun, Sky]:
    """Sun and sky for a solar position (apparent elevation, degrees, above the horizon).

    ``weather`` None: CIE type 1 if ``overcast`` else 12, no clouds; a weather with a
    type decides ``overcast`` itself (types 1-5)."""
    if not elevation_deg > 0.0:
        raise ValueError(
            f"elevation_deg: the sun is {elevation_deg:.2f} deg, below the horizon; "
            "frames are daytime, choose another time"
        )
    weather = weather or Weather()
    cie_type = weather.cie_type or (OVERCAST_TYPE if overcast else CLEAR_TYPE)
    direction = _vec3(sun_direction(azimuth_deg, elevation_deg))
    trans = _transmittance(elevation_deg)
    scale = _sky_scale(elevation_deg)
    grey = Sky(
        zenith=_vec3(float(v) * scale for v in OVERCAST_ZENITH),
        horizon=OVERCAST_HORIZON,
        overcast=True,
    )
    # the horizon takes a little of the sun's warmth when it is low
    default = Sky()
    warm = (trans / _transmittance(REFERENCE_ELEVATION_DEG)) ** 0.25
    horizon = np.clip(np.asarray(default.horizon) * warm / warm.mean(), 0.0, 1.0)
    clear = Sky(
        zenith=_vec3(float(v) * scale for v in default.zenith),
        horizon=_vec3(horizon),
        overcast=False,
    )
    sky = replace(
        _type_sky(cie_type, clear, grey, np.asarray(direction)),
        cloud_cover=weather.cloud_cover,
        cloud_offset=weather.cloud_offset,
        cloud_softness=weather.cloud_softness,
        cloud_size_m=weather.cloud_size_m,
        cloud_height_m=weather.cloud_height_m,
    )
    radiance = _SUN_TOP * trans * SKY_TYPE_LIGHT[cie_type][0]
    if sky.cloud_cover > 0.0:  # a cloud in front of the sun
        alpha = float(cloud_alpha(sky, np.asarray([direction]))[0])
        radiance = radiance * (1 - CLOUD_SUN_BLOCK * alpha)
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
                "cie_type": int(self.sky.cie_type),
                "cloud_cover": float(self.sky.cloud_cover),
                "cloud_offset": [float(v) for v in self.sky.cloud_offset],
                "cloud_softness": float(self.sky.cloud_softness),
                "cloud_size_m": float(self.sky.cloud_size_m),
                "cloud_height_m": float(self.sky.cloud_height_m),
            },
        }


def lighting_at(
    latitude: float,
    longitude: float,
    when: dt.datetime,
    overcast: bool,
    weather: Weather | None = None,
) -> Lighting:
    azimuth, elevation = solar_position(latitude, longitude, when)
    if elevation <= 0.0:
        raise ValueError(
            f"when: at {when.isoformat()} the sun is {elevation:.2f} deg, below the horizon "
            f"at ({latitude}, {longitude}); frames are daytime"
        )
    sun, sky = daylight_at(azimuth, elevation, overcast, weather)
    return Lighting(sun, sky, when, latitude, longitude, azimuth, elevation, sky.overcast)


def _group(cie_type: int) -> str:
    return next(name for name, types in CIE_GROUPS.items() if cie_type in types)


def draw_weather(spec: LightingSpec, overcast: bool, rng: np.random.Generator) -> Weather:
    """A survey's CIE type (from ``spec.sky_types``, else 1 if ``overcast`` else 12), cloud
    cover (uniform in ``spec.cloud_cover``, else ``DEFAULT_CLOUD_COVER`` of the type's
    group) and cloud offset. Always four draws from ``rng``, whatever the config."""
    u = rng.random(4)
    types = spec.allowed_sky_types()
    if types:
        cie_type = types[min(int(u[0] * len(types)), len(types) - 1)]
    else:
        cie_type = OVERCAST_TYPE if overcast else CLEAR_TYPE
    lo, hi = spec.cloud_cover or DEFAULT_CLOUD_COVER[_group(cie_type)]
    return Weather(
        cie_type=cie_type,
        cloud_cover=float(lo + (hi - lo) * u[1]),
        cloud_offset=(float(CLOUD_OFFSET_RANGE * u[2]), float(CLOUD_OFFSET_RANGE * u[3])),
        cloud_softness=spec.cloud_softness,
        cloud_size_m=spec.cloud_size_m,
        cloud_height_m=spec.cloud_height_m,
    )


def random_lighting(
    spec: LightingSpec, rng: np.random.Generator, sky_rng: np.random.Generator | None = None
) -> Lighting:
    """Draw a date, a local hour and the cloud cover; redraw while the sun is too low.

    A fixed ``spec.when`` replaces the date and hour (the cloud cover is still drawn);
    it is an error if its sun is below ``min_elevation_deg``. The sky (CIE type, clouds:
    ``draw_weather``) comes from ``sky_rng``, by default a child stream spawned from
    ``rng`` (``Generator.spawn``: it takes no draws from ``rng``, so the date, hour and
    overcast draws are those of earlier versions).
    """
    if sky_rng is None:
        sky_rng = rng.spawn(1)[0]
    fixed = spec.fixed_when()
    if fixed is not None:
        overcast = bool(rng.random() < spec.overcast_probability)
        weather = draw_weather(spec, overcast, sky_rng)
        light = lighting_at(spec.latitude, spec.longitude, fixed, overcast, weather)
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
            weather = draw_weather(spec, overcast, sky_rng)
            sun, sky = daylight_at(azimuth, elevation, overcast, weather)
            return Lighting(
                sun, sky, when, spec.latitude, spec.longitude, azimuth, elevation, sky.overcast
            )
    raise ValueError(
        f"min_elevation_deg: no sun at or above {spec.min_elevation_deg} deg in {MAX_TRIES} "
        f"draws of date_range {spec.date_range} and hour_range {spec.hour_range} at "
        f"({spec.latitude}, {spec.longitude}); lower it or widen the ranges"
    )
