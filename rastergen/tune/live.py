"""What the tuner computes on its OpenGL thread: live frames and incremental metrics.

``LiveMetrics`` scores a path with the sweep engine (``rastergen.sweep``): each view's
``Seen`` is kept by its camera (pose, zoom, size), so after an edit only the views
whose camera changed are scored again; the sums over the path (``PlanAccumulator``)
are cheap and made afresh. ``metrics`` gives what the page shows: coverage at the
target GSD overall and per facade, crack recall per damage state, images, flight
time, motion blur and the GSD, all as ``rastergen sweep`` computes them
(``rastergen.sweep.metrics``, ``rastergen.sweep.flight``).

``live_image`` renders one pass of the prepared scene at the live size and turns it
into an RGB picture (label passes in their palettes, depth and instance as the
dataset's previews do, ``rastergen.dataset.writer.colourise``).
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from rastergen.cameras import Camera
from rastergen.dataset.writer import colourise
from rastergen.render.frame import NothingInView
from rastergen.scene import Scene
from rastergen.spec.sweep import FlightSpec
from rastergen.sweep.engine import ScoringSession
from rastergen.sweep.flight import blur_px, flight_cost
from rastergen.sweep.metrics import STATES, plan_metrics
from rastergen.sweep.score import PlanAccumulator, Seen
from rastergen.sweep.surface import FACADES
from rastergen.tune.path import TunePath

#: the passes the live view offers, as the drop-down lists them
LIVE_PASSES = (
    "rgb",
    "component",
    "component_class",
    "damage_state",
    "damage",
    "instance",
    "depth",
    "normals",
)
#: Seen results kept beyond the current path's (an undo or a drag back costs nothing)
SPARE_VIEWS = 256

#: heat-map classes of a surface sample and their colours (RGB)
HEAT = (
    ("not seen", (150, 150, 150)),
    ("seen, coarser than the target", (235, 140, 40)),
    ("at target in one view", (120, 200, 60)),
    ("at target in >= views_per_point views", (30, 110, 230)),
)


def camera_key(cam: Camera) -> tuple:
    """What makes a view's score: the pose, intrinsics and size, rounded to 1e-9."""
    parts = np.concatenate([cam.R.ravel(), cam.t.ravel(), cam.K.ravel()])
    return (cam.width, cam.height, *np.round(parts, 9).tolist())


@dataclass
class Refresh:
    """One metrics refresh: the metrics, how many views were scored again, seconds."""

    metrics: dict[str, float | int]
    scored: int
    seconds: float
    heat: np.ndarray  # (N,) uint8 HEAT class of each inspectable surface sample


class LiveMetrics:
    """The path's metrics from cached per-view scores (module docstring)."""

    def __init__(self, session: ScoringSession, flight: FlightSpec) -> None:
        self.session, self.flight = session, flight
        self.cache: OrderedDict[tuple, Seen] = OrderedDict()

    def seen(self, cam: Camera) -> tuple[Seen, bool]:
        """The view's score, and whether it was scored now (not from the cache)."""
        key = camera_key(cam)
        hit = self.cache.get(key)
        if hit is not None:
            self.cache.move_to_end(key)
            return hit, False
        s = self.session.scorer.see(cam)
        self.cache[key] = s
        return s, True

    def score(self, path: TunePath) -> tuple[list[Seen], int]:
        """Each view's score (on the OpenGL thread), and how many were scored now."""
        seens, scored = [], 0
        views = path.views()
        for v in views:
            s, new = self.seen(v.camera)
            scored += new
            seens.append(s)
        while len(self.cache) > len(views) + SPARE_VIEWS:
            self.cache.popitem(last=False)
        return seens, scored

    def summarise(self, path: TunePath, seens: list[Seen], scored: int, t0: float) -> Refresh:
        """The path's metrics from its views' scores (any thread)."""
        acc = self.session.accumulator()
        for s in seens:
            acc.add(s)
        metrics = self.metrics(path, acc)
        return Refresh(metrics, scored, time.perf_counter() - t0, self.heat(acc))

    def metrics(self, path: TunePath, acc: PlanAccumulator) -> dict[str, float | int]:
        t = self.session.targets
        row: dict[str, float | int] = {"images": len(path.waypoints)}
        if not path.waypoints:
            return row
        row |= plan_metrics(self.session.surface, acc, t.views_per_point, t.detect_px, t.measure_px)
        centres = np.array([w.position for w in path.waypoints])
        yaws = np.array([w.yaw_deg for w in path.waypoints])
        row |= flight_cost(centres, yaws, self.flight).row()
        fine = float(row["gsd_p5_mm"])
        row["blur_px"] = blur_px(self.flight, fine)
        row["blur_ok"] = int(bool(row["blur_px"] <= t.blur_px))
        return row

    def heat(self, acc: PlanAccumulator) -> np.ndarray:
        k = self.session.targets.views_per_point
        cls = np.zeros(len(acc.seen), np.uint8)
        cls[acc.seen > 0] = 1
        cls[acc.good > 0] = 2
        cls[acc.good >= k] = 3
        return cls


def metrics_markdown(m: dict[str, float | int], targets) -> str:
    """The metrics panel of the page (Markdown)."""

    def pct(key: str) -> str:
        v = m.get(key)
        return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{100 * v:.1f} %"

    def num(key: str, fmt: str = "{:.1f}") -> str:
        v = m.get(key)
        return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else fmt.format(v)

    lines = [
        f"**{m.get('images', 0)} images**, flight {num('flight_time_s', '{:.0f}')} s, "
        f"path {num('path_m', '{:.0f}')} m, blur {num('blur_px', '{:.2f}')} px",
        "",
        f"| coverage at {targets.gsd_mm:g} mm/px | |",
        "|---|---|",
        f"| all | {pct('coverage_gsd')} |",
    ]
    lines += [f"| {f} | {pct('coverage_gsd_' + f)} |" for f in FACADES if f"coverage_gsd_{f}" in m]
    lines += ["", "| crack recall (detect) | |", "|---|---|", f"| all | {pct('crack_detect')} |"]
    lines += [f"| {name.upper()} | {pct('crack_detect_' + name)} |" for _, name in STATES]
    lines += [
        "",
        f"GSD median {num('gsd_median_mm', '{:.2f}')} mm/px, "
        f"p95 {num('gsd_p95_mm', '{:.2f}')} mm/px",
    ]
    return "\n".join(lines)


def live_image(session: ScoringSession, scene: Scene, cam: Camera, pass_name: str) -> np.ndarray:
    """(H, W, 3) uint8 RGB picture of ``pass_name`` of ``scene`` from ``cam`` with the
    session's renderer (black if it sees nothing)."""
    if pass_name not in LIVE_PASSES:
        raise ValueError(f"pass {pass_name!r}; allowed: {', '.join(LIVE_PASSES)}")
    try:
        frame = session.renderer.render(scene, cam, (pass_name,))
    except NothingInView:
        return np.zeros((cam.height, cam.width, 3), np.uint8)
    array = frame[pass_name]
    if pass_name == "rgb":
        return np.ascontiguousarray(array)
    return np.ascontiguousarray(colourise(pass_name, array)[..., ::-1])
