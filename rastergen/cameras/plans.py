"""Camera poses of flight plans: UAV surveys, facade passes, ground views, waypoint files.

``plan_views`` turns one ``PlanSpec`` (``rastergen.spec.plans``) into a list of
``View``: a camera in the OpenCV convention plus the plan's name, the view's index
and its waypoint as plain numbers. Angles follow ``rastergen.spec.plans``: yaw in
degrees counter-clockwise from +x, pitch positive up, roll about the optical axis
positive right side down; the camera's right axis is horizontal when roll is 0
(as in ``look_at`` with Z up), also looking straight down, where yaw then says
where the image's top points (its ``-y`` axis is the horizontal direction ``yaw``).

Every view is checked: no camera inside the building's bounding box or an obstacle
box, none below ``MIN_CAMERA_HEIGHT``, none nearer the building than the plan's
standoff. Problems raise ``PlanError`` naming the plan, the field, the value and
what is allowed. Random draws (jitter) come only from the ``rng`` passed in.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rastergen.cameras.pinhole import Camera
from rastergen.cameras.sensors import camera_from_sensor
from rastergen.errors import RastergenError
from rastergen.spec.plans import FacadePass, GroundViews, PlanSpec, UavSurvey, WaypointsPlan
from rastergen.spec.render import CameraSpec

#: Lowest camera centre above the ground (m): below it a tripod or drone would touch down.
MIN_CAMERA_HEIGHT = 0.3
#: WGS84 equatorial radius (m) for the equirectangular lat/lon -> metres approximation.
EARTH_RADIUS_M = 6378137.0
#: Slack of the geometric checks (m), far below any planned distance.
_EPS = 1e-6
CSV_COLUMNS = ("x", "y", "z", "yaw", "pitch", "roll")
_REQUIRED = ("x", "y", "z", "yaw", "pitch")
_NAV_WAYPOINT = 16
_GIMBAL_COMMANDS = (205, 1000)  # MAV_CMD_DO_MOUNT_CONTROL, DO_GIMBAL_MANAGER_PITCHYAW
_FRAMES_RELATIVE = (3, 6, 10, 11)  # relative to home (terrain frames taken as relative)
_FRAMES_ABSOLUTE = (0, 5)  # above mean sea level

Pose = tuple[float, float, float, float, float, float]  # x, y, z, yaw, pitch, roll


class PlanError(RastergenError, ValueError):
    """An impossible flight plan or waypoint file (bad input, exit 2)."""

    exit_code = 2


@dataclass(frozen=True)
class View:
    camera: Camera
    plan: str  # name of the plan that made it
    index: int  # position in the plan, from 0
    waypoint: dict  # x, y, z (m), yaw_deg, pitch_deg, roll_deg: plain floats


# -- angles ---------------------------------------------------------------------


def rotation_from_angles(yaw_deg: float, pitch_deg: float, roll_deg: float = 0.0) -> np.ndarray:
    """(3, 3) world -> camera rotation of a camera with this yaw, pitch and roll."""
    y, p, r = np.radians([yaw_deg, pitch_deg, roll_deg])
    z = np.array([np.cos(p) * np.cos(y), np.cos(p) * np.sin(y), np.sin(p)])
    x0 = np.array([np.sin(y), -np.cos(y), 0.0])  # horizontal right, also at +-90 deg pitch
    y0 = np.cross(z, x0)
    x = np.cos(r) * x0 + np.sin(r) * y0
    return np.stack([x, np.cross(z, x), z])


def angles_from_rotation(R: np.ndarray) -> tuple[float, float, float]:
    """Yaw, pitch, roll (degrees) of a world -> camera rotation (3, 3)."""
    R = np.asarray(R, np.float64)
    x, z = R[0], R[2]
    horizontal = math.hypot(z[0], z[1])
    pitch = math.atan2(z[2], horizontal)
    # straight up or down: yaw from the right axis, roll 0
    yaw = math.atan2(z[1], z[0]) if horizontal > 1e-9 else math.atan2(x[0], -x[1])
    x0 = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    y0 = np.cross(z, x0)
    roll = math.atan2(float(x @ y0), float(x @ x0))
    return math.degrees(yaw), math.degrees(pitch), math.degrees(roll)


# -- cameras --------------------------------------------------------------------


def camera_for(spec: CameraSpec, width: int, height: int, R, t) -> Camera:
    """A camera with ``spec``'s intrinsics (sensor preset or pinhole FOV) and pose R, t."""
    if spec.sensor is None:
        return Camera.from_fov(
            width, height, spec.hfov_deg, R, t, spec.near, spec.far, tuple(spec.distortion)
        )
    return camera_from_sensor(
        spec.sensor, width, height, R, t, spec.focal_mm, spec.near, spec.far, tuple(spec.distortion)
    )


def footprint_m(camera: Camera, distance_m: float) -> tuple[float, float]:
    """Width and height (m) of the ideal pinhole image on a plane ``distance_m`` ahead,
    perpendicular to the optical axis (pixel edges, not centres)."""
    return distance_m * camera.width / camera.K[0, 0], distance_m * camera.height / camera.K[1, 1]


def _view(plan: str, index: int, pose: Pose, spec: CameraSpec, width: int, height: int) -> View:
    x, y, z, yaw, pitch, roll = (float(v) for v in pose)
    R = rotation_from_angles(yaw, pitch, roll)
    cam = camera_for(spec, width, height, R, -R @ np.array([x, y, z]))
    wp = {"x": x, "y": y, "z": z, "yaw_deg": yaw, "pitch_deg": pitch, "roll_deg": roll}
    return View(cam, plan, index, wp)


# -- geometry helpers -------------------------------------------------------------


@dataclass(frozen=True)
class _Facade:
    centre: np.ndarray  # (2,) middle of the face in XY
    normal: np.ndarray  # (2,) outward unit normal
    right: np.ndarray  # (2,) image right for a camera facing the face
    half_width: float
    yaw_deg: float  # yaw of a camera looking at the face along -normal


def _facade(bounds: np.ndarray, name: str) -> _Facade:
    (x0, y0, _), (x1, y1, _) = bounds
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    table = {
        "south": ((cx, y0), (0, -1), (1, 0), (x1 - x0) / 2, 90.0),
        "east": ((x1, cy), (1, 0), (0, 1), (y1 - y0) / 2, 180.0),
        "north": ((cx, y1), (0, 1), (-1, 0), (x1 - x0) / 2, -90.0),
        "west": ((x0, cy), (-1, 0), (0, -1), (y1 - y0) / 2, 0.0),
    }
    c, n, r, hw, yaw = table[name]
    return _Facade(np.array(c, float), np.array(n, float), np.array(r, float), float(hw), yaw)


def box_distance(point: np.ndarray, box: np.ndarray) -> float:
    """Euclidean distance (m) from a point (3,) to an axis-aligned box (2, 3); 0 inside."""
    gap = np.maximum(np.maximum(box[0] - point, point - box[1]), 0.0)
    return float(np.linalg.norm(gap))


def _inside(point: np.ndarray, box: np.ndarray) -> bool:
    return bool(np.all(point >= box[0] - _EPS) and np.all(point <= box[1] + _EPS))


def _direction_angles(eye: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    d = target - eye
    return math.degrees(math.atan2(d[1], d[0])), math.degrees(math.atan2(d[2], math.hypot(*d[:2])))


def _grid(length: float, footprint: float, spacing: float) -> int:
    """How many images ``spacing`` apart, ``footprint`` wide, it takes to cover ``length``."""
    if length <= footprint + _EPS:
        return 1
    return math.ceil((length - footprint) / spacing - 1e-9) + 1


# -- the four kinds -------------------------------------------------------------


def ring_altitudes(plan: UavSurvey, bounds: np.ndarray) -> list[float]:
    """Ring altitudes (m above ground) of a survey; one ring flies halfway up the range."""
    if plan.altitudes_m is not None:
        return [float(a) for a in plan.altitudes_m]
    base, top = float(bounds[0, 2]), float(bounds[1, 2])
    lo = base + plan.lowest_fraction * (top - base)
    hi = top + plan.top_margin_m
    if plan.rings == 1:
        return [(lo + hi) / 2]
    return [float(a) for a in np.linspace(lo, hi, plan.rings)]


def _survey(plan: UavSurvey, bounds: np.ndarray, rng: np.random.Generator) -> list[Pose]:
    centre = (bounds[0] + bounds[1]) / 2
    radius = float(np.linalg.norm(bounds[1, :2] - bounds[0, :2]) / 2) + plan.standoff_m
    n = plan.views_per_ring
    altitudes = ring_altitudes(plan, bounds)
    jitter = rng.uniform(-1.0, 1.0, size=(len(altitudes), n)) * plan.azimuth_jitter_deg
    poses: list[Pose] = []
    for i, alt in enumerate(altitudes):
        offset = 180.0 / n if plan.stagger and i % 2 else 0.0
        target = np.array([centre[0], centre[1], np.clip(alt, bounds[0, 2], bounds[1, 2])])
        for j in range(n):
            az = np.radians(plan.start_azimuth_deg + j * 360.0 / n + offset + jitter[i, j])
            eye = np.array([centre[0] + radius * np.cos(az), centre[1] + radius * np.sin(az), alt])
            yaw, pitch = _direction_angles(eye, target)
            poses.append((*eye, yaw, pitch, 0.0))
    return poses


def facade_spacing(plan: FacadePass, probe: Camera) -> tuple[float, float, float, float]:
    """Footprint width, height and waypoint spacing along and across the track (m)."""
    fw, fh = footprint_m(probe, plan.standoff_m)
    return fw, fh, (1 - plan.overlap) * fw, (1 - plan.across_overlap) * fh


def _facade_pass(plan: FacadePass, bounds: np.ndarray, probe: Camera) -> list[Pose]:
    fw, fh, step_a, step_v = facade_spacing(plan, probe)
    z_lo = plan.z_min_m
    z_hi = float(bounds[1, 2]) if plan.z_max_m is None else plan.z_max_m
    n_v = _grid(z_hi - z_lo, fh, step_v)
    # centred like the tracks' waypoints: every optical axis meets the covered band
    rows = (z_lo + z_hi) / 2 + (np.arange(n_v) - (n_v - 1) / 2) * step_v
    rows += max(0.0, MIN_CAMERA_HEIGHT - rows[0])  # keep the lowest track off the ground
    poses: list[Pose] = []
    for name in plan.facades:
        f = _facade(bounds, name)
        half = f.half_width + plan.margin_m
        n_a = _grid(2 * half, fw, step_a)
        along = (np.arange(n_a) - (n_a - 1) / 2) * step_a
        for j, z in enumerate(rows):
            for s in along if j % 2 == 0 else along[::-1]:
                xy = f.centre + f.normal * plan.standoff_m + f.right * s
                poses.append((xy[0], xy[1], float(z), f.yaw_deg, 0.0, 0.0))
    return poses


def _shares(total: int, weights: Sequence[float]) -> list[int]:
    """``total`` split in proportion to ``weights`` (largest remainder, ties by order)."""
    w = np.asarray(weights, float)
    exact = total * w / w.sum()
    counts = np.floor(exact).astype(int)
    order = sorted(range(len(w)), key=lambda i: (-(exact[i] - counts[i]), i))
    for i in order[: total - int(counts.sum())]:
        counts[i] += 1
    return [int(c) for c in counts]


def _ground(plan: GroundViews, bounds: np.ndarray, rng: np.random.Generator) -> list[Pose]:
    facades = [_facade(bounds, name) for name in plan.facades]
    counts = _shares(plan.views, [f.half_width for f in facades])
    draws = rng.uniform(-1.0, 1.0, size=(plan.views, 4))
    lo, hi = plan.pitch_deg
    roof = float(bounds[1, 2]) - plan.eye_height_m
    poses: list[Pose] = []
    for f, count in zip(facades, counts, strict=True):
        spacing = 2 * f.half_width / max(count, 1)
        for i in range(count):
            u = draws[len(poses)]
            s = -f.half_width + (i + 0.5) * spacing + u[0] * plan.along_jitter * spacing / 2
            d = plan.street_offset_m + u[1] * plan.across_jitter_m
            # aim inside the facade's width, so that the optical axis meets the building
            aim = s + d * math.tan(math.radians(u[2] * plan.yaw_jitter_deg))
            aim = float(np.clip(aim, -f.half_width, f.half_width))
            turn = math.degrees(math.atan2(aim - s, d))
            reach = math.hypot(d, aim - s)
            top = max(lo, min(hi, math.degrees(math.atan2(roof, reach))))
            pitch = lo + (top - lo) * (u[3] + 1) / 2
            xy = f.centre + f.normal * d + f.right * s
            poses.append((xy[0], xy[1], plan.eye_height_m, f.yaw_deg - turn, pitch, 0.0))
    return poses


# -- waypoint files -------------------------------------------------------------


def _number(text: str) -> float | None:
    try:
        v = float(text)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def _read_text(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise PlanError(f"{path}: waypoint file not found") from None
    except (OSError, UnicodeDecodeError) as err:
        raise PlanError(f"{path}: cannot read the waypoint file: {err}") from None


def _read_csv(path: Path) -> tuple[list[Pose], list[str]]:
    lines = [(n, line) for n, line in enumerate(_read_text(path).splitlines(), 1) if line.strip()]
    if not lines:
        raise PlanError(f"{path}: empty file; expected a header line {','.join(_REQUIRED)}[,roll]")
    head_no, head = lines[0]
    header = [c.strip().lower() for c in next(csv.reader([head]))]
    unknown = [c for c in header if c not in CSV_COLUMNS]
    missing = [c for c in _REQUIRED if c not in header]
    if unknown or missing or len(set(header)) != len(header):
        problem = f"missing column(s) {missing}" if missing else f"unknown column(s) {unknown}"
        if not (unknown or missing):
            problem = "a column appears twice"
        raise PlanError(
            f"{path}: line {head_no}: header {header}: {problem}; "
            f"allowed: {', '.join(_REQUIRED)} and optionally roll, each once"
        )
    poses, where = [], []
    for n, line in lines[1:]:
        row = next(csv.reader([line]))
        if len(row) != len(header):
            raise PlanError(f"{path}: line {n}: {len(row)} fields; the header has {len(header)}")
        values = dict(zip(header, (_number(c) for c in row), strict=True))
        for col, cell in zip(header, row, strict=True):
            if values[col] is None:
                raise PlanError(
                    f"{path}: line {n}: column {col!r}: {cell.strip()!r}; allowed: a finite number"
                )
        poses.append(tuple(values.get(c, 0.0) for c in CSV_COLUMNS))
        where.append(f"{path.name} line {n}")
    return poses, where


def read_waypoints_csv(path: str | Path) -> list[dict]:
    """Poses of a CSV waypoint file (header ``x,y,z,yaw,pitch[,roll]``), in file order."""
    return [_waypoint(p) for p in _read_csv(Path(path))[0]]


def _flatten(items: object, loc: str) -> Iterable[tuple[str, dict]]:
    if not isinstance(items, list):
        raise PlanError(f"{loc}: expected a list of mission items, got {type(items).__name__}")
    for i, item in enumerate(items):
        here = f"{loc}[{i}]"
        if not isinstance(item, dict):
            raise PlanError(f"{here}: expected a mission item (JSON object)")
        if item.get("type") == "ComplexItem":  # survey / corridor: its generated items
            inner = (item.get("TransectStyleComplexItem") or {}).get("Items")
            if inner is None:
                raise PlanError(f"{here}: complex item without TransectStyleComplexItem.Items")
            yield from _flatten(inner, f"{here}.TransectStyleComplexItem.Items")
        else:
            yield here, item


def _params(item: dict, here: str, indices: Sequence[int]) -> list[float | None]:
    params = item.get("params")
    if not isinstance(params, list) or len(params) < 7:
        raise PlanError(f"{here}: params: {params!r}; allowed: a list of 7 numbers")
    out: list[float | None] = []
    for k in indices:
        v = params[k]
        ok = v is None or (isinstance(v, int | float) and not isinstance(v, bool))
        if not ok:
            raise PlanError(f"{here}: params[{k}]: {v!r}; allowed: a number")
        out.append(None if v is None or not math.isfinite(v) else float(v))
    return out


def _home(mission: dict, path: Path) -> tuple[float, float, float]:
    home = mission.get("plannedHomePosition")
    ok = isinstance(home, list) and len(home) >= 3
    if ok:
        ok = all(isinstance(v, int | float) and math.isfinite(v) for v in home[:3])
    if not ok:
        raise PlanError(
            f"{path}: mission.plannedHomePosition: {home!r}; allowed: [lat, lon, alt] numbers"
        )
    return float(home[0]), float(home[1]), float(home[2])


def _read_qgc(path: Path, default_pitch_deg: float) -> tuple[list[Pose], list[str]]:
    try:
        data = json.loads(_read_text(path))
    except json.JSONDecodeError as err:
        raise PlanError(f"{path}: line {err.lineno}: malformed JSON: {err.msg}") from None
    mission = data.get("mission") if isinstance(data, dict) else None
    if not isinstance(mission, dict):
        raise PlanError(f"{path}: no 'mission' object; expected a QGroundControl .plan file")
    lat0, lon0, alt0 = _home(mission, path)
    scale = EARTH_RADIUS_M * math.cos(math.radians(lat0))
    rows: list[list[float | None]] = []  # x, y, z, yaw or None, pitch
    where: list[str] = []
    pitch = default_pitch_deg
    for here, item in _flatten(mission.get("items"), f"{path.name}: mission.items"):
        command = item.get("command")
        if command in _GIMBAL_COMMANDS:
            (p,) = _params(item, here, [0])
            if p is None:
                raise PlanError(f"{here}: params[0] (gimbal pitch): null; allowed: a number")
            pitch = p
            if rows:
                rows[-1][4] = p
        elif command == _NAV_WAYPOINT:
            heading, lat, lon, alt = _params(item, here, [3, 4, 5, 6])
            if lat is None or lon is None or alt is None:
                raise PlanError(f"{here}: params[4..6] (lat, lon, alt): null; allowed: numbers")
            frame = item.get("frame", 3)
            if frame in _FRAMES_ABSOLUTE:
                alt -= alt0
            elif frame not in _FRAMES_RELATIVE:
                allowed = _FRAMES_RELATIVE + _FRAMES_ABSOLUTE
                raise PlanError(f"{here}: frame: {frame!r}; allowed: {allowed}")
            x = scale * math.radians(lon - lon0)
            y = EARTH_RADIUS_M * math.radians(lat - lat0)
            yaw = None if heading is None else 90.0 - heading
            rows.append([x, y, alt, yaw, pitch])
            where.append(here)
    return _fill_yaw(rows), where


def _fill_yaw(rows: list[list[float | None]]) -> list[Pose]:
    """Waypoints without a heading look towards the next one (the last: as the one before)."""
    poses: list[Pose] = []
    previous = 90.0  # a lone waypoint without heading looks north
    for i, (x, y, z, yaw, pitch) in enumerate(rows):
        if yaw is None:
            yaw = previous
            if i + 1 < len(rows):
                dx, dy = rows[i + 1][0] - x, rows[i + 1][1] - y
                if math.hypot(dx, dy) > 1e-6:
                    yaw = math.degrees(math.atan2(dy, dx))
        yaw = (yaw + 180.0) % 360.0 - 180.0
        previous = yaw
        poses.append((x, y, z, yaw, pitch, 0.0))
    return poses


def read_qgc_plan(path: str | Path, default_pitch_deg: float = 0.0) -> list[dict]:
    """Poses of a QGroundControl ``.plan`` mission (local metres around the home position)."""
    return [_waypoint(p) for p in _read_qgc(Path(path), default_pitch_deg)[0]]


def _waypoint(pose: Pose) -> dict:
    keys = ("x", "y", "z", "yaw_deg", "pitch_deg", "roll_deg")
    return {k: float(v) for k, v in zip(keys, pose, strict=True)}


def _waypoints(plan: WaypointsPlan, base_dir: Path | None) -> tuple[list[Pose], list[str]]:
    path = Path(plan.path).expanduser()
    if not path.is_absolute():
        path = (base_dir or Path.cwd()) / path
    fmt = plan.format
    if fmt == "auto":
        fmt = "qgc" if path.suffix.lower() == ".plan" else "csv"
    try:
        if fmt == "qgc":
            poses, where = _read_qgc(path, plan.default_pitch_deg)
        else:
            poses, where = _read_csv(path)
    except PlanError as err:
        raise PlanError(f"plan {plan.name!r} (waypoints): path: {err}") from None
    ox, oy, oz = plan.origin
    return [(p[0] + ox, p[1] + oy, p[2] + oz, *p[3:]) for p in poses], where


def write_waypoints_csv(views: Sequence[View], path: str | Path) -> Path:
    """Write the views' poses as a waypoint CSV (``x,y,z,yaw,pitch,roll``) that a
    ``waypoints`` plan reads back to the same cameras; returns the path."""
    path = Path(path)
    lines = [",".join(CSV_COLUMNS)]
    for v in views:
        centre = v.camera.center
        angles = angles_from_rotation(v.camera.R)
        lines.append(",".join(repr(float(c)) for c in (*centre, *angles)))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


# -- checks and the entry point -------------------------------------------------


def _as_boxes(bounds: np.ndarray, obstacles: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    bounds = np.asarray(bounds, np.float64)
    if bounds.shape != (2, 3) or not np.all(bounds[1] > bounds[0]):
        raise PlanError(f"bounds: {bounds.tolist()}; allowed: (2, 3) min/max with min < max")
    boxes = np.zeros((0, 2, 3)) if obstacles is None else np.asarray(obstacles, np.float64)
    if boxes.ndim != 3 or boxes.shape[1:] != (2, 3):
        raise PlanError(f"obstacles: shape {boxes.shape}; allowed: (N, 2, 3) min/max boxes")
    return bounds, boxes


def _standoff(plan: PlanSpec) -> tuple[str, float]:
    if isinstance(plan, UavSurvey | FacadePass):
        return "standoff_m", plan.standoff_m
    if isinstance(plan, GroundViews):
        return "min_standoff_m", plan.min_standoff_m
    return "", 0.0


def _check_plan(plan: PlanSpec) -> None:
    """Re-check what the spec checks, for plans built without validation."""
    fields = {"ground": "street_offset_m"}
    field = fields.get(plan.kind, "standoff_m")
    if plan.kind != "waypoints" and getattr(plan, field) < plan.min_standoff_m:
        raise PlanError(
            f"plan {plan.name!r} ({plan.kind}): {field}: {getattr(plan, field)} m; "
            f"allowed: >= min_standoff_m ({plan.min_standoff_m} m)"
        )


def _check_pose(
    plan: PlanSpec, i: int, where: str, c: np.ndarray, bounds: np.ndarray, boxes: np.ndarray
) -> None:
    head = f"plan {plan.name!r} ({plan.kind}) view {i}{where}: camera centre {np.round(c, 3)}"
    if c[2] < MIN_CAMERA_HEIGHT:
        raise PlanError(f"{head}: z = {c[2]:.3f} m; allowed: >= {MIN_CAMERA_HEIGHT} m (ground)")
    if _inside(c, bounds):
        raise PlanError(f"{head} is inside the building's bounds {bounds.tolist()}")
    for k, box in enumerate(boxes):
        if _inside(c, box):
            raise PlanError(f"{head} is inside obstacle {k} {box.tolist()}")
    field, least = _standoff(plan)
    gap = box_distance(c, bounds)
    if field and gap < least - _EPS:
        raise PlanError(f"{head}: {gap:.3f} m from the building; allowed: {field} >= {least} m")


def plan_views(
    plan: PlanSpec,
    bounds: np.ndarray,
    camera: CameraSpec,
    width: int,
    height: int,
    rng: np.random.Generator,
    obstacles: np.ndarray | None = None,
    base_dir: Path | None = None,
) -> list[View]:
    """The views of one plan around a building with bounding box ``bounds`` (2, 3).

    ``camera`` gives the intrinsics (its pose fields are ignored), ``obstacles``
    (N, 2, 3) boxes no camera may be inside, ``base_dir`` the folder that a
    waypoint plan's ``path`` is relative to (default: the working directory).
    Deterministic given ``rng``; raises ``PlanError`` for an impossible plan. A
    generated view (survey, facade pass, ground) whose camera would be inside an
    obstacle (a tree crown, a neighbour) is left out, as a pilot would skip it, and
    keeps its index free so that the other views keep their ids; an imported waypoint
    inside one is an error.
    """
    bounds, boxes = _as_boxes(bounds, obstacles)
    _check_plan(plan)
    where: list[str] = []
    if isinstance(plan, UavSurvey):
        poses = _survey(plan, bounds, rng)
    elif isinstance(plan, FacadePass):
        poses = _facade_pass(plan, bounds, camera_for(camera, width, height, np.eye(3), [0, 0, 0]))
    elif isinstance(plan, GroundViews):
        poses = _ground(plan, bounds, rng)
    elif isinstance(plan, WaypointsPlan):
        poses, where = _waypoints(plan, base_dir)
    else:
        raise PlanError(f"plan kind: {getattr(plan, 'kind', plan)!r}; allowed: a PlanSpec")
    if not poses:
        raise PlanError(f"plan {plan.name!r} ({plan.kind}): no views; allowed: at least one")
    views = []
    imported = isinstance(plan, WaypointsPlan)
    for i, pose in enumerate(poses):
        view = _view(plan.name, i, pose, camera, width, height)
        if not imported and any(_inside(view.camera.center, box) for box in boxes):
            continue
        label = f" ({where[i]})" if where else ""
        _check_pose(plan, i, label, view.camera.center, bounds, boxes)
        views.append(view)
    if not views:
        raise PlanError(
            f"plan {plan.name!r} ({plan.kind}): every view is inside an obstacle; "
            "allowed: at least one free view (change the standoff or the altitudes)"
        )
    return views
