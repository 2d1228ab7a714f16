"""Benchmark: ``rastergen sweep`` of 100 UAV survey plans of about 50 views on the
quickstart building, against rendering the same views as full frames.

The sweep: the quickstart config with a ``sweep:`` section drawn by Latin hypercube
(``--plans`` plans, seed 1): a ``uav_survey`` with rings 3-5, 10-17 views per ring,
standoff 5-14 m and gimbal pitch offsets (about 54 views per plan on average). Its
prepared scene comes from the scene cache (made first if it is not there: "prepare").
Rows, in this one command:

* the whole sweep with ``--workers`` processes (default: one per core) and with one:
  seconds, plans/s, scored views/s; warm: the surface samples are made once per
  building and spacing and kept in the scene cache ("open + surface" row: what a first
  sweep of a building adds), each worker opens them and keeps one renderer;
* the report (tables, plan files, Pareto figures, heat maps of the top 10 plans);
* per view, in one process: scoring a view (occlusion pass at the scoring width, depth
  and instance, then visibility, GSD, crack pixels) against rendering the same view as
  a full frame with every pass (RGB included) at the config's image size with the same
  renderer: the reference;
* the scoring width against the metrics' accuracy: the first ``--accuracy-plans`` plans
  scored at 160-480 px against 960 px.

Not a test; timings on a shared 2-core machine are noisy: compare ratios of one run.

    python tools/bench_sweep.py [--plans 100] [--workers 2] [--frames 60]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent


def sweep_config(folder: Path, plans: int) -> Path:
    data = yaml.safe_load((ROOT / "configs" / "quickstart.yaml").read_text(encoding="utf-8"))
    data["sweep"] = {
        "plan": {"kind": "uav_survey"},
        "axes": {
            "rings": {"min": 3, "max": 5},
            "views_per_ring": {"min": 10, "max": 17},
            "standoff_m": {"min": 5.0, "max": 14.0},
            "top_margin_m": {"min": 0.5, "max": 4.0},
        },
        "sampling": {"mode": "lhs", "samples": plans, "seed": 1},
        "targets": {"gsd_mm": 20.0},
    }
    path = folder / "bench-sweep.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plans", type=int, default=100)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--frames", type=int, default=60, help="views in the per-view rows")
    parser.add_argument(
        "--accuracy-plans", type=int, default=10, help="plans in the scoring-width rows"
    )
    args = parser.parse_args()

    from rastergen import pipeline, progress
    from rastergen.render import PASSES
    from rastergen.store.cache import SceneCache
    from rastergen.sweep.engine import SweepSession, run_sweep, surface_file, sweep_spec
    from rastergen.sweep.report import write_outputs

    progress.set_enabled(False)
    work = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    try:
        path = sweep_config(work, args.plans)
        config = pipeline.load_config(path)
        cache = SceneCache()
        t = time.perf_counter()
        pipeline.BuildingRun(config, 0, base_dir=path.parent, cache=cache).prepared  # noqa: B018
        prepare = time.perf_counter() - t

        # the surface samples, made afresh (what a first sweep of a building adds), then
        # kept in the cache for the sweeps below (warm) and opened by each worker
        surface, digest = surface_file(config, path.parent, cache, work)
        surface.unlink(missing_ok=True)
        t = time.perf_counter()
        session = SweepSession(config, path.parent, cache, surface, digest)
        t_open_surface = time.perf_counter() - t
        session.close()

        rows = []
        for workers in dict.fromkeys([args.workers, 1]):
            out = work / f"w{workers}"
            t = time.perf_counter()
            res = run_sweep(
                config, path, out, workers=workers, cache=cache, progress=False, report=False
            )
            dt = time.perf_counter() - t
            views = sum(int(r.row.get("images", 0)) for r in res.results)
            rows.append((f"sweep, {workers} worker{'s' if workers > 1 else ''}", dt, res, views))

        # the parts: a session with the surface saved, the report, per-view costs
        t = time.perf_counter()
        session = SweepSession(config, path.parent, cache, surface, digest)
        t_open = time.perf_counter() - t
        t = time.perf_counter()
        write_outputs(session, rows[0][2].results, work / "report")
        t_report = time.perf_counter() - t

        spec = sweep_spec(config)
        views = []
        for i, values in enumerate(spec.expand(config.seed)):
            views += session.views(values, f"p{i:04d}")[0]
            if len(views) >= args.frames:
                break
        views = views[: args.frames]
        for v in views[:3]:  # warm both paths
            session.scorer.see(v.camera)
            session.renderer.render(session.scene, v.camera, PASSES)
        score_ms, frame_ms = [], []
        for v in views:  # interleaved: the machine's noise hits both alike
            t = time.perf_counter()
            session.scorer.see(v.camera)
            score_ms.append((time.perf_counter() - t) * 1000)
            t = time.perf_counter()
            session.renderer.render(session.scene, v.camera, PASSES)
            frame_ms.append((time.perf_counter() - t) * 1000)
        # the scoring width against the metrics' accuracy: the first plans at each width
        # against 960 px (differences in area or length fractions)

        from rastergen.sweep.metrics import plan_metrics
        from rastergen.sweep.score import Scorer

        t_ = spec.targets
        keys = ("coverage_seen", "coverage_gsd", "coverage_multi", "crack_detect")
        widths = (160, 240, 320, 480, 960)
        plans = []
        for i, values in enumerate(spec.expand(config.seed)[: args.accuracy_plans]):
            plans.append(session.views(values, f"p{i:04d}")[0])
        metrics: dict[int, list[dict]] = {}
        for w in widths:
            scorer = Scorer(session.scorer.occlusion, session.surface, w)
            metrics[w] = []
            for plan in plans:
                acc = session.accumulate(plan, scorer, keep_views=False)
                metrics[w].append(
                    plan_metrics(
                        session.surface, acc, t_.views_per_point, t_.detect_px, t_.measure_px
                    )
                )
        session.close()

        n = len(rows[0][2].results)
        total_views = rows[0][3]
        w, h = config.render.width, config.render.height
        print(
            f"rastergen sweep, quickstart building: {n} uav_survey plans (LHS), "
            f"{total_views} views ({total_views / max(n, 1):.0f} per plan), scoring width "
            f"{spec.scoring.width} px, {os.cpu_count()} cores\n"
        )
        print(f"  {'':<22}{'seconds':>9}{'plans/s':>9}{'views/s':>9}")
        for name, dt, _, nviews in rows:
            print(f"  {name:<22}{dt:9.1f}{n / dt:9.2f}{nviews / dt:9.1f}")
        print(f"  {'prepare (cache)':<22}{prepare:9.1f}")
        print(f"  {'open + surface':<22}{t_open_surface:9.1f}   (once per building, then cached)")
        print(f"  {'open (surface saved)':<22}{t_open:9.1f}   (each worker)")
        print(f"  {'report':<22}{t_report:9.1f}   (tables, plans, figures, 10 heat maps)")
        s, f = statistics.median(score_ms), statistics.median(frame_ms)
        print(f"\nper view, one process, median of {len(views)} views (ms):")
        print(f"  {'scored':<40}{s:8.1f}{f / s:8.1f}x")
        print(f"  {f'full frame, every pass, {w}x{h}':<40}{f:8.1f}     ref")
        print("\nreference = full frames of the same views with the same renderer, this run")
        print(
            f"\nscoring width vs accuracy, {len(plans)} plans: largest difference from 960 px "
            "(fraction of the area or the crack length)"
        )
        print(f"  {'width':>6}" + "".join(f"{k:>16}" for k in keys))
        for w in widths[:-1]:
            diffs = [
                max(abs(a[k] - b[k]) for a, b in zip(metrics[w], metrics[960], strict=True))
                for k in keys
            ]
            print(f"  {w:>6}" + "".join(f"{d:16.4f}" for d in diffs))
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
