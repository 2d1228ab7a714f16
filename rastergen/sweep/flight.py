"""What flying a plan costs: path length, flight time, photo interval, shutter limit.

The aircraft takes off from home (the ground point below the first photo), climbs to
the first photo, flies the photos in plan order and comes back to home. Each leg between
two positions takes the longest of: its horizontal length at ``speed_m_s``, its climb at
``climb_m_s`` (or descent at ``descent_m_s``) and its change of heading at
``yaw_rate_deg_s``; at each photo where the track turns by an angle a the velocity
changes by ``2 v sin(a / 2)``, which takes that over ``acceleration_m_s2`` more. With
``stop_at_photos`` the aircraft brakes to a stop at every photo, hovers ``hover_s`` and
speeds up again (``v / acceleration`` more each way, less the distance saved); legs
shorter than the distance it needs to reach ``speed_m_s`` are flown on a triangular
speed profile.

Photo interval: the shortest time between two consecutive photos, against the camera's
``min_photo_interval_s``. Motion blur (px) is ``v x exposure / GSD`` at the photo's
speed (0 when stopping), and the slowest shutter within the blur budget is
``budget x GSD / v``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rastergen.spec.sweep import FlightSpec


@dataclass(frozen=True)
class FlightCost:
    images: int
    path_m: float
    time_s: float
    photo_interval_s: float  # shortest time between consecutive photos (inf for one photo)
    interval_ok: bool

    def row(self) -> dict[str, float | int | bool]:
        return {
            "images": self.images,
            "path_m": self.path_m,
            "flight_time_s": self.time_s,
            "photo_interval_s": self.photo_interval_s,
            "interval_ok": self.interval_ok,
        }


def _leg_time(d_h: float, dz: float, dyaw_deg: float, f: FlightSpec) -> float:
    v, a = f.speed_m_s, f.acceleration_m_s2
    if f.stop_at_photos:  # from rest to rest: trapezoid, or triangle on short legs
        reach = v * v / a
        cruise = 2 * math.sqrt(d_h / a) if d_h < reach else d_h / v + v / a
    else:
        cruise = d_h / v
    vertical = dz / f.climb_m_s if dz > 0 else -dz / f.descent_m_s
    return max(cruise, vertical, abs(dyaw_deg) / f.yaw_rate_deg_s)


def _turn(a: np.ndarray, b: np.ndarray) -> float:
    """Angle (rad) between horizontal directions a and b (0 when either is a hover)."""
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na < 1e-9 or nb < 1e-9:
        return 0.0
    return math.acos(float(np.clip(a @ b / (na * nb), -1.0, 1.0)))


def _wrap(deg: float) -> float:
    return (deg + 180.0) % 360.0 - 180.0


def flight_cost(centres: np.ndarray, yaws_deg: np.ndarray, f: FlightSpec) -> FlightCost:
    """The cost of flying photos at ``centres`` (N, 3) with headings ``yaws_deg`` (N,)."""
    centres = np.asarray(centres, np.float64)
    n = len(centres)
    if n == 0:
        return FlightCost(0, 0.0, 0.0, math.inf, True)
    home = np.array([centres[0, 0], centres[0, 1], 0.0])
    path = np.vstack([home, centres, home])
    yaws = np.concatenate([[yaws_deg[0]], yaws_deg, [yaws_deg[-1]]])
    legs = np.diff(path, axis=0)
    horiz = np.linalg.norm(legs[:, :2], axis=1)
    times = np.array(
        [
            _leg_time(float(horiz[i]), float(legs[i, 2]), _wrap(float(yaws[i + 1] - yaws[i])), f)
            for i in range(len(legs))
        ]
    )
    extra = np.zeros(len(legs))
    for i in range(1, n):  # the turn at photo i (between the legs that meet there)
        if not f.stop_at_photos:
            dv = 2 * f.speed_m_s * math.sin(_turn(legs[i, :2], legs[i + 1, :2]) / 2)
            extra[i] += dv / f.acceleration_m_s2
    if f.stop_at_photos:
        extra[1 : n + 1] += f.hover_s
    total = float(times.sum() + extra.sum())
    between = times[1:n] + extra[1:n]  # photo i -> photo i + 1
    interval = float(between.min()) if n > 1 else math.inf
    return FlightCost(
        n,
        float(np.linalg.norm(legs, axis=1).sum()),
        total,
        interval,
        bool(interval >= f.min_photo_interval_s),
    )


def blur_px(f: FlightSpec, gsd_mm: float) -> float:
    """Motion blur in px of a photo taken at GSD ``gsd_mm`` (0 when stopping)."""
    if f.stop_at_photos or not math.isfinite(gsd_mm) or gsd_mm <= 0:
        return 0.0
    return f.speed_m_s * 1000.0 * f.exposure_s / gsd_mm


def slowest_shutter_s(f: FlightSpec, gsd_mm: float, budget_px: float) -> float:
    """The longest exposure that keeps blur within ``budget_px`` at ``gsd_mm``."""
    if f.stop_at_photos or not math.isfinite(gsd_mm):
        return math.inf
    return budget_px * gsd_mm / (f.speed_m_s * 1000.0)
