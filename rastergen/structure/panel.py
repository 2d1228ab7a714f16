"""Local component analysis: an infill panel with its confining columns and beam.

The paper ran these in Abaqus (concrete damaged plasticity); here they run in
OpenSeesPy, in the wall's own panel frame (``rastergen.geometry`` ``Component.panel``:
``a`` along the facade seen from outside, ``b`` up, origin at the bottom-left corner of
the clear infill), so that a point of the FE mesh is the same point of the wall's
damage textures. The model:

* domain: the clear infill ``[0, W] x [0, H]`` with its opening cut out, the two
  confining columns ``[-c, 0]`` and ``[W, W + c]`` and the beam ``[H, H + d]`` above
  (``c`` the column width along the facade, ``d`` the beam's total depth);
* 4-node ``quad`` elements in plane stress on a structured grid aligned with every
  edge (``mesh_m`` the target element size); thickness = wall thickness in the infill,
  the members' widths in the frame;
* materials: ``ASDConcrete3D`` wrapped for plane stress, with explicit tension and
  compression laws whose softening is regularised by fracture energy over the element
  size (crack band): frame concrete after the paper's Table 2 (peak f'c at eps_c0,
  f'cu at eps_cu), tensile strength 0.33 sqrt(f'c) MPa (ACI), G_f 100 N/m; masonry E
  5 GPa, f_m 6 MPa, f_t 0.3 MPa (weaker in tension than concrete, as the paper
  requires), G_f 20 N/m (``shared/reference/opensees-notes.md``);
* rebar: ``Truss`` elements with Steel01 on mesh lines at the bar positions
  (longitudinal bars of both column faces and both beam faces, areas from Eqs. 4-5);
* boundary and load: bottom edge fixed; the top edge's nodes share their horizontal
  displacement, pushed monotonically (``LoadControl`` on an imposed ``sp``, IMPL-EX
  integration) to the largest drift; the fields are recorded as the push passes
  each damage-state drift (0.125, 0.25, 0.82, 1.5 % by default).

Fields per element (averaged over its 4 Gauss points): tension damage d+, compression
damage d-, and tensile equivalent plastic strain, resampled onto a grid over the clear
infill (the wall's panel frame).
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from types import ModuleType

import numpy as np
import numpy.typing as npt

from rastergen.spec.building import BuildingSpec, Facade
from rastergen.structure.opensees_env import load_opensees
from rastergen.structure.sections import reinforce
from rastergen.structure.worker import AnalysisTimeout, in_worker

DRIFTS = (0.00125, 0.0025, 0.0082, 0.015)


@dataclass(frozen=True)
class PanelSpec:
    """Everything a panel result depends on (SI units: m, Pa)."""

    width: float  # clear span W
    height: float  # clear height H
    column_width: float  # along the facade
    column_thickness: float  # perpendicular to the facade
    beam_depth: float
    beam_width: float
    wall_thickness: float
    opening: tuple[float, float, float, float] | None  # a0, b0, a1, b1 in the panel frame
    cover: float
    fc: float
    fcu: float
    eps_c0: float
    eps_cu: float
    fy: float
    es: float
    column_bar_area: float  # per column face
    beam_bar_area: float  # per beam face
    mesh_m: float = 0.1
    drifts: tuple[float, ...] = DRIFTS
    step_m: float = 2e-4  # imposed top displacement per step
    masonry: tuple[float, float, float, float] = (5e9, 6e6, 0.3e6, 20.0)  # E, fm, ft, Gf

    def __post_init__(self) -> None:
        for name in (
            "width",
            "height",
            "column_width",
            "column_thickness",
            "beam_depth",
            "beam_width",
            "wall_thickness",
            "cover",
            "mesh_m",
            "step_m",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"panel {name}: {getattr(self, name)}; allowed: > 0")
        if not self.drifts or min(self.drifts) <= 0:
            raise ValueError(f"panel drifts: {self.drifts}; allowed: positive drift ratios")

    @property
    def story_height(self) -> float:
        return self.height + self.beam_depth


@dataclass(frozen=True)
class PanelFields:
    drifts: tuple[float, ...]  # the drift levels reached, in order
    tension_damage: np.ndarray  # (levels, ny, nx) float32 in [0, 1], over the clear infill
    compression_damage: np.ndarray
    plastic_strain: np.ndarray  # tensile equivalent plastic strain
    converged: bool = True
    message: str = "converged"
    elements: int = 0
    seconds: float = 0.0
    # the confining members' end-region fields, same layout (levels, 3 fields, ny, nx) in
    # the panel frame: "column_left" a in [-c, 0], "column_right" [W, W + c], both over
    # b in [0, H + d]; "beam" a in [-c, W + c], b in [H, H + d]; fields d+, d-, eps_p
    members: dict[str, np.ndarray] = field(default_factory=dict)

    def at_drift(self, drift: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(d+, d-, eps_p) over the infill at any drift (``fields_at_drift``)."""
        stack = (self.tension_damage, self.compression_damage, self.plastic_strain)
        d_plus, d_minus, eps_p = fields_at_drift(self.drifts, stack, drift)
        return d_plus, d_minus, eps_p


def fields_at_drift(
    levels: npt.ArrayLike, stack: Sequence[np.ndarray], drift: float
) -> tuple[np.ndarray, ...]:
    """Fields recorded at drift ``levels`` (each of ``stack``: (levels, ...)) at any drift:
    linear between the analysed levels, from zero below the first, held beyond the last."""
    levels = np.asarray(levels)
    if len(levels) == 0:
        return tuple(np.zeros(f.shape[1:], np.float32) for f in stack)
    if drift <= levels[0]:
        w = max(drift, 0.0) / levels[0]
        return tuple((f[0] * w).astype(np.float32) for f in stack)
    k = int(np.searchsorted(levels, drift)) - 1
    if k >= len(levels) - 1:
        return tuple(f[-1] for f in stack)
    t = (drift - levels[k]) / (levels[k + 1] - levels[k])
    return tuple(((1 - t) * f[k] + t * f[k + 1]).astype(np.float32) for f in stack)


def panel_spec(
    spec: BuildingSpec, facade: Facade, story: int, bay: int, mesh_m: float = 0.1
) -> PanelSpec:
    """The FE panel of one wall: the same numbers the geometry used for that wall."""
    _, op = spec.opening_at(facade, story, bay)
    width, height = spec.clear_span(facade, bay), spec.clear_height(story)
    opening = None
    if op.kind != "none":
        centre = width / 2 + op.offset
        opening = (centre - op.width / 2, op.sill, centre + op.width / 2, op.sill + op.height)
    along_x = facade in ("south", "north")
    cw = spec.column.width_x if along_x else spec.column.width_y
    ct = spec.column.width_y if along_x else spec.column.width_x
    c, b = spec.concrete, spec.beam
    col = reinforce(cw, ct, spec.cover, c.fc_mpa, spec.steel.fy_mpa)
    beam = reinforce(b.depth, b.width, spec.cover, c.fc_mpa, spec.steel.fy_mpa)
    return PanelSpec(
        width=width,
        height=height,
        column_width=cw,
        column_thickness=ct,
        beam_depth=b.depth,
        beam_width=b.width,
        wall_thickness=spec.infill.thickness,
        opening=opening,
        cover=spec.cover,
        fc=c.fc_mpa * 1e6,
        fcu=c.fcu_mpa * 1e6,
        eps_c0=c.eps_c0,
        eps_cu=c.eps_cu,
        fy=spec.steel.fy_mpa * 1e6,
        es=spec.steel.es_mpa * 1e6,
        column_bar_area=col.area_per_face,
        beam_bar_area=beam.area_per_face,
        mesh_m=mesh_m,
    )


def analyse_panel(
    p: PanelSpec, grid: tuple[int, int] = (128, 128), timeout_s: float = 600.0
) -> PanelFields:
    """Run the panel in a fresh worker process with a time limit; never raises for a
    failed analysis: the result is flagged and holds the drift levels it reached."""
    try:
        return in_worker(_run_panel, p, grid, timeout_s=timeout_s)
    except AnalysisTimeout as err:
        return _empty(grid, str(err))
    except Exception as err:  # a crashed worker: report, never propagate
        return _empty(grid, f"{type(err).__name__}: {err}")


def _empty(grid: tuple[int, int], message: str) -> PanelFields:
    z = np.zeros((0, grid[1], grid[0]), np.float32)
    return PanelFields((), z, z, z, converged=False, message=message)


# -- in the worker ---------------------------------------------------------------------


def _lines(breaks: list[float], size: float) -> np.ndarray:
    """Grid lines through every break, no cell wider than ``size``."""
    breaks = sorted(set(round(b, 9) for b in breaks))
    out = [breaks[0]]
    for lo, hi in itertools.pairwise(breaks):
        n = max(1, int(np.ceil((hi - lo) / size - 1e-9)))
        out.extend(lo + (hi - lo) * np.arange(1, n + 1) / n)
    return np.asarray(out)


def _solid_cells(p: PanelSpec, xa: np.ndarray, xb: np.ndarray) -> np.ndarray:
    am = (xa[:-1] + xa[1:]) / 2
    bm = (xb[:-1] + xb[1:]) / 2
    solid = np.ones((len(bm), len(am)), bool)
    if p.opening is not None:
        a0, b0, a1, b1 = p.opening
        solid &= ~(((bm > b0) & (bm < b1))[:, None] & ((am > a0) & (am < a1))[None, :])
    return solid


def _uniaxial_laws(
    E: float,
    ft: float,
    gf_t: float,
    fc: float,
    eps_c0: float,
    fcu: float,
    eps_cu: float,
    gf_c: float,
    lch: float,
) -> tuple[list[float], ...]:
    """ASDConcrete3D backbone points (positive magnitudes), crack-band regularised."""
    eps_cr = ft / E
    eps_tu = eps_cr + 2.0 * gf_t / (ft * lch)
    te = [0.0, eps_cr, eps_tu, eps_tu * 10]
    ts = [0.0, ft, 0.02 * ft, 0.02 * ft]
    eps_a = 0.4 * fc / E
    eps_u = max(eps_cu, eps_c0 + 2.0 * gf_c / ((fc + fcu) * lch))
    ce = [0.0, eps_a, eps_c0, eps_u, eps_u * 3]
    cs = [0.0, 0.4 * fc, fc, fcu, 0.2 * fc]

    def damage(eps: list[float], sig: list[float]) -> list[float]:
        return [
            0.0 if e <= 0 else float(np.clip(1 - s / (E * e), 0, 0.99))
            for e, s in zip(eps, sig, strict=False)
        ]

    return te, ts, damage(te, ts), ce, cs, damage(ce, cs)


def _run_panel(p: PanelSpec, grid: tuple[int, int]) -> PanelFields:
    t0 = time.perf_counter()
    ops = load_opensees()
    ops.logFile("/dev/null", "-noEcho")
    ops.wipe()
    ops.model("basic", "-ndm", 2, "-ndf", 2)
    c, W, H, d = p.column_width, p.width, p.height, p.beam_depth
    a_breaks = [-c, -c + p.cover, -p.cover, 0.0, W, W + p.cover, W + c - p.cover, W + c]
    b_breaks = [0.0, H, H + p.cover, H + d - p.cover, H + d]
    if p.opening is not None:
        a_breaks += [p.opening[0], p.opening[2]]
        b_breaks += [p.opening[1], p.opening[3]]
    xa, xb = _lines(a_breaks, p.mesh_m), _lines(b_breaks, p.mesh_m)

    def node(i: int, j: int) -> int:
        return 1 + i + j * len(xa)

    solid = _solid_cells(p, xa, xb)  # (cells_b, cells_a) bool: False inside the opening
    used = np.zeros((len(xb), len(xa)), bool)  # nodes of solid cells only: none left free
    for dj in (0, 1):
        for di in (0, 1):
            used[dj : dj + solid.shape[0], di : di + solid.shape[1]] |= solid
    for j, b in enumerate(xb):
        for i, a in enumerate(xa):
            if used[j, i]:
                ops.node(node(i, j), float(a), float(b))
    lch = p.mesh_m
    E_c = 4700 * np.sqrt(p.fc / 1e6) * 1e6
    ft_c = 0.33 * np.sqrt(p.fc / 1e6) * 1e6
    laws_c = _uniaxial_laws(E_c, ft_c, 100.0, p.fc, p.eps_c0, p.fcu, p.eps_cu, 100.0 * 250, lch)
    E_m, fm, ft_m, gf_m = p.masonry
    laws_m = _uniaxial_laws(E_m, ft_m, gf_m, fm, 0.002, 0.2 * fm, 0.006, gf_m * 250, lch)
    for tag, E, laws in ((1, E_c, laws_c), (3, E_m, laws_m)):
        te, ts, td, ce, cs, cd = laws
        ops.nDMaterial(
            "ASDConcrete3D",
            tag,
            E,
            0.2,
            "-Te",
            *te,
            "-Ts",
            *ts,
            "-Td",
            *td,
            "-Ce",
            *ce,
            "-Cs",
            *cs,
            "-Cd",
            *cd,
            "-implex",
        )
        ops.nDMaterial("PlaneStress", tag + 1, tag)
    ops.uniaxialMaterial("Steel01", 10, p.fy, p.es, 0.01)
    cells = np.zeros((len(xb) - 1, len(xa) - 1), np.int64)  # element tag per cell, 0 = hole
    e = 1
    for j in range(len(xb) - 1):
        for i in range(len(xa) - 1):
            if not solid[j, i]:
                continue
            am, bm = (xa[i] + xa[i + 1]) / 2, (xb[j] + xb[j + 1]) / 2
            frame = am < 0 or am > W or bm > H
            thick = (p.beam_width if bm > H else p.column_thickness) if frame else p.wall_thickness
            mat = 2 if frame else 4
            ops.element(
                "quad",
                e,
                node(i, j),
                node(i + 1, j),
                node(i + 1, j + 1),
                node(i, j + 1),
                float(thick),
                "PlaneStress",
                mat,
            )
            cells[j, i] = e
            e += 1
    n_quads = e - 1
    for a in (-c + p.cover, -p.cover, W + p.cover, W + c - p.cover):  # column bars
        i = int(np.argmin(np.abs(xa - a)))
        for j in range(len(xb) - 1):
            ops.element("Truss", e, node(i, j), node(i, j + 1), p.column_bar_area, 10)
            e += 1
    for b in (H + p.cover, H + d - p.cover):  # beam bars
        j = int(np.argmin(np.abs(xb - b)))
        for i in range(len(xa) - 1):
            ops.element("Truss", e, node(i, j), node(i + 1, j), p.beam_bar_area, 10)
            e += 1
    for i in range(len(xa)):
        if used[0, i]:
            ops.fix(node(i, 0), 1, 1)
    top = len(xb) - 1
    master = node(0, top)
    for i in range(1, len(xa)):
        if used[top, i]:
            ops.equalDOF(master, node(i, top), 1)
    total = max(p.drifts) * p.story_height
    ops.timeSeries("Linear", 1)
    ops.pattern("Plain", 1, 1)
    ops.sp(master, 1, total)
    ops.constraints("Transformation")
    ops.numberer("RCM")
    ops.system("UmfPack")
    ops.test("NormDispIncr", 1e-5, 20)
    ops.algorithm("Newton")
    steps = int(np.ceil(total / p.step_m))
    ops.integrator("LoadControl", 1.0 / steps)
    ops.analysis("Static")
    targets = sorted(p.drifts)
    reached, fields = [], []
    converged, message = True, "converged"
    k, lam = 0, 0.0
    while k < len(targets) and lam < 1.0 + 1e-12:
        if not _static_step(ops, 1.0 / steps):
            converged = False
            message = f"no convergence at drift {lam * max(p.drifts) * 100:.3f} %"
            break
        lam = ops.getTime()
        while k < len(targets) and lam * max(p.drifts) >= targets[k] - 1e-12:
            fields.append(_element_fields(ops, n_quads))
            reached.append(targets[k])
            k += 1
    maps = [_resample(f, cells, xa, xb, (0.0, W, 0.0, H), grid) for f in fields]
    ny, nx = grid[1], grid[0]
    pitch = W / nx  # members sampled at the infill grid's spacing
    regions = {
        "column_left": (-c, 0.0, 0.0, H + d),
        "column_right": (W, W + c, 0.0, H + d),
        "beam": (-c, W + c, H, H + d),
    }
    members = {}
    for name, (a0, a1, b0, b1) in regions.items():
        g = (max(2, round((a1 - a0) / pitch)), max(2, round((b1 - b0) / pitch)))
        members[name] = (
            np.stack([np.stack(_resample(f, cells, xa, xb, (a0, a1, b0, b1), g)) for f in fields])
            if fields
            else np.zeros((0, 3, g[1], g[0]), np.float32)
        )

    def stack(q: int) -> np.ndarray:
        return np.stack([m[q] for m in maps]) if maps else np.zeros((0, ny, nx), np.float32)

    ops.wipe()
    return PanelFields(
        tuple(reached),
        stack(0),
        stack(1),
        stack(2),
        converged,
        message,
        n_quads,
        time.perf_counter() - t0,
        members=members,
    )


def _static_step(ops: ModuleType, dlam: float) -> bool:
    for algo in ("Newton", "KrylovNewton"):
        ops.algorithm(algo)
        if ops.analyze(1) == 0:
            return True
    ops.algorithm("Newton")
    for k in (1, 2, 3):
        ops.integrator("LoadControl", dlam / 2**k)
        ok = all(ops.analyze(1) == 0 for _ in range(2**k))
        ops.integrator("LoadControl", dlam)
        if ok:
            return True
    return False


def _element_fields(ops: ModuleType, n: int) -> np.ndarray:
    """(n, 3): mean d+, d-, tensile plastic strain over the 4 Gauss points."""
    out = np.zeros((n, 3))
    for e in range(1, n + 1):
        acc = np.zeros(3)
        for gp in range(1, 5):
            dmg = ops.eleResponse(e, "material", gp, "damage") or [0.0, 0.0]
            eps = ops.eleResponse(e, "material", gp, "equivalentPlasticStrain") or [0.0, 0.0]
            acc += (dmg[0], dmg[1], eps[0])
        out[e - 1] = acc / 4
    return out


def _resample(
    f: np.ndarray,
    cells: np.ndarray,
    xa: np.ndarray,
    xb: np.ndarray,
    rect: tuple[float, float, float, float],
    grid: tuple[int, int],
) -> tuple[np.ndarray, ...]:
    """Element values onto a (ny, nx) grid of ``rect`` = (a0, a1, b0, b1) in the panel
    frame, row 0 at the top (b = b1), sampled at cell centres; openings give 0."""
    nx, ny = grid
    a0, a1, b0, b1 = rect
    a = a0 + (np.arange(nx) + 0.5) / nx * (a1 - a0)
    b = b1 - (np.arange(ny) + 0.5) / ny * (b1 - b0)
    i = np.clip(np.searchsorted(xa, a) - 1, 0, len(xa) - 2)
    j = np.clip(np.searchsorted(xb, b) - 1, 0, len(xb) - 2)
    tags = cells[j[:, None], i[None, :]]
    out = []
    for q in range(3):
        vals = np.r_[0.0, f[:, q]]  # tag 0 (opening) -> 0
        out.append(vals[tags].astype(np.float32))
    return tuple(out)
