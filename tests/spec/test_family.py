from pathlib import Path

import pytest
import yaml

from rastergen.errors import ConfigError
from rastergen.seeding import Seeds
from rastergen.spec import BuildingFamily, load_config, parse_config

REPO = Path(__file__).resolve().parents[2]
FAMILIES = sorted((REPO / "configs" / "families").glob("*.yaml"))


def _family(name: str) -> dict:
    return yaml.safe_load((REPO / "configs" / "families" / f"{name}.yaml").read_text())


def test_three_archetypes_and_twelve_presets():
    assert {p.stem for p in FAMILIES} == {"corner", "narrow", "commercial"}
    presets = sorted((REPO / "configs" / "buildings").glob("*.yaml"))
    assert len(presets) == 12


@pytest.mark.parametrize("preset", sorted((REPO / "configs" / "buildings").glob("*.yaml")))
def test_each_preset_is_its_family_realised_with_its_seed(preset):
    config = load_config(preset)
    family, seed = preset.stem.rsplit("-", 1)
    realised = parse_config({"seed": int(seed), "family": _family(family)}).building_spec()
    assert config.seed == int(seed)
    assert realised == config.building_spec()


def test_same_seed_same_building_other_seed_other_building():
    fam = BuildingFamily.model_validate(_family("corner"))
    a = fam.sample(Seeds(5).child("building", 0, "family"))
    b = fam.sample(Seeds(5).child("building", 0, "family"))
    c = fam.sample(Seeds(6).child("building", 0, "family"))
    assert a == b
    assert a.bay_widths_x != c.bay_widths_x or a.story_heights != c.story_heights


def test_realisations_vary_but_stay_inside_their_ranges():
    fam = BuildingFamily.model_validate(_family("commercial"))
    specs = [fam.sample(Seeds(s).child("f")) for s in range(12)]
    assert len({s.bays_x for s in specs}) == 2  # integers: [5, 6]
    for s in specs:
        assert all(4.6 <= w <= 5.4 for w in s.bay_widths_x)
        assert len(s.bay_widths_x) == s.bays_x  # per: bay_x follows the sampled count
        assert 4.0 <= s.story_heights[0] <= 4.5


def test_adding_a_parameter_does_not_shift_the_others():
    base = {"name": "f", "parameters": {"bay_widths_x": {"uniform": [3.5, 4.5]}}}
    more = {
        "name": "f",
        "parameters": {**base["parameters"], "slab_thickness": {"uniform": [0.1, 0.15]}},
    }
    seeds = Seeds(11).child("f")
    a = BuildingFamily.model_validate(base).sample_parameters(seeds)
    b = BuildingFamily.model_validate(more).sample_parameters(seeds)
    assert a["bay_widths_x"] == b["bay_widths_x"]


@pytest.mark.parametrize(
    ("params", "needle"),
    [
        ({"colum": {"width_x": 0.3}}, "parameters.colum"),
        ({"column": {"width_z": {"uniform": [0.3, 0.4]}}}, "parameters.column.width_z"),
        ({"slab_thickness": {"uniform": [0.2, 0.1]}}, "parameters.slab_thickness"),
        ({"stories": {"integers": [3]}}, "parameters.stories"),
        ({"balconies": {"choice": [[{"facade": "south", "stories": [2], "dept": 1}]]}}, "dept"),
    ],
)
def test_bad_family_templates_name_the_field(params, needle):
    with pytest.raises(ConfigError) as info:
        parse_config({"family": {"name": "f", "parameters": params}})
    assert needle in str(info.value)


def test_a_family_that_gives_an_impossible_building_says_which_seed():
    fam = {
        "name": "f",
        "parameters": {"openings": {"south": {"typical": {"width": {"uniform": [5.0, 6.0]}}}}},
    }
    with pytest.raises(ConfigError) as info:
        parse_config({"seed": 3, "family": fam})
    msg = str(info.value)
    assert "seed 3" in msg and "openings.south.typical.width" in msg
