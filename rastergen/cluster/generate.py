"""``rastergen generate --ray``: the dataset of a config, sharded over a Ray cluster.

The work is the single-process generator's (``rastergen.generate``), cut into Ray
tasks along the shards it already has:

1. ``views``: per building, its frames (survey, view): the driver learns every frame
   id, and with them the manifest's order, without analysing anything.
2. ``panel``: per distinct FE wall panel of the buildings still to make whose
   prepared scene is not in the cache, its nonlinear analysis, into the panel cache.
3. ``prepare``: per building, the prepared scene (global analysis, damage, materials,
   upload plan, AO) from the scene cache or made and stored there, after its panels;
   it returns ``buildings/<b>.json``.
4. ``frames``: per shard (building, survey), its frames in tasks of at most
   ``chunk_frames``, after the building's ``prepare``. Each Ray worker keeps one
   renderer open (``LP_NUM_THREADS`` = the task's CPUs) and the building it rendered
   last, renders and encodes with the single-process writer into a scratch folder of
   its own, and returns the files' bytes and manifest lines.

The driver alone writes into the dataset folder: every file by an atomic rename as a
task's result arrives, the manifest in frame order (results that arrive early wait
for the ones before them), a building's contact sheet once its frames are all in. So
the dataset is the same bytes as a single-process run whatever the number of workers
and whatever order tasks finish in, a worker killed mid-task leaves nothing in the
dataset (Ray runs the task again, ``max_retries``), and ``--resume`` works as it does
without Ray: the manifest lists complete frames only, in frame order.

The caches are the sharing: workers read the prepared scenes and FE panels from
folders that every node must see at the same path (``check_shared``, at start).
"""

from __future__ import annotations

import gc
import importlib.util
import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from types import ModuleType
from typing import Any

from rastergen import progress as progress_
from rastergen.cluster.admission import Admission, Work
from rastergen.cluster.session import (
    RayOptions,
    check_shared,
    ray_errors,
    ray_session,
    render_cpus,
)
from rastergen.dataset.folder import building_id, contact_sheet, write_meta, write_text
from rastergen.dataset.queue import WriteQueue
from rastergen.dataset.writer import atomic_write
from rastergen.errors import ConfigError
from rastergen.generate import (
    FrameJob,
    GenerateResult,
    Progress,
    building_jobs,
    building_record,
    finish_run,
    no_views,
    open_run,
    render_frames,
)
from rastergen.pipeline import BuildingRun, Timing
from rastergen.render import Renderer, renderer_for
from rastergen.spec import RunConfig
from rastergen.store.cache import SceneCache
from rastergen.structure.cache import cached_panel
from rastergen.structure.cache import default_cache_dir as default_panel_dir
from rastergen.structure.components import panel_grid, wall_types

#: Ray's retries of a task whose worker died (killed, out of memory, node lost)
MAX_RETRIES = 3


@dataclass(frozen=True)
class Job:
    """What every task of one run needs; put into the object store once."""

    token: str  # this run's id: a worker's kept state belongs to one run
    config: RunConfig
    base_dir: Path
    cache_root: Path
    panel_dir: Path
    render_cpus: int
    write_threads: int
    write_queue: int


@dataclass(frozen=True)
class Chunk:
    """Consecutive frames of one shard (building, survey): one render task."""

    building: int
    survey: int
    frames: tuple[str, ...]
    views: tuple[int, ...]  # their view indices


# -- the tasks (run in Ray workers) ------------------------------------------------------
_kept: dict[str, Any] = {}  # per worker process: the run token, its renderer and last building


@contextmanager
def light_spawn() -> Iterator[None]:
    """While a task runs: processes it spawns (every OpenSees analysis runs in a fresh
    one, ``rastergen.structure.worker``) import an empty ``__main__``. Ray runs its
    worker as the script ``default_worker.py``, and ``multiprocessing``'s spawn re-runs
    the parent's main script in every child: all of Ray, 0.45 s more per process
    (0.55 against 0.10 s to start one, measured in a Ray task). A main module with a
    ``__spec__`` is imported by name instead, so pointing it at
    ``rastergen._spawn_main`` for the task's duration costs the children
    nothing."""
    main = sys.modules["__main__"]
    saved = getattr(main, "__spec__", None)
    main.__spec__ = importlib.util.find_spec("rastergen._spawn_main")
    try:
        yield
    finally:
        main.__spec__ = saved


def _run_for(job: Job, k: int) -> BuildingRun:
    """Building ``k`` of the run, kept from the worker's last task when it was the same
    (its prepared scene stays loaded), with a fresh ``Timing`` for this task."""
    os.environ["RASTERGEN_PANEL_CACHE_DIR"] = str(job.panel_dir)
    progress_.set_enabled(False)  # the driver shows the progress
    kept = _kept.get("run")
    if kept is None or kept[0] != (job.token, k):
        opts = job.config.dataset
        assert opts is not None
        run = BuildingRun(
            job.config, k, opts.damaged, job.base_dir, Timing(), SceneCache(job.cache_root)
        )
        _kept["run"] = kept = ((job.token, k), run)
    run = kept[1]
    run.timing = Timing()
    return run


def _renderer(job: Job) -> Renderer:
    """The worker's renderer, opened on its first render task and kept open."""
    if _kept.get("renderer_token") != job.token:
        old = _kept.pop("renderer", None)
        if old is not None:
            old.close()
        # llvmpipe draws on LP_NUM_THREADS threads: the CPUs Ray gave this task
        os.environ["LP_NUM_THREADS"] = str(job.render_cpus)
        _kept["renderer"], _kept["renderer_token"] = renderer_for(job.config.render), job.token
    renderer: Renderer = _kept["renderer"]
    return renderer


def views_task(job: Job, k: int) -> list[tuple[str, int, int]]:
    """Building ``k``'s frames in generation order: (frame id, survey, view index)."""
    opts = job.config.dataset
    assert opts is not None
    run = BuildingRun(job.config, k, opts.damaged, job.base_dir)
    return [(j.frame, j.survey, j.view.index) for j in building_jobs(run)]


def _info(kind: str, k: int, start: float, frames: int = 0) -> dict[str, Any]:
    """What the driver keeps of a task for ``timing.json``: kind, building, frames,
    start and end (epoch seconds) and node: the measured per-task costs that
    ``tools/project_cluster.py`` schedules onto larger clusters."""
    import ray

    return {
        "kind": kind,
        "building": k,
        "frames": frames,
        "start": round(start, 3),
        "end": round(time.time(), 3),
        "node": ray.get_runtime_context().get_node_id()[:12],
    }


def panel_task(job: Job, k: int, key: str) -> tuple[None, dict[str, float], dict[str, Any]]:
    """FE wall panel ``key`` of building ``k``, analysed into the panel cache."""
    start = time.time()
    opts = job.config.structure.local
    p, _ = wall_types(job.config.dataset_building_spec(k), opts)[key]
    t = time.perf_counter()
    folder = Path(opts.cache_dir) if opts.cache_dir else job.panel_dir
    with light_spawn():
        cached_panel(p, panel_grid(p, opts.grid), folder, opts.timeout_s)
    return None, {"local analysis": time.perf_counter() - t}, _info("panel", k, start)


def prepare_task(job: Job, k: int) -> tuple[str, dict[str, float], dict[str, Any]]:
    """Building ``k``'s prepared scene, from the scene cache or made and stored there
    (the driver starts it after its FE panels); returns ``buildings/<b>.json``, the stages'
    seconds and the task's ``_info``."""
    start = time.time()
    run = _run_for(job, k)
    with light_spawn():  # the global analyses, and panels not in the cache
        text = building_record(job.config, run)
    assert run.cache is not None
    run.cache.wait()  # stored before the render tasks look for it
    seconds = run.timing.seconds
    # a run that made its scene holds every stage's artefacts (the damage masks, the
    # textures before upload: about 10 GB for a QuakeCity building); render tasks open
    # the stored scene instead, so this worker lets it go
    _kept.pop("run", None)
    del run
    gc.collect()
    return text, seconds, _info("prepare", k, start)


def _scratch_root() -> Path:
    shm = Path("/dev/shm")
    root = shm if shm.is_dir() and os.access(shm, os.W_OK) else Path(tempfile.gettempdir())
    root = root / "rastergen-ray"
    root.mkdir(exist_ok=True)
    for old in root.glob("w*-*"):  # left by workers that were killed mid-task
        pid = old.name[1:].split("-", 1)[0]
        if pid.isdigit() and not Path(f"/proc/{pid}").exists():
            shutil.rmtree(old, ignore_errors=True)
    return root


def frames_task(
    job: Job, chunk: Chunk
) -> tuple[tuple[list[str], dict[str, bytes]], dict[str, float], dict[str, Any]]:
    """Render and encode ``chunk`` (the driver starts it after its building's prepare);
    returns its manifest lines in frame order and its files (path in the dataset ->
    bytes), the stages' seconds and the task's ``_info``."""
    start = time.time()
    run = _run_for(job, chunk.building)
    renderer = _renderer(job)
    views = {v.index: v for v in run.views[chunk.survey]}
    todo = [
        FrameJob(f, chunk.building, chunk.survey, views[i])
        for f, i in zip(chunk.frames, chunk.views, strict=True)
    ]
    timing = run.timing
    with timing.stage("upload"):  # nothing when this worker's renderer has the scene
        renderer.prepare(run.survey_scene(chunk.survey))
    scratch = Path(tempfile.mkdtemp(prefix=f"w{os.getpid()}-", dir=_scratch_root()))
    try:
        lines: list[str] = []
        writes: WriteQueue[str] = WriteQueue(job.write_threads, job.write_queue)
        with writes:
            render_frames(run, todo, renderer, writes, scratch, timing, lines.extend)
        files = {}
        for line in lines:
            for rel in json.loads(line)["files"].values():
                files[rel] = (scratch / rel).read_bytes()
        info = _info("frames", chunk.building, start, len(todo))
        return (lines, files), timing.seconds, info
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


# -- the driver --------------------------------------------------------------------------
def _chunks(frames: list[tuple[str, int, int]], k: int, done: set[str], size: int) -> list[Chunk]:
    """The frames of building ``k`` still to make, as render tasks: per survey, runs of
    at most ``size`` consecutive frames."""
    out: list[Chunk] = []
    todo = [(f, s, i) for f, s, i in frames if f not in done]
    for survey in sorted({s for _, s, _ in todo}):
        mine = [(f, i) for f, s, i in todo if s == survey]
        for a in range(0, len(mine), size):
            part = mine[a : a + size]
            out.append(Chunk(k, survey, tuple(f for f, _ in part), tuple(i for _, i in part)))
    return out


def generate_on_ray(
    config: RunConfig,
    config_path: Path,
    out: Path,
    options: RayOptions,
    resume: bool = False,
    force: bool = False,
    progress: bool = True,
    cache: SceneCache | None = None,
    on_progress: Callable[[int, int], None] | None = None,
    write_threads: int = 2,
    write_queue: int = 4,
) -> GenerateResult:
    """``rastergen.generate.generate`` on Ray (module docstring): the same dataset,
    byte for byte. ``cache`` is the prepared-scene cache every node shares (default:
    ``SceneCache()``, from ``--cache-dir`` or ``$RASTERGEN_CACHE_DIR``)."""
    t0 = time.perf_counter()
    # the checks that need no cluster come first, and nothing is written before the
    # cluster answers and every node sees the caches
    if config.dataset is None:
        raise ConfigError(["dataset: missing; a config for 'generate' needs a dataset section"])
    with WriteQueue[str](write_threads, write_queue):  # its sizes, checked
        pass
    cache = cache or SceneCache()
    panel_dir = Path(config.structure.local.cache_dir or default_panel_dir())
    with ray_session(options) as ray:
        job = Job(
            os.urandom(8).hex(),
            config,
            Path(config_path).parent.resolve(),
            cache.root.resolve(),
            panel_dir.resolve(),
            render_cpus(ray, options),
            write_threads,
            write_queue,
        )
        check_shared(ray, {"scene cache": job.cache_root, "FE panel cache": job.panel_dir})
        writes, digest, done = open_run(config, out, resume, force, write_threads, write_queue)
        with writes:  # the workers write; the driver only renames their files into place
            pass
        with ray_errors(ray):  # a task's own error, as without Ray
            return _drive(ray, job, out, digest, done, options, progress, on_progress, t0)


def _drive(
    ray: ModuleType,
    job: Job,
    out: Path,
    digest: str,
    done: dict[str, dict[str, Any]],
    options: RayOptions,
    progress: bool,
    on_progress: Callable[[int, int], None] | None,
    t0: float,
) -> GenerateResult:
    config, opts = job.config, job.config.dataset
    assert opts is not None
    n = config.building_count()
    timing = Timing()
    remote = ray.remote(max_retries=MAX_RETRIES, retry_exceptions=False)
    views_r = remote(views_task).options(num_cpus=1)
    panel_r = remote(panel_task).options(num_cpus=1)
    # a prepare runs its analyses two at a time and its damage and textures on two
    # threads, and a QuakeCity building's peaks at about 10 GB: it takes a render
    # task's CPUs, so that a node runs at most as many as it runs renderers
    prepare_r = remote(prepare_task).options(num_cpus=job.render_cpus)
    frames_r = remote(frames_task).options(num_cpus=job.render_cpus)
    ref = ray.put(job)
    tasks: list[dict[str, Any]] = []
    cpus = int(ray.cluster_resources().get("CPU", 0))
    # timing.json keeps every task of this run and of the runs it resumes (the parts
    # of a dataset made in several sittings), also when this one is interrupted
    parts = [*_earlier_parts(out), {"cpus": cpus, "tasks": tasks}]
    finished = False
    try:
        with timing.stage("cameras (views tasks)"):
            frames = ray.get([views_r.remote(ref, k) for k in range(n)])
        jobs = [f for per in frames for f in per]
        if not jobs:
            no_views(config)
        out.mkdir(parents=True, exist_ok=True)
        write_meta(out, config, config.model_dump(mode="json"), digest, len(jobs))
        bar = Progress(
            len(jobs),
            sum(f in done for f, _, _ in jobs),
            progress,
            [k for k in range(n) for f, _, _ in frames[k] if f not in done],
            n,
            on_progress,
        )
        chunks = [
            c for k in range(n) for c in _chunks(frames[k], k, set(done), options.chunk_frames)
        ]
        # the driver's work list, in its order (rastergen.cluster.admission): per
        # building its new FE panels, then its prepare; then the render tasks
        work: list[Work] = []
        start: list[Callable[[], Any]] = []  # per work: hand it to Ray, get its ref
        panels: dict[str, int] = {}  # panel key -> its work (one per run)
        prepared: dict[int, int] = {}
        cache = SceneCache(job.cache_root)
        for k in sorted({c.building for c in chunks}):
            needs = []
            run = BuildingRun(config, k, opts.damaged, job.base_dir)
            cold = not cache.path(run.key).is_file()
            if opts.damaged and config.structure.local.enabled and cold:  # FE panels first
                local = config.structure.local
                for key in sorted(wall_types(config.dataset_building_spec(k), local)):
                    if key not in panels:  # a panel key: buildings share wall types
                        panels[key] = len(work)
                        work.append(Work("panel", k, 1))
                        start.append(partial(panel_r.remote, ref, k, key))
                    needs.append(panels[key])
            prepared[k] = len(work)
            work.append(Work("prepare", k, job.render_cpus, tuple(needs)))
            start.append(partial(prepare_r.remote, ref, k))
        first_chunk = len(work)
        for c in chunks:
            work.append(Work("frames", c.building, job.render_cpus, (prepared[c.building],)))
            start.append(partial(frames_r.remote, ref, c))
        queue = Admission(work)

        def submit() -> dict[Any, int]:
            cpus = int(ray.cluster_resources().get("CPU", 0))
            return {start[i](): i for i in queue.admit(cpus)}

        made = _collect(
            ray,
            queue,
            submit,
            first_chunk,
            chunks,
            out,
            opts.contact_sheet,
            frames,
            timing,
            bar,
            tasks,
        )
        timing.add("wall", time.perf_counter() - t0)
        result = finish_run(out, made, timing, {"ray": parts})
        finished = True
        return result
    finally:
        if not finished and (out / "dataset.json").is_file():
            timing.add("wall", time.perf_counter() - t0)
            text = json.dumps({**timing.seconds, "ray": parts}, indent=1)
            write_text(out / "timing.json", text + "\n")


def _earlier_parts(out: Path) -> list[dict[str, Any]]:
    """The Ray tasks of the runs before this one on ``out`` (its ``timing.json``)."""
    try:
        parts = json.loads((out / "timing.json").read_text(encoding="utf-8")).get("ray", [])
    except (OSError, ValueError, AttributeError):
        return []
    return parts if isinstance(parts, list) else []


def _collect(
    ray: ModuleType,
    queue: Admission,
    submit: Callable[[], dict[Any, int]],
    first_chunk: int,
    chunks: list[Chunk],
    out: Path,
    sheets: bool,
    frames: list[list[tuple[str, int, int]]],
    timing: Timing,
    bar: Progress,
    tasks: list[dict[str, Any]],
) -> int:
    """Run ``queue``'s work (``submit`` hands Ray what it admits; work
    ``first_chunk + i`` renders ``chunks[i]``) and take the results as they come:
    files into ``out``, the manifest in frame order, contact sheets when a building
    is complete, each task's ``_info`` and stage seconds into ``tasks``; returns the
    frames made."""
    lines: dict[int, list[str]] = {}
    left = {k: sum(c.building == k for c in chunks) for k in {c.building for c in chunks}}
    head, made = 0, 0
    pending = submit()
    with open(out / "manifest.jsonl", "a", encoding="utf-8") as manifest:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            w = pending.pop(ready[0])
            result, seconds, info = ray.get(ready[0])
            queue.done(w)
            pending.update(submit())  # the next work runs while this result is written
            _add(timing, seconds)
            # its stages' seconds too: a dataset made in resumed parts keeps them all
            tasks.append({**info, "stages": {s: round(dt, 3) for s, dt in seconds.items()}})
            kind, k = queue.work[w].kind, queue.work[w].building
            if kind == "prepare":
                write_text(out / "buildings" / f"{building_id(k)}.json", result)
            elif kind == "frames":
                i = w - first_chunk
                entries, files = result
                t = time.perf_counter()
                for rel, data in files.items():
                    _write_bytes(out / rel, data)
                timing.add("write (driver)", time.perf_counter() - t)
                lines[i] = entries
                while head in lines:  # the manifest in frame order
                    for line in lines.pop(head):
                        manifest.write(line)
                        manifest.flush()
                        bar.tick()
                        made += 1
                    os.fsync(manifest.fileno())
                    b = chunks[head].building
                    left[b] -= 1
                    if left[b] == 0 and sheets:
                        with timing.stage("write (driver)"):
                            contact_sheet(out, [f for f, _, _ in frames[b]], building_id(b))
                    head += 1
    if queue.stuck:  # cannot happen: every work's inputs are earlier work
        raise RuntimeError(f"{queue.unfinished} tasks were never ready")
    return made


def _write_bytes(path: Path, data: bytes) -> None:
    atomic_write(path, lambda tmp: tmp.write_bytes(data))


def _add(timing: Timing, seconds: dict[str, float]) -> None:
    for name, dt in seconds.items():
        timing.add(name, dt)
