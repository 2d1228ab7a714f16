"""One building's shard of a dataset: its views, its scene, its frames.

Each step reads as the pipeline: spec -> geometry -> (analysis -> damage ->
materials) -> city and lighting -> scene; views of every survey from the plan, the
building's bounds and the city's obstacles. Every draw has its own seed stream under
``<root>:building/<k>``: ``city``, ``survey/<plan>/views``, ``survey/<plan>/lighting``
(and the damage and materials streams of their stages), so adding a survey or a
building changes no other shard.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from rastergen.dataset.generate import FrameJob, Timing, building_id


@dataclass
class Layout:
    """What the views need: the building's geometry and the city around it."""

    building: object  # rastergen.geometry.Building
    city: object | None  # rastergen.scene.city.City
    views: list[list]  # per survey: [View], empty where the survey skips this building


@dataclass
class Shard:
    layout: Layout
    meshes: tuple
    lighting: list  # per survey: rastergen.scene.solar.Lighting (None where skipped)
    plan_seeds: list[str]
    record: dict  # buildings/<b>.json
    split: str
    scenes: dict = field(default_factory=dict)  # per survey: the meshes under its light


def split_of(config, k: int) -> str:
    tests = config.dataset.split.test_buildings
    if tests is None:
        tests = [config.building_count() - 1] if config.building_count() > 1 else []
    return "test" if k in tests else "train"


def _texel_mm(config) -> float:
    # textures at the damage masks' resolution: the building's atlas at that density
    return config.damage.texel_mm if config.dataset.damaged else config.geometry.texel_mm


def layout(config, k: int, base_dir: Path) -> Layout:
    from rastergen.cameras.plans import plan_views
    from rastergen.geometry import build_building
    from rastergen.scene.city import city

    seeds = config.building_seeds(k)
    building = build_building(config.dataset_building_spec(k), texel_mm=_texel_mm(config))
    bounds = building.bounds()
    town = None
    if config.scene.city.enabled:
        town = city(bounds, config.scene.city, seeds.child("city").rng())
    obstacles = town.obstacles if town is not None else None
    views = []
    for survey in config.dataset.surveys:
        if survey.buildings is not None and k not in survey.buildings:
            views.append([])
            continue
        rng = seeds.child("survey", survey.plan.name, "views").rng()
        views.append(
            plan_views(
                survey.plan,
                bounds,
                config.render.camera,
                config.render.width,
                config.render.height,
                rng,
                obstacles=obstacles,
                base_dir=base_dir,
            )
        )
    return Layout(building, town, views)


def frame_jobs(config, base_dir: Path) -> tuple[list[FrameJob], list[Layout]]:
    """Every frame of the dataset in generation order, and each building's layout."""
    jobs, layouts = [], []
    for k in range(config.building_count()):
        lay = layout(config, k, base_dir)
        layouts.append(lay)
        for s, views in enumerate(lay.views):
            name = config.dataset.surveys[s].plan.name
            for v in views:
                jobs.append(FrameJob(f"{building_id(k)}_{name}_{v.index:04d}", k, s, v))
    if not jobs:
        raise_no_views(config)
    return jobs, layouts


def raise_no_views(config) -> None:
    from rastergen.errors import ConfigError

    names = ", ".join(s.plan.name for s in config.dataset.surveys)
    raise ConfigError([f"dataset.surveys: {names} give no views of any building"])


def prepare_building(config, k: int, lay: Layout, base_dir: Path, timing: Timing) -> Shard:
    """The building's scene (damaged and textured, or plain) in its city, and the
    lighting of each survey."""
    from rastergen.scene.building import ground_mesh, scene_from_building
    from rastergen.scene.solar import random_lighting

    seeds = config.building_seeds(k)
    building = lay.building
    record: dict = {
        "id": building_id(k),
        "split": split_of(config, k),
        "spec": building.spec.model_dump(mode="json"),
        "seed": seeds.label,
    }
    if config.dataset.damaged:
        meshes = _damaged_meshes(config, k, building, base_dir, timing, record)
    else:
        meshes = list(scene_from_building(building, ground=False).meshes)
    t = time.perf_counter()
    if lay.city is not None:
        meshes += list(lay.city.meshes)
    else:
        meshes.append(ground_mesh(building))
    lighting, plan_seeds = [], []
    for s, survey in enumerate(config.dataset.surveys):
        stream = seeds.child("survey", survey.plan.name)
        plan_seeds.append(stream.child("views").label)
        if lay.views[s]:
            lighting.append(random_lighting(config.scene.lighting, stream.child("lighting").rng()))
        else:
            lighting.append(None)
    timing.add("scene", time.perf_counter() - t)
    return Shard(lay, tuple(meshes), lighting, plan_seeds, record, split_of(config, k))


def _damaged_meshes(config, k, building, base_dir: Path, timing: Timing, record: dict) -> list:
    from rastergen.damage.building import damage_building, damage_table
    from rastergen.materials.compose import textured_scene
    from rastergen.structure.components import analyse_walls
    from rastergen.structure.ground_motion import motion_from_spec
    from rastergen.structure.response import global_response

    seeds = config.building_seeds(k)
    spec = building.spec
    t = time.perf_counter()
    motion = motion_from_spec(
        config.structure.ground_motion, seeds.child("ground_motion"), base_dir=base_dir
    )
    response = global_response(spec, motion, config.structure.global_timeout_s)
    timing.add("global analysis", time.perf_counter() - t)
    t = time.perf_counter()
    walls = analyse_walls(spec, config.structure.local)
    timing.add("local analysis", time.perf_counter() - t)
    t = time.perf_counter()
    peak = response.peak_drift()
    damage = damage_building(building, peak, walls, config.damage, seeds)
    timing.add("damage", time.perf_counter() - t)
    t = time.perf_counter()
    scene = textured_scene(building, seeds, damage, ground=False)
    timing.add("materials", time.perf_counter() - t)
    record["ground_motion"] = {"name": motion.name, "pga_g": float(motion.pga)}
    record["peak_drift"] = {d: [float(x) for x in v] for d, v in peak.items()}
    record["damage"] = damage_table(damage)
    return list(scene.meshes)


def render_frame(renderer, shard: Shard, job: FrameJob, config):
    light = shard.lighting[job.survey]
    scene = _scene(shard, job.survey, light, config.render.exposure)
    passes = [p for p in config.render.passes if p != "normals" or config.dataset.normals]
    return renderer.render(scene, job.view.camera, passes)


def upload(renderer, shard: Shard, job: FrameJob, config) -> None:
    """Upload the shard's meshes and textures (the first frame's cost, timed apart)."""
    light = shard.lighting[job.survey]
    renderer.prepare(_scene(shard, job.survey, light, config.render.exposure))


def _scene(shard: Shard, survey: int, light, exposure: float):
    """The shard's scene under a survey's light; the meshes tuple is shared, so the
    renderer keeps its upload."""
    from rastergen.scene import Scene

    if survey not in shard.scenes:
        shard.scenes[survey] = Scene(shard.meshes, light.sun, light.sky, exposure)
    return shard.scenes[survey]
