"""``rastergen generate``: a complete, exactly annotated dataset (the paper's QuakeCity).

Per building (``b00``, ``b01``, ...) the pipeline (``rastergen.pipeline.BuildingRun``):
spec -> geometry -> global and local analysis -> damage -> materials -> city and
lighting -> the views of every survey -> frames, written into a dataset folder
(``rastergen.dataset.folder``). Generation is sharded by (building, survey): a shard's
views, lighting and files depend on the config, the root seed and the shard alone, so
shards can be made in any order or on other machines and give the same files.

``resume`` skips complete frames (and buildings whose frames are all complete,
without analysing them again), so an interrupted run finishes with the same files as
an uninterrupted one.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from rastergen import progress as progress_
from rastergen.cameras.poses import View
from rastergen.dataset.folder import (
    building_id,
    config_hash,
    contact_sheet,
    open_dataset,
    pixel_counts,
    read_manifest,
    split_of,
    write_frame_files,
    write_meta,
    write_text,
)
from rastergen.dataset.queue import WriteQueue
from rastergen.dataset.stats import write_stats
from rastergen.errors import ConfigError
from rastergen.pipeline import BuildingRun, Timing, stage, survey_seeds
from rastergen.render import Renderer, renderer_for
from rastergen.render.camera_model import camera_shot, flight_directions
from rastergen.render.frame import Frame
from rastergen.spec import RunConfig
from rastergen.store.cache import SceneCache


@dataclass(frozen=True)
class FrameJob:
    frame: str  # frame id: <building>_<plan>_<index>
    building: int
    survey: int
    view: View


def building_jobs(run: BuildingRun) -> list[FrameJob]:
    """The frames of one building in generation order: survey, view (its shards)."""
    assert run.config.dataset is not None
    jobs = []
    for s, views in enumerate(run.views):
        name = run.config.dataset.surveys[s].plan.name
        for v in views:
            jobs.append(FrameJob(f"{building_id(run.k)}_{name}_{v.index:04d}", run.k, s, v))
    return jobs


def frame_jobs(runs: list[BuildingRun]) -> list[FrameJob]:
    """Every frame of the dataset in generation order: building, survey, view."""
    jobs = [job for run in runs for job in building_jobs(run)]
    if not jobs:
        no_views(runs[0].config)
    return jobs


def no_views(config: RunConfig) -> NoReturn:
    """Raise the error of a dataset whose surveys give no views at all."""
    assert config.dataset is not None
    names = ", ".join(s.plan.name for s in config.dataset.surveys)
    raise ConfigError([f"dataset.surveys: {names} give no views of any building"])


def render_passes(config: RunConfig) -> list[str]:
    """The passes a dataset frame renders (normals only when the dataset keeps them)."""
    assert config.dataset is not None
    return [p for p in config.render.passes if p != "normals" or config.dataset.normals]


class Progress:
    """Frames done, frames per second and ETA, and the building whose frames come next
    (``rastergen.progress``: a bar on a terminal, log lines elsewhere; ``enabled=False``:
    debug log lines only)."""

    def __init__(
        self,
        total: int,
        done: int,
        enabled: bool = True,
        buildings: list[int] | None = None,
        count: int = 1,
        on_progress: Callable[[int, int], None] | None = None,
    ) -> None:
        self.total, self.done, self.made = total, done, 0
        self.on_progress = on_progress
        self.todo, self.count = buildings or [], count  # building of each frame to make
        self.task = progress_.Task(
            self._desc(), total, "frame", initial=done, enabled=enabled, interval_s=5.0
        )
        if done >= total:
            self.task.close()

    def _desc(self) -> str:
        if self.count > 1 and self.made < len(self.todo):
            return f"frames, building {self.todo[self.made] + 1}/{self.count}"
        return "frames"

    def tick(self, n: int = 1) -> None:
        self.done += n
        self.made += n
        self.task.set_description(self._desc())
        self.task.update(n)
        if self.on_progress is not None:
            self.on_progress(self.done, self.total)
        if self.done >= self.total:
            self.task.close()


@dataclass
class GenerateResult:
    frames: int  # complete frames in the dataset
    made: int  # frames made by this run
    timing: dict[str, float]


def open_run(
    config: RunConfig, out: Path, resume: bool, force: bool, write_threads: int, write_queue: int
) -> tuple[WriteQueue[str], str, dict[str, dict[str, Any]]]:
    """Every check that comes before a file is written: the dataset section, the writer
    sizes, the output folder (``open_dataset``); returns the write queue, the config
    hash and the complete frames already in ``out``."""
    if config.dataset is None:
        raise ConfigError(["dataset: missing; a config for 'generate' needs a dataset section"])
    writes: WriteQueue[str] = WriteQueue(write_threads, write_queue)  # checked before any file
    digest = config_hash(config.model_dump(mode="json"))
    return writes, digest, open_dataset(out, digest, resume, force)


def building_record(config: RunConfig, run: BuildingRun) -> str:
    """The text of ``buildings/<b>.json``: id, split and ``BuildingRun.record``."""
    record = {"id": building_id(run.k), "split": split_of(config, run.k)}
    record.update(run.record())
    return json.dumps(record, indent=1) + "\n"


def render_frames(
    run: BuildingRun,
    todo: list[FrameJob],
    renderer: Renderer,
    writes: WriteQueue[str],
    out: Path,
    timing: Timing,
    written: Callable[[list[str]], None],
) -> None:
    """Render ``todo`` (frames of ``run``'s building, in frame order) and write their
    files into ``out`` on the write queue; ``written`` gets their manifest lines in frame
    order as they are done. The frame loop of one process and of a Ray worker alike."""
    passes = render_passes(run.config)
    modelled = timing if run.config.render.camera_model else None
    for job in todo:
        with timing.stage("render"):
            scene = run.survey_scene(job.survey)
            frame = renderer.render(scene, job.view.camera, passes)
        with stage(modelled, "camera model"):  # timed when on
            frame, shot = _camera_model(frame, scene.exposure, job, run)
        # blocks while write_queue frames wait to be written (memory)
        written(writes.submit(_finish, frame, out, job, run, timing, shot))
    written(writes.drain())


def generate(
    config: RunConfig,
    config_path: Path,
    out: Path,
    resume: bool = False,
    force: bool = False,
    progress: bool = True,
    cache: SceneCache | None = None,
    on_progress: Callable[[int, int], None] | None = None,
    write_threads: int = 2,
    write_queue: int = 4,
) -> GenerateResult:
    """Make (or complete) the dataset of ``config`` in ``out``; with ``cache``, each
    building's prepared scene comes from (or goes to) the prepared-scene store;
    ``on_progress(done, total)`` is called after each frame written. Frames are written
    on ``write_threads`` threads while the next ones render, at most ``write_queue``
    frames waiting (``rastergen.dataset.queue``); neither changes a file. The same run
    sharded over a Ray cluster: ``rastergen.cluster.generate_on_ray``."""
    writes, digest, done = open_run(config, out, resume, force, write_threads, write_queue)
    opts = config.dataset
    assert opts is not None
    timing = Timing()
    base_dir = Path(config_path).parent
    runs = [
        BuildingRun(config, k, opts.damaged, base_dir, timing, cache)
        for k in range(config.building_count())
    ]
    jobs = frame_jobs(runs)
    out.mkdir(parents=True, exist_ok=True)
    write_meta(out, config, config.model_dump(mode="json"), digest, len(jobs))
    bar = Progress(
        len(jobs),
        sum(j.frame in done for j in jobs),
        progress,
        [j.building for j in jobs if j.frame not in done],
        config.building_count(),
        on_progress,
    )
    made = 0
    manifest = open(out / "manifest.jsonl", "a", encoding="utf-8")  # noqa: SIM115

    def written(lines: list[str]) -> None:  # in frame order: the manifest's
        nonlocal made
        for line in lines:
            manifest.write(line)
            manifest.flush()
            bar.tick()
            made += 1

    try:
        with renderer_for(config.render) as renderer, writes:
            for run in runs:
                mine = [j for j in jobs if j.building == run.k]
                todo = [j for j in mine if j.frame not in done]
                if not todo:
                    continue
                write_text(
                    out / "buildings" / f"{building_id(run.k)}.json", building_record(config, run)
                )
                first = run.survey_scene(todo[0].survey)  # analysis ... scene, timed apart
                with timing.stage("upload"):  # textures and mipmaps: the first frame's cost
                    renderer.prepare(first)
                with timing.stage("frame loop"):  # rendering and writing (they overlap)
                    render_frames(run, todo, renderer, writes, out, timing, written)
                    os.fsync(manifest.fileno())
                if opts.contact_sheet:
                    with timing.stage("write"):
                        contact_sheet(out, [j.frame for j in mine], building_id(run.k))
    finally:
        manifest.close()
        if cache is not None:
            cache.wait()  # the prepared scenes written while the frames rendered
    return finish_run(out, made, timing)


def finish_run(
    out: Path, made: int, timing: Timing, extra: dict[str, Any] | None = None
) -> GenerateResult:
    """``stats.json``, ``report.md`` (``rastergen.dataset.stats``), ``timing.json`` (the
    stages' seconds, and ``extra``: a Ray run's tasks) and the result of a run that made
    ``made`` frames."""
    manifest = read_manifest(out)
    with timing.stage("write"):
        write_stats(out, manifest)
    text = json.dumps({**timing.seconds, **(extra or {})}, indent=1)
    write_text(out / "timing.json", text + "\n")
    return GenerateResult(len(manifest), made, timing.seconds)


def _camera_model(
    frame: Frame, exposure: float, job: FrameJob, run: BuildingRun
) -> tuple[Frame, dict[str, Any]]:
    """The frame through ``render.camera_model`` (when on) and its JPEG quality, drawn
    from the frame's own stream; returns the frame and its manifest fields."""
    config = run.config
    assert config.dataset is not None
    plan = config.dataset.surveys[job.survey].plan
    seeds = survey_seeds(config, job.building, plan.name).child("camera_model", job.view.index)
    direction = None
    if config.render.camera_model is not None:  # the flight direction at this photo
        views = run.views[job.survey]
        dirs = flight_directions(np.array([v.camera.center for v in views]), plan.kind)
        direction = dirs[next(i for i, v in enumerate(views) if v.index == job.view.index)]
    return camera_shot(frame, config.render, seeds, exposure, direction)


def _finish(
    frame: Frame, out: Path, job: FrameJob, run: BuildingRun, timing: Timing, shot: dict[str, Any]
) -> str:
    """Write one frame's files (on a writer thread); returns its manifest line."""
    config = run.config
    assert config.dataset is not None
    t = time.perf_counter()
    widths = run.crack_widths_um if run.damaged else None
    files = write_frame_files(
        frame, out, job.frame, config.dataset, shot.get("jpeg_quality"), widths
    )
    timing.add("write", time.perf_counter() - t)
    view = job.view
    survey = config.dataset.surveys[job.survey]
    entry = {
        "frame": job.frame,
        "building": building_id(job.building),
        "split": split_of(config, job.building),
        "plan": survey.plan.name,
        "kind": survey.plan.kind,
        "waypoint": view.index,
        "pose": view.waypoint,
        "camera": frame.camera.to_json(),
        "sun": run.lighting[job.survey].to_json(),
        "seed": survey_seeds(config, job.building, survey.plan.name).child("views").label,
        "backend": frame.backend,
        "pixels": pixel_counts(frame),
        "files": files,
        **shot,  # camera_model, jpeg_quality (when on)
    }
    return json.dumps(entry, separators=(",", ":")) + "\n"
