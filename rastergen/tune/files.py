"""The tuner's files: its working folder, and paths saved and loaded in three formats.

Every name the page sends is resolved inside the working folder (``inside``): no
absolute paths, no ``..``, nothing that a symlink takes outside, only the suffixes
the tuner writes, at most ``MAX_NAME`` characters; files it reads are at most
``MAX_FILE_BYTES``. Saving is atomic (a temporary sibling renamed over the target).

Formats:

* plan YAML (``.yaml``/``.yml``): a ``waypoints`` plan with inline ``poses``
  ``[x, y, z, yaw, pitch, roll, hfov]``, which a config's survey takes as it is;
  loading also takes a plan of any other kind (``uav_survey``, ``facade_pass``,
  ``ground``), whose views become the waypoints.
* waypoint CSV (``.csv``): ``x,y,z,yaw,pitch,roll,hfov``.
* QGroundControl mission (``.plan``): waypoints with heading, gimbal pitch, zoom and a
  photo each, geodetic about the home position (``rastergen.cameras.waypoints``).

A malformed file raises ``PlanError`` naming the file and the line.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml
from pydantic import TypeAdapter, ValidationError

from rastergen.cameras.poses import PlanError
from rastergen.cameras.waypoints import qgc_mission, waypoints_csv
from rastergen.dataset.writer import atomic_write
from rastergen.spec.config import format_errors
from rastergen.spec.plans import PLAN_KINDS, PlanSpec, WaypointsPlan
from rastergen.tune.path import TunePath

MAX_NAME = 200
MAX_FILE_BYTES = 4 * 1024 * 1024
SUFFIXES = (".yaml", ".yml", ".csv", ".plan")
_PLAN = TypeAdapter(PlanSpec)


def inside(root: Path, name: str, suffixes: tuple[str, ...] = SUFFIXES) -> Path:
    """``name`` as a path inside the working folder ``root`` (module docstring), or
    ``PlanError`` saying why not."""
    if not isinstance(name, str) or not name.strip():
        raise PlanError("file name: empty; allowed: a file name inside the working folder")
    name = name.strip()
    if len(name) > MAX_NAME or "\x00" in name:
        raise PlanError(f"file name: longer than {MAX_NAME} characters or not text")
    rel = Path(name)
    if rel.is_absolute() or name.startswith("~"):
        raise PlanError(f"file name {name!r}: absolute; allowed: a name inside {root}")
    if ".." in rel.parts or "\\" in name:
        raise PlanError(f"file name {name!r}: '..' or '\\'; allowed: a name inside {root}")
    if rel.suffix.lower() not in suffixes:
        raise PlanError(
            f"file name {name!r}: suffix {rel.suffix!r}; allowed: {', '.join(suffixes)}"
        )
    base = root.resolve()
    target = (base / rel).resolve()  # follows symlinks, also of the parents
    if not target.is_relative_to(base):
        raise PlanError(f"file name {name!r}: leads outside the working folder {root}")
    return target


# -- saving -------------------------------------------------------------------------
def plan_yaml(path: TunePath, name: str = "tune") -> str:
    poses = [[*wp.pose(), wp.hfov_deg] for wp in path.waypoints]
    doc = {"kind": "waypoints", "name": name, "poses": poses}
    head = "# a rastergen waypoints plan: [x, y, z, yaw, pitch, roll, hfov] per view\n"
    return head + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)


def save(
    path: TunePath,
    target: Path,
    home: tuple[float, float, float],
    speed_m_s: float | None = None,
) -> Path:
    """Write ``path`` to ``target`` in the format of its suffix (module docstring)."""
    suffix = target.suffix.lower()
    if not path.waypoints:
        raise PlanError("the path has no waypoints; nothing to save")
    poses = [wp.pose() for wp in path.waypoints]
    hfov = [wp.hfov_deg for wp in path.waypoints]
    if suffix in (".yaml", ".yml"):
        text = plan_yaml(path, _plan_name(target))
    elif suffix == ".csv":
        text = waypoints_csv(poses, hfov)
    elif suffix == ".plan":
        text = json.dumps(qgc_mission(poses, home, speed_m_s, hfov), indent=2) + "\n"
    else:
        raise PlanError(f"{target.name}: suffix {suffix!r}; allowed: {', '.join(SUFFIXES)}")
    atomic_write(target, lambda p: p.write_text(text, encoding="utf-8"))
    return target


def _plan_name(target: Path) -> str:
    stem = "".join(c if c.isalnum() or c in "_-" else "_" for c in target.stem)
    return stem[:64] or "tune"


# -- loading -------------------------------------------------------------------------
def _line_of(node: yaml.Node | None, loc: tuple) -> int | None:
    """1-based line of the YAML node at ``loc`` (the deepest one found)."""
    line = None if node is None else node.start_mark.line + 1
    for key in loc:
        if isinstance(node, yaml.MappingNode):
            nxt = next((v for k, v in node.value if getattr(k, "value", None) == str(key)), None)
        elif isinstance(node, yaml.SequenceNode) and isinstance(key, int) and key < len(node.value):
            nxt = node.value[key]
        else:
            nxt = None
        if nxt is None:
            break
        node, line = nxt, nxt.start_mark.line + 1
    return line


def read_plan(file: Path) -> PlanSpec:
    """The plan in ``file``: a plan YAML of any kind, or a waypoint CSV or ``.plan``
    (read when the plan's views are made, with errors naming the line)."""
    try:
        size = file.stat().st_size
    except FileNotFoundError:
        raise PlanError(f"{file}: file not found") from None
    except OSError as err:
        raise PlanError(f"{file}: cannot read: {err}") from None
    if size > MAX_FILE_BYTES:
        raise PlanError(f"{file}: {size} bytes; allowed: at most {MAX_FILE_BYTES}")
    suffix = file.suffix.lower()
    if suffix in (".csv", ".plan"):
        return WaypointsPlan(path=str(file))
    if suffix not in (".yaml", ".yml"):
        raise PlanError(f"{file}: suffix {suffix!r}; allowed: {', '.join(SUFFIXES)}")
    try:
        text = file.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise PlanError(f"{file}: cannot read: {err}") from None
    try:
        loader = yaml.SafeLoader(text)  # one parse: the nodes (for lines) and the data
        try:
            node = loader.get_single_node()
            data: Any = None if node is None else loader.construct_document(node)
        finally:
            loader.dispose()
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"{file}: line {mark.line + 1}" if mark else str(file)
        raise PlanError(
            f"{where}: malformed YAML: {getattr(err, 'problem', None) or err}"
        ) from None
    if isinstance(data, dict) and set(data) == {"plan"}:  # a survey's {plan: ...}
        data = data["plan"]
        node = node.value[0][1] if isinstance(node, yaml.MappingNode) else node
    if not isinstance(data, dict):
        raise PlanError(
            f"{file}: line 1: expected a plan (a mapping with 'kind'), got {data!r:.40}"
        )
    try:
        plan = _PLAN.validate_python(data)
    except ValidationError as err:
        first = err.errors()[0]
        loc = tuple(p for p in first["loc"] if p not in PLAN_KINDS)
        line = _line_of(node, loc)
        tags = tuple(f"{k}." for k in PLAN_KINDS)  # the union's tag, not a field
        problems = [
            p[len(next(t for t in tags if p.startswith(t))) :] if p.startswith(tags) else p
            for p in format_errors(err, (), WaypointsPlan)
        ]
        raise PlanError(f"{file}: line {line}: {'; '.join(problems)}") from None
    if isinstance(plan, WaypointsPlan) and plan.path is not None:
        # a plan YAML's file is relative to the YAML, inside the same folder rules
        ref = Path(plan.path)
        if ref.is_absolute() or ".." in ref.parts:
            raise PlanError(
                f"{file}: line {_line_of(node, ('path',))}: path: {plan.path!r}; "
                "allowed: a file beside the plan YAML"
            )
        target = (file.parent / ref).resolve()
        if not target.is_relative_to(file.parent.resolve()):
            raise PlanError(f"{file}: path: {plan.path!r} leads outside the plan's folder")
        plan = plan.model_copy(update={"path": str(target)})
    return plan
