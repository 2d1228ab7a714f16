"""The global frame of a ``BuildingSpec`` in one direction, as a 2D OpenSees model.

Every frame line parallel to the direction has the same grid, sections and story
heights, so one 2D frame carries them all: its sections are multiplied by the number
of frame lines, and each floor is a rigid diaphragm (the nodes of a level share their
horizontal displacement). Members are centre-line elements from grid line to grid
line and level to level (no rigid joint zones). Section properties are gross
rectangles (beams: web width times total depth; the slab's flange is left out).
Concrete modulus after ACI 318-14 19.2.2.1: ``E_c = 4700 sqrt(f'c)`` MPa.

Floor masses (lumped on the floor's nodes, horizontal DOF) hold the slab, the beams,
half the columns and half the perimeter infill of the stories above and below
(masonry 18 kN/m^3, openings not subtracted).

This module is the elastic core of the global analysis; the nonlinear fibre sections,
infill struts, gravity and time-history analysis build on the same geometry.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType
from typing import Literal

import numpy as np

from rastergen.spec.building import BuildingSpec
from rastergen.structure.opensees_env import load_opensees
from rastergen.structure.worker import in_worker

G = 9.80665  # m/s^2
MASONRY_UNIT_WEIGHT_KN_M3 = 18.0


@dataclass(frozen=True)
class FrameModel:
    direction: Literal["x", "y"]
    lines: np.ndarray  # column-line coordinates along the direction (m)
    levels: np.ndarray  # z of each level, 0 first (m)
    n_frames: int  # parallel frame lines this model stands for
    E: float  # Pa
    column_A: float  # m^2, one column
    column_I: float  # m^4, one column, bending in the frame's plane
    beam_A: float
    beam_I: float
    floor_mass: np.ndarray  # (stories,) kg, whole building, per floor level 1..N


def concrete_modulus_pa(fc_mpa: float) -> float:
    return 4700.0 * np.sqrt(fc_mpa) * 1e6


def frame_model(spec: BuildingSpec, direction: Literal["x", "y"]) -> FrameModel:
    col = spec.column
    if direction == "x":
        lines, n_frames = spec.x_lines, spec.bays_y + 1
        depth, width = col.width_x, col.width_y
    else:
        lines, n_frames = spec.y_lines, spec.bays_x + 1
        depth, width = col.width_y, col.width_x
    beam = spec.beam
    return FrameModel(
        direction=direction,
        lines=np.asarray(lines, float),
        levels=np.asarray(spec.levels, float),
        n_frames=n_frames,
        E=concrete_modulus_pa(spec.concrete.fc_mpa),
        column_A=width * depth,
        column_I=width * depth**3 / 12,
        beam_A=beam.width * beam.depth,
        beam_I=beam.width * beam.depth**3 / 12,
        floor_mass=floor_masses(spec),
    )


def floor_masses(spec: BuildingSpec) -> np.ndarray:
    """(stories,) kg lumped at each floor level 1..N."""
    rho_c = spec.concrete.unit_weight_kn_m3 * 1e3 / G
    rho_m = MASONRY_UNIT_WEIGHT_KN_M3 * 1e3 / G
    c, b = spec.column, spec.beam
    plan_x = spec.x_lines[-1] + c.width_x
    plan_y = spec.y_lines[-1] + c.width_y
    slab = plan_x * plan_y * spec.slab_thickness * rho_c
    drop = b.depth - spec.slab_thickness
    beam_len = (spec.bays_y + 1) * (spec.x_lines[-1] - spec.bays_x * c.width_x) + (
        spec.bays_x + 1
    ) * (spec.y_lines[-1] - spec.bays_y * c.width_y)
    beams = beam_len * b.width * drop * rho_c
    n_cols = (spec.bays_x + 1) * (spec.bays_y + 1)
    perimeter = 2 * (spec.x_lines[-1] + spec.y_lines[-1])
    story = np.zeros(spec.stories)  # column and infill mass of each story
    for s, h in enumerate(spec.story_heights):
        cols = n_cols * c.width_x * c.width_y * h * rho_c
        walls = perimeter * (h - b.depth) * spec.infill.thickness * rho_m
        story[s] = cols + walls
    above = np.append(story[1:], 0.0)
    return slab + beams + story / 2 + above / 2


@dataclass(frozen=True)
class ElasticResult:
    periods: np.ndarray  # (n_modes,) s
    shapes: np.ndarray  # (n_modes, stories) floor displacements, max |.| = 1
    stiffness: np.ndarray  # (stories,) N/m, story shear over interstory drift, uniform push


def analyse_elastic(model: FrameModel, n_modes: int = 3) -> ElasticResult:
    """Modal periods and shapes, and story stiffness under a uniform lateral push.

    Runs in a fresh worker process (``rastergen.structure.worker``).
    """
    return in_worker(_analyse_elastic, model, n_modes)


def _analyse_elastic(model: FrameModel, n_modes: int) -> ElasticResult:
    ops = load_opensees()
    stories = len(model.levels) - 1
    n_modes = min(n_modes, stories)
    build_elastic_frame(ops, model)
    eig = ops.eigen("-fullGenLapack", n_modes) if stories < 2 else ops.eigen(n_modes)
    periods = 2 * np.pi / np.sqrt(np.asarray(eig, float))
    shapes = np.array(
        [
            [ops.nodeEigenvector(node_tag(0, s), m + 1, 1) for s in range(1, stories + 1)]
            for m in range(n_modes)
        ]
    )
    shapes /= np.abs(shapes).max(axis=1, keepdims=True)
    stiffness = _push(ops, model, stories)
    ops.wipe()
    return ElasticResult(periods, shapes, stiffness)


def node_tag(i: int, s: int) -> int:
    return 1000 * (s + 1) + i + 1


def new_frame_domain(ops: ModuleType, m: FrameModel) -> None:
    """A fresh 2D domain with the frame's nodes, bases fixed (shared by every model)."""
    ops.wipe()
    ops.model("basic", "-ndm", 2, "-ndf", 3)
    for s, z in enumerate(m.levels):
        for i, x in enumerate(m.lines):
            ops.node(node_tag(i, s), float(x), float(z))
            if s == 0:
                ops.fix(node_tag(i, s), 1, 1, 1)


def build_elastic_frame(ops: ModuleType, m: FrameModel) -> None:
    new_frame_domain(ops, m)
    n_lines, stories = len(m.lines), len(m.levels) - 1
    ops.geomTransf("Linear", 1)
    e = 1
    k = m.n_frames
    for s in range(1, stories + 1):
        for i in range(n_lines):
            ops.element(
                "elasticBeamColumn",
                e,
                node_tag(i, s - 1),
                node_tag(i, s),
                m.column_A * k,
                m.E,
                m.column_I * k,
                1,
            )
            e += 1
        for i in range(n_lines - 1):
            ops.element(
                "elasticBeamColumn",
                e,
                node_tag(i, s),
                node_tag(i + 1, s),
                m.beam_A * k,
                m.E,
                m.beam_I * k,
                1,
            )
            e += 1
        share = m.floor_mass[s - 1] / n_lines
        for i in range(n_lines):
            ops.mass(node_tag(i, s), share, 1e-9 * share, 1e-9 * share)
            if i > 0:  # rigid diaphragm: one horizontal displacement per floor
                ops.equalDOF(node_tag(0, s), node_tag(i, s), 1)


def _push(ops: ModuleType, m: FrameModel, stories: int) -> np.ndarray:
    """Uniform unit load at every floor: story stiffness = story shear / story drift."""
    ops.timeSeries("Linear", 1)
    ops.pattern("Plain", 1, 1)
    for s in range(1, stories + 1):
        ops.load(node_tag(0, s), 1.0, 0.0, 0.0)
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("BandGeneral")
    ops.algorithm("Linear")
    ops.integrator("LoadControl", 1.0)
    ops.analysis("Static")
    ops.analyze(1)
    u = np.array([0.0] + [ops.nodeDisp(node_tag(0, s), 1) for s in range(1, stories + 1)])
    shear = np.arange(stories, 0, -1, dtype=float)  # unit loads above each story
    return shear / np.diff(u)
