"""The pipeline API: the stages one call each, chained by BuildingRun, timed apart."""

from __future__ import annotations

import time

import pytest
import yaml

from rastergen import pipeline
from rastergen.damage.building import damage_table
from rastergen.errors import ConfigError
from rastergen.labels import SceneClass
from rastergen.spec import RunConfig

TINY = """
seed: 4
building: {stories: 2, story_heights: 3.0, bays_x: 2, bay_widths_x: 4.0, bays_y: 1,
           bay_widths_y: 4.0}
structure:
  ground_motion: {source: stochastic, pga_g: 0.3, stochastic: {duration_s: 3.0}}
  local: {mesh_m: 0.3, step_mm: 2.0, grid: 32, cache_dir: CACHE}
damage: {texel_mm: 20.0}
render: {width: 64, height: 48}
dataset:
  surveys:
    - plan: {kind: uav_survey, rings: 1, views_per_ring: 3, standoff_m: 8}
    - plan: {kind: ground, views: 2}
"""


@pytest.fixture(scope="module")
def config(tmp_path_factory):
    folder = tmp_path_factory.mktemp("pipeline")
    path = folder / "tiny.yaml"
    path.write_text(TINY.replace("CACHE", str(folder / "cache")))
    return pipeline.load_config(path)


@pytest.fixture(scope="module")
def run(config):
    r = pipeline.BuildingRun(config)
    t = time.perf_counter()
    r.scene_meshes  # noqa: B018 - every stage up to the scene, once
    r.views  # noqa: B018
    r.wall_s = time.perf_counter() - t  # type: ignore[attr-defined]
    return r


def test_the_stage_calls_make_what_the_run_makes(config, run):
    """The module's docstring, call by call: the same artefacts as ``BuildingRun``."""
    building = pipeline.build(config, damaged=True)
    response = pipeline.analyse(config, building)
    damage = pipeline.damage(config, building, response)
    meshes = pipeline.materials(config, building, damage)
    town = pipeline.context(config, building)
    light = pipeline.survey_lighting(config)[0]
    scene = pipeline.scene(meshes, town, building, light.sun, light.sky)
    views = pipeline.views(config, building, town)

    assert response.peak_drift() == run.response.peak_drift()
    assert damage_table(damage) == damage_table(run.damage)
    assert [m.name for m in scene.meshes] == [m.name for m in run.scene_meshes]
    assert [len(m.faces) for m in scene.meshes] == [len(m.faces) for m in run.scene_meshes]
    assert [[v.waypoint for v in s] for s in views] == [[v.waypoint for v in s] for s in run.views]
    assert scene.sun == run.survey_scene(0).sun
    # damaged: textured meshes with reliefs where something spalled; plain otherwise
    # either way with the building's fixtures (downpipes, facade cables), the same ones
    plain = pipeline.materials(config, building, None)
    parts = [m for m in plain if m.scene_class == SceneClass.BUILDING]
    assert len(parts) == len(building.components) <= len(meshes)
    fitted = [m.name for m in meshes if m.scene_class != SceneClass.BUILDING]
    assert fitted and fitted == [m.name for m in plain if m.scene_class != SceneClass.BUILDING]
    assert all(
        m.material.base_color_map is not None
        for m in meshes
        if m.name[-6:] != "/rebar" and m.scene_class == SceneClass.BUILDING
    )


def test_the_run_makes_each_artefact_once_and_times_each_stage_apart(run):
    assert run.damage is run.damage and run.scene_meshes is run.scene_meshes
    assert run.survey_scene(1) is run.survey_scene(1)
    # both surveys' scenes share one meshes tuple: a renderer keeps its upload
    assert run.survey_scene(0).meshes is run.survey_scene(1).meshes
    seconds = run.timing.seconds
    assert {
        "global analysis",
        "local analysis",
        "damage",
        "materials",
        "prepare",
        "cameras",
    } <= set(seconds)
    # no stage's timer runs inside another's: together they fit in the wall time
    assert sum(seconds.values()) <= run.wall_s * 1.01 + 0.01


def test_a_plain_run_analyses_nothing(config):
    r = pipeline.BuildingRun(config, damaged=False)
    r.scene_meshes  # noqa: B018
    assert "global analysis" not in r.timing.seconds and "damage" not in r.timing.seconds
    assert all(m.material.base_color_map is None for m in r.meshes)


def test_views_need_a_dataset_section(config):
    bare = RunConfig.model_validate(
        {k: v for k, v in yaml.safe_load(TINY).items() if k not in ("dataset", "structure")}
    )
    with pytest.raises(ConfigError, match="dataset"):
        pipeline.views(bare, pipeline.build(bare), None)
