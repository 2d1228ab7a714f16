"""A 3D elastic frame of the whole building, to check the 2D-per-direction model.

Every column and beam of the building as an elastic 3D beam-column (gross sections,
ACI modulus, G = E / 2.4, torsion constant of a rectangle), fixed bases, and each
floor a rigid diaphragm (``rigidDiaphragm`` about a master node at the floor's centre
of mass). ``story_drifts`` applies the same lateral floor forces to this model and to
``rastergen.structure.frame2d``'s lumped 2D frame and returns both drift profiles;
the test suite requires them to agree within 10 % (the issue's condition for using one
2D frame per direction).
"""

from __future__ import annotations

from types import ModuleType
from typing import Literal

import numpy as np

from rastergen.spec.building import BuildingSpec
from rastergen.structure.frame2d import (
    build_elastic_frame,
    concrete_modulus_pa,
    floor_masses,
    frame_model,
    node_tag,
)
from rastergen.structure.opensees_env import load_opensees
from rastergen.structure.worker import in_worker


def _torsion(b: float, h: float) -> float:
    a, c = max(b, h), min(b, h)
    return a * c**3 * (1 / 3 - 0.21 * c / a * (1 - c**4 / (12 * a**4)))


def story_drifts(spec: BuildingSpec, direction: Literal["x", "y"]) -> tuple[np.ndarray, ...]:
    """Interstory drift ratios (3D, 2D) under floor forces proportional to floor mass
    times height (an inverted-triangle equivalent static load)."""
    return in_worker(_both, spec, direction)


def _forces(spec: BuildingSpec) -> np.ndarray:
    m = floor_masses(spec)
    z = np.asarray(spec.levels[1:])
    f = m * z
    return f / f.sum() * 1e5  # 100 kN of base shear, well inside the elastic range


def _both(spec: BuildingSpec, direction: str) -> tuple[np.ndarray, np.ndarray]:
    ops = load_opensees()
    ops.logFile("/dev/null", "-noEcho")
    forces = _forces(spec)
    h = np.asarray(spec.story_heights)
    u3 = _run_3d(ops, spec, direction, forces)
    u2 = _run_2d(ops, spec, direction, forces)
    return np.diff(np.r_[0, u3]) / h, np.diff(np.r_[0, u2]) / h


def _static(ops: ModuleType) -> None:
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("UmfPack")
    ops.test("NormDispIncr", 1e-10, 10)
    ops.algorithm("Linear")
    ops.integrator("LoadControl", 1.0)
    ops.analysis("Static")
    if ops.analyze(1) != 0:
        raise RuntimeError("elastic static analysis failed")


def _run_3d(ops: ModuleType, spec: BuildingSpec, direction: str, forces: np.ndarray) -> np.ndarray:
    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 6)
    x, y, z = spec.x_lines, spec.y_lines, spec.levels
    E = concrete_modulus_pa(spec.concrete.fc_mpa)
    G = E / 2.4

    def tag(i: int, j: int, s: int) -> int:
        return 1 + i + j * len(x) + s * len(x) * len(y)

    for s, zs in enumerate(z):
        for j, yj in enumerate(y):
            for i, xi in enumerate(x):
                ops.node(tag(i, j, s), float(xi), float(yj), float(zs))
                if s == 0:
                    ops.fix(tag(i, j, s), 1, 1, 1, 1, 1, 1)
    ops.geomTransf("Linear", 1, 1.0, 0.0, 0.0)  # columns: local x up, local z along +x
    ops.geomTransf("Linear", 2, 0.0, 0.0, 1.0)  # beams: local z up, Iy = vertical bending
    cx, cy = spec.column.width_x, spec.column.width_y
    bw, bd = spec.beam.width, spec.beam.depth
    e = 1
    masters = []
    for s in range(1, len(z)):
        for j in range(len(y)):
            for i in range(len(x)):
                # columns: local z = global x, local y = -global y; Iy (about global y)
                # resists sway along x, Iz (about global x) sway along y
                ops.element(
                    "elasticBeamColumn",
                    e,
                    tag(i, j, s - 1),
                    tag(i, j, s),
                    cx * cy,
                    E,
                    G,
                    _torsion(cx, cy),
                    cy * cx**3 / 12,
                    cx * cy**3 / 12,
                    1,
                )
                e += 1
        beam = (bw * bd, E, G, _torsion(bw, bd), bw * bd**3 / 12, bd * bw**3 / 12, 2)
        pairs = [(tag(i, j, s), tag(i + 1, j, s)) for j in range(len(y)) for i in range(len(x) - 1)]
        pairs += [
            (tag(i, j, s), tag(i, j + 1, s)) for i in range(len(x)) for j in range(len(y) - 1)
        ]
        for a, b in pairs:  # beams along x, then along y
            ops.element("elasticBeamColumn", e, a, b, *beam)
            e += 1
        master = 100000 + s
        ops.node(master, float(x[-1] / 2), float(y[-1] / 2), float(z[s]))
        ops.fix(master, 0, 0, 1, 1, 1, 0)
        slaves = [tag(i, j, s) for j in range(len(y)) for i in range(len(x))]
        ops.rigidDiaphragm(3, master, *slaves)
        masters.append(master)
    ops.timeSeries("Linear", 1)
    ops.pattern("Plain", 1, 1)
    dof = 1 if direction == "x" else 2
    for master, f in zip(masters, forces, strict=True):
        load = [0.0] * 6
        load[dof - 1] = float(f)
        ops.load(master, *load)
    _static(ops)
    u = np.array([ops.nodeDisp(m, dof) for m in masters])
    ops.wipe()
    return u


def _run_2d(ops: ModuleType, spec: BuildingSpec, direction: str, forces: np.ndarray) -> np.ndarray:
    model = frame_model(spec, direction)  # type: ignore[arg-type]
    build_elastic_frame(ops, model)
    ops.timeSeries("Linear", 1)
    ops.pattern("Plain", 1, 1)
    for s, f in enumerate(forces, start=1):
        ops.load(node_tag(0, s), float(f), 0.0, 0.0)
    _static(ops)
    u = np.array([ops.nodeDisp(node_tag(0, s), 1) for s in range(1, len(forces) + 1)])
    ops.wipe()
    return u
