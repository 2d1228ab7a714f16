"""The ``rastergen`` command line.

Every command validates its whole input before writing anything; output files
are written into a staging folder and moved into place only when all of them
are complete, so a failed run leaves the output folder as it was. Bad input
exits with status 2 and a message naming the field, the value and what is
allowed; a missing system component (e.g. EGL) exits with status 3.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import yaml

from rastergen import __version__, pipeline, progress
from rastergen.cameras.from_spec import camera_from_options
from rastergen.core.sky import Sky, Sun
from rastergen.damage.building import state_counts
from rastergen.damage.report import write_masks, write_report
from rastergen.dataset.staging import Staging
from rastergen.dataset.writer import write_frame
from rastergen.errors import ConfigError, RastergenError
from rastergen.generate import generate
from rastergen.geometry import Building
from rastergen.geometry.export import export_glb, summary
from rastergen.memory import set_huge_pages
from rastergen.render import renderer_for
from rastergen.render.camera_model import camera_shot
from rastergen.render.preview import render_preview
from rastergen.resources import config_path
from rastergen.seeding import Seeds
from rastergen.store.cache import SceneCache
from rastergen.structure.components import write_wall_types
from rastergen.structure.response import write_response


def _say(msg: str) -> None:
    sys.stderr.write(msg + "\n")


def cmd_building(args: argparse.Namespace) -> int:
    """Build the configured building and export it (glb, summary, preview)."""

    stage = Staging(Path(args.out), "building")  # refuses a folder it may not replace
    t0 = time.perf_counter()
    config = pipeline.load_config(args.config)
    building = pipeline.build(config)
    spec = building.spec
    t_build = time.perf_counter() - t0
    resolved = {
        "seed": config.seed,
        "building": spec.model_dump(mode="json"),
        "geometry": config.geometry.model_dump(mode="json"),
    }
    info = summary(building, config.seed, config.building_seeds().label)
    with stage:
        stage.path("building.glb").write_bytes(export_glb(building))
        stage.path("building.yaml").write_text(yaml.safe_dump(resolved, sort_keys=False))
        if not args.no_preview:
            _write_preview(building, stage.path("preview.png"), args.preview_size)
        info["timing_s"] = {"build": round(t_build, 3), "total": round(time.perf_counter() - t0, 3)}
        stage.path("summary.json").write_text(json.dumps(info, indent=2) + "\n")
        written = stage.commit()
    counts = ", ".join(f"{v} {k}" for k, v in info["components"].items() if v)
    _say(
        f"{spec.name}: {info['component_total']} components ({counts}), "
        f"{info['triangles']} triangles"
    )
    for path in written:
        _say(f"  wrote {path}")
    return 0


def _write_preview(building: Building, path: Path, size: tuple[int, int]) -> None:
    rgb = render_preview(building, *size)
    if not cv2.imwrite(str(path), rgb[:, :, ::-1]):
        raise RastergenError(f"could not write {path}")


def _render_overrides(args: argparse.Namespace) -> dict[str, Any]:
    render: dict[str, Any] = {}
    camera: dict[str, Any] = {}
    if args.width is not None:
        render["width"] = args.width
    if args.height is not None:
        render["height"] = args.height
    if args.passes is not None:
        render["passes"] = [p.strip() for p in args.passes.split(",") if p.strip()]
    if args.msaa is not None:
        render["msaa"] = args.msaa
    if args.backend is not None:
        render["backend"] = args.backend
    if args.sensor is not None:
        camera["sensor"] = None if args.sensor == "none" else args.sensor
    if args.hfov is not None:
        camera["hfov_deg"] = args.hfov
    if (args.eye is None) != (args.target is None):
        raise ConfigError(["--eye and --target go together: give both or neither"])
    if args.eye is not None:
        camera["look_at"] = {"eye": args.eye, "target": args.target}
        camera["orbit"] = None
    if camera:
        render["camera"] = camera
    return {"render": render} if render else {}


def cmd_render(args: argparse.Namespace) -> int:
    """Render the configured building from one camera: RGB, every label, depth, camera."""

    stage = Staging(Path(args.out), "render")  # refuses a folder it may not replace
    config = pipeline.load_config(args.config, _render_overrides(args))
    opts = config.render
    run = pipeline.BuildingRun(
        config,
        damaged=args.damaged,
        base_dir=Path(args.config).parent,
        cache=_cache(args),
        in_city=False,
    )
    d, r = opts.sun.direction, opts.sun.radiance
    sun = Sun((d[0], d[1], d[2]), (r[0], r[1], r[2]))
    scene = run.scene(sun, Sky(overcast=opts.overcast))
    camera = camera_from_options(opts, run.building.bounds())
    t0 = time.perf_counter()
    with renderer_for(opts) as renderer:
        frame = renderer.render(scene, camera, opts.passes)
    t_render = time.perf_counter() - t0
    # one still from a hovering camera: no motion blur direction
    seeds = Seeds(config.seed).child("render", "camera_model")
    frame, shot = camera_shot(frame, opts, seeds, scene.exposure)
    with stage:
        write_frame(frame, stage.dir, "frame", True, shot.get("jpeg_quality"), shot)
        written = stage.commit()
    if run.cache is not None:
        run.cache.wait()
    _say(
        f"{run.building.spec.name}: {camera.width}x{camera.height} from "
        f"{[round(float(x), 2) for x in camera.center]} in {t_render * 1000:.0f} ms "
        f"(context start included), {len(written)} files in {args.out}"
    )
    return 0


def cmd_analyze(args: argparse.Namespace) -> int:
    """Structural analysis: global time history (periods, drifts) and the local wall
    panels' damage fields at the damage-state drifts, with plots."""

    stage = Staging(Path(args.out), "analyze")  # refuses a folder it may not replace
    config = pipeline.load_config(args.config)
    t0 = time.perf_counter()
    building = pipeline.build(config)
    analysis = pipeline.analyse(
        config, building, base_dir=Path(args.config).parent, local=not args.no_local
    )
    response, walls, motion = analysis.global_, analysis.walls, analysis.motion
    with stage:
        write_response(response, stage.dir)
        if walls:
            write_wall_types(list(walls), stage.dir)
        written = stage.commit()
    drifts = {
        d: ", ".join(f"{100 * v:.3f}" for v in vals) for d, vals in response.peak_drift().items()
    }
    _say(
        f"{building.spec.name} under {motion.name} at PGA {motion.pga:.3f} g "
        f"({time.perf_counter() - t0:.1f} s): T1 x {response.x.periods[0]:.3f} s, "
        f"y {response.y.periods[0]:.3f} s; peak drift % x [{drifts['x']}], y [{drifts['y']}]"
    )
    for d in (response.x, response.y):
        if not d.history.converged:
            _say(f"  warning: direction {d.direction}: {d.history.message}")
    if walls:
        hits = sum(w.cached for w in walls)
        _say(
            f"  {sum(len(w.walls) for w in walls)} walls in {len(walls)} types "
            f"({hits} from the cache)"
        )
    for w in walls:
        if not w.fields.converged:
            _say(f"  warning: wall type {w.key[:8]} ({w.walls[0]}): {w.fields.message}")
    for path in written:
        _say(f"  wrote {path}")
    return 0


def cmd_generate(args: argparse.Namespace) -> int:
    """Generate a dataset: every survey of every building of the config, with exact
    labels, depth, manifest, split, previews (resumable)."""

    overrides = {"render": {"backend": args.backend}} if args.backend else None
    config = pipeline.load_config(args.config, overrides)
    if config.dataset is None:
        raise ConfigError(["dataset: missing; a config for 'generate' needs a dataset section"])
    t0 = time.perf_counter()
    kwargs: dict[str, Any] = {
        "resume": args.resume,
        "force": args.force,
        "cache": _cache(args),
        "write_threads": args.write_threads,
        "write_queue": args.write_queue,
    }
    if args.ray is not None:
        from rastergen.cluster import generate_on_ray

        ray = _ray_options(args, kwargs["cache"])
        result = generate_on_ray(config, Path(args.config), Path(args.out), ray, **kwargs)
    else:
        result = generate(config, Path(args.config), Path(args.out), **kwargs)
    dt = time.perf_counter() - t0
    stages = ", ".join(f"{k} {v:.1f} s" for k, v in result.timing.items())
    _say(
        f"{result.frames} frames in {args.out} ({result.made} made in {dt:.1f} s"
        f"{f', {result.made / dt:.2f} frames/s' if result.made else ''}; {stages})"
    )
    stats = json.loads((Path(args.out) / "stats.json").read_text(encoding="utf-8"))
    mix = stats["components"]
    if sum(mix["total"].values()):
        states = ", ".join(
            f"{s} {n} ({100 * mix['share'][s]:.1f} %)" for s, n in mix["total"].items()
        )
        _say(f"  components: {states}")
    _say(f"  statistics: {Path(args.out) / 'report.md'}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """Score many flight plans of one building (the config's sweep section) by coverage
    at the target GSD, crack recall, flight time and blur; tables, plans and a report
    (resumable)."""
    from rastergen.sweep import run_sweep
    from rastergen.sweep.report import console_table, top_plans

    config = pipeline.load_config(args.config)
    if config.sweep is None:
        raise ConfigError(["sweep: missing; a config for 'sweep' needs a sweep section"])
    out = Path(args.out)
    cache = _cache(args)
    kwargs: dict[str, Any] = {"workers": args.workers, "cache": cache}
    if args.ray is not None:
        from rastergen.cluster.sweep import sweep_on_ray

        options = _ray_options(args, cache)
        result = sweep_on_ray(
            config, Path(args.config), out, options, args.resume, args.force, **kwargs
        )
    else:
        result = run_sweep(config, Path(args.config), out, args.resume, args.force, **kwargs)
    rows = [r.row for r in result.results]
    feasible = sum(bool(r.get("feasible")) for r in rows)
    rate = f", {result.scored / result.seconds:.2f} plans/s" if result.scored else ""
    _say(
        f"{result.plans} plans in {out} ({feasible} feasible; {result.scored} scored in "
        f"{result.seconds:.1f} s{rate})"
    )
    top = top_plans(rows, config.sweep.top)
    if top:
        _say(f"top {len(top)} by coverage at {config.sweep.targets.gsd_mm} mm/px:")
        _say(console_table(rows, top))
    _say(f"  report: {out / 'report.html'}; table: {out / 'sweep.csv'}")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Score a model's predictions (index PNGs per label set, named like the frames)
    against a dataset's ground truth: IoU, precision, recall and F1 per class, by split,
    building, plan kind, damage state and GSD; boundary-tolerant mask scores;
    confusion matrices; a Markdown, HTML and JSON report."""
    from rastergen.evaluate.report import write_report
    from rastergen.evaluate.run import evaluate, evaluate_masks, found_sets, metrics

    dataset, predictions = Path(args.dataset), Path(args.predictions)
    if args.tolerance < 0:
        raise ConfigError([f"--tolerance: {args.tolerance}; a distance in pixels, >= 0"])
    out = Path(args.out) if args.out else predictions.with_name(predictions.name + "-eval")
    sets = args.sets.split(",") if args.sets else None
    if args.masks is not None:  # masks from outside rastergen, as crack datasets ship them
        if args.masks not in ("crack", "spall", "rebar"):
            raise ConfigError([f"--masks: {args.masks!r}; allowed: crack, spall, rebar"])
        results = evaluate_masks(dataset, predictions, args.masks, args.tolerance)
    else:
        instances = predictions / "instances.json"
        if sets is None and instances.is_file() and not found_sets(predictions, required=False):
            results = {}  # instance predictions alone
        else:
            results = evaluate(dataset, predictions, sets, args.tolerance)
    m = metrics(results, args.tolerance)
    if args.masks is None and (predictions / "instances.json").is_file():
        from rastergen.evaluate.instances import score_instances

        m["instances"] = score_instances(dataset, predictions / "instances.json")
        _say(f"instances: AP {_score(m['instances']['all']['AP'])} (COCO segm)")
    write_report(out, m, f"{predictions.name} on {dataset.name}")
    for s, r in m["sets"].items():
        miss = f", {r['missing']} frames without a prediction" if r["missing"] else ""
        _say(f"{s}: {r['frames']} frames, mean IoU {_score(r['all']['mean_iou'])}{miss}")
        if "tolerant" in r:
            t = r["tolerant"]["all"]
            _say(f"  within {args.tolerance:g} px: F1 {_score(t['f1'])}")
    _say(f"  report: {out / 'report.html'}; metrics: {out / 'metrics.json'}")
    return 0


def _score(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f}"


def cmd_baseline(args: argparse.Namespace) -> int:
    """A reference predictor with no trained weights, to run the evaluation loop: a
    classical crack detector (Frangi or black-hat filtering of the RGB) and a
    majority-class damage-state predictor; writes predictions rastergen evaluate reads."""
    from rastergen.evaluate.baseline import run_baseline

    info = run_baseline(Path(args.dataset), Path(args.out), args.detector, args.threshold)
    _say(
        f"{info['frames']} frames predicted into {args.out}: cracks by {args.detector}, "
        f"every component pixel {info['damage_state']['majority']}"
    )
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    """A dataset's labels as COCO instances (components, exact RLE masks, damage states)
    and COCO panoptic (components as things, the scene classes as stuff)."""
    from rastergen.dataset.coco import export

    formats = tuple(args.format.split(","))
    written = export(Path(args.dataset), Path(args.out), formats, args.split)
    for path in written:
        _say(f"  {path}")
    return 0


def cmd_tune(args: argparse.Namespace) -> int:
    """Edit a flight path around the config's damaged building in the browser: live
    raster view, coverage and crack recall as you drag, save as plan YAML, CSV or
    QGroundControl .plan, and generate its dataset."""
    from rastergen.tune import LOCAL_HOSTS, serve
    from rastergen.tune.files import read_plan

    config = pipeline.load_config(args.config)
    plan = read_plan(Path(args.plan)) if args.plan else None
    workdir = Path(args.workdir)
    if workdir.exists() and not workdir.is_dir():
        raise ConfigError([f"--workdir: {workdir} exists and is not a folder"])
    workdir.mkdir(parents=True, exist_ok=True)
    if args.host not in LOCAL_HOSTS:
        _say(
            f"warning: --host {args.host}: the tuner is reachable from other machines; "
            "it has no login, so anyone who reaches it can read and write its working folder"
        )
    _say(f"opening building {args.building or 0} of {args.config} (the first time: minutes)...")
    serve(
        config,
        Path(args.config),
        workdir,
        _cache(args),
        plan,
        args.host,
        args.port,
        args.building,
        args.min_standoff,
        on_ready=lambda url: _say(f"rastergen tune: open {url}  (Ctrl-C stops)"),
    )
    return 0


def _workers(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a whole number") from None
    if not 1 <= v <= 256:
        raise argparse.ArgumentTypeError(f"{text!r}: allowed: 1..256")
    return v


def _cache(args: argparse.Namespace) -> SceneCache | None:
    """The prepared-scene cache the options ask for (None with ``--no-cache``)."""
    if getattr(args, "no_cache", False):
        return None
    return SceneCache(Path(args.cache_dir) if getattr(args, "cache_dir", None) else None)


def cmd_prepare(args: argparse.Namespace) -> int:
    """Prepare every building of the config for rendering and store it in the scene
    cache (analysis, damage, materials, texture pages and mip chains), so that
    ``generate`` and ``render`` open it in seconds."""

    config = pipeline.load_config(args.config)
    cache = SceneCache(Path(args.cache_dir) if args.cache_dir else None)
    damaged = config.dataset.damaged if config.dataset is not None else True
    runs = [
        pipeline.BuildingRun(config, k, damaged, Path(args.config).parent, cache=cache)
        for k in range(config.building_count())
    ]
    for run in runs:
        t0 = time.perf_counter()
        had = cache.path(run.key).exists()
        run.prepared  # noqa: B018 - read or made and stored
        dt = time.perf_counter() - t0
        _say(
            f"{run.building.spec.name}: {'already prepared' if had else 'prepared'} in "
            f"{dt:.1f} s ({run.key})"
        )
    cache.wait()
    for run in runs:
        path = cache.path(run.key)
        if path.exists():
            _say(f"  {path} ({path.stat().st_size / 2**20:.0f} MB)")
    return 0


def cmd_cache(args: argparse.Namespace) -> int:
    """List or prune the prepared-scene cache."""
    cache = SceneCache(Path(args.cache_dir) if args.cache_dir else None)
    if args.action == "list":
        entries = cache.entries()
        sys.stdout.write(
            f"{cache.root}: {len(entries)} entries, "
            f"{sum(e.size for e in entries) / 2**20:.0f} MB "
            f"(cap {cache.max_bytes / 2**30:g} GB)\n"
        )
        for e in reversed(entries):  # most recently used first
            lab = e.label
            what = (
                "unreadable"
                if lab.get("unreadable")
                else f"{lab.get('building')} #{lab.get('index')}"
                f"{' damaged' if lab.get('damaged') else ''}"
                f"{' in city' if lab.get('city') else ''}"
            )
            used = time.strftime("%Y-%m-%d %H:%M", time.localtime(e.used))
            sys.stdout.write(f"  {e.key}  {e.size / 2**20:8.1f} MB  {used}  {what}\n")
        return 0
    if args.max_gb is not None:
        removed = cache.evict(int(args.max_gb * 2**30))
    else:
        older = args.older_than_days * 86400 if args.older_than_days is not None else None
        removed = cache.prune(older, everything=args.all)
    _say(
        f"removed {len(removed)} entries, {sum(e.size for e in removed) / 2**20:.0f} MB; "
        f"{cache.total_bytes() / 2**20:.0f} MB left in {cache.root}"
    )
    return 0


def cmd_damage(args: argparse.Namespace) -> int:
    """Damage of every wall, column and beam: states, Table 4 parameters, crack, spall
    and rebar masks; the damage table and figures (and the masks, with --masks)."""

    stage = Staging(Path(args.out), "damage")  # refuses a folder it may not replace
    config = pipeline.load_config(args.config)
    run = pipeline.BuildingRun(config, base_dir=Path(args.config).parent)
    damage, building = run.damage, run.building
    with stage:
        write_report(damage, config.damage, stage.dir, building, list(run.response.walls))
        if args.masks:
            write_masks(damage, building, stage.dir / "masks")
        written = stage.commit()
    by_class: dict[str, list[int]] = {}
    for d in damage:
        by_class.setdefault(d.cls, []).append(d.params.state)
    _say(f"{building.spec.name}: DS0-DS3 = {state_counts(damage).tolist()}")
    for cls, states in by_class.items():
        _say(f"  {cls}: {len(states)}, DS0-DS3 = {[states.count(k) for k in range(4)]}")
    for path in written:
        _say(f"  wrote {path}")
    return 0


def cmd_presets(args: argparse.Namespace) -> int:
    """List the bundled building presets and families."""
    for kind in ("families", "buildings"):
        folder = config_path(kind)
        sys.stdout.write(f"{kind} ({folder}):\n")
        for p in sorted(folder.glob("*.yaml")):
            sys.stdout.write(f"  {p.stem}\n")
    return 0


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected WIDTHxHEIGHT, e.g. 960x720") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise argparse.ArgumentTypeError(f"{text!r}: each side must be 16..8192 pixels")
    return w, h


_CACHE_DIR_HELP = (
    "prepared-scene cache folder (default: $RASTERGEN_CACHE_DIR, else ~/.cache/rastergen/scenes)"
)


def _cache_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--cache-dir", help=_CACHE_DIR_HELP)
    p.add_argument(
        "--no-cache",
        action="store_true",
        help="prepare the scene in memory only: neither read nor write the scene cache",
    )


def _ray_options(args: argparse.Namespace, cache: SceneCache | None) -> Any:
    """The ``RayOptions`` of ``--ray [ADDRESS]`` and its companions."""
    from rastergen.cluster import RayOptions

    if cache is None:
        raise ConfigError(
            [
                "--no-cache: --ray shares prepared scenes between workers through the scene "
                "cache; drop --no-cache (and see --cache-dir)"
            ]
        )
    return RayOptions(
        address=None if args.ray == "local" else args.ray,
        num_cpus=args.ray_cpus,
        render_cpus=args.render_cpus,
        **({"chunk_frames": args.ray_chunk} if getattr(args, "ray_chunk", None) else {}),
    )


def _ray_arguments(p: argparse.ArgumentParser, chunks: bool) -> None:
    p.add_argument(
        "--ray",
        nargs="?",
        const="local",
        metavar="ADDRESS",
        help="run the shards as Ray tasks (extra rastergen[ray]): no ADDRESS starts a "
        "local Ray on this machine; auto, HOST:PORT or ray://HOST:PORT joins a cluster "
        "(docs/cluster.md)",
    )
    p.add_argument(
        "--ray-cpus",
        type=_workers,
        help="CPUs of the local Ray instance that --ray without ADDRESS starts "
        "(default: every core)",
    )
    p.add_argument(
        "--render-cpus",
        type=_workers,
        help="with --ray: CPUs of each render task, its worker's llvmpipe threads (default 2, "
        "at most a node's CPUs)",
    )
    if chunks:
        p.add_argument(
            "--ray-chunk",
            type=_workers,
            help="with --ray: frames per render task, at most (default 16; no file changes)",
        )


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: must be >= 0")
    return v


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rastergen",
        description="Synthetic inspection testbeds of earthquake-damaged RC buildings.",
    )
    parser.add_argument("--version", action="version", version=f"rastergen {__version__}")
    parser.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        help="debug messages, including the output of the OpenSees worker processes",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("building", help=cmd_building.__doc__, description=cmd_building.__doc__)
    p.add_argument("config", help="run config YAML (e.g. configs/default.yaml)")
    p.add_argument("--out", required=True, help="output folder (created if missing)")
    p.add_argument("--no-preview", action="store_true", help="skip the PNG preview (no OpenGL)")
    p.add_argument(
        "--preview-size",
        type=_size,
        default=(960, 720),
        metavar="WxH",
        help="preview image size (default 960x720)",
    )
    p.set_defaults(func=cmd_building)

    p = sub.add_parser("render", help=cmd_render.__doc__, description=cmd_render.__doc__)
    p.add_argument("config", help="run config YAML; its 'render' section sets the camera")
    p.add_argument("--out", required=True, help="output folder (created if missing)")
    p.add_argument("--width", type=int, help="image width in pixels")
    p.add_argument("--height", type=int, help="image height in pixels")
    p.add_argument(
        "--eye",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help="camera centre (world metres); with --target, replaces the orbit",
    )
    p.add_argument(
        "--target", type=float, nargs=3, metavar=("X", "Y", "Z"), help="point the camera looks at"
    )
    p.add_argument("--sensor", help="dji_phantom3, nikon_d3300, or none (pinhole, --hfov)")
    p.add_argument("--hfov", type=float, help="horizontal field of view of a pinhole (deg)")
    p.add_argument("--passes", help="comma-separated passes (default: all)")
    p.add_argument("--msaa", type=int, help="RGB multisampling: 1, 2, 4 or 8")
    p.add_argument(
        "--backend", choices=["raster", "cycles"], help="raster (default) or cycles (Blender)"
    )
    p.add_argument(
        "--damaged",
        action="store_true",
        help="analyse and damage the building first (cached FE panels), then render it with "
        "procedural materials showing its cracks, spalls and exposed rebar",
    )
    _cache_options(p)
    p.set_defaults(func=cmd_render)

    p = sub.add_parser("analyze", help=cmd_analyze.__doc__, description=cmd_analyze.__doc__)
    p.add_argument("config", help="run config YAML; its 'structure' section sets the motion")
    p.add_argument("--out", required=True, help="output folder (created if missing)")
    p.add_argument("--no-local", action="store_true", help="global analysis only")
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser("damage", help=cmd_damage.__doc__, description=cmd_damage.__doc__)
    p.add_argument("config", help="run config YAML ('structure' and 'damage' sections)")
    p.add_argument("--out", required=True, help="output folder (created if missing)")
    p.add_argument(
        "--masks",
        action="store_true",
        help="also write every component's masks and depth maps (masks/<component>.npz)",
    )
    p.set_defaults(func=cmd_damage)

    p = sub.add_parser("generate", help=cmd_generate.__doc__, description=cmd_generate.__doc__)
    p.add_argument("config", help="run config YAML with a 'dataset' section")
    p.add_argument("--out", required=True, help="dataset folder (created if missing)")
    p.add_argument(
        "--resume", action="store_true", help="complete an interrupted run of the same config"
    )
    p.add_argument(
        "--force", action="store_true", help="replace a dataset of another config in --out"
    )
    p.add_argument(
        "--backend", choices=["raster", "cycles"], help="override render.backend of the config"
    )
    p.add_argument(
        "--write-threads",
        type=_workers,
        default=2,
        help="threads encoding and writing frames while the next render (default 2)",
    )
    p.add_argument(
        "--write-queue",
        type=_workers,
        default=4,
        help="frames at most waiting to be written; rendering waits beyond (default 4)",
    )
    _cache_options(p)
    _ray_arguments(p, chunks=True)
    p.set_defaults(func=cmd_generate)

    p = sub.add_parser("sweep", help=cmd_sweep.__doc__, description=cmd_sweep.__doc__)
    p.add_argument("config", help="run config YAML with a 'sweep' section")
    p.add_argument("--out", required=True, help="sweep folder (created if missing)")
    p.add_argument(
        "--resume", action="store_true", help="complete an interrupted sweep of the same config"
    )
    p.add_argument(
        "--force", action="store_true", help="replace a sweep of another config in --out"
    )
    p.add_argument(
        "--workers",
        type=_workers,
        help="worker processes, one renderer each (default: one per core; 1 with --no-cache)",
    )
    _cache_options(p)
    _ray_arguments(p, chunks=False)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("evaluate", help=cmd_evaluate.__doc__, description=cmd_evaluate.__doc__)
    p.add_argument(
        "dataset", help="a dataset folder (rastergen generate), or with --masks a folder of masks"
    )
    p.add_argument(
        "predictions",
        help="folder with a sub-folder of PNGs per label set scored (component, "
        "damage_state, crack, ...), each named like its frame",
    )
    p.add_argument("--out", help="evaluation folder (default: PREDICTIONS-eval beside it)")
    p.add_argument("--sets", help="comma-separated label sets to score (default: every one found)")
    p.add_argument(
        "--masks",
        metavar="SET",
        help="DATASET is a folder of SET (crack, spall, rebar) masks from outside rastergen "
        "(real photos' ground truth, 0/255 images), matched to predictions by file name",
    )
    p.add_argument(
        "--tolerance",
        type=float,
        default=2.0,
        help="pixels within which a mask's pixel counts as matched, for the tolerant score",
    )
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("baseline", help=cmd_baseline.__doc__, description=cmd_baseline.__doc__)
    p.add_argument("dataset", help="a dataset folder (rastergen generate)")
    p.add_argument("--out", required=True, help="predictions folder (crack/, damage_state/)")
    p.add_argument(
        "--detector", default="frangi", help="crack detector: frangi (default) or blackhat"
    )
    p.add_argument(
        "--threshold",
        type=float,
        help="frangi: share of the frame's largest response (default 0.15); blackhat: grey "
        "levels (default 25)",
    )
    p.set_defaults(func=cmd_baseline)

    p = sub.add_parser("export", help=cmd_export.__doc__, description=cmd_export.__doc__)
    p.add_argument("dataset", help="a dataset folder (rastergen generate)")
    p.add_argument("--out", required=True, help="folder for the COCO files")
    p.add_argument(
        "--format", default="instances,panoptic", help="instances, panoptic or both (default)"
    )
    p.add_argument("--split", help="only this split's frames (default: every frame)")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("tune", help=cmd_tune.__doc__, description=cmd_tune.__doc__)
    p.add_argument("config", help="run config YAML")
    p.add_argument(
        "--plan", help="start from this plan YAML (any kind), waypoint CSV or QGroundControl .plan"
    )
    p.add_argument("--port", type=int, default=8080, help="port (default 8080; 0: any free one)")
    p.add_argument(
        "--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1: this machine)"
    )
    p.add_argument(
        "--workdir",
        default=".",
        help="the only folder the page reads and writes files in (default: the current one)",
    )
    p.add_argument("--building", type=int, help="building index (default: the sweep's, else 0)")
    p.add_argument(
        "--min-standoff",
        type=_positive,
        metavar="M",
        help="least distance from the building (default: the start plan's min_standoff_m)",
    )
    _cache_options(p)
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser("prepare", help=cmd_prepare.__doc__, description=cmd_prepare.__doc__)
    p.add_argument("config", help="run config YAML")
    p.add_argument("--cache-dir", help=_CACHE_DIR_HELP)
    p.set_defaults(func=cmd_prepare)

    p = sub.add_parser("cache", help=cmd_cache.__doc__, description=cmd_cache.__doc__)
    p.add_argument("action", choices=["list", "prune"])
    p.add_argument("--cache-dir", help=_CACHE_DIR_HELP)
    how = p.add_mutually_exclusive_group()
    how.add_argument("--all", action="store_true", help="prune: remove every entry")
    how.add_argument(
        "--older-than-days",
        type=_positive,
        metavar="DAYS",
        help="prune: remove entries unused for DAYS days",
    )
    how.add_argument(
        "--max-gb",
        type=_positive,
        metavar="GB",
        help="prune: remove the least recently used entries until GB are left "
        "(default: RASTERGEN_CACHE_MAX_GB, 20)",
    )
    p.set_defaults(func=cmd_cache)

    p = sub.add_parser("presets", help=cmd_presets.__doc__, description=cmd_presets.__doc__)
    p.set_defaults(func=cmd_presets)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    progress.configure_logging(args.verbose)
    huge = set_huge_pages(False)  # the whole command: rastergen.memory
    try:
        return _run(args)
    finally:
        if huge is not None:
            set_huge_pages(huge)


def _run(args: argparse.Namespace) -> int:
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except RastergenError as err:
        _say(f"rastergen {args.command}: error: {err}")
        return err.exit_code
    except KeyboardInterrupt:
        _say("interrupted")
        return 130


if __name__ == "__main__":
    sys.exit(main())
