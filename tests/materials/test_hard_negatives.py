"""Hard negatives in the textures: formwork joints and tie holes, sealant joints and
rain-wash stains change the look and never the damage labels."""

import numpy as np
import pytest

from rastergen.damage.building import damage_building
from rastergen.geometry import build_building
from rastergen.labels import ComponentClass
from rastergen.materials import textures as tx
from rastergen.materials.compose import building_look, component_textures
from rastergen.seeding import Seeds
from rastergen.spec import BuildingSpec
from rastergen.spec.damage import DamageOptions
from rastergen.spec.structure import LocalOptions
from rastergen.structure.components import analyse_walls

C = ComponentClass
BASE = {
    "stories": 2,
    "story_heights": 3.0,
    "bays_x": 1,
    "bay_widths_x": 4.0,
    "bays_y": 1,
    "bay_widths_y": 3.5,
}
OFF = {"formwork": False, "sealant_joints": False, "rain_stains": 0.0}
DRIFTS = {"x": [0.02, 0.012], "y": [0.015, 0.01]}
SEEDS = Seeds(11).child("building", 0)


def _spec(fixtures: dict, **more) -> BuildingSpec:
    return BuildingSpec.model_validate({**BASE, **more, "fixtures": fixtures})


@pytest.fixture(scope="module")
def damage(tmp_path_factory):
    spec = _spec({})
    opts = LocalOptions(
        mesh_m=0.3, step_mm=2.0, grid=32, cache_dir=str(tmp_path_factory.mktemp("cache"))
    )
    building = build_building(spec, texel_mm=5.0)
    dmg = damage_building(building, DRIFTS, analyse_walls(spec, opts), DamageOptions(), SEEDS)
    return {d.name: d for d in dmg}


def _maps(fixtures: dict, name: str, damage, **more):
    building = build_building(_spec(fixtures, **more), texel_mm=5.0)
    comp = next(c for c in building.components if c.name == name)
    look = building_look(building, SEEDS)
    return comp, component_textures(building, comp, look, SEEDS, damage[name])


def _same_labels(a, b) -> None:
    assert a.damage.tobytes() == b.damage.tobytes()
    assert (a.crack is None) == (b.crack is None)
    if a.crack is not None:
        assert a.crack.offsets.tobytes() == b.crack.offsets.tobytes()


def test_formwork_joints_and_tie_holes_show_in_the_look_not_in_the_labels(damage):
    name = "column/s1/x0y0"
    comp, on = _maps({**OFF, "formwork": True}, name, damage)
    _, off = _maps(OFF, name, damage)
    _same_labels(on, off)
    s = tx.surface(comp)
    # a vertical chart of the column: a joint every 1.2 m up it, a tie hole every 0.6 m
    k = next(i for i, c in enumerate(comp.charts) if abs(c.v[2]) > 0.99 or abs(c.u[2]) > 0.99)
    up = s.b_mm if abs(comp.charts[k].v[2]) > 0.99 else s.a_mm
    joint = (s.chart == k) & (np.abs(up - 1200.0) < 3.0)
    assert joint.any()
    assert np.all(on.damage[joint & (off.damage == 0)] == 0)
    diff = np.abs(on.layer.base - off.layer.base).max(axis=-1) > 1e-4
    assert diff[joint].mean() > 0.9  # darker along the joint (it is a grout ridge)
    assert (on.layer.height_mm[joint] > off.layer.height_mm[joint]).mean() > 0.9
    # between the joints (1.2 and 2.4 m up) and the rows of ties (0.3, 0.9, 1.5 m ...)
    far = (s.chart == k) & (np.abs((up % 600) - 300) > 40)
    far &= (np.abs(up - 1200.0) > 40) & (np.abs(up - 2400.0) > 40)
    assert not diff[far].any()
    holes = on.layer.height_mm < off.layer.height_mm - 2.0
    assert holes.any() and not (on.damage[holes & (off.damage == 0)]).any()


def test_sealant_joints_line_the_wall_ends_and_change_nothing_else(damage):
    name = "wall/south/s1/b0"
    comp, on = _maps({**OFF, "sealant_joints": True}, name, damage)
    _, off = _maps(OFF, name, damage)
    _same_labels(on, off)
    s = tx.surface(comp)
    k = next(i for i, c in enumerate(comp.charts) if c.name == comp.panel.chart)
    width = comp.panel.width * 1000
    strip = (s.chart == k) & ((np.abs(s.a_mm - 8) < 6) | (np.abs(s.a_mm - (width - 8)) < 6))
    assert strip.any()
    diff = np.abs(on.layer.base - off.layer.base).max(axis=-1) > 1e-4
    sound = off.damage == 0  # a spall shows its fracture, with or without a joint
    assert diff[strip & sound].all() and not diff[~strip].any()
    assert np.all(on.damage[strip & sound] == 0)
    grey = on.layer.base[strip & sound]
    assert np.ptp(grey, axis=-1).max() < 0.02  # a grey elastomer


def test_rain_wash_runs_down_from_sill_ends_and_the_roof_edge(damage):
    name = "wall/south/s1/b0"
    comp, on = _maps({**OFF, "rain_stains": 1.5}, name, damage)
    _, off = _maps(OFF, name, damage)
    _same_labels(on, off)
    s = tx.surface(comp)
    lum_on = on.layer.base.mean(axis=-1)
    lum_off = off.layer.base.mean(axis=-1)
    darker = lum_on < lum_off - 1e-4
    assert darker.any() and not (lum_on > lum_off + 1e-6).any()  # stains only darken
    k = next(i for i, c in enumerate(comp.charts) if c.name == comp.panel.chart)
    # the wall's window: 1.2 m wide, centred, sill at 0.9 m (the spec's defaults)
    width = comp.panel.width * 1000
    a0, a1 = width / 2 - 600, width / 2 + 600
    assert not darker[s.b_mm > 900].any()  # nothing above the sill on the ground story
    ends = (s.chart == k) & (s.b_mm < 900) & (np.minimum(abs(s.a_mm - a0), abs(s.a_mm - a1)) < 60)
    mid = (s.chart == k) & (s.b_mm < 900) & (np.abs(s.a_mm - width / 2) < 300)
    drop = lum_off - lum_on
    assert drop[ends].mean() > drop[mid].mean()  # water runs off a sill's ends
    # the top story: washed down from the roof edge
    top, on2 = _maps({**OFF, "rain_stains": 1.5}, "wall/south/s2/b0", damage)
    _, off2 = _maps(OFF, "wall/south/s2/b0", damage)
    s2 = tx.surface(top)
    k2 = next(i for i, c in enumerate(top.charts) if c.name == top.panel.chart)
    high = (s2.chart == k2) & (s2.b_mm > top.panel.height * 1000 - 300)
    d2 = off2.layer.base.mean(axis=-1) - on2.layer.base.mean(axis=-1)
    assert d2[high].max() > 0.01


def test_hard_negatives_are_deterministic(damage):
    a = _maps({}, "column/s1/x0y0", damage)[1]
    b = _maps({}, "column/s1/x0y0", damage)[1]
    for x, y in ((a.layer.base, b.layer.base), (a.normal, b.normal), (a.damage, b.damage)):
        assert x.tobytes() == y.tobytes()
