"""One plan's inspection metrics from its ``PlanAccumulator`` (``docs/sweep.md``).

Coverage is an area fraction of the inspectable surface (``Surface.exterior``): *seen*
by at least one view, *at target* (seen by a view at GSD <= the target and incidence
<= the limit) and *multi-view* (at target in at least ``views_per_point`` views),
overall, per facade and per component class. The GSD distribution is that of each
seen point's finest GSD, weighted by area. Crack recall is a fraction of crack length
on the inspectable surface imaged at >= ``detect_px`` (detectable) and >=
``measure_px`` (measurable) pixels across in at least one view, overall, per damage
state and per crack-width bin; spall and exposed-rebar coverage are the *at target*
area fractions of the spalled and rebar samples. A damaged component (DS >= 1) is
*visible* when one of its cracks is detectable or one of its spall or rebar points is
at target; components with no damage on the inspectable surface are not counted.
"""

from __future__ import annotations

import math

import numpy as np

from rastergen.sweep.score import PlanAccumulator
from rastergen.sweep.surface import FACADES, REBAR, SPALL, Surface, class_name

#: crack-width bins (mm): [lo, hi)
WIDTH_BINS = (
    (0.0, 1.0, "lt1mm"),
    (1.0, 2.0, "1-2mm"),
    (2.0, 3.0, "2-3mm"),
    (3.0, 5.0, "3-5mm"),
    (5.0, math.inf, "ge5mm"),
)
STATES = ((2, "ds1"), (3, "ds2"), (4, "ds3"))  # damage_state label id, name


def _frac(w: np.ndarray, hit: np.ndarray, where: np.ndarray | None = None) -> float:
    if where is not None:
        w, hit = w[where], hit[where]
    total = float(w.sum())
    return float(w[hit].sum() / total) if total > 0 else math.nan


def weighted_quantile(values: np.ndarray, weights: np.ndarray, q: float) -> float:
    """The ``q`` quantile of ``values`` weighted by ``weights`` (NaN when empty)."""
    if not len(values) or float(weights.sum()) <= 0:
        return math.nan
    order = np.argsort(values, kind="stable")
    v, w = values[order], weights[order]
    c = np.cumsum(w)
    return float(v[min(np.searchsorted(c, q * c[-1], side="left"), len(v) - 1)])


def coverage_groups(surface: Surface) -> list[tuple[str, np.ndarray]]:
    """(column suffix, sample mask) of every facade and component class with area."""
    out = []
    for i, name in enumerate(FACADES):
        m = surface.facade == i
        if m.any():
            out.append((name, m))
    for cls in np.unique(surface.cls):
        out.append((class_name(int(cls)), surface.cls == cls))
    return out


def plan_metrics(
    surface: Surface,
    acc: PlanAccumulator,
    views_per_point: int,
    detect_px: float,
    measure_px: float,
) -> dict[str, float | int]:
    """The metric columns of one plan (module docstring); ``surface`` holds only the
    inspectable samples."""
    a = surface.area
    seen, good, multi = acc.seen > 0, acc.good > 0, acc.good >= views_per_point
    row: dict[str, float | int] = {
        "coverage_seen": _frac(a, seen),
        "coverage_gsd": _frac(a, good),
        "coverage_multi": _frac(a, multi),
    }
    for name, m in coverage_groups(surface):
        row[f"coverage_seen_{name}"] = _frac(a, seen, m)
        row[f"coverage_gsd_{name}"] = _frac(a, good, m)
        row[f"coverage_multi_{name}"] = _frac(a, multi, m)
    g, w = acc.best_gsd[seen], a[seen]
    row["gsd_median_mm"] = weighted_quantile(g, w, 0.5)
    row["gsd_p95_mm"] = weighted_quantile(g, w, 0.95)
    row["gsd_p5_mm"] = weighted_quantile(g, w, 0.05)
    length, px = surface.crack_length_m, acc.crack_px
    detect, measure = px >= detect_px, px >= measure_px
    row["crack_length_m"] = float(length.sum())
    row["crack_detect"] = _frac(length, detect)
    row["crack_measure"] = _frac(length, measure)
    for sid, name in STATES:
        m = surface.crack_state == sid
        row[f"crack_detect_{name}"] = _frac(length, detect, m)
        row[f"crack_measure_{name}"] = _frac(length, measure, m)
    for lo, hi, name in WIDTH_BINS:
        m = (surface.crack_width_mm >= lo) & (surface.crack_width_mm < hi)
        row[f"crack_detect_{name}"] = _frac(length, detect, m)
        row[f"crack_measure_{name}"] = _frac(length, measure, m)
    row["spall_gsd"] = _frac(a, good, surface.damage == SPALL)
    row["rebar_gsd"] = _frac(a, good, surface.damage == REBAR)
    shown, total = visible_components(surface, acc, detect_px)
    for sid, name in STATES:
        row[f"damaged_{name}"] = total.get(sid, 0)
        row[f"visible_{name}"] = shown.get(sid, 0)
    n_total, n_shown = sum(total.values()), sum(shown.values())
    row["damaged_visible"] = n_shown / n_total if n_total else math.nan
    return row


def visible_components(
    surface: Surface, acc: PlanAccumulator, detect_px: float
) -> tuple[dict[int, int], dict[int, int]]:
    """(visible, countable) damaged components per damage_state label id."""
    damaged = (surface.damage == SPALL) | (surface.damage == REBAR)
    evidence = set(surface.instance[damaged].tolist()) | set(surface.crack_instance.tolist())
    shown_ids = set(surface.instance[damaged & (acc.good > 0)].tolist())
    shown_ids |= set(surface.crack_instance[acc.crack_px >= detect_px].tolist())
    total: dict[int, int] = {}
    shown: dict[int, int] = {}
    for iid in sorted(evidence):
        state = surface.components[iid][2]
        if state < 2:  # DS0 (or no state): nothing to see
            continue
        total[state] = total.get(state, 0) + 1
        if iid in shown_ids:
            shown[state] = shown.get(state, 0) + 1
    return shown, total


def visible_names(surface: Surface, acc: PlanAccumulator, detect_px: float) -> list[str]:
    """Names of the damaged components visible in the plan (sorted)."""
    damaged = (surface.damage == SPALL) | (surface.damage == REBAR)
    ids = set(surface.instance[damaged & (acc.good > 0)].tolist())
    ids |= set(surface.crack_instance[acc.crack_px >= detect_px].tolist())
    return sorted(surface.components[i][0] for i in ids if surface.components[i][2] >= 2)
