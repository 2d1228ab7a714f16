"""The path the trajectory tuner edits: waypoints, their smooth curve, and its checks.

A ``TunePath`` is a list of ``Waypoint`` (camera centre, yaw, pitch, zoom) flown by one
camera (a ``CameraSpec`` and image size). Every edit goes through one method that
checks its input (finite numbers, angles in range, a zoom the lens can reach, at most
``MAX_WAYPOINTS``), bumps ``revision`` and says which waypoints changed, so that the
tuner re-scores only those views.

The path between waypoints is a centripetal Catmull-Rom curve (Barry and Goldman's
pyramidal form, alpha 0.5: no cusps or self-intersections within a segment), sampled
``CURVE_SAMPLES`` times per segment: what the 3D view draws, what the timeline flies
and what ``problems`` checks against the building's bounding box and the obstacle
boxes (the same boxes every plan is checked against, ``rastergen.cameras.checks``).
Yaw turns the short way between waypoints; pitch and zoom change linearly.
"""

from __future__ import annotations

import copy
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from rastergen.cameras import Camera
from rastergen.cameras.checks import EPS, MIN_CAMERA_HEIGHT
from rastergen.cameras.from_spec import camera_from_spec, hfov_range, spec_hfov, zoomed
from rastergen.cameras.pinhole import hfov_deg
from rastergen.cameras.poses import PlanError, Pose, View, rotation_from_angles, waypoint
from rastergen.spec.render import CameraSpec

#: most waypoints a path may hold (a tuner session stays interactive)
MAX_WAYPOINTS = 1000
#: farthest a waypoint may be from the world origin (m)
MAX_COORD_M = 10_000.0
#: curve samples per segment between two waypoints
CURVE_SAMPLES = 16


@dataclass(frozen=True)
class Waypoint:
    """One photo position: camera centre (m), yaw and pitch (deg, ``rastergen.cameras.
    poses``), horizontal field of view (deg)."""

    x: float
    y: float
    z: float
    yaw_deg: float
    pitch_deg: float
    hfov_deg: float

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])

    def pose(self) -> Pose:
        return (self.x, self.y, self.z, self.yaw_deg, self.pitch_deg, 0.0)


def _finite(name: str, v: float, limit: float = MAX_COORD_M) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise PlanError(f"{name}: {v!r}; allowed: a number") from None
    if not math.isfinite(f) or abs(f) > limit:
        raise PlanError(f"{name}: {v!r}; allowed: a finite number within +-{limit:g}")
    return f


def wrap_deg(a: float) -> float:
    """An angle in (-180, 180]."""
    a = (a + 180.0) % 360.0 - 180.0
    return 180.0 if a == -180.0 else a


@dataclass
class TunePath:
    """The waypoints being edited and the camera that flies them (module docstring)."""

    camera: CameraSpec
    width: int
    height: int
    waypoints: list[Waypoint] = field(default_factory=list)
    revision: int = 0

    # -- the camera ------------------------------------------------------------------
    def __post_init__(self) -> None:
        # the camera's derived values, kept: a drag asks for them at every move
        self._zooms: dict[tuple[int, int, float], CameraSpec] = {}
        self._default_hfov = spec_hfov(self.camera, self.width, self.height)
        self._hfov_limits = hfov_range(self.camera, self.width, self.height)

    @property
    def default_hfov(self) -> float:
        return self._default_hfov

    @property
    def hfov_limits(self) -> tuple[float, float]:
        """The zoom range of the lens at the path's image size (deg)."""
        return self._hfov_limits

    def _zoomed(self, w: int, h: int, hfov: float) -> CameraSpec:
        key = (w, h, hfov)
        spec = self._zooms.get(key)
        if spec is None:
            if len(self._zooms) > 4096:
                self._zooms.clear()
            spec = self._zooms[key] = zoomed(self.camera, w, h, hfov)
        return spec

    def camera_of(
        self, wp: Waypoint, width: int | None = None, height: int | None = None
    ) -> Camera:
        """The camera at ``wp`` for a ``width`` x ``height`` image (default: the path's
        size; another size of the same aspect keeps the field of view)."""
        w, h = width or self.width, height or self.height
        R = rotation_from_angles(wp.yaw_deg, wp.pitch_deg, 0.0)
        spec = self._zoomed(w, h, wp.hfov_deg)
        return camera_from_spec(spec, w, h, R, -R @ wp.position)

    def views(self, name: str = "tune") -> list[View]:
        return [
            View(self.camera_of(wp), name, i, waypoint(wp.pose()))
            for i, wp in enumerate(self.waypoints)
        ]

    def snapshot(self) -> TunePath:
        """A copy whose waypoints later edits leave as they are."""
        out = copy.copy(self)
        out.waypoints = list(self.waypoints)
        return out

    # -- checked edits -----------------------------------------------------------------
    def checked(self, wp: Waypoint, where: str) -> Waypoint:
        """``wp`` with its numbers checked and its yaw wrapped (raises ``PlanError``)."""
        x, y, z = (_finite(f"{where}: {k}", getattr(wp, k)) for k in ("x", "y", "z"))
        yaw = wrap_deg(_finite(f"{where}: yaw_deg", wp.yaw_deg, 1e6))
        pitch = _finite(f"{where}: pitch_deg", wp.pitch_deg, 1e6)
        if not -90.0 <= pitch <= 90.0:
            raise PlanError(f"{where}: pitch_deg: {pitch:g}; allowed: -90..90")
        hfov = _finite(f"{where}: hfov_deg", wp.hfov_deg, 1e6)
        lo, hi = self.hfov_limits
        if not lo - 1e-6 <= hfov <= hi + 1e-6:
            raise PlanError(
                f"{where}: hfov_deg: {hfov:.4g}; allowed: {lo:.4g}..{hi:.4g} deg "
                f"({self.camera.sensor or 'pinhole'} at {self.width}x{self.height})"
            )
        return Waypoint(x, y, z, yaw, pitch, min(max(hfov, lo), hi))

    def _index(self, i: int, extra: int = 0) -> int:
        if not isinstance(i, int | np.integer) or not 0 <= i < len(self.waypoints) + extra:
            n = len(self.waypoints) + extra
            raise PlanError(f"waypoint {i!r}: no such waypoint; allowed: 0..{n - 1}")
        return int(i)

    def replace_all(self, waypoints: Sequence[Waypoint]) -> list[int]:
        if len(waypoints) > MAX_WAYPOINTS:
            raise PlanError(f"{len(waypoints)} waypoints; allowed: at most {MAX_WAYPOINTS}")
        self.waypoints = [self.checked(w, f"waypoint {i}") for i, w in enumerate(waypoints)]
        self.revision += 1
        return list(range(len(self.waypoints)))

    def update(self, i: int, **fields: float) -> list[int]:
        """Set fields of waypoint ``i`` (x, y, z, yaw_deg, pitch_deg, hfov_deg)."""
        i = self._index(i)
        unknown = set(fields) - set(_FIELDS)
        if unknown:
            raise PlanError(f"waypoint {i}: {sorted(unknown)}; allowed: {', '.join(_FIELDS)}")
        new = self.checked(replace(self.waypoints[i], **fields), f"waypoint {i}")
        if new == self.waypoints[i]:
            return []
        self.waypoints[i] = new
        self.revision += 1
        return [i]

    def move(self, i: int, position: Sequence[float]) -> list[int]:
        x, y, z = (float(c) for c in position)
        return self.update(i, x=x, y=y, z=z)

    def insert(self, i: int, wp: Waypoint | None = None) -> list[int]:
        """A waypoint before ``i`` (``i`` = the count: at the end); without ``wp`` it is
        halfway between its neighbours (past the end: a step beyond the last)."""
        i = self._index(i, extra=1)
        if len(self.waypoints) >= MAX_WAYPOINTS:
            raise PlanError(f"{MAX_WAYPOINTS} waypoints; allowed: at most {MAX_WAYPOINTS}")
        if wp is None:
            wp = self._between(i)
        self.waypoints.insert(i, self.checked(wp, f"waypoint {i}"))
        self.revision += 1
        return list(range(i, len(self.waypoints)))

    def _between(self, i: int) -> Waypoint:
        pts = self.waypoints
        if not pts:
            return Waypoint(0.0, -10.0, 5.0, 90.0, 0.0, self.default_hfov)
        if 0 < i < len(pts):
            a, b = pts[i - 1], pts[i]
            mid = (a.position + b.position) / 2
            yaw = a.yaw_deg + wrap_deg(b.yaw_deg - a.yaw_deg) / 2
            return Waypoint(
                float(mid[0]),
                float(mid[1]),
                float(mid[2]),
                wrap_deg(yaw),
                (a.pitch_deg + b.pitch_deg) / 2,
                (a.hfov_deg + b.hfov_deg) / 2,
            )
        end, nxt = (pts[-1], pts[-2]) if i else (pts[0], pts[1] if len(pts) > 1 else None)
        step = np.array([2.0, 0.0, 0.0]) if nxt is None else end.position - nxt.position
        if np.linalg.norm(step) < 1e-6:
            step = np.array([2.0, 0.0, 0.0])
        return replace(end, **dict(zip("xyz", (end.position + step).tolist(), strict=True)))

    def delete(self, i: int) -> list[int]:
        i = self._index(i)
        del self.waypoints[i]
        self.revision += 1
        return list(range(i, len(self.waypoints)))

    # -- the curve and the timeline ---------------------------------------------------
    def curve(self, samples: int = CURVE_SAMPLES) -> np.ndarray:
        """(S, 3) points of the smooth path through the waypoints (module docstring)."""
        return catmull_rom(np.array([w.position for w in self.waypoints]), samples)

    def at(self, u: float) -> Waypoint:
        """The pose at timeline position ``u`` in [0, count - 1] (waypoint i at u = i)."""
        n = len(self.waypoints)
        if n == 0:
            raise PlanError("the path has no waypoints")
        u = min(max(float(u), 0.0), n - 1.0)
        i = min(math.floor(u), max(n - 2, 0))
        f = u - i
        if n == 1:
            return self.waypoints[0]
        a, b = self.waypoints[i], self.waypoints[i + 1]
        pts = np.array([w.position for w in self.waypoints])
        pos = _segment(pts, i, np.array([f]))[0]
        return Waypoint(
            float(pos[0]),
            float(pos[1]),
            float(pos[2]),
            wrap_deg(a.yaw_deg + f * wrap_deg(b.yaw_deg - a.yaw_deg)),
            a.pitch_deg + f * (b.pitch_deg - a.pitch_deg),
            a.hfov_deg + f * (b.hfov_deg - a.hfov_deg),
        )


_FIELDS = ("x", "y", "z", "yaw_deg", "pitch_deg", "hfov_deg")


def waypoints_of(views: Sequence[View]) -> list[Waypoint]:
    """The waypoints of a plan's views (their camera's yaw, pitch and field of view)."""
    out = []
    for v in views:
        w = v.waypoint
        hfov = hfov_deg(v.camera.K, v.camera.width)
        out.append(Waypoint(w["x"], w["y"], w["z"], w["yaw_deg"], w["pitch_deg"], hfov))
    return out


# -- centripetal Catmull-Rom ----------------------------------------------------------
def _segments(p: np.ndarray, idx: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(len(idx), len(f), 3) points at fractions ``f`` of segments ``idx`` (segment i
    runs p[i] -> p[i+1]); the end segments mirror their outer control point."""
    n = len(p)
    p1, p2 = p[idx], p[idx + 1]
    p0 = np.where((idx > 0)[:, None], p[np.maximum(idx - 1, 0)], 2 * p1 - p2)
    p3 = np.where((idx + 2 < n)[:, None], p[np.minimum(idx + 2, n - 1)], 2 * p2 - p1)
    ctrl = [p0, p1, p2, p3]
    t = [np.zeros(len(idx))]
    for a, b in itertools.pairwise(ctrl):
        t.append(t[-1] + np.maximum(np.linalg.norm(b - a, axis=1) ** 0.5, 1e-9))
    tk = [x[:, None, None] for x in t]  # (m, 1, 1)
    tt = tk[1] + f[None, :, None] * (tk[2] - tk[1])  # (m, k, 1)
    c = [x[:, None, :] for x in ctrl]

    def lerp(a, b, ta, tb):
        return ((tb - tt) * a + (tt - ta) * b) / (tb - ta)

    a1 = lerp(c[0], c[1], tk[0], tk[1])
    a2 = lerp(c[1], c[2], tk[1], tk[2])
    a3 = lerp(c[2], c[3], tk[2], tk[3])
    b1 = lerp(a1, a2, tk[0], tk[2])
    b2 = lerp(a2, a3, tk[1], tk[3])
    return lerp(b1, b2, tk[1], tk[2])


def _segment(p: np.ndarray, i: int, f: np.ndarray) -> np.ndarray:
    """Points at fractions ``f`` of segment ``i`` (p[i] -> p[i+1]) of the curve."""
    return _segments(p, np.array([i]), f)[0]


def catmull_rom(points: np.ndarray, samples: int = CURVE_SAMPLES) -> np.ndarray:
    """(S, 3) centripetal Catmull-Rom curve through ``points`` (N, 3), ``samples`` per
    segment; it passes through every point (S = (N - 1) * samples + 1)."""
    points = np.asarray(points, np.float64)
    if len(points) < 2:
        return points.copy()
    f = np.arange(samples) / samples
    parts = _segments(points, np.arange(len(points) - 1), f).reshape(-1, 3)
    return np.concatenate([parts, points[-1:]])


# -- checks ------------------------------------------------------------------------------
@dataclass
class Problems:
    """What is wrong with a path, for the red marks of the 3D view."""

    waypoints: dict[int, str] = field(default_factory=dict)  # index -> message
    segments: dict[int, str] = field(default_factory=dict)  # segment i (wp i -> i+1) -> msg

    def messages(self) -> list[str]:
        out = [f"waypoint {i}: {m}" for i, m in sorted(self.waypoints.items())]
        out += [f"path {i}->{i + 1}: {m}" for i, m in sorted(self.segments.items())]
        return out


def segments_hit_boxes(a: np.ndarray, b: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """(S, B) whether segment a[s] -> b[s] (S, 3) meets box k (B, 2, 3): the slab test,
    all pairs at once."""
    a, d = a[:, None, :], (b - a)[:, None, :]
    lo_b, hi_b = boxes[None, :, 0, :], boxes[None, :, 1, :]
    flat = np.abs(d) < 1e-12
    safe = np.where(flat, 1.0, d)
    t0, t1 = (lo_b - a) / safe, (hi_b - a) / safe
    lo = np.where(flat, -np.inf, np.minimum(t0, t1))
    hi = np.where(flat, np.inf, np.maximum(t0, t1))
    outside = (flat & ((a < lo_b) | (a > hi_b))).any(axis=2)
    enter, leave = lo.max(axis=2), hi.min(axis=2)
    return (enter <= leave) & (leave >= 0.0) & (enter <= 1.0) & ~outside


def problems(
    path: TunePath,
    bounds: np.ndarray,
    boxes: np.ndarray,
    min_standoff_m: float,
    cache: dict | None = None,
) -> Problems:
    """Waypoints below ``MIN_CAMERA_HEIGHT``, inside the building or an obstacle or
    nearer the building's box than ``min_standoff_m``, and segments of the curve that
    pass through the building or an obstacle (boxes as ``rastergen.cameras.checks``)."""
    out = Problems()
    n = len(path.waypoints)
    if n == 0:
        return out
    bounds = np.asarray(bounds, np.float64)
    boxes = np.asarray(boxes, np.float64).reshape(-1, 2, 3)
    c = np.array([w.position for w in path.waypoints])
    gap = np.linalg.norm(np.maximum(np.maximum(bounds[0] - c, c - bounds[1]), 0.0), axis=1)
    eps = EPS
    in_box = np.all(
        (c[:, None] >= boxes[None, :, 0] - eps) & (c[:, None] <= boxes[None, :, 1] + eps), axis=2
    )
    for i in range(n):
        if c[i, 2] < MIN_CAMERA_HEIGHT:
            out.waypoints[i] = f"z {c[i, 2]:.2f} m; allowed: >= {MIN_CAMERA_HEIGHT} m"
        elif gap[i] <= eps:
            out.waypoints[i] = "inside the building"
        elif gap[i] < min_standoff_m:
            out.waypoints[i] = (
                f"{gap[i]:.2f} m from the building; allowed: >= {min_standoff_m:g} m (min standoff)"
            )
        elif in_box[i].any():
            out.waypoints[i] = f"inside obstacle {int(np.argmax(in_box[i]))}"
    if n < 2:
        return out
    all_boxes = np.concatenate([bounds[None], boxes])
    for j, msg in segment_problems(path, all_boxes, {} if cache is None else cache).items():
        out.segments[j] = msg
    return out


def _controls(path: TunePath, j: int) -> tuple:
    """What curve segment j (waypoint j -> j + 1) depends on: waypoints j-1 .. j+2."""
    n = len(path.waypoints)
    near = path.waypoints[max(j - 1, 0) : min(j + 3, n)]
    return (*((w.x, w.y, w.z) for w in near), (j == 0, j + 2 >= n))


def segment_problems(path: TunePath, boxes: np.ndarray, cache: dict) -> dict[int, str]:
    """Curve segments that pass through a box (box 0: the building, k: obstacle k - 1);
    ``cache`` keeps each segment's answer by its control points, so after a move only
    the (at most four) segments the moved waypoint shapes are tested again."""
    n = len(path.waypoints)
    keys = [_controls(path, j) for j in range(n - 1)]
    todo = [j for j in range(n - 1) if keys[j] not in cache]
    if todo:
        pts = np.array([w.position for w in path.waypoints])
        f = np.arange(CURVE_SAMPLES + 1) / CURVE_SAMPLES
        samples = _segments(pts, np.array(todo), f)  # (T, K + 1, 3)
        a, b = samples[:, :-1].reshape(-1, 3), samples[:, 1:].reshape(-1, 3)
        # boxes that can matter: those meeting the segments' bounding box
        lo, hi = samples.reshape(-1, 3).min(0), samples.reshape(-1, 3).max(0)
        near = np.nonzero(np.all((boxes[:, 0] <= hi) & (boxes[:, 1] >= lo), axis=1))[0]
        hit = segments_hit_boxes(a, b, boxes[near]).reshape(len(todo), CURVE_SAMPLES, -1)
        for t, j in enumerate(todo):
            ks = np.nonzero(hit[t].any(axis=0))[0]
            msg = None
            if len(ks):
                k = int(near[ks[0]])
                msg = "passes through " + ("the building" if k == 0 else f"obstacle {k - 1}")
            cache[keys[j]] = msg
    if len(cache) > 8 * max(n, 64):  # drop the answers of long-gone shapes
        keep = set(keys)
        for key in [k for k in cache if k not in keep]:
            del cache[key]
    return {j: cache[keys[j]] for j in range(n - 1) if cache[keys[j]] is not None}
