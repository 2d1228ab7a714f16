"""Waypoint files: CSV (``x,y,z,yaw,pitch[,roll][,hfov]``) and QGroundControl ``.plan``
missions.

Readers return ``Imported``: poses (``rastergen.cameras.poses.Pose``) in file order,
where each came from (file and line, or mission item) for error messages, and each
pose's zoom (horizontal field of view in degrees, None: the plan's camera); formats
and angle conventions are documented in ``rastergen.spec.plans.WaypointsPlan``.
``write_waypoints_csv`` (``waypoints_csv`` for poses) writes views back as a CSV and
``qgc_mission`` poses as a QGroundControl mission, each read back by a ``waypoints``
plan to the same cameras. A malformed file raises ``PlanError`` naming the file, the line
or item, the value and what is allowed.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TypeAlias

import pymap3d

from rastergen.cameras.poses import PlanError, Pose, View, angles_from_rotation, waypoint
from rastergen.spec.plans import WaypointsPlan

CSV_COLUMNS = ("x", "y", "z", "yaw", "pitch", "roll", "hfov")
_REQUIRED = ("x", "y", "z", "yaw", "pitch")
_NAV_WAYPOINT = 16
_GIMBAL_COMMANDS = (205, 1000)  # MAV_CMD_DO_MOUNT_CONTROL, DO_GIMBAL_MANAGER_PITCHYAW
_ZOOM = 531  # MAV_CMD_SET_CAMERA_ZOOM
_ZOOM_HFOV = 4  # its zoom type ZOOM_TYPE_HORIZONTAL_FOV: params[1] is the horizontal FOV (deg)
_FRAMES_RELATIVE = (3, 6, 10, 11)  # relative to home (terrain frames taken as relative)
_FRAMES_ABSOLUTE = (0, 5)  # above mean sea level

#: a value parsed from JSON
Json: TypeAlias = "dict[str, Json] | list[Json] | str | int | float | bool | None"
#: a mission item, a JSON object
Item: TypeAlias = "dict[str, Json]"


@dataclass
class Imported:
    """What a waypoint file holds: poses, where each came from, and each one's zoom."""

    poses: list[Pose]
    where: list[str]
    hfov: list[float | None]  # horizontal field of view (deg); None: the plan's camera


# -- CSV ------------------------------------------------------------------------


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


def _csv_header(path: Path, head_no: int, head: str) -> list[str]:
    header = [c.strip().lower() for c in next(csv.reader([head]))]
    unknown = [c for c in header if c not in CSV_COLUMNS]
    missing = [c for c in _REQUIRED if c not in header]
    if unknown or missing or len(set(header)) != len(header):
        problem = f"missing column(s) {missing}" if missing else f"unknown column(s) {unknown}"
        if not (unknown or missing):
            problem = "a column appears twice"
        raise PlanError(
            f"{path}: line {head_no}: header {header}: {problem}; "
            f"allowed: {', '.join(_REQUIRED)} and optionally roll, hfov, each once"
        )
    return header


def _csv_pose(path: Path, n: int, header: list[str], line: str) -> tuple[Pose, float | None]:
    row = next(csv.reader([line]))
    if len(row) != len(header):
        raise PlanError(f"{path}: line {n}: {len(row)} fields; the header has {len(header)}")
    values: dict[str, float] = {}
    for col, cell in zip(header, row, strict=True):
        v = _number(cell)
        if v is None:
            raise PlanError(
                f"{path}: line {n}: column {col!r}: {cell.strip()!r}; allowed: a finite number"
            )
        values[col] = v
    x, y, z, yaw, pitch = (values[c] for c in _REQUIRED)
    hfov = values.get("hfov")
    if hfov is not None and not HFOV_MIN < hfov < HFOV_MAX:
        raise PlanError(
            f"{path}: line {n}: column 'hfov': {hfov}; allowed: {HFOV_MIN} < hfov < {HFOV_MAX}"
        )
    return (x, y, z, yaw, pitch, values.get("roll", 0.0)), hfov


#: a zoom's horizontal field of view (deg) lies strictly between these (as ``CameraSpec``)
HFOV_MIN, HFOV_MAX = 1.0, 179.0


def read_csv(path: Path) -> Imported:
    """Poses of a CSV waypoint file and where each came from (``name line n``)."""
    lines = [(n, line) for n, line in enumerate(_read_text(path).splitlines(), 1) if line.strip()]
    if not lines:
        raise PlanError(f"{path}: empty file; expected a header line {','.join(_REQUIRED)}[,roll]")
    header = _csv_header(path, *lines[0])
    rows = [_csv_pose(path, n, header, line) for n, line in lines[1:]]
    where = [f"{path.name} line {n}" for n, _ in lines[1:]]
    return Imported([r[0] for r in rows], where, [r[1] for r in rows])


def read_waypoints_csv(path: str | Path) -> list[dict[str, float]]:
    """Poses of a CSV waypoint file (header ``x,y,z,yaw,pitch[,roll]``), in file order."""
    return [waypoint(p) for p in read_csv(Path(path)).poses]


def waypoints_csv(poses: Sequence[Pose], hfov: Sequence[float | None] | None = None) -> str:
    """The text of a waypoint CSV (``x,y,z,yaw,pitch,roll``) of ``poses``; with ``hfov``
    holding a zoom (deg) also an ``hfov`` column, which then needs one for every pose."""
    zoom = hfov is not None and any(h is not None for h in hfov)
    lines = [",".join(CSV_COLUMNS if zoom else CSV_COLUMNS[:6])]
    for i, p in enumerate(poses):
        cells = [repr(float(c)) for c in p]
        if zoom:
            assert hfov is not None
            h = hfov[i]
            if h is None:
                raise ValueError(f"pose {i}: no hfov; a CSV with an hfov column needs one per pose")
            cells.append(repr(float(h)))
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def view_pose(view: View) -> Pose:
    """The pose (x, y, z, yaw, pitch, roll) of a view's camera."""
    x, y, z = (float(c) for c in view.camera.center)
    return (x, y, z, *angles_from_rotation(view.camera.R))


def write_waypoints_csv(views: Sequence[View], path: str | Path) -> Path:
    """Write the views' poses as a waypoint CSV that a ``waypoints`` plan reads back to
    the same cameras; returns the path."""
    path = Path(path)
    path.write_text(waypoints_csv([view_pose(v) for v in views]), encoding="utf-8")
    return path


# -- QGroundControl .plan -------------------------------------------------------


@dataclass
class _Row:
    """A NAV_WAYPOINT in local metres; yaw None: no heading in the file."""

    x: float
    y: float
    z: float
    yaw: float | None
    pitch: float
    hfov: float | None = None


def _flatten(items: Json, loc: str) -> Iterator[tuple[str, Item]]:
    if not isinstance(items, list):
        raise PlanError(f"{loc}: expected a list of mission items, got {type(items).__name__}")
    for i, item in enumerate(items):
        here = f"{loc}[{i}]"
        if not isinstance(item, dict):
            raise PlanError(f"{here}: expected a mission item (JSON object)")
        if item.get("type") == "ComplexItem":  # survey / corridor: its generated items
            style = item.get("TransectStyleComplexItem") or {}
            inner = style.get("Items") if isinstance(style, dict) else None
            if inner is None:
                raise PlanError(f"{here}: complex item without TransectStyleComplexItem.Items")
            yield from _flatten(inner, f"{here}.TransectStyleComplexItem.Items")
        else:
            yield here, item


def _params(item: Item, here: str, indices: Sequence[int]) -> list[float | None]:
    params = item.get("params")
    if not isinstance(params, list) or len(params) < 7:
        raise PlanError(f"{here}: params: {params!r}; allowed: a list of 7 numbers")
    out: list[float | None] = []
    for k in indices:
        v = params[k]
        if v is None:
            out.append(None)
        elif isinstance(v, int | float) and not isinstance(v, bool):
            out.append(float(v) if math.isfinite(v) else None)
        else:
            raise PlanError(f"{here}: params[{k}]: {v!r}; allowed: a number")
    return out


def _home(mission: Item, path: Path) -> tuple[float, float, float]:
    home = mission.get("plannedHomePosition")
    first = home[:3] if isinstance(home, list) else []
    numbers = [v for v in first if isinstance(v, int | float) and math.isfinite(v)]
    if len(numbers) < 3:
        raise PlanError(
            f"{path}: mission.plannedHomePosition: {home!r}; allowed: [lat, lon, alt] numbers"
        )
    return float(numbers[0]), float(numbers[1]), float(numbers[2])


def _mission(path: Path) -> Item:
    try:
        data = json.loads(_read_text(path))
    except json.JSONDecodeError as err:
        raise PlanError(f"{path}: line {err.lineno}: malformed JSON: {err.msg}") from None
    mission = data.get("mission") if isinstance(data, dict) else None
    if not isinstance(mission, dict):
        raise PlanError(f"{path}: no 'mission' object; expected a QGroundControl .plan file")
    return mission


def _nav_row(item: Item, here: str, home: tuple[float, float, float], pitch: float) -> _Row:
    alt0 = home[2]
    heading, lat, lon, alt = _params(item, here, [3, 4, 5, 6])
    if lat is None or lon is None or alt is None:
        raise PlanError(f"{here}: params[4..6] (lat, lon, alt): null; allowed: numbers")
    frame = item.get("frame", 3)
    if frame in _FRAMES_ABSOLUTE:
        alt -= alt0
    elif frame not in _FRAMES_RELATIVE:
        allowed = _FRAMES_RELATIVE + _FRAMES_ABSOLUTE
        raise PlanError(f"{here}: frame: {frame!r}; allowed: {allowed}")
    x, y, z = local_from_geodetic(lat, lon, alt0 + alt, home)
    yaw = None if heading is None else 90.0 - heading
    return _Row(x, y, z, yaw, pitch)


def read_qgc(path: Path, default_pitch_deg: float) -> Imported:
    """Poses of a QGroundControl ``.plan`` mission, where each came from (item path) and
    each one's zoom (a SET_CAMERA_ZOOM of type horizontal FOV sets it for the waypoint it
    follows and the later ones, as a gimbal command sets the pitch)."""
    mission = _mission(path)
    home = _home(mission, path)
    rows: list[_Row] = []
    where: list[str] = []
    pitch = default_pitch_deg
    hfov: float | None = None
    for here, item in _flatten(mission.get("items"), f"{path.name}: mission.items"):
        command = item.get("command")
        if command == _ZOOM:
            kind, value = _params(item, here, [0, 1])
            if kind != _ZOOM_HFOV:
                continue  # steps or a range: no field of view to take from them
            if value is None or not HFOV_MIN < value < HFOV_MAX:
                raise PlanError(
                    f"{here}: params[1] (horizontal FOV): {value!r}; "
                    f"allowed: {HFOV_MIN} < hfov < {HFOV_MAX} degrees"
                )
            hfov = value
            if rows:
                rows[-1].hfov = value
        elif command in _GIMBAL_COMMANDS:
            (p,) = _params(item, here, [0])
            if p is None:
                raise PlanError(f"{here}: params[0] (gimbal pitch): null; allowed: a number")
            pitch = p
            if rows:
                rows[-1].pitch = p
        elif command == _NAV_WAYPOINT:
            row = _nav_row(item, here, home, pitch)
            row.hfov = hfov
            rows.append(row)
            where.append(here)
    return Imported(_fill_yaw(rows), where, [r.hfov for r in rows])


def _fill_yaw(rows: list[_Row]) -> list[Pose]:
    """Waypoints without a heading look towards the next one (the last: as the one before)."""
    poses: list[Pose] = []
    previous = 90.0  # a lone waypoint without heading looks north
    for i, row in enumerate(rows):
        yaw = row.yaw
        if yaw is None:
            yaw = previous
            if i + 1 < len(rows):
                dx, dy = rows[i + 1].x - row.x, rows[i + 1].y - row.y
                if math.hypot(dx, dy) > 1e-6:
                    yaw = math.degrees(math.atan2(dy, dx))
        yaw = (yaw + 180.0) % 360.0 - 180.0
        previous = yaw
        poses.append((row.x, row.y, row.z, yaw, row.pitch, 0.0))
    return poses


def read_qgc_plan(path: str | Path, default_pitch_deg: float = 0.0) -> list[dict[str, float]]:
    """Poses of a QGroundControl ``.plan`` mission (local metres around the home position)."""
    return [waypoint(p) for p in read_qgc(Path(path), default_pitch_deg).poses]


def local_from_geodetic(
    lat: float, lon: float, h: float, home: tuple[float, float, float]
) -> tuple[float, float, float]:
    """East, north, up metres of a WGS84 point (degrees, ellipsoidal height m) in the
    local tangent plane at ``home`` (lat, lon, height): rastergen's x, y, z about the
    home position (pymap3d's ``geodetic2enu``; exact both ways with ``geodetic_from_local``)."""
    e, n, u = pymap3d.geodetic2enu(lat, lon, h, *home)
    return float(e), float(n), float(u)


def geodetic_from_local(
    x: float, y: float, z: float, home: tuple[float, float, float]
) -> tuple[float, float, float]:
    """Latitude, longitude (degrees) and height (m) of local x (east), y (north), z (up)
    about ``home`` (``local_from_geodetic``'s inverse: pymap3d's ``enu2geodetic``)."""
    lat, lon, h = pymap3d.enu2geodetic(x, y, z, *home)
    return float(lat), float(lon), float(h)


_TAKEOFF, _RETURN, _IMAGE_CAPTURE = 22, 20, 2000  # MAV_CMD_NAV_TAKEOFF, _RETURN_TO_LAUNCH, ...


def _item(k: int, command: int, params: list[float | None], frame: int = 2) -> Item:
    return {
        "type": "SimpleItem",
        "autoContinue": True,
        "command": command,
        "doJumpId": k,
        "frame": frame,
        "params": list(params),
    }


def qgc_mission(
    poses: Sequence[Pose],
    home: tuple[float, float, float] = (0.0, 0.0, 0.0),
    speed_m_s: float | None = None,
    hfov: Sequence[float | None] | None = None,
) -> dict[str, Json]:
    """A QGroundControl ``.plan`` document flying ``poses`` (local metres around the world
    origin, which sits at ``home`` = latitude, longitude, altitude AMSL): a takeoff, per
    pose a NAV_WAYPOINT (heading, relative altitude), a MOUNT_CONTROL with the gimbal
    pitch, with ``hfov`` a SET_CAMERA_ZOOM to that horizontal field of view where it
    changes, and an IMAGE_START_CAPTURE of one photo, then return to launch. ``read_qgc``
    reads it back to the same poses and zooms (WGS84 geodetic <-> local ENU both ways)."""
    lat0, lon0, alt0 = home
    items: list[Json] = []
    k = 1
    first_z = float(poses[0][2]) if poses else 10.0
    items.append(_item(k, _TAKEOFF, [0, 0, 0, None, lat0, lon0, first_z], frame=3))
    zoom: float | None = None
    for i, (x, y, z, yaw, pitch, _roll) in enumerate(poses):
        lat, lon, h = geodetic_from_local(float(x), float(y), float(z), home)
        rel = h - alt0  # above home: the relative-altitude frame (3)
        heading = (90.0 - float(yaw)) % 360.0
        k += 1
        nav = _item(k, _NAV_WAYPOINT, [0, 0, 0, heading, lat, lon, rel], frame=3)
        nav |= {"AMSLAltAboveTerrain": None, "Altitude": rel, "AltitudeMode": 1}
        items.append(nav)
        k += 1
        items.append(_item(k, 205, [float(pitch), 0, 0, 0, 0, 0, 2]))  # MAV_MOUNT_MODE_MAVLINK
        fov = None if hfov is None else hfov[i]
        if fov is not None and fov != zoom:
            k += 1
            items.append(_item(k, _ZOOM, [_ZOOM_HFOV, float(fov), 0, 0, 0, 0, 0]))
            zoom = fov
        k += 1
        items.append(_item(k, _IMAGE_CAPTURE, [0, 0, 1, None, None, None, None]))
    k += 1
    items.append(_item(k, _RETURN, [0, 0, 0, 0, 0, 0, 0]))
    mission: dict[str, Json] = {
        "firmwareType": 12,  # PX4; ArduPilot reads these commands too
        "globalPlanAltitudeMode": 1,
        "items": items,
        "plannedHomePosition": [lat0, lon0, alt0],
        "vehicleType": 2,
        "version": 2,
    }
    if speed_m_s is not None:
        mission["cruiseSpeed"] = mission["hoverSpeed"] = float(speed_m_s)
    return {
        "fileType": "Plan",
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "groundStation": "QGroundControl",
        "mission": mission,
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }


# -- a waypoints plan -----------------------------------------------------------


def plan_poses(plan: WaypointsPlan, base_dir: Path | None) -> Imported:
    """The poses of a ``waypoints`` plan (inline, or its file, ``base_dir`` or the working
    directory for a relative path; shifted by ``origin``), where each came from and its
    zoom."""
    ox, oy, oz = plan.origin
    if plan.poses is not None:
        rows = [list(p) + [0.0] * (6 - len(p)) for p in plan.poses]  # roll defaults to 0
        poses: list[Pose] = [(r[0] + ox, r[1] + oy, r[2] + oz, r[3], r[4], r[5]) for r in rows]
        where = [f"poses[{i}]" for i in range(len(poses))]
        return Imported(poses, where, [r[6] if len(r) > 6 else None for r in rows])
    assert plan.path is not None  # one of path and poses: checked by the plan model
    path = Path(plan.path).expanduser()
    if not path.is_absolute():
        path = (base_dir or Path.cwd()) / path
    fmt = plan.format
    if fmt == "auto":
        fmt = "qgc" if path.suffix.lower() == ".plan" else "csv"
    try:
        got = read_qgc(path, plan.default_pitch_deg) if fmt == "qgc" else read_csv(path)
    except PlanError as err:
        raise PlanError(f"plan {plan.name!r} (waypoints): path: {err}") from None
    got.poses = [(p[0] + ox, p[1] + oy, p[2] + oz, p[3], p[4], p[5]) for p in got.poses]
    return got
