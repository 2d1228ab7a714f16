"""The pipeline: every stage of rastergen as one typed call.

::

    config = pipeline.load_config("configs/quickstart.yaml")   # RunConfig
    building = pipeline.build(config, damaged=True)            # Building
    response = pipeline.analyse(config, building)              # StructuralResponse
    damage = pipeline.damage(config, building, response)       # list[ComponentDamage]
    meshes = pipeline.materials(config, building, damage)      # list[SceneMesh]
    town = pipeline.context(config, building)                  # City | None
    light = pipeline.survey_lighting(config)[0]                # Lighting of survey 0
    scene = pipeline.scene(meshes, town, building, light.sun, light.sky)  # Scene
    views = pipeline.views(config, building, town)             # per survey: [View]
    frame = renderer.render(scene, views[0][0].camera)         # Frame

Each function takes the artefacts of the stages before it, draws only from its own
seed streams (``config.building_seeds(k)`` and their children) and returns a plain
artefact; ``BuildingRun`` chains them for one building of a config (what ``render``,
``damage``, ``generate``, the benchmarks and the tests need), so the analyse ->
damage -> texture chain exists once. ``Timing`` with ``stage`` times the stages.
``BuildingRun(..., cache=SceneCache())`` opens the building's prepared scene from the
prepared-scene store (``rastergen.store``) when it is there, skipping every stage up to
the upload, and stores it otherwise.

Every command of the CLI, the dataset generator and the benchmarks call these.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from rastergen.cameras.plans import plan_views
from rastergen.cameras.poses import View
from rastergen.core.scene import Scene, SceneMesh
from rastergen.core.sky import Sky, Sun
from rastergen.damage.building import (
    ComponentDamage,
    component_states,
    damage_building,
    damage_table,
)
from rastergen.dataset.instances import instance_table
from rastergen.errors import ConfigError
from rastergen.geometry import Building, build_building
from rastergen.materials.compose import textured_meshes
from rastergen.memory import small_pages
from rastergen.render.bake import bake_ambient
from rastergen.render.upload import plan_upload
from rastergen.scene.building import ground_mesh, plain_meshes
from rastergen.scene.city import City, city
from rastergen.scene.fixtures import fixtures
from rastergen.scene.solar import Lighting, random_lighting
from rastergen.seeding import Seeds
from rastergen.spec import RunConfig
from rastergen.spec import load_config as _load_config
from rastergen.store.cache import SceneCache, scene_key
from rastergen.store.prepared import PreparedScene
from rastergen.structure.components import WallType, analyse_walls
from rastergen.structure.ground_motion import GroundMotion, building_motion, motion_from_spec
from rastergen.structure.response import GlobalResponse, global_response

log = logging.getLogger(__name__)

__all__ = [
    "BuildingRun",
    "StructuralResponse",
    "Timing",
    "analyse",
    "build",
    "context",
    "damage",
    "load_config",
    "materials",
    "scene",
    "survey_lighting",
    "survey_seeds",
    "views",
]


# -- timing -----------------------------------------------------------------------------
@dataclass
class Timing:
    """Seconds per stage, summed over every time a stage runs (``stage``); writer
    threads add to it beside the main thread."""

    seconds: dict[str, float] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def add(self, stage: str, dt: float) -> None:
        with self._lock:
            self.seconds[stage] = self.seconds.get(stage, 0.0) + dt

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Time the ``with`` block as stage ``name`` (also when it raises)."""
        t = time.perf_counter()
        try:
            yield
        finally:
            self.add(name, time.perf_counter() - t)


@contextmanager
def stage(timing: Timing | None, name: str) -> Iterator[None]:
    """``timing.stage(name)``, or nothing without a ``Timing``."""
    if timing is None:
        yield
        return
    with timing.stage(name):
        yield


# -- the stages -------------------------------------------------------------------------
@dataclass(frozen=True)
class StructuralResponse:
    """What the FE analyses say about one building: its global response to the ground
    motion (story drifts per direction) and the damage fields of its wall types."""

    motion: GroundMotion
    global_: GlobalResponse
    walls: tuple[WallType, ...]
    #: with ``structure.ground_motion.target``: the PGAs tried, each with the share of
    #: components it put in the target state or worse, and whether the last met it
    target: dict[str, Any] | None = None

    def peak_drift(self) -> dict[str, list[float]]:
        return self.global_.peak_drift()


def load_config(path: str | Path, overrides: Mapping[str, Any] | None = None) -> RunConfig:
    """The validated run config of a YAML file (``rastergen.spec.load_config``)."""
    return _load_config(path, dict(overrides) if overrides else None)


def texel_mm(config: RunConfig, damaged: bool) -> float:
    """Texture density of a building: the damage masks' when it is damaged (its
    textures come from them), the geometry's otherwise."""
    return config.damage.texel_mm if damaged else config.geometry.texel_mm


def build(config: RunConfig, k: int = 0, damaged: bool = False) -> Building:
    """Building ``k`` of ``config`` (spec -> geometry)."""
    return build_building(config.dataset_building_spec(k), texel_mm=texel_mm(config, damaged))


def analyse(
    config: RunConfig,
    building: Building,
    k: int = 0,
    base_dir: Path = Path("."),
    local: bool = True,
    timing: Timing | None = None,
) -> StructuralResponse:
    """Global nonlinear time history and (with ``local``) the wall panels' damage fields
    of building ``k`` under the configured ground motion; ``base_dir`` resolves a motion
    file named relative to the config."""
    spec = building.spec
    seeds = config.building_seeds(k)
    gm = config.structure.ground_motion
    target = None
    with stage(timing, "global analysis"):
        drawn = building_motion(gm, seeds.child("ground_motion", "draw").rng())
        motion = motion_from_spec(drawn, seeds.child("ground_motion"), base_dir=base_dir)
        response = global_response(spec, motion, config.structure.global_timeout_s)
        if gm.target is not None:

            def at(pga: float) -> GroundMotion:  # the same motion at another PGA
                again = drawn.model_copy(update={"pga_g": pga})
                return motion_from_spec(again, seeds.child("ground_motion"), base_dir=base_dir)

            motion, response, target = _reach_target(config, building, k, at, motion, response)
    walls: list[WallType] = []
    if local and config.structure.local.enabled:
        with stage(timing, "local analysis"):
            walls = analyse_walls(spec, config.structure.local)
    return StructuralResponse(motion, response, tuple(walls), target)


def _reach_target(
    config: RunConfig,
    building: Building,
    k: int,
    at: Callable[[float], GroundMotion],
    motion: GroundMotion,
    response: GlobalResponse,
) -> tuple[GroundMotion, GlobalResponse, dict[str, Any]]:
    """Raise the motion's PGA by ``target.step`` until the target share of components
    is in the target state or worse, or ``target.max_pga_g`` is reached
    (``rastergen.spec.structure.DamageTarget``)."""
    target = config.structure.ground_motion.target
    assert target is not None
    pga = motion.pga
    tries: list[list[float]] = []
    while True:
        states = component_states(
            building, response.peak_drift(), config.damage, config.building_seeds(k)
        )
        share = sum(s >= target.state for s in states.values()) / max(1, len(states))
        tries.append([round(pga, 4), round(share, 4)])
        if share >= target.share or pga >= target.max_pga_g:
            break
        pga = min(pga * target.step, target.max_pga_g)
        motion = at(pga)
        response = global_response(building.spec, motion, config.structure.global_timeout_s)
    record = {
        "state": target.state,
        "share": target.share,
        "tries": tries,
        "met": tries[-1][1] >= target.share,
    }
    if not record["met"]:
        log.warning(
            "%s: damage target (%.0f %% of components in DS%d or worse) not reached at the "
            "largest PGA, %g g: %.1f %%",
            building.spec.name,
            100 * target.share,
            target.state,
            target.max_pga_g,
            100 * tries[-1][1],
        )
    return motion, response, record


def damage(
    config: RunConfig,
    building: Building,
    response: StructuralResponse,
    k: int = 0,
    timing: Timing | None = None,
) -> list[ComponentDamage]:
    """Damage states, parameters and masks of every wall, column and beam."""
    with stage(timing, "damage"):
        return damage_building(
            building,
            response.peak_drift(),
            list(response.walls),
            config.damage,
            config.building_seeds(k),
        )


def materials(
    config: RunConfig,
    building: Building,
    damage: list[ComponentDamage] | None,
    k: int = 0,
    timing: Timing | None = None,
) -> list[SceneMesh]:
    """The building's scene meshes: procedural layered materials showing ``damage``
    (spall reliefs, rebar, crack fields); with ``damage`` None, plain per-class
    materials; either way with its fixtures (downpipes, facade cables) from its own
    ``fixtures`` stream."""
    with stage(timing, "materials"):
        if damage is None:
            meshes = plain_meshes(building)
        else:
            meshes = textured_meshes(building, config.building_seeds(k), damage)
        return meshes + fixtures(building, config.building_seeds(k).child("fixtures").rng())


def context(config: RunConfig, building: Building, k: int = 0) -> City | None:
    """The city block around building ``k`` (None when the config turns it off)."""
    if not config.scene.city.enabled:
        return None
    return city(building.bounds(), config.scene.city, config.building_seeds(k).child("city").rng())


def scene(
    meshes: list[SceneMesh],
    town: City | None,
    building: Building,
    sun: Sun | None = None,
    sky: Sky | None = None,
    exposure: float = 1.0,
) -> Scene:
    """The renderer-neutral scene: the building's meshes in its city (or on a ground
    plane without one), under ``sun`` and ``sky``."""
    around = list(town.meshes) if town is not None else [ground_mesh(building)]
    return Scene(tuple(meshes) + tuple(around), sun or Sun(), sky or Sky(), exposure)


def views(
    config: RunConfig,
    building: Building,
    town: City | None,
    k: int = 0,
    base_dir: Path = Path("."),
) -> list[list[View]]:
    """Per survey of the config's dataset: the views of building ``k`` (empty where the
    survey skips it), each from its own seed stream."""
    if config.dataset is None:
        raise ConfigError(["dataset: missing; surveys need a dataset section"])
    obstacles = town.obstacles if town is not None else None
    out: list[list[View]] = []
    for survey in config.dataset.surveys:
        if survey.buildings is not None and k not in survey.buildings:
            out.append([])
            continue
        rng = survey_seeds(config, k, survey.plan.name).child("views").rng()
        width, height = survey.size or (config.render.width, config.render.height)
        out.append(
            plan_views(
                survey.plan,
                building.bounds(),
                survey.camera or config.render.camera,
                width,
                height,
                rng,
                obstacles=obstacles,
                base_dir=base_dir,
            )
        )
    return out


def survey_seeds(config: RunConfig, k: int, plan: str) -> Seeds:
    """The seed stream of survey ``plan`` over building ``k``: its ``views`` and
    ``lighting`` are child streams, so adding a survey shifts no other shard."""
    return config.building_seeds(k).child("survey", plan)


def survey_lighting(config: RunConfig, k: int = 0) -> list[Lighting]:
    """Per survey: its sun and sky, drawn from the survey's own lighting stream."""
    if config.dataset is None:
        raise ConfigError(["dataset: missing; surveys need a dataset section"])
    return [
        random_lighting(
            config.scene.lighting, survey_seeds(config, k, s.plan.name).child("lighting").rng()
        )
        for s in config.dataset.surveys
    ]


# -- one building, end to end ------------------------------------------------------------
@dataclass
class BuildingRun:
    """Building ``k`` of a config carried through the stages: each artefact is made on
    first use and kept, so a command asks for what it needs (``render --damaged`` the
    scene, ``damage`` the damage, ``generate`` everything) and nothing runs twice.

    ``prepared`` is the building in its context ready to render (scene meshes, the
    raster backend's upload plan, the record); with a ``cache`` it is read from the
    prepared-scene store when the store has it (no analysis, materials or mipmaps:
    ``rastergen.store``), and made and stored otherwise. ``in_city`` False puts the
    building on a ground plane instead of its city block (``render``)."""

    config: RunConfig
    k: int = 0
    damaged: bool = True
    base_dir: Path = Path(".")
    timing: Timing = field(default_factory=Timing)
    cache: SceneCache | None = None
    in_city: bool = True
    _scenes: dict[int, Scene] = field(default_factory=dict, repr=False)

    @cached_property
    def building(self) -> Building:
        with self.timing.stage("cameras"):  # geometry: needed first for the views
            return build(self.config, self.k, self.damaged)

    @cached_property
    def response(self) -> StructuralResponse:
        return analyse(self.config, self.building, self.k, self.base_dir, timing=self.timing)

    @cached_property
    def damage(self) -> list[ComponentDamage]:
        return damage(self.config, self.building, self.response, self.k, self.timing)

    @cached_property
    def meshes(self) -> list[SceneMesh]:
        dmg = self.damage if self.damaged else None
        return materials(self.config, self.building, dmg, self.k, self.timing)

    # each artefact asks for the ones it needs before its own stage timer starts, so
    # that no stage's seconds include another's

    @cached_property
    def city(self) -> City | None:
        building = self.building
        with self.timing.stage("cameras"):
            return context(self.config, building, self.k)

    @cached_property
    def views(self) -> list[list[View]]:
        building, town = self.building, self.city
        with self.timing.stage("cameras"):
            return views(self.config, building, town, self.k, self.base_dir)

    @cached_property
    def lighting(self) -> list[Lighting]:
        return survey_lighting(self.config, self.k)

    @cached_property
    def key(self) -> str:
        """The prepared scene's cache key (``rastergen.store.cache.scene_key``)."""
        return scene_key(self.config, self.k, self.damaged, self.in_city, self.base_dir)

    @cached_property
    def prepared(self) -> PreparedScene:
        """The building in its context, ready to render: from the cache when it holds
        this scene, made (and stored) otherwise."""
        with small_pages():  # gigabytes of short-lived arrays (rastergen.memory)
            if self.cache is None:
                return self._prepare()
            return self._from_cache(self.cache)

    def _from_cache(self, cache: SceneCache) -> PreparedScene:
        label = {
            "building": self.config.dataset_building_spec(self.k).name,
            "index": self.k,
            "damaged": self.damaged,
            "city": self.in_city,
            "seed": self.config.building_seeds(self.k).label,
        }
        return cache.get_or_make(self.key, self._prepare, label, self.timing.stage)

    def _prepare(self) -> PreparedScene:
        meshes, building = self.meshes, self.building
        town = self.city if self.in_city else None
        record = self._record()
        with self.timing.stage("prepare"):  # the upload plan: pages and mip chains
            all_meshes = scene(meshes, town, building).meshes
            plan = plan_upload(all_meshes)
        # what every instance id of the frames is (rastergen.dataset.instances)
        record["instances"] = instance_table(building, all_meshes, record.get("damage", ()))
        if self.config.render.ambient_occlusion:
            with self.timing.stage("bake"):  # ambient occlusion (rastergen.render.bake)
                plan = bake_ambient(
                    plan, directions=self.config.render.ambient_occlusion_directions
                )
        return PreparedScene(all_meshes, plan, record)

    @property
    def scene_meshes(self) -> tuple[SceneMesh, ...]:
        """The building's meshes and its context's, one tuple for every scene of the run
        (a renderer keeps its upload across scenes with the same meshes tuple)."""
        return self.prepared.meshes

    def scene(self, sun: Sun | None = None, sky: Sky | None = None) -> Scene:
        """The building in its context under ``sun`` and ``sky``."""
        p = self.prepared
        return Scene(
            p.meshes, sun or Sun(), sky or Sky(), self.config.render.exposure, {"raster": p.plan}
        )

    def survey_scene(self, survey: int) -> Scene:
        """The scene under survey ``survey``'s light (one per survey, kept)."""
        if survey not in self._scenes:
            light = self.lighting[survey]
            self._scenes[survey] = self.scene(light.sun, light.sky)
        return self._scenes[survey]

    @cached_property
    def crack_widths_um(self) -> np.ndarray:
        """(65536,) uint16: each instance id's crack width in micrometres, 0 where it
        has none (from the instance table: a component's cracks share one width);
        indexed by a frame's 16-bit instance ids."""
        rows = self.record().get("instances", [])
        lut = np.zeros(1 << 16, np.uint16)
        for e in rows:
            width = e.get("crack_width_mm")
            if width:
                lut[int(e["id"])] = min(65535, round(float(width) * 1000))
        return lut

    def record(self) -> dict[str, Any]:
        """What a dataset keeps of the building (kept in the prepared scene): spec, seed,
        the instance table (every instance id its frames can show,
        ``rastergen.dataset.instances``) and, when damaged, the ground motion, peak
        drifts, the periods and convergence of the global analysis per direction and the
        damage table."""
        return dict(self.prepared.record)

    def _record(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "spec": self.building.spec.model_dump(mode="json"),
            "seed": self.config.building_seeds(self.k).label,
        }
        if self.damaged:
            motion = self.response.motion
            out["ground_motion"] = {"name": motion.name, "pga_g": float(motion.pga)}
            gm = self.config.structure.ground_motion
            if gm.draw is not None or gm.target is not None:  # which motion, and why
                out["ground_motion"]["source"] = motion.source
            if self.response.target is not None:
                out["ground_motion"]["target"] = self.response.target
            out["peak_drift"] = {
                d: [float(x) for x in v] for d, v in self.response.peak_drift().items()
            }
            g = self.response.global_
            out["response"] = {  # what the damage came from, per direction
                d.direction: {
                    "periods_s": [float(x) for x in d.periods],
                    "converged": bool(d.history.converged),
                    "message": d.history.message,
                }
                for d in (g.x, g.y)
            }
            out["damage"] = damage_table(self.damage)
        return out
