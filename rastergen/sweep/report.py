"""What a sweep writes: the tables, the plans, the Pareto report and the heat maps.

- ``sweep.csv`` and ``sweep.parquet``: one row per plan in plan order (``plan``, ``kind``,
  the axis values as ``axis.<name>``, ``feasible`` and ``reason``, then the metrics of
  ``docs/sweep.md``); floats in the CSV as Python's shortest round-trip repr.
- ``plans/<plan>.yaml`` (a rastergen survey plan with the flight, camera and image
  size it was scored with), ``plans/<plan>.plan`` (QGroundControl mission) and
  ``plans/<plan>.csv`` (waypoints) for every feasible plan.
- ``pareto.png`` and ``report.html`` (plotly, self-contained): coverage at the target
  GSD and crack recall against flight time, the Pareto front marked, hover shows the
  plan's axes; the HTML also lists the top plans and shows their heat maps.
- ``heatmaps/<plan>.png``: for the top plans (``sweep.top``), each facade unrolled
  (along the facade x height), coloured by how each point was seen.

``top_plans`` ranks feasible plans by coverage at target (then crack recall, then
shorter flight time, then plan number); ``pareto`` finds the plans no other plan beats
in both flight time and the objective. Tables are written atomically.
"""

from __future__ import annotations

import csv
import html
import io
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from rastergen.cameras.poses import Pose
from rastergen.cameras.waypoints import qgc_mission, waypoints_csv
from rastergen.dataset.writer import atomic_write
from rastergen.spec.sweep import apply_axes
from rastergen.sweep.surface import FACADES, facade_of

if TYPE_CHECKING:
    from rastergen.sweep.engine import PlanResult, SweepSession

HEAT_COLOURS = np.array(  # not seen, seen, at target, at target in >= k views
    [[0.82, 0.82, 0.82], [0.98, 0.75, 0.35], [0.55, 0.80, 0.45], [0.10, 0.50, 0.25]]
)
_OUTWARD = {
    "south": np.array([0.0, -1.0]),
    "east": np.array([1.0, 0.0]),
    "north": np.array([0.0, 1.0]),
    "west": np.array([-1.0, 0.0]),
}
HEAT_NAMES = ("not seen", "seen", "at target GSD", "at target, multi-view")
TABLE_COLUMNS = (
    "plan",
    "images",
    "flight_time_s",
    "coverage_gsd",
    "coverage_multi",
    "crack_detect",
    "crack_measure",
    "gsd_median_mm",
    "blur_px",
)


def columns(rows: list[dict[str, Any]]) -> list[str]:
    """Every column, in first-seen order (a feasible row first defines the metrics)."""
    order: list[str] = []
    for r in sorted(rows, key=lambda r: not r.get("feasible", False)):
        for k in r:
            if k not in order:
                order.append(k)
    return order


def _csv_cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    cols = columns(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_csv_cell(r.get(c)) for c in cols])
    text = buf.getvalue()
    atomic_write(path, lambda p: p.write_text(text, encoding="utf-8"))


def write_parquet(rows: list[dict[str, Any]], path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = columns(rows)
    arrays = {}
    for c in cols:
        vals = [r.get(c) for r in rows]
        present = [v for v in vals if v is not None]
        if present and all(isinstance(v, bool) for v in present):
            arrays[c] = pa.array(vals, pa.bool_())
        elif present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
            arrays[c] = pa.array(vals, pa.int64())
        elif present and all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in present
        ):
            arrays[c] = pa.array([math.nan if v is None else float(v) for v in vals], pa.float64())
        else:
            arrays[c] = pa.array([None if v is None else str(v) for v in vals], pa.string())
    table = pa.table(arrays)
    atomic_write(path, lambda p: pq.write_table(table, p, compression="zstd"))


# -- ranking ------------------------------------------------------------------------
def _num(r: dict[str, Any], key: str) -> float:
    v = r.get(key)
    return float(v) if isinstance(v, int | float) and math.isfinite(float(v)) else -math.inf


def top_plans(rows: list[dict[str, Any]], n: int) -> list[dict[str, Any]]:
    feasible = [r for r in rows if r.get("feasible")]
    key = lambda r: (  # noqa: E731
        -_num(r, "coverage_gsd"),
        -_num(r, "crack_detect"),
        float(r.get("flight_time_s", math.inf)),
        r["plan"],
    )
    return sorted(feasible, key=key)[:n]


def pareto(rows: list[dict[str, Any]], objective: str) -> list[str]:
    """Plans (ids, by flight time) that no other plan beats in both flight time (less)
    and ``objective`` (more)."""
    pts = [
        (float(r["flight_time_s"]), _num(r, objective), r["plan"])
        for r in rows
        if r.get("feasible")
    ]
    pts.sort(key=lambda p: (p[0], -p[1], p[2]))
    front, best = [], -math.inf
    for _t, v, pid in pts:
        if v > best:
            front.append(pid)
            best = v
    return front


# -- plans ----------------------------------------------------------------------------
def write_plan_files(session: SweepSession, res: PlanResult, out: Path) -> None:
    if not res.row.get("feasible"):
        return
    pid = res.row["plan"]
    values = {k[5:]: _value(v) for k, v in res.row.items() if k.startswith("axis.")}
    plan, flight, cam, size = apply_axes(session.spec, values, session.config.render.camera)
    w, h = size or (session.config.render.width, session.config.render.height)
    doc = {
        "plan": plan.model_copy(update={"name": pid}).model_dump(mode="json"),
        "camera": cam.model_dump(mode="json", exclude={"look_at", "orbit"}),
        "width": w,
        "height": h,
        "flight": flight.model_dump(mode="json"),
    }
    head = f"# sweep plan {pid}: a dataset survey's plan, with what it was scored with\n"
    text = head + yaml.safe_dump(doc, sort_keys=False)
    folder = out / "plans"
    atomic_write(folder / f"{pid}.yaml", lambda p: p.write_text(text, encoding="utf-8"))
    poses: list[Pose] = [(p[0], p[1], p[2], p[3], p[4], p[5]) for p in res.poses]
    qgc = json.dumps(qgc_mission(poses, speed_m_s=flight.speed_m_s), indent=2) + "\n"
    atomic_write(folder / f"{pid}.plan", lambda p: p.write_text(qgc, encoding="utf-8"))
    text_csv = waypoints_csv(poses)
    atomic_write(folder / f"{pid}.csv", lambda p: p.write_text(text_csv, encoding="utf-8"))


def _value(v: Any) -> Any:
    if isinstance(v, str) and v[:1] in "[{":
        return json.loads(v)
    return v


# -- figures --------------------------------------------------------------------------
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def write_pareto_png(rows: list[dict[str, Any]], path: Path) -> None:
    plt = _plt()
    feasible = [r for r in rows if r.get("feasible")]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, (obj, label) in zip(
        axes,
        (("coverage_gsd", "coverage at target GSD"), ("crack_detect", "crack length detectable")),
        strict=True,
    ):
        t = [float(r["flight_time_s"]) / 60 for r in feasible]
        v = [_num(r, obj) for r in feasible]
        ax.scatter(t, [x if math.isfinite(x) else np.nan for x in v], s=14, c="#8aa", label="plans")
        front = set(pareto(rows, obj))
        fr = sorted(
            (float(r["flight_time_s"]) / 60, _num(r, obj)) for r in feasible if r["plan"] in front
        )
        if fr:
            ax.plot(*zip(*fr, strict=True), "o-", c="#c33", ms=5, label="Pareto front")
        ax.set_xlabel("flight time (min)")
        ax.set_ylabel(label)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, dpi=110, format="png"))
    plt.close(fig)


def heat_state(acc_seen: np.ndarray, acc_good: np.ndarray, k: int) -> np.ndarray:
    return np.where(acc_good >= k, 3, np.where(acc_good > 0, 2, np.where(acc_seen > 0, 1, 0)))


def write_heatmap(session: SweepSession, res: PlanResult, path: Path) -> None:
    """Each facade of the building unrolled, coloured by ``HEAT_NAMES``; crack samples
    dotted (red: detectable)."""
    plt = _plt()
    views, _ = session.views(
        {k[5:]: _value(v) for k, v in res.row.items() if k.startswith("axis.")}, res.row["plan"]
    )
    acc = session.accumulate(views)
    s = session.surface
    state = heat_state(acc.seen, acc.good, session.spec.targets.views_per_point)
    detect = acc.crack_px >= session.spec.targets.detect_px
    lo, hi = session.bounds
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.6))
    along_axis = {"south": (0, 1.0), "east": (1, 1.0), "north": (0, -1.0), "west": (1, -1.0)}
    for ax, name in zip(axes, FACADES[:4], strict=True):
        outward = _OUTWARD[name]
        m = np.nonzero(s.facade == FACADES.index(name))[0]
        m = m[np.argsort(s.points[m, :2] @ outward, kind="stable")]  # outermost drawn last
        a, sign = along_axis[name]
        x = sign * (s.points[m, a] - (lo[a] if sign > 0 else hi[a]))
        ax.scatter(x, s.points[m, 2], c=HEAT_COLOURS[state[m]], s=3, marker="s", linewidths=0)
        cm = facade_of(s.crack_normals) == FACADES.index(name)
        cx = sign * (s.crack_points[cm, a] - (lo[a] if sign > 0 else hi[a]))
        ax.scatter(cx, s.crack_points[cm, 2], c=np.where(detect[cm], "#d22", "#222"), s=0.6)
        ax.set_title(name)
        ax.set_aspect("equal")
        ax.set_xlabel("along (m)")
    axes[0].set_ylabel("height (m)")
    handles = [plt.Line2D([], [], marker="s", ls="", color=c) for c in HEAT_COLOURS]
    handles += [plt.Line2D([], [], marker=".", ls="", color=c) for c in ("#d22", "#222")]
    fig.legend(
        handles,
        [*HEAT_NAMES, "crack: detectable", "crack: not"],
        loc="lower center",
        ncol=6,
        fontsize=8,
    )
    fig.suptitle(f"{res.row['plan']}: coverage at {session.spec.targets.gsd_mm} mm/px")
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    atomic_write(path, lambda p: fig.savefig(p, dpi=100, format="png"))
    plt.close(fig)


def write_html(
    rows: list[dict[str, Any]], top: list[dict[str, Any]], path: Path, heat: dict[str, str]
) -> None:
    import plotly.graph_objects as go
    import plotly.io as pio
    from plotly.subplots import make_subplots

    feasible = [r for r in rows if r.get("feasible")]
    axes = [c for c in columns(rows) if c.startswith("axis.")]
    fig = make_subplots(
        rows=1, cols=2, subplot_titles=("coverage at target GSD", "crack length detectable")
    )
    for col, obj in ((1, "coverage_gsd"), (2, "crack_detect")):
        text = [
            "<br>".join(
                [r["plan"], *(f"{a[5:]}: {r.get(a)}" for a in axes), f"images: {r['images']}"]
            )
            for r in feasible
        ]
        fig.add_trace(
            go.Scatter(
                x=[float(r["flight_time_s"]) / 60 for r in feasible],
                y=[_num(r, obj) if math.isfinite(_num(r, obj)) else None for r in feasible],
                mode="markers",
                text=text,
                hoverinfo="text",
                name="plans",
                marker={"color": "#8aa"},
                showlegend=col == 1,
            ),
            row=1,
            col=col,
        )
        front = pareto(rows, obj)
        fr = sorted(
            (r for r in feasible if r["plan"] in front), key=lambda r: float(r["flight_time_s"])
        )
        fig.add_trace(
            go.Scatter(
                x=[float(r["flight_time_s"]) / 60 for r in fr],
                y=[_num(r, obj) for r in fr],
                mode="lines+markers",
                text=[r["plan"] for r in fr],
                name="Pareto front",
                marker={"color": "#c33"},
                showlegend=col == 1,
            ),
            row=1,
            col=col,
        )
        fig.update_xaxes(title_text="flight time (min)", row=1, col=col)
        fig.update_yaxes(range=[-0.02, 1.02], row=1, col=col)
    plot = pio.to_html(fig, full_html=False, include_plotlyjs=True)
    cols = ["plan", *axes, *TABLE_COLUMNS[1:]]
    head = "".join(f"<th>{html.escape(c.removeprefix('axis.'))}</th>" for c in cols)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(_fmt(r.get(c)))}</td>" for c in cols) + "</tr>"
        for r in top
    )
    imgs = "".join(
        f'<h3>{html.escape(p)}</h3><img src="{html.escape(src)}" width="100%">'
        for p, src in heat.items()
    )
    infeasible = [r for r in rows if not r.get("feasible")]
    bad = "".join(
        f"<li>{html.escape(r['plan'])}: {html.escape(str(r.get('reason')))}</li>"
        for r in infeasible
    )
    doc = (
        "<!doctype html><html><head><meta charset='utf-8'><title>rastergen sweep</title>"
        "<style>body{font-family:sans-serif;margin:1em 2em}table{border-collapse:collapse}"
        "td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}</style></head><body>"
        f"<h1>rastergen sweep: {len(rows)} plans, {len(feasible)} feasible</h1>{plot}"
        f"<h2>Top plans</h2><table><tr>{head}</tr>{body}</table>"
        + (f"<h2>Infeasible plans</h2><ul>{bad}</ul>" if bad else "")
        + f"<h2>Coverage heat maps</h2>{imgs}</body></html>\n"
    )
    atomic_write(path, lambda p: p.write_text(doc, encoding="utf-8"))


def _fmt(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float):
        return f"{v:.3g}" if math.isfinite(v) else str(v)
    return str(v)


def console_table(rows: list[dict[str, Any]], top: list[dict[str, Any]]) -> str:
    """The top plans as a fixed-width text table."""
    axes = [c for c in columns(rows) if c.startswith("axis.")]
    cols = ["plan", *axes, *TABLE_COLUMNS[1:]]
    names = [c.removeprefix("axis.") for c in cols]
    cells = [[_fmt(r.get(c)) for c in cols] for r in top]
    widths = [
        max(len(n), *(len(row[i]) for row in cells)) if cells else len(n)
        for i, n in enumerate(names)
    ]
    lines = ["  ".join(n.rjust(w) for n, w in zip(names, widths, strict=True))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)) for row in cells]
    return "\n".join(lines)


def write_outputs(session: SweepSession, results: list[PlanResult], out: Path) -> None:
    rows = [r.row for r in results]
    write_csv(rows, out / "sweep.csv")
    write_parquet(rows, out / "sweep.parquet")
    for res in results:
        write_plan_files(session, res, out)
    top = top_plans(rows, session.spec.top)
    heat = {}
    by_id = {r.row["plan"]: r for r in results}
    for r in top:
        write_heatmap(session, by_id[r["plan"]], out / "heatmaps" / f"{r['plan']}.png")
        heat[r["plan"]] = f"heatmaps/{r['plan']}.png"
    write_pareto_png(rows, out / "pareto.png")
    write_html(rows, top, out / "report.html", heat)
