"""Fixtures on the inspected building: downpipes and facade cables (hard negatives).

Crack detectors raise most of their false alarms on long thin edges that are not
cracks: downpipes and their brackets, cables stapled along a facade. The building
carries some of each, labelled as what they are (scene class ``fixture`` for pipes,
their brackets, rainwater heads and junction boxes; ``cable`` for the cables), never
as a component (component class 0) and never as damage (no damage map, state 0).

* Downpipes run at a column line (a building corner or between two bays), a few
  centimetres off the column face, from a rainwater head under the roof edge (or the
  parapet's top) down to a shoe above the ground, held by a bracket per story.
* A cable run follows one slab edge of a facade, held by clips every
  ``cable_clip_spacing`` and sagging a little between them; at the end away from any
  downpipe it drops down the corner column to a junction box.

Where they go is drawn from the building's ``fixtures`` stream; a fixture whose box
would meet a window, door, balcony or railing (or another fixture) is left out, so
none covers an opening. Column lines next to a balcony and slab edges that carry a
balcony are never candidates.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np

from rastergen.core.colour import hex_to_linear_rgba
from rastergen.core.primitives import Geometry, box, cylinder, tube
from rastergen.core.scene import Material, SceneMesh
from rastergen.geometry import Building
from rastergen.labels import ComponentClass, SceneClass
from rastergen.spec.building import BuildingSpec

FIRST_FIXTURE_ID = 20000  # between the building's components and the city (30000 up)
GAP = 0.04  # m: a downpipe's back off the column face (its brackets bridge it)
_UP = np.array([0.0, 0.0, 1.0])
_KEEP_CLEAR = (
    ComponentClass.WINDOW_PANE,
    ComponentClass.WINDOW_FRAME,
    ComponentClass.DOOR,
    ComponentClass.BALCONY,
    ComponentClass.RAILING,
)


@dataclass(frozen=True)
class _Facade:
    """A facade's frame: ``origin`` at its first grid line (seen from outside, left),
    ``u`` to the right, ``out`` outward; grid lines at ``lines`` along ``u``; the
    column and slab faces lie ``face`` outward of the grid line."""

    name: str
    origin: np.ndarray
    u: np.ndarray
    out: np.ndarray
    lines: np.ndarray
    face: float

    def at(self, along: float, out: float, z: float) -> np.ndarray:
        return self.origin + along * self.u + out * self.out + z * _UP


def _facades(spec: BuildingSpec) -> list[_Facade]:
    x, y = spec.x_lines, spec.y_lines
    fx, fy = spec.column.width_x / 2, spec.column.width_y / 2
    rows = (
        ("south", (x[0], y[0]), (1, 0), (0, -1), x, fy),
        ("east", (x[-1], y[0]), (0, 1), (1, 0), y, fx),
        ("north", (x[-1], y[-1]), (-1, 0), (0, 1), x[-1] - x[::-1], fy),
        ("west", (x[0], y[-1]), (0, -1), (-1, 0), y[-1] - y[::-1], fx),
    )
    return [
        _Facade(n, np.array([*o, 0.0]), np.array([*u, 0.0]), np.array([*d, 0.0]), lines, face)
        for n, o, u, d, lines, face in rows
    ]


@dataclass
class _Placer:
    """Boxes that fixtures must keep clear of, and the fixtures placed so far."""

    keep_clear: np.ndarray  # (N, 2, 3)
    placed: list[np.ndarray] = field(default_factory=list)

    def free(self, parts: Sequence[Geometry], margin: float = 0.02) -> bool:
        """Whether the box of every part keeps ``margin`` clear of every box held."""
        boxes = np.concatenate([self.keep_clear, np.array(self.placed).reshape(-1, 2, 3)])
        for v, _, _ in parts:
            lo, hi = v.min(axis=0) - margin, v.max(axis=0) + margin
            if np.all((boxes[:, 0] < hi) & (boxes[:, 1] > lo), axis=1).any():
                return False
        return True

    def take(self, parts: Sequence[Geometry]) -> None:
        self.placed += [np.stack([v.min(axis=0), v.max(axis=0)]) for v, _, _ in parts]


def _join(parts: Sequence[Geometry]) -> tuple[np.ndarray, ...]:
    vs, ns, fs, size = [], [], [], 0
    for v, n, f in parts:
        vs.append(v)
        ns.append(n)
        fs.append(np.asarray(f) + size)
        size += len(v)
    return np.concatenate(vs), np.concatenate(ns), np.concatenate(fs)


def _balcony_lines(spec: BuildingSpec, fac: _Facade) -> set[int]:
    """Grid lines (seen from outside) of ``fac`` that bound a balcony's bay."""
    out: set[int] = set()
    n = spec.facade_bays(fac.name)  # type: ignore[arg-type]
    for bal in spec.balconies:
        if bal.facade != fac.name:
            continue
        for bay in spec.balcony_bays(bal):
            k = bay if fac.name in ("south", "east") else n - 1 - bay
            out |= {k, k + 1}
    return out


def _roof_top(spec: BuildingSpec) -> float:
    top = float(spec.levels[-1])
    return top + spec.parapet.height if spec.parapet.enabled else top


def _downpipe(spec: BuildingSpec, fac: _Facade, along: float) -> Sequence[Geometry]:
    """A pipe with its rainwater head, brackets (one per story) and shoe."""
    f = spec.fixtures
    r = f.downpipe_diameter / 2
    out = fac.face + GAP + r
    top = _roof_top(spec) - 0.12
    parts = [cylinder(fac.at(along, out, 0.3), fac.at(along, out, top - 0.25), r, sides=8)]
    head = [
        fac.at(along - 2 * r, fac.face + 0.005, top - 0.3),
        fac.at(along + 2 * r, out + 1.5 * r, top),
    ]
    parts.append(box(np.min(head, axis=0), np.max(head, axis=0)))
    # the shoe turns the pipe away from the wall just above the ground
    parts.append(cylinder(fac.at(along, out, 0.34), fac.at(along, out + 0.12, 0.1), r, sides=8))
    levels = spec.levels
    for s in range(spec.stories):
        z = float(levels[s] + 0.55 * (levels[s + 1] - levels[s]))
        clamp = [
            fac.at(along - r - 0.012, fac.face, z - 0.02),
            fac.at(along + r + 0.012, out + r + 0.008, z + 0.02),
        ]
        parts.append(box(np.min(clamp, axis=0), np.max(clamp, axis=0)))
    return parts


def _cable_run(spec: BuildingSpec, fac: _Facade, level: int, a0: float, a1: float):
    """(cable parts, clip parts) of a run along the slab edge at ``level`` from
    ``a0`` to ``a1`` along the facade: spans sagging between clips."""
    f = spec.fixtures
    r = f.cable_diameter / 2
    z = float(spec.levels[level]) - spec.slab_thickness / 2
    out = fac.face + r + 0.002
    n = max(1, round((a1 - a0) / f.cable_clip_spacing))
    clips = np.linspace(a0, a1, n + 1)
    cable, held = [], []
    t = np.linspace(0.0, 1.0, 7)
    for p, q in pairwise(clips):
        pts = np.stack([fac.at(p + (q - p) * s, out, z - 4 * f.cable_sag * s * (1 - s)) for s in t])
        cable.append(tube(pts, r, sides=4))
    for a in clips:
        c = [
            fac.at(a - 0.008, fac.face, z - r - 0.004),
            fac.at(a + 0.008, out + r + 0.003, z + r + 0.004),
        ]
        held.append(box(np.min(c, axis=0), np.max(c, axis=0)))
    return cable, held


def _mesh(name, parts, material, cls: SceneClass, iid: int) -> SceneMesh:
    v, n, f = _join(parts)
    return SceneMesh(
        name=name,
        vertices=v.astype(np.float32),
        normals=n.astype(np.float32),
        uvs=np.zeros((len(v), 2), np.float32),
        faces=f.astype(np.uint32),
        material=material,
        instance_id=iid,
        scene_class=int(cls),
    )


def fixtures(building: Building, rng: np.random.Generator) -> list[SceneMesh]:
    """The downpipes and facade cables of ``building`` (see the module docstring),
    drawn from ``rng``: same building and rng state, same arrays."""
    spec, f = building.spec, building.spec.fixtures
    clear = [c.mesh.vertices for c in building.components if c.cls in _KEEP_CLEAR]
    placer = _Placer(np.array([[v.min(axis=0), v.max(axis=0)] for v in clear]).reshape(-1, 2, 3))
    pipe_mat = Material("fixture_downpipe", hex_to_linear_rgba(f.downpipe_colour), 0.45, 0.6)
    cable_mat = Material("fixture_cable", hex_to_linear_rgba(f.cable_colour), 0.6)
    box_mat = Material("fixture_box", (0.55, 0.55, 0.53, 1.0), 0.6)
    facades = _facades(spec)
    meshes: list[SceneMesh] = []
    iid = FIRST_FIXTURE_ID
    piped: set[tuple[str, int]] = set()
    lines = [(fac, k) for fac in facades for k in range(len(fac.lines))]
    for j in rng.permutation(len(lines)):
        if len(piped) >= f.downpipes:
            break
        fac, k = lines[j]
        if k in _balcony_lines(spec, fac):
            continue
        parts = _downpipe(spec, fac, float(fac.lines[k]))
        if not placer.free(parts):
            continue
        placer.take(parts)
        meshes.append(
            _mesh(f"fixture/downpipe/{fac.name}/{k}", parts, pipe_mat, SceneClass.FIXTURE, iid)
        )
        piped.add((fac.name, k))
        iid += 1
    runs = [(fac, level) for fac in facades for level in range(1, spec.stories + 1)]
    done = 0
    for j in rng.permutation(len(runs)):
        if done >= f.cables:
            break
        fac, level = runs[j]
        if any(b.facade == fac.name and level + 1 in b.stories for b in spec.balconies):
            continue  # a balcony slab stands on this slab edge
        half = spec.column_width_along(fac.name) / 2
        a0, a1 = -half + 0.08, float(fac.lines[-1]) + half - 0.08
        cable, clips = _cable_run(spec, fac, level, a0, a1)
        if not placer.free(cable + clips, margin=0.005):
            continue
        # at the end without a downpipe, the cable drops to a junction box
        end = len(fac.lines) - 1
        corner, a = (0, a0 + 0.05) if (fac.name, 0) not in piped else (end, a1 - 0.05)
        z = float(spec.levels[level]) - spec.slab_thickness / 2
        r = f.cable_diameter / 2
        drop = [
            tube(
                np.stack(
                    [fac.at(a, fac.face + r + 0.002, z), fac.at(a, fac.face + r + 0.002, 1.9)]
                ),
                r,
                sides=4,
            )
        ]
        jb = [fac.at(a - 0.09, fac.face, 1.55), fac.at(a + 0.09, fac.face + 0.09, 1.85)]
        jbox = [box(np.min(jb, axis=0), np.max(jb, axis=0))]
        with_drop = (fac.name, corner) not in piped and placer.free(drop + jbox)
        placer.take(cable + clips)
        if with_drop:
            cable += drop
            placer.take(drop + jbox)
            meshes.append(
                _mesh(f"fixture/box/{fac.name}/{level}", jbox, box_mat, SceneClass.FIXTURE, iid)
            )
            iid += 1
        meshes.append(
            _mesh(
                f"fixture/cable/{fac.name}/{level}", cable + clips, cable_mat, SceneClass.CABLE, iid
            )
        )
        iid += 1
        done += 1
    return meshes
