"""Damage of every wall of a small building from its local analyses."""

import numpy as np
import pytest

from rastergen.damage.building import damage_table, damage_walls, state_counts, wall_drift
from rastergen.geometry import build_building
from rastergen.labels import ComponentClass
from rastergen.seeding import Seeds
from rastergen.spec import BuildingSpec
from rastergen.spec.damage import DamageOptions
from rastergen.spec.structure import LocalOptions
from rastergen.structure.components import analyse_walls

SPEC = BuildingSpec.model_validate(
    {
        "stories": 2,
        "story_heights": 3.0,
        "bays_x": 1,
        "bay_widths_x": 4.0,
        "bays_y": 1,
        "bay_widths_y": 4.0,
    }
)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    opts = LocalOptions(
        mesh_m=0.3, step_mm=2.0, grid=32, cache_dir=str(tmp_path_factory.mktemp("cache"))
    )
    building = build_building(SPEC, texel_mm=10.0)
    return building, analyse_walls(SPEC, opts)


def test_every_wall_gets_a_state_parameters_and_masks(setup):
    building, types = setup
    drifts = {"x": [0.02, 0.01], "y": [0.0004, 0.0002]}
    dmg = damage_walls(building, drifts, types, DamageOptions(), Seeds(3).child("building", 0))
    walls = building.of_class(ComponentClass.WALL)
    assert len(dmg) == len(walls) == 8
    for d, comp in zip(dmg, walls, strict=True):
        assert d.drift == wall_drift(drifts, comp.facade, comp.story)
        h, w = d.masks.shape
        assert (
            abs(w * 10 - comp.panel.width * 1000) <= 10
            and abs(h * 10 - comp.panel.height * 1000) <= 10
        )
    heavy = [d for d in dmg if d.drift >= 0.01]
    light = [d for d in dmg if d.drift < 0.001]
    assert np.mean([d.params.state for d in heavy]) > np.mean([d.params.state for d in light])
    assert any(d.masks.spall.any() for d in heavy)  # 1-2 % drift: DS3 mostly, spalling
    assert not any(d.masks.spall.any() for d in light if d.params.state == 0)
    rows = damage_table(dmg)
    assert {r["component"] for r in rows} == {c.name for c in walls}
    assert state_counts(dmg).sum() == 8


def test_damage_is_deterministic_per_seed(setup):
    building, types = setup
    drifts = {"x": [0.008, 0.004], "y": [0.006, 0.003]}
    a = damage_walls(building, drifts, types, DamageOptions(), Seeds(4).child("building", 0))
    b = damage_walls(building, drifts, types, DamageOptions(), Seeds(4).child("building", 0))
    c = damage_walls(building, drifts, types, DamageOptions(), Seeds(5).child("building", 0))
    assert damage_table(a) == damage_table(b)
    assert all(np.array_equal(x.masks.crack, y.masks.crack) for x, y in zip(a, b, strict=True))
    assert damage_table(a) != damage_table(c)
