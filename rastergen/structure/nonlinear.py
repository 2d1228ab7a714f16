"""Nonlinear global time history: fibre-section frame with infill struts, per direction.

The frame geometry and masses are those of ``rastergen.structure.frame2d`` (one 2D
frame standing for every parallel frame line, rigid floors). Here the members are
force-based beam-columns (5 Lobatto points) with fibre sections built with
``patch``/``layer``:

* confined core: Concrete01 with the paper's Table 2 (f'c 41.36 MPa at 0.004, f'cu
  34.4 MPa at 0.015), from the spec's ``concrete``;
* unconfined cover: Concrete01, f'c / 1.3 at 0.002, crushed (0.2 f'c) at 0.005 (an
  assumption: the paper gives only the confined curve);
* rebar: Steel01 (f_y, E_s, 1 % hardening), longitudinal area from Eqs. 4-5
  (``rastergen.structure.sections``), half in each face.

Infill: the perimeter frames of the direction carry masonry infill, modelled as two
compression-only diagonal struts per panel (Concrete01 without tension: f_m 6 MPa at
0.002, so E_m about 6 GPa). Strut width after Mainstone (FEMA 356 eq. 7-14),
``a = 0.175 (lambda_1 h_col)^-0.4 r_inf``, reduced for the panel's opening by
Al-Chaar's factor ``1 - 2 a_o^0.54 + a_o^1.14`` (a_o = opening / panel area).

Loading: gravity (floor masses times g, on the floor's nodes) in ten load-controlled
steps, held; then the ground motion along the frame (UniformExcitation), Newmark
average acceleration, Rayleigh damping (5 % on modes 1 and 3, or 1 and 2 for two-story
frames). Each step: Newton, then KrylovNewton, then NewtonLineSearch, then the step
halved (up to 4 times); a step that still fails ends the analysis with a flag and the
results up to the last converged step.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType
from typing import Literal

import numpy as np

from rastergen.spec.building import BuildingSpec, Facade
from rastergen.structure.frame2d import FrameModel, G, frame_model, new_frame_domain, node_tag
from rastergen.structure.ground_motion import GroundMotion
from rastergen.structure.opensees_env import load_opensees
from rastergen.structure.sections import reinforce
from rastergen.structure.worker import AnalysisTimeout, in_worker

MASONRY_FM_MPA = 6.0
MASONRY_E_MPA = 5000.0
DAMPING = 0.05


@dataclass(frozen=True)
class Strut:
    story: int  # 1-based
    bay: int  # between column lines bay and bay + 1
    area: float  # m^2, one strut (all infilled frames of the direction lumped)


@dataclass(frozen=True)
class NonlinearModel:
    frame: FrameModel
    heights: tuple[float, ...]
    column: tuple[float, float]  # (depth in plane, width)
    beam: tuple[float, float]
    cover: float
    fc_mpa: float
    fcu_mpa: float
    eps_c0: float
    eps_cu: float
    fy_mpa: float
    es_mpa: float
    struts: tuple[Strut, ...]


@dataclass(frozen=True)
class TimeHistory:
    periods: np.ndarray  # (3,) s, of the nonlinear model at rest under gravity
    time: np.ndarray  # (T,) s
    drift: np.ndarray  # (T, stories) interstory drift ratio
    peak_drift: np.ndarray  # (stories,) max |drift|
    converged: bool
    message: str


def strut_areas(spec: BuildingSpec, direction: Literal["x", "y"]) -> tuple[Strut, ...]:
    """Equivalent struts of the infilled perimeter frames along ``direction``."""
    facades: tuple[Facade, Facade] = ("south", "north") if direction == "x" else ("west", "east")
    col_depth = spec.column.width_x if direction == "x" else spec.column.width_y
    col_width = spec.column.width_y if direction == "x" else spec.column.width_x
    e_fe = 4700 * np.sqrt(spec.concrete.fc_mpa)
    i_col = col_width * col_depth**3 / 12
    t = spec.infill.thickness
    struts = []
    for story in range(1, spec.stories + 1):
        h_col = spec.story_heights[story - 1]
        h_inf = spec.clear_height(story)
        for bay in range(spec.facade_bays(facades[0])):
            l_inf = spec.clear_span(facades[0], bay)
            theta = np.arctan2(h_inf, l_inf)
            lam = (MASONRY_E_MPA * t * np.sin(2 * theta) / (4 * e_fe * i_col * h_inf)) ** 0.25
            width = 0.175 * (lam * h_col) ** -0.4 * np.hypot(h_inf, l_inf)
            area = 0.0
            for facade in facades:  # both facades number bays in grid order
                _, op = spec.opening_at(facade, story, bay)
                ratio = 0.0 if op.kind == "none" else op.width * op.height / (l_inf * h_inf)
                reduction = max(0.0, 1 - 2 * ratio**0.54 + ratio**1.14)
                area += width * t * reduction
            struts.append(Strut(story, bay, area))
    return tuple(struts)


def nonlinear_model(
    spec: BuildingSpec, direction: Literal["x", "y"], infill: bool = True
) -> NonlinearModel:
    col = spec.column
    depth, width = (col.width_x, col.width_y) if direction == "x" else (col.width_y, col.width_x)
    c = spec.concrete
    return NonlinearModel(
        frame=frame_model(spec, direction),
        heights=tuple(spec.story_heights),
        column=(depth, width),
        beam=(spec.beam.depth, spec.beam.width),
        cover=spec.cover,
        fc_mpa=c.fc_mpa,
        fcu_mpa=c.fcu_mpa,
        eps_c0=c.eps_c0,
        eps_cu=c.eps_cu,
        fy_mpa=spec.steel.fy_mpa,
        es_mpa=spec.steel.es_mpa,
        struts=strut_areas(spec, direction) if infill else (),
    )


def run_time_history(
    model: NonlinearModel,
    motion: GroundMotion,
    max_steps: int | None = None,
    timeout_s: float | None = 1800.0,
) -> TimeHistory:
    """The time history in a fresh worker process with a time limit; a run that hits
    the limit comes back flagged, with no results, instead of raising."""
    try:
        return in_worker(_time_history, model, motion, max_steps, timeout_s=timeout_s)
    except AnalysisTimeout as err:
        stories = len(model.frame.levels) - 1
        return TimeHistory(
            np.zeros(min(3, stories)),
            np.zeros(0),
            np.zeros((0, stories)),
            np.zeros(stories),
            False,
            str(err),
        )


# -- in the worker --------------------------------------------------------------------

_CONF, _COVER, _STEEL, _MASONRY = 1, 2, 3, 4


def _materials(ops: ModuleType, m: NonlinearModel) -> None:
    mpa = 1e6
    ops.uniaxialMaterial(
        "Concrete01", _CONF, -m.fc_mpa * mpa, -m.eps_c0, -m.fcu_mpa * mpa, -m.eps_cu
    )
    fcu = m.fc_mpa / 1.3
    ops.uniaxialMaterial("Concrete01", _COVER, -fcu * mpa, -0.002, -0.2 * fcu * mpa, -0.005)
    ops.uniaxialMaterial("Steel01", _STEEL, m.fy_mpa * mpa, m.es_mpa * mpa, 0.01)
    ops.uniaxialMaterial(
        "Concrete01", _MASONRY, -MASONRY_FM_MPA * mpa, -0.002, -0.2 * MASONRY_FM_MPA * mpa, -0.006
    )


def _fiber_section(
    ops: ModuleType, tag: int, depth: float, width: float, m: NonlinearModel, scale: int
) -> None:
    """Fibre section, y along the depth; areas times ``scale`` (lumped frame lines)."""
    r = reinforce(depth, width, m.cover, m.fc_mpa, m.fy_mpa)
    y, z, c = depth / 2, width * scale / 2, m.cover
    ops.section("Fiber", tag)
    ops.patch("rect", _CONF, 10, 1, -y + c, -z + c * scale, y - c, z - c * scale)
    ops.patch("rect", _COVER, 2, 1, -y, -z, -y + c, z)
    ops.patch("rect", _COVER, 2, 1, y - c, -z, y, z)
    ops.patch("rect", _COVER, 10, 1, -y + c, -z, y - c, -z + c * scale)
    ops.patch("rect", _COVER, 10, 1, -y + c, z - c * scale, y - c, z)
    bar = r.area_per_face * scale / 3
    ops.layer("straight", _STEEL, 3, bar, y - c, z - c, y - c, -z + c)
    ops.layer("straight", _STEEL, 3, bar, -y + c, z - c, -y + c, -z + c)


def _build(ops: ModuleType, m: NonlinearModel) -> None:
    f = m.frame
    new_frame_domain(ops, f)
    n_lines, stories = len(f.lines), len(f.levels) - 1
    _materials(ops, m)
    _fiber_section(ops, 1, *m.column, m, f.n_frames)
    _fiber_section(ops, 2, *m.beam, m, f.n_frames)
    ops.geomTransf("PDelta", 1)
    ops.geomTransf("Linear", 2)
    ops.beamIntegration("Lobatto", 1, 1, 5)
    ops.beamIntegration("Lobatto", 2, 2, 5)
    e = 1
    for s in range(1, stories + 1):
        for i in range(n_lines):
            ops.element("forceBeamColumn", e, node_tag(i, s - 1), node_tag(i, s), 1, 1)
            e += 1
        for i in range(n_lines - 1):
            ops.element("forceBeamColumn", e, node_tag(i, s), node_tag(i + 1, s), 2, 2)
            e += 1
        share = f.floor_mass[s - 1] / n_lines
        for i in range(n_lines):
            ops.mass(node_tag(i, s), share, share, 1e-6 * share)
            if i > 0:
                ops.equalDOF(node_tag(0, s), node_tag(i, s), 1)
    for st in m.struts:
        if st.area <= 0:
            continue
        a, b = st.bay, st.bay + 1
        ops.element("Truss", e, node_tag(a, st.story - 1), node_tag(b, st.story), st.area, _MASONRY)
        ops.element(
            "Truss", e + 1, node_tag(b, st.story - 1), node_tag(a, st.story), st.area, _MASONRY
        )
        e += 2


def _analysis(ops: ModuleType, kind: str) -> None:
    ops.wipeAnalysis()
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("UmfPack")
    ops.test("NormDispIncr", 1e-6, 25)
    ops.algorithm("Newton")
    if kind == "static":
        ops.integrator("LoadControl", 0.1)
        ops.analysis("Static")
    else:
        ops.integrator("Newmark", 0.5, 0.25)
        ops.analysis("Transient")


def _gravity(ops: ModuleType, m: NonlinearModel) -> None:
    f = m.frame
    n_lines = len(f.lines)
    ops.timeSeries("Linear", 1)
    ops.pattern("Plain", 1, 1)
    for s in range(1, len(f.levels)):
        for i in range(n_lines):
            ops.load(node_tag(i, s), 0.0, -f.floor_mass[s - 1] * G / n_lines, 0.0)
    _analysis(ops, "static")
    if ops.analyze(10) != 0:
        raise RuntimeError("gravity analysis did not converge")
    ops.loadConst("-time", 0.0)


def _step(ops: ModuleType, dt: float) -> bool:
    for algo in (("Newton",), ("KrylovNewton",), ("NewtonLineSearch", 0.8)):
        ops.algorithm(*algo)
        if ops.analyze(1, dt) == 0:
            ops.algorithm("Newton")
            return True
    for k in range(1, 5):  # halve the step
        sub = dt / 2**k
        if all(ops.analyze(1, sub) == 0 for _ in range(2**k)):
            ops.algorithm("Newton")
            return True
    return False


def _time_history(m: NonlinearModel, motion: GroundMotion, max_steps: int | None) -> TimeHistory:
    ops = load_opensees()
    ops.logFile("/dev/null", "-noEcho")
    _build(ops, m)
    _gravity(ops, m)
    stories = len(m.frame.levels) - 1
    n_modes = min(3, stories)
    lam = np.asarray(
        ops.eigen("-fullGenLapack", n_modes) if stories < 3 else ops.eigen(n_modes), float
    )
    omega = np.sqrt(lam)
    periods = 2 * np.pi / omega
    wi, wj = omega[0], omega[min(2, n_modes - 1)] if n_modes > 1 else omega[0] * 3
    alpha_m = DAMPING * 2 * wi * wj / (wi + wj)
    beta_k = DAMPING * 2 / (wi + wj)
    ops.rayleigh(alpha_m, 0.0, beta_k, 0.0)
    accel = motion.accel_g * G
    ops.timeSeries("Path", 2, "-dt", motion.dt, "-values", *accel.tolist())
    ops.pattern("UniformExcitation", 2, 1, "-accel", 2)
    _analysis(ops, "transient")
    n = len(accel) if max_steps is None else min(len(accel), max_steps)
    h = np.asarray(m.heights)
    drift = np.zeros((n, stories))
    time = np.arange(n) * motion.dt
    converged, message = True, "converged"
    for k in range(1, n):
        if not _step(ops, motion.dt):
            converged = False
            message = f"no convergence at t = {k * motion.dt:.3f} s; results up to the last step"
            drift, time = drift[:k], time[:k]
            break
        u = np.array([0.0] + [ops.nodeDisp(node_tag(0, s), 1) for s in range(1, stories + 1)])
        drift[k] = np.diff(u) / h
    ops.wipe()
    return TimeHistory(periods, time, drift, np.abs(drift).max(axis=0), converged, message)
