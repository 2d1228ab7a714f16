"""The sweep engine: plans -> views -> scores, with long-lived renderers, resumable.

``SweepSession`` holds what scoring needs and keeps it open across plans: the
building's prepared scene (from the prepared-scene store), one raster renderer, the
building's surface samples with their inspectable part marked, and a ``Scorer``.
``score_plan`` turns one set of axis values into a row of the sweep table. Every plan
flies the same seeded jitter (``config.building_seeds(k).child("sweep", "views")``:
common random numbers, so that two plans differ only by their axes).

``run_sweep`` scores a config's sweep into a folder: the surface samples (made once per
building and spacing, kept beside the prepared scene in the scene cache, or in the
folder as ``surface.npz`` without a cache), ``results/<plan>.json`` (one per scored
plan, written atomically: a killed sweep keeps every finished plan and ``resume``
scores only the others), then the tables and the report (``rastergen.sweep.report``).
With ``workers`` > 1 each worker process opens its own session from the scene store
(one renderer per core); results are ordered by plan number, never by finishing order,
so the tables are the same bytes for any number of workers and after any interruption.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import shutil
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from rastergen import progress as progress_
from rastergen.cameras.plans import plan_views
from rastergen.cameras.poses import PlanError, View
from rastergen.cameras.waypoints import view_pose
from rastergen.dataset.folder import config_hash
from rastergen.dataset.writer import atomic_write
from rastergen.errors import ConfigError, RastergenError
from rastergen.pipeline import BuildingRun
from rastergen.render import RasterRenderer
from rastergen.render.occlusion import OcclusionPass, merge_meshes
from rastergen.scene import Scene
from rastergen.spec import RunConfig
from rastergen.spec.sweep import ScoringSpec, SweepSpec, TargetSpec, apply_axes
from rastergen.store.cache import SceneCache
from rastergen.sweep.flight import blur_px, flight_cost, slowest_shutter_s
from rastergen.sweep.metrics import plan_metrics, visible_names
from rastergen.sweep.score import PlanAccumulator, Scorer, exterior_only, mark_exterior, overlaps
from rastergen.sweep.surface import ARRAY_FIELDS, Surface, sample_surface

FORMAT = 1


def sweep_spec(config: RunConfig) -> SweepSpec:
    if config.sweep is None:
        raise ConfigError(["sweep: missing; a config for 'sweep' needs a sweep section"])
    return config.sweep


def plan_ids(count: int) -> list[str]:
    width = max(4, len(str(count - 1)))
    return [f"p{i:0{width}d}" for i in range(count)]


# -- the surface file -----------------------------------------------------------------
@dataclass(frozen=True)
class Occluders:
    """What the occlusion pass draws (``rastergen.render.occlusion``): every mesh of the
    scene but the spall reliefs, as one vertex array, one face array and per-vertex
    instance ids."""

    vertices: np.ndarray  # (V, 3) float32
    faces: np.ndarray  # (F, 3) uint32
    instance: np.ndarray  # (V,) uint32

    @classmethod
    def of(cls, meshes) -> Occluders:
        return cls(*merge_meshes([m for m in meshes if not m.inside_spall]))


def save_surface(surface: Surface, occluders: Occluders, path: Path, digest: str) -> None:
    """The surface samples and the occluders of one building, in one ``.npz``."""
    comps = json.dumps({str(k): list(v) for k, v in sorted(surface.components.items())})
    occ = {f"occ_{k}": getattr(occluders, k) for k in ("vertices", "faces", "instance")}

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            arrays = {**surface.arrays(), **occ, "components": np.array(comps)}
            np.savez(fh, digest=np.array(digest), **arrays)

    atomic_write(path, write)


def load_surface(path: Path, digest: str) -> tuple[Surface, Occluders] | None:
    """What ``save_surface`` wrote at ``path`` for ``digest``; None when absent or for
    another digest."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z["digest"]) != digest:
                return None
            arrays: dict[str, Any] = {k: z[k] if k in z.files else None for k in ARRAY_FIELDS}
            occ = Occluders(*(z[f"occ_{k}"] for k in ("vertices", "faces", "instance")))
            comps = json.loads(str(z["components"]))
    except (OSError, KeyError, ValueError):
        return None
    components = {int(k): (str(v[0]), int(v[1]), int(v[2])) for k, v in comps.items()}
    return Surface(**arrays, components=components), occ


# -- one session --------------------------------------------------------------------
@dataclass
class PlanResult:
    index: int
    row: dict[str, Any]
    poses: list[list[float]]  # x, y, z, yaw, pitch, roll per view
    visible: list[str]  # damaged components whose damage is visible

    def to_json(self) -> dict[str, Any]:
        return {"index": self.index, "row": self.row, "poses": self.poses, "visible": self.visible}

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> PlanResult:
        return cls(int(d["index"]), dict(d["row"]), list(d["poses"]), list(d["visible"]))


class ScoringSession:
    """A building ready to score views on: its prepared scene (opened on first use), one
    raster renderer, the inspectable surface samples and a ``Scorer`` (module
    docstring); what a sweep and the trajectory tuner (``rastergen.tune``) share."""

    def __init__(
        self,
        config: RunConfig,
        base_dir: Path,
        cache: SceneCache | None,
        surface_path: Path | None = None,
        digest: str = "",
        *,
        scoring: ScoringSpec,
        targets: TargetSpec,
    ) -> None:
        self.config, self.base_dir = config, base_dir
        self.scoring, self.targets = scoring, targets
        k = scoring.building  # checked against the buildings by the config
        damaged = config.dataset.damaged if config.dataset is not None else True
        self.run = BuildingRun(config, k, damaged, base_dir, cache=cache)
        self.bounds = self.run.building.bounds()
        town = self.run.city
        self.obstacles = town.obstacles if town is not None else None
        # as ``generate`` renders (the tuner's live RGB view): the config's AO bake
        self.renderer = RasterRenderer(
            ambient_occlusion=config.render.ambient_occlusion,
            ao_directions=config.render.ambient_occlusion_directions,
            windows=config.render.windows,
        )
        # scoring needs the surface samples and the occluders' geometry only: the
        # prepared scene (textures and all) is opened just to make them, once per
        # building and spacing, and for heat maps (``scene``)
        saved = None if surface_path is None else load_surface(surface_path, digest)
        if saved is None:
            scene = self.scene
            surface = sample_surface(scene.meshes, scoring.spacing_m)
            surface = mark_exterior(self.renderer, scene, surface)
            occluders = Occluders.of(scene.meshes)
            if surface_path is not None:
                save_surface(surface, occluders, surface_path, digest)
        else:
            surface, occluders = saved
        self.surface = exterior_only(surface)
        occlusion = OcclusionPass(
            self.renderer, occluders.vertices, occluders.faces, occluders.instance
        )
        self.scorer = Scorer(occlusion, self.surface, scoring.width)

    @cached_property
    def scene(self) -> Scene:
        """The building's prepared scene (opened on first use)."""
        return self.run.scene()

    def close(self) -> None:
        self.scorer.close()
        self.renderer.close()

    def accumulate(
        self, views: list[View], scorer: Scorer | None = None, keep_views: bool = True
    ) -> PlanAccumulator:
        """The plan's sums over ``views``, scored by ``scorer`` (the session's by default);
        ``keep_views`` keeps each view's result (the overlaps need them)."""
        acc = self.accumulator()
        for v in views:
            acc.add((scorer or self.scorer).see(v.camera), keep_views)
        return acc

    def accumulator(self) -> PlanAccumulator:
        """An empty ``PlanAccumulator`` for this surface and the targets."""
        t = self.targets
        return PlanAccumulator(
            len(self.surface),
            len(self.surface.crack_width_mm),
            t.gsd_mm,
            math.cos(math.radians(t.max_incidence_deg)),
        )


class SweepSession(ScoringSession):
    """A building ready to score a sweep's plans on (module docstring)."""

    def __init__(
        self,
        config: RunConfig,
        base_dir: Path,
        cache: SceneCache | None,
        surface_path: Path | None = None,
        digest: str = "",
    ) -> None:
        self.spec = sweep_spec(config)
        super().__init__(
            config,
            base_dir,
            cache,
            surface_path,
            digest,
            scoring=self.spec.scoring,
            targets=self.spec.targets,
        )

    def views(self, values: dict[str, Any], pid: str) -> tuple[list[View], Any]:
        """The views of the plan with axis ``values`` (raises ``PlanError``), and its
        flight spec."""
        plan, flight, cam, size = apply_axes(self.spec, values, self.config.render.camera)
        plan = plan.model_copy(update={"name": pid})
        w, h = size or (self.config.render.width, self.config.render.height)
        rng = self.config.building_seeds(self.spec.scoring.building).child("sweep", "views").rng()
        views = plan_views(
            plan, self.bounds, cam, w, h, rng, obstacles=self.obstacles, base_dir=self.base_dir
        )
        return views, flight

    def score_plan(self, index: int, pid: str, values: dict[str, Any]) -> PlanResult:
        """One row of the sweep table; a plan that cannot be flown (a view inside the
        building or an obstacle, too close, no view) is a row with ``feasible`` False and
        the reason, never an error."""
        t = self.spec.targets
        row: dict[str, Any] = {"plan": pid, "kind": self.spec.plan.kind}
        row |= {f"axis.{k}": _cell(v) for k, v in values.items()}
        try:
            views, flight = self.views(values, pid)
            acc = self.accumulate(views)
        except (PlanError, RastergenError) as err:
            row |= {"feasible": False, "reason": str(err)}
            return PlanResult(index, row, [], [])
        row |= {"feasible": True, "reason": ""}
        poses = [list(view_pose(v)) for v in views]
        centres = np.array([p[:3] for p in poses])
        cost = flight_cost(centres, np.array([p[3] for p in poses]), flight)
        row |= cost.row()
        metrics = plan_metrics(self.surface, acc, t.views_per_point, t.detect_px, t.measure_px)
        front, side = overlaps(acc.views)
        row |= metrics
        row["overlap_front"], row["overlap_side"] = front, side
        fine = float(metrics["gsd_p5_mm"])
        row["blur_px"] = blur_px(flight, fine)
        row["blur_ok"] = bool(row["blur_px"] <= t.blur_px)
        row["slowest_shutter_s"] = slowest_shutter_s(flight, fine, t.blur_px)
        return PlanResult(index, row, poses, visible_names(self.surface, acc, t.detect_px))


def _cell(v: Any) -> Any:
    """An axis value as a table cell: lists as compact JSON."""
    if isinstance(v, list | dict):
        return json.dumps(v, separators=(",", ":"))
    return v


# -- worker processes ---------------------------------------------------------------
_session: SweepSession | None = None


def init_worker(
    config: RunConfig,
    base_dir: Path,
    cache_root: Path,
    surface: Path,
    digest: str,
    workers: int,
) -> None:
    """Open this worker process's ``SweepSession`` (``score_job`` scores with it)."""
    global _session
    if _session is not None:
        _session.close()
    # llvmpipe rasterizes on as many threads as there are cores; with a worker per core
    # that oversubscribes them (set LP_NUM_THREADS yourself to choose)
    os.environ.setdefault("LP_NUM_THREADS", str(max(1, (os.cpu_count() or 1) // workers)))
    progress_.set_enabled(False)
    _session = SweepSession(config, base_dir, SceneCache(cache_root), surface, digest)


def score_job(job: tuple[int, str, dict[str, Any]]) -> dict[str, Any]:
    assert _session is not None
    return _session.score_plan(*job).to_json()


#: scores jobs elsewhere: (``init_worker``'s arguments, jobs) -> ``score_job`` results
Executor = Callable[
    [tuple[Any, ...], list[tuple[int, str, dict[str, Any]]]], Iterator[dict[str, Any]]
]


# -- the sweep ----------------------------------------------------------------------
@dataclass
class SweepResult:
    plans: int
    scored: int  # plans scored by this run
    seconds: float
    results: list[PlanResult]
    out: Path


def _open_folder(out: Path, digest: str, resume: bool, force: bool) -> None:
    if out.exists() and not out.is_dir():
        raise ConfigError([f"--out: {out} exists and is not a folder"])
    if not out.exists() or not any(out.iterdir()):
        return
    meta_path = out / "sweep.json"
    if not meta_path.is_file():
        raise ConfigError(
            [f"--out: {out} is not empty and holds no rastergen sweep; refusing to write there"]
        )
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as err:
        raise ConfigError([f"--out: {meta_path} is unreadable ({err})"]) from None
    if force:
        for name in ("results", "plans", "heatmaps"):
            shutil.rmtree(out / name, ignore_errors=True)
        for name in (
            "sweep.json",
            "surface.npz",
            "sweep.csv",
            "sweep.parquet",
            "pareto.png",
            "report.html",
        ):
            (out / name).unlink(missing_ok=True)
        return
    if meta.get("config_hash") != digest:
        raise ConfigError(
            [
                f"--out: {out} holds the sweep of another config (hash {meta.get('config_hash')}, "
                f"this one {digest}); use --force to replace it or another folder"
            ]
        )
    if not resume and any((out / "results").glob("p*.json")):
        raise ConfigError(
            [
                f"--out: {out} already holds this config's sweep; use --resume to complete "
                "it or --force to start over"
            ]
        )


def _done(out: Path, ids: list[str]) -> dict[int, PlanResult]:
    found: dict[int, PlanResult] = {}
    folder = out / "results"
    for tmp in folder.glob(".*.tmp*"):  # what a killed run left half-written
        tmp.unlink(missing_ok=True)
    for i, pid in enumerate(ids):
        path = folder / f"{pid}.json"
        if path.is_file():
            try:
                found[i] = PlanResult.from_json(json.loads(path.read_text(encoding="utf-8")))
            except (OSError, ValueError, KeyError):
                continue  # unreadable: score it again
    return found


def surface_revision() -> str:
    """A digest of the code that makes surface samples (a change makes new files)."""
    import hashlib

    h = hashlib.sha256(str(FORMAT).encode())
    for name in ("surface.py", "score.py"):
        h.update((Path(__file__).parent / name).read_bytes())
    return h.hexdigest()[:12]


def surface_file(
    config: RunConfig,
    base_dir: Path,
    cache: SceneCache | None,
    out: Path,
    scoring: ScoringSpec | None = None,
) -> tuple[Path, str]:
    """Where the surface samples of ``scoring``'s building and spacing (default: the
    sweep's) are kept, and their digest: beside the prepared scene in the cache (every
    sweep and tuner of that building and spacing shares them), else in ``out``."""
    scoring = scoring or sweep_spec(config).scoring
    k, spacing = scoring.building, scoring.spacing_m
    damaged = config.dataset.damaged if config.dataset is not None else True
    key = BuildingRun(config, k, damaged, base_dir).key
    digest = f"{key}|{spacing!r}|{surface_revision()}"
    if cache is None:
        return out / "surface.npz", digest
    return cache.sidecar(key, f"surface-{spacing:g}m-{surface_revision()}.npz"), digest


def run_sweep(
    config: RunConfig,
    config_path: Path,
    out: Path,
    resume: bool = False,
    force: bool = False,
    workers: int | None = None,
    cache: SceneCache | None = None,
    progress: bool = True,
    report: bool = True,
    executor: Executor | None = None,
) -> SweepResult:
    """Score every plan of ``config``'s sweep into ``out`` (module docstring). With
    ``executor`` (it needs ``cache``), the pending plans are scored by it instead of
    worker processes here: ``executor(init_worker's arguments, jobs)`` yields each job's
    ``score_job`` result in any order (``rastergen.cluster.sweep``: Ray tasks)."""
    from rastergen.sweep.report import write_outputs

    spec = sweep_spec(config)
    t0 = time.perf_counter()
    digest = config_hash(config.model_dump(mode="json"))
    _open_folder(out, digest, resume, force)
    values = spec.expand(config.seed)
    ids = plan_ids(len(values))
    out.mkdir(parents=True, exist_ok=True)
    meta = {"format": FORMAT, "config_hash": digest, "plans": len(ids)}
    atomic_write(out / "sweep.json", lambda p: p.write_text(json.dumps(meta, indent=2) + "\n"))
    done = _done(out, ids)
    base_dir = Path(config_path).parent
    surface, surface_digest = surface_file(config, base_dir, cache, out)
    session = SweepSession(config, base_dir, cache, surface, surface_digest)
    try:
        pending = [(i, ids[i], values[i]) for i in range(len(ids)) if i not in done]
        n_workers = 1 if cache is None else (workers or os.cpu_count() or 1)
        n_workers = max(1, min(n_workers, len(pending)))

        def keep(res: PlanResult) -> None:
            path = out / "results" / f"{ids[res.index]}.json"
            text = json.dumps(res.to_json(), allow_nan=True)  # key order: the columns
            atomic_write(path, lambda p: p.write_text(text + "\n", encoding="utf-8"))
            done[res.index] = res

        with progress_.task(
            "plans", total=len(ids), unit="plan", initial=len(done), enabled=progress
        ) as bar:
            if executor is not None and pending:
                if cache is None:
                    raise ConfigError(["--no-cache: a sweep's executor needs the scene cache"])
                args = (config, base_dir, cache.root, surface, surface_digest, n_workers)
                for d in executor(args, pending):
                    keep(PlanResult.from_json(d))
                    bar.update()
            elif n_workers == 1:
                for job in pending:
                    keep(session.score_plan(*job))
                    bar.update()
            else:
                assert cache is not None
                ctx = multiprocessing.get_context("spawn")
                args = (config, base_dir, cache.root, surface, surface_digest, n_workers)
                with ctx.Pool(n_workers, initializer=init_worker, initargs=args) as pool:
                    for d in pool.imap_unordered(score_job, pending):
                        keep(PlanResult.from_json(d))
                        bar.update()
        results = [done[i] for i in range(len(ids))]
        if report:
            write_outputs(session, results, out)
    finally:
        session.close()
    return SweepResult(len(ids), len(pending), time.perf_counter() - t0, results, out)
