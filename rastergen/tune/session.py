"""The tuner's state and edit API, without the web page: what the page and tests drive.

``TuneSession`` opens one building of a config (its prepared scene from the scene
cache, its surface samples, a raster renderer on the OpenGL thread, ``rastergen.tune.
gl``) and holds the path being edited (``rastergen.tune.path.TunePath``), the selected
waypoint, the timeline position and the live pass. Every edit is checked, made under
one lock, and announced to the listeners (the page, ``rastergen.tune.app``), which
therefore all see the same state: several browser tabs show one path.

After an edit the session asks the OpenGL thread for a live frame of the selected
waypoint (or of the timeline position) and, once edits pause, a metrics refresh that
re-scores only the changed views (``rastergen.tune.live.LiveMetrics``).

Targets, flight model and scoring come from the config's ``sweep`` section when it has
one, else the sweep's defaults; the minimum standoff from the starting plan's
``min_standoff_m`` (2 m for imported waypoints, or ``min_standoff_m`` given here).
"""

from __future__ import annotations

import copy
import logging
import math
import multiprocessing
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rastergen.cameras.checks import as_boxes
from rastergen.cameras.plans import plan_views
from rastergen.cameras.poses import PlanError
from rastergen.errors import ConfigError, RastergenError
from rastergen.scene import Scene
from rastergen.spec import RunConfig
from rastergen.spec.dataset import Survey
from rastergen.spec.plans import PlanSpec, UavSurvey, WaypointsPlan
from rastergen.spec.render import CameraSpec
from rastergen.spec.sweep import FlightSpec, ScoringSpec, TargetSpec
from rastergen.store.cache import SceneCache
from rastergen.sweep.engine import ScoringSession, surface_file
from rastergen.tune import files
from rastergen.tune.gl import GLThread, Latest
from rastergen.tune.live import LIVE_PASSES, LiveMetrics, Refresh, live_image
from rastergen.tune.path import Problems, TunePath, Waypoint, problems, waypoints_of

log = logging.getLogger(__name__)

#: the live view's width (its height keeps the camera's aspect)
LIVE_WIDTH = 640
#: the metrics refresh this long after the last edit (s)
METRICS_DELAY_S = 0.15
#: most path announcements (checks and page updates) per second
ANNOUNCE_HZ = 10.0
#: a minimum standoff for plans that have none (imported waypoints)
DEFAULT_MIN_STANDOFF_M = 2.0


@dataclass
class StartPlan:
    """A plan the path can start from: the plan, its camera and image size."""

    label: str
    plan: PlanSpec
    camera: CameraSpec
    size: tuple[int, int]
    base_dir: Path | None


@dataclass
class JobState:
    """The dataset generation started from the page."""

    state: str = "idle"  # idle | running | done | failed | stopped
    done: int = 0
    total: int = 0
    out: str = ""
    message: str = ""


@dataclass
class Listeners:
    path: list[Callable[[list[int], bool], None]] = field(default_factory=list)
    live: list[Callable[[np.ndarray], None]] = field(default_factory=list)
    metrics: list[Callable[[Refresh], None]] = field(default_factory=list)
    job: list[Callable[[JobState], None]] = field(default_factory=list)


class TuneSession:
    """One building, one path being tuned (module docstring)."""

    def __init__(
        self,
        config: RunConfig,
        config_path: Path,
        workdir: Path,
        cache: SceneCache | None = None,
        plan: PlanSpec | None = None,
        building: int | None = None,
        min_standoff_m: float | None = None,
        live_width: int = LIVE_WIDTH,
    ) -> None:
        self.config, self.config_path = config, Path(config_path)
        self.base_dir = self.config_path.parent
        self.workdir = Path(workdir)
        if not self.workdir.is_dir():
            raise ConfigError([f"--workdir: {workdir} is not a folder"])
        self.cache = cache
        sweep = config.sweep
        scoring = sweep.scoring if sweep is not None else ScoringSpec()
        if building is not None:
            if not 0 <= building < config.building_count():
                raise ConfigError(
                    [f"--building: {building}; allowed: 0..{config.building_count() - 1}"]
                )
            scoring = scoring.model_copy(update={"building": building})
        self.scoring = scoring
        self.targets = sweep.targets if sweep is not None else TargetSpec()
        self.flight = sweep.flight if sweep is not None else FlightSpec()
        self.live_width = int(live_width)
        self._min_standoff = min_standoff_m
        state_dir = self.workdir / ".rastergen-tune"
        surface, digest = surface_file(config, self.base_dir, cache, state_dir, scoring)
        if cache is None:
            state_dir.mkdir(exist_ok=True)

        def make() -> ScoringSession:
            s = ScoringSession(
                config,
                self.base_dir,
                cache,
                surface,
                digest,
                scoring=scoring,
                targets=self.targets,
            )
            s.renderer.prepare(self._scene_of(s))
            return s

        self.gl: GLThread[ScoringSession] = GLThread(make, lambda s: s.close())
        try:
            self.gl.wait_ready()
            self.bounds, self.boxes, self.scene, self.surface = self.gl.call(
                lambda s: (
                    *as_boxes(s.bounds, s.obstacles),
                    self._scene_of(s),
                    s.surface,
                )
            )
        except BaseException:
            self.gl.stop()
            raise
        self.metrics = LiveMetrics(self._session_ref(), self.flight)
        self.lock = threading.RLock()
        self.listeners = Listeners()
        self.starts = self._start_plans()
        first = self.starts[0] if plan is None else self._start_of(plan, "--plan", None)
        self.path = TunePath(first.camera, *first.size)
        self.min_standoff_m = DEFAULT_MIN_STANDOFF_M
        self.selected = 0
        self.timeline: float | None = None  # None: the live view shows the selection
        self.pass_name = "rgb"
        self.home = self._default_home()
        self.job = JobState()
        self._proc: Any = None
        self.last_refresh: Refresh | None = None
        self.problems = Problems()
        self._segment_cache: dict = {}
        self._ui = threading.Condition()
        self._pending: list[Any] = [set(), False]
        self._ui_asked = self._ui_done = 0
        self._ui_stop = False
        self._sums: Latest[tuple[TunePath, list, int, float]] = Latest(
            lambda job: self._publish(self.metrics.summarise(*job)), "rastergen-tune-sums"
        )
        threading.Thread(target=self._announcer, name="rastergen-tune-ui", daemon=True).start()
        try:
            self.start_from(first)  # a malformed --plan file raises here
            self.settle()
        except BaseException:
            self.close()
            raise

    # -- opening --------------------------------------------------------------------
    def _session_ref(self) -> ScoringSession:
        return self.gl.call(lambda s: s)

    def _scene_of(self, s: ScoringSession) -> Scene:
        """The scene the live view draws: under the first survey's light when the config
        has a dataset, else under the default sun."""
        if self.config.dataset is not None and self.config.dataset.surveys:
            return s.run.survey_scene(0)
        return s.run.scene()

    def _default_home(self) -> tuple[float, float, float]:
        light = self.config.scene.lighting
        return (light.latitude, light.longitude, 0.0)

    def _start_plans(self) -> list[StartPlan]:
        out: list[StartPlan] = []
        render = self.config.render
        size = (render.width, render.height)
        if self.config.dataset is not None:
            for i, sv in enumerate(self.config.dataset.surveys):
                out.append(
                    StartPlan(
                        f"survey {i}: {sv.plan.name} ({sv.plan.kind})",
                        sv.plan,
                        sv.camera or render.camera,
                        tuple(sv.size) if sv.size else size,  # type: ignore[arg-type]
                        self.base_dir,
                    )
                )
        if self.config.sweep is not None:
            p = self.config.sweep.plan
            out.append(
                StartPlan(f"sweep: {p.name} ({p.kind})", p, render.camera, size, self.base_dir)
            )
        if not out:
            out.append(StartPlan("uav_survey (default)", UavSurvey(), render.camera, size, None))
        return out

    def _start_of(self, plan: PlanSpec, label: str, base_dir: Path | None) -> StartPlan:
        render = self.config.render
        return StartPlan(label, plan, render.camera, (render.width, render.height), base_dir)

    # -- listeners -----------------------------------------------------------------------
    def _emit_path(self, changed: list[int], structural: bool) -> None:
        for cb in list(self.listeners.path):
            cb(changed, structural)

    def _after_edit(self, changed: list[int], structural: bool) -> None:
        self._announce(changed, structural)
        self.request_live()
        self.request_metrics()

    def _announce(self, changed: list[int], structural: bool) -> None:
        """Hand an edit to the announcing thread, which checks the path and tells the
        listeners at most ``ANNOUNCE_HZ`` times a second: a drag's many moves cost one
        check and one page update per tick, not one per move."""
        with self._ui:
            self._pending[0].update(changed)
            self._pending[1] = self._pending[1] or structural
            self._ui_asked += 1
            self._ui.notify_all()

    def _announcer(self) -> None:
        last = 0.0
        while True:
            with self._ui:
                while self._ui_asked == self._ui_done and not self._ui_stop:
                    self._ui.wait()
                if self._ui_stop:
                    return
            time.sleep(max(0.0, last + 1.0 / ANNOUNCE_HZ - time.monotonic()))
            with self._ui:
                asked = self._ui_asked
                changed, structural = self._pending
                self._pending = [set(), False]
            try:
                with self.lock:
                    n = len(self.path.waypoints)
                    self.problems = problems(
                        self.path, self.bounds, self.boxes, self.min_standoff_m, self._segment_cache
                    )
                self._emit_path(sorted(i for i in changed if i < n), structural)
            except Exception:  # a listener's failure must not stop the announcements
                log.exception("tuner: announcing an edit failed")
            last = time.monotonic()
            with self._ui:
                self._ui_done = asked
                self._ui.notify_all()

    def settle(self, timeout: float = 30.0) -> None:
        """Wait until every edit so far is checked and announced (tests, scripts)."""
        deadline = time.monotonic() + timeout
        with self._ui:
            while self._ui_done != self._ui_asked:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError("the tuner's edits were not announced in time")
                self._ui.wait(left)

    # -- starting points ----------------------------------------------------------------
    def start_from(self, start: StartPlan) -> None:
        """Replace the path with the views of ``start``'s plan (raises ``PlanError``)."""
        rng = self.config.building_seeds(self.scoring.building).child("tune", "views").rng()
        w, h = start.size
        views = plan_views(
            start.plan,
            self.bounds,
            start.camera,
            w,
            h,
            rng,
            obstacles=self.boxes,
            base_dir=start.base_dir,
        )
        with self.lock:
            path = TunePath(start.camera, w, h)
            path.replace_all(waypoints_of(views))
            path.revision = self.path.revision + 1
            self.path = path
            least = getattr(start.plan, "min_standoff_m", None)
            self.min_standoff_m = float(
                self._min_standoff
                if self._min_standoff is not None
                else least
                if least is not None
                else DEFAULT_MIN_STANDOFF_M
            )
            self.selected = 0
            self.timeline = None
            self._after_edit(list(range(len(path.waypoints))), True)

    def start_label(self, label: str) -> None:
        for s in self.starts:
            if s.label == label:
                return self.start_from(s)
        raise PlanError(f"start plan {label!r}; allowed: {', '.join(s.label for s in self.starts)}")

    def load(self, name: str) -> Path:
        """Load a plan YAML, CSV or ``.plan`` from the working folder."""
        target = files.inside(self.workdir, name)
        plan = files.read_plan(target)
        self.start_from(self._start_of(plan, name, target.parent))
        return target

    def save(self, name: str) -> Path:
        """Save the path into the working folder, in the format of the name's suffix."""
        target = files.inside(self.workdir, name)
        with self.lock:
            path = self.path.snapshot()
        return files.save(path, target, self.home, self.flight.speed_m_s)

    def set_home(self, lat: float, lon: float, alt: float) -> None:
        lat, lon, alt = (float(v) for v in (lat, lon, alt))
        if not (-90 <= lat <= 90 and -180 <= lon <= 180 and math.isfinite(alt) and abs(alt) < 1e5):
            raise PlanError(
                f"home: {lat}, {lon}, {alt}; allowed: latitude -90..90, longitude -180..180, "
                "altitude a finite number of metres"
            )
        with self.lock:
            self.home = (lat, lon, alt)

    # -- edits ---------------------------------------------------------------------------
    def select(self, i: int) -> None:
        with self.lock:
            self.path._index(i)
            self.selected, self.timeline = int(i), None
            self._announce([], False)
            self.request_live()

    def move(self, i: int, position) -> None:
        with self.lock:
            changed = self.path.move(i, position)
            self.selected, self.timeline = int(i), None
            if changed:
                self._after_edit(changed, False)

    def update(self, i: int, **fields: float) -> None:
        with self.lock:
            changed = self.path.update(i, **fields)
            self.selected, self.timeline = int(i), None
            if changed:
                self._after_edit(changed, False)

    def insert(self, i: int) -> None:
        """A new waypoint before ``i`` (``i`` = the count: after the last)."""
        with self.lock:
            changed = self.path.insert(i)
            self.selected, self.timeline = int(i), None
            self._after_edit(changed, True)

    def delete(self, i: int) -> None:
        with self.lock:
            if len(self.path.waypoints) <= 1:
                raise PlanError("the path's last waypoint; a path keeps at least one")
            changed = self.path.delete(i)
            self.selected = min(int(i), len(self.path.waypoints) - 1)
            self.timeline = None
            self._after_edit(changed, True)

    def set_timeline(self, u: float | None) -> None:
        with self.lock:
            if u is not None:
                u = float(u)
                if not math.isfinite(u):
                    raise PlanError(f"timeline: {u}; allowed: 0..{len(self.path.waypoints) - 1}")
                u = min(max(u, 0.0), len(self.path.waypoints) - 1.0)
            self.timeline = u
            self.request_live()

    def set_pass(self, name: str) -> None:
        if name not in LIVE_PASSES:
            raise PlanError(f"live pass {name!r}; allowed: {', '.join(LIVE_PASSES)}")
        with self.lock:
            self.pass_name = name
            self.request_live()

    def set_target_gsd(self, mm: float) -> None:
        """The GSD the coverage counts as at target (mm/px); views need no re-scoring."""
        mm = float(mm)
        if not (math.isfinite(mm) and 0 < mm <= 1000):
            raise PlanError(f"target GSD: {mm} mm/px; allowed: 0 < gsd <= 1000")
        with self.lock:
            self.targets = self.targets.model_copy(update={"gsd_mm": mm})
            targets = self.targets
        self.gl.call(lambda s: setattr(s, "targets", targets))
        self.request_metrics(0.0)

    # -- live frames and metrics ----------------------------------------------------
    @property
    def live_size(self) -> tuple[int, int]:
        w = self.live_width
        return w, max(1, round(w * self.path.height / self.path.width))

    def live_waypoint(self) -> Waypoint:
        with self.lock:
            if self.timeline is not None:
                return self.path.at(self.timeline)
            return self.path.waypoints[self.selected]

    def live_camera(self):
        with self.lock:
            return self.path.camera_of(self.live_waypoint(), *self.live_size)

    def request_live(self) -> None:
        """Ask for a live frame of the state when the OpenGL thread gets to it (a drag's
        moves in between cost nothing)."""

        def draw(s: ScoringSession) -> None:
            with self.lock:
                cam, name = self.live_camera(), self.pass_name
            image = live_image(s, self.scene, cam, name)
            for cb in list(self.listeners.live):
                cb(image)

        self.gl.live(draw)

    def render_live(self) -> np.ndarray:
        """The live view now (on the OpenGL thread; for tests and the benchmark)."""
        with self.lock:
            cam, name = self.live_camera(), self.pass_name
        return self.gl.call(lambda s: live_image(s, self.scene, cam, name))

    def request_metrics(self, delay_s: float = METRICS_DELAY_S) -> None:
        """Score the changed views once edits pause (OpenGL thread), then sum the path's
        metrics on the summing thread, which leaves the OpenGL thread to live frames."""

        def score(s: ScoringSession) -> None:
            t0 = time.perf_counter()
            with self.lock:
                path = self.path.snapshot()
            seens, scored = self.metrics.score(path)
            self._sums.put((path, seens, scored, t0))

        self.gl.later(score, delay_s)

    def _publish(self, r: Refresh) -> Refresh:
        self.last_refresh = r
        for cb in list(self.listeners.metrics):
            cb(r)
        return r

    def refresh_metrics(self) -> Refresh:
        """Score the changed views and sum the metrics now; returns them."""
        t0 = time.perf_counter()
        with self.lock:
            path = self.path.snapshot()
        seens, scored = self.gl.call(lambda s: self.metrics.score(path))
        return self._publish(self.metrics.summarise(path, seens, scored, t0))

    # -- the dataset of this path ---------------------------------------------------
    def dataset_config(self) -> RunConfig:
        """The config with one survey: this path, around the tuned building."""
        if self.config.dataset is None:
            raise PlanError("the config has no dataset section; 'generate' needs one")
        with self.lock:
            path = self.path.snapshot()
        poses = [[*wp.pose(), wp.hfov_deg] for wp in path.waypoints]
        survey = Survey(
            plan=WaypointsPlan(name="tune", poses=poses),
            buildings=[self.scoring.building],
            camera=path.camera,
            size=[path.width, path.height],
        )
        dataset = self.config.dataset.model_copy(update={"surveys": [survey]})
        return self.config.model_copy(update={"dataset": dataset})

    def start_dataset(self, name: str) -> Path:
        """Generate the dataset of this path into ``datasets/<name>`` of the working
        folder, in a background process (progress in ``job``; ``stop_dataset``)."""
        safe = name.strip() if isinstance(name, str) else ""
        if not safe or len(safe) > 64 or not all(c.isalnum() or c in "-_" for c in safe):
            raise PlanError(f"dataset name {name!r}; allowed: 1 to 64 letters, digits, '-' and '_'")
        out = self.workdir / "datasets" / safe
        if not out.resolve().is_relative_to(self.workdir.resolve()):
            raise PlanError(f"dataset {safe!r}: datasets/ leads outside the working folder")
        with self.lock:
            if self.job.state == "running" or (self._proc is not None and self._proc.is_alive()):
                raise PlanError("a dataset is being generated; wait for it or stop it")
            config = self.dataset_config()
            ctx = multiprocessing.get_context("spawn")
            q = ctx.Queue()
            root = None if self.cache is None else self.cache.root
            proc = ctx.Process(
                target=_generate_child,
                args=(config, self.config_path, out, root, q),
                daemon=True,
            )
            proc.start()
            self._proc = proc
            job = self.job = JobState("running", 0, len(self.path.waypoints), str(out))
        threading.Thread(target=self._watch, args=(proc, q, job), daemon=True).start()
        self._emit_job()
        return out

    def stop_dataset(self) -> None:
        with self.lock:
            proc = self._proc
        if proc is not None and proc.is_alive():
            proc.terminate()

    def _emit_job(self) -> None:
        with self.lock:
            job = copy.copy(self.job)
        for cb in list(self.listeners.job):
            cb(job)

    def _watch(self, proc, q, job: JobState) -> None:
        """Follow one generation: its messages update ``job`` (the page sees it while it
        is the current job), until its process has ended."""
        while True:
            try:
                kind, a, b = q.get(timeout=0.25)
            except queue.Empty:
                if not proc.is_alive():
                    with self.lock:
                        if job.state == "running":  # ended without a word: killed
                            job.state = "stopped"
                            job.message = f"stopped (exit {proc.exitcode})"
                    self._emit_job()
                    return
                continue
            with self.lock:
                if kind == "progress":
                    job.done, job.total = int(a), int(b)
                elif kind == "done":
                    job.state, job.message = "done", str(b)
                elif kind == "error":
                    job.state, job.message = "failed", str(b)
            self._emit_job()

    def wait_dataset(self, timeout: float = 600.0) -> JobState:
        """Wait until the current generation has ended and its process exited."""
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            with self.lock:
                proc, job = self._proc, copy.copy(self.job)
            if job.state != "running" and (proc is None or not proc.is_alive()):
                return job
            time.sleep(0.1)
        raise TimeoutError("the dataset did not finish in time")

    def close(self) -> None:
        self.stop_dataset()
        with self._ui:
            self._ui_stop = True
            self._ui.notify_all()
        self._sums.close()
        self.gl.stop()


def _generate_child(config: RunConfig, config_path: Path, out: Path, cache_root, q) -> None:
    """The background dataset generation (a spawned process)."""
    from rastergen import progress as progress_
    from rastergen.generate import generate

    progress_.set_enabled(False)
    try:
        cache = None if cache_root is None else SceneCache(cache_root)
        res = generate(
            config,
            config_path,
            out,
            resume=True,
            progress=False,
            cache=cache,
            on_progress=lambda done, total: q.put(("progress", done, total)),
        )
        q.put(("done", res.frames, f"{res.frames} frames in {out}"))
    except RastergenError as err:
        q.put(("error", 0, str(err)))
    except Exception as err:  # reported in the page; the tuner keeps running
        log.exception("tuner: dataset generation failed")
        q.put(("error", 0, f"{type(err).__name__}: {err}"))
