import pytest

from rastergen.errors import ConfigError
from rastergen.spec import BuildingSpec, parse_config


def test_defaults_are_a_valid_building():
    spec = BuildingSpec()
    assert spec.story_heights == [3.0] * 4 and len(spec.x_lines) == 4
    assert spec.levels[-1] == pytest.approx(12.0)


def test_one_value_stands_for_every_story_and_bay():
    spec = BuildingSpec(stories=3, story_heights=3.2, bays_x=2, bay_widths_x=4.5)
    assert spec.story_heights == [3.2, 3.2, 3.2]
    assert spec.bay_widths_x == [4.5, 4.5]


def test_opening_rules_resolve_with_their_config_path(small_spec):
    path, op = small_spec.opening_at("south", 1, 0)
    assert (path, op.kind) == ("openings.south.ground", "door")
    path, op = small_spec.opening_at("south", 2, 1)
    assert (path, op.kind) == ("openings.south.overrides.0", "none")
    path, op = small_spec.opening_at("south", 3, 1)
    assert (path, op.kind) == ("openings.south.typical", "window")


def _problem(data: dict) -> str:
    with pytest.raises(ConfigError) as info:
        parse_config({"building": data})
    return str(info.value)


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        ({"stories": 0}, "building.stories"),
        ({"story_heights": [3.0, 3.0]}, "story_heights"),
        ({"story_heights": 2.0}, "story_heights"),  # no room under the beam
        ({"openings": {"east": {"typical": {"width": 4.0}}}}, "openings.east.typical.width"),
        ({"openings": {"south": {"typical": {"sill": 2.2}}}}, "openings.south.typical.sill"),
        ({"openings": {"west": {"typical": {"kind": "door", "sill": 0.5}}}}, "west.typical.sill"),
        ({"openings": {"north": {"overrides": [{"story": 9, "bay": 0}]}}}, "overrides.0.story"),
        ({"balconies": [{"facade": "south", "stories": [1]}]}, "balconies.0.stories"),
        ({"balconies": [{"facade": "south", "stories": [7]}]}, "balconies.0.stories"),
        ({"cover": 0.15}, "cover"),
        ({"beam": {"width": 0.5}}, "beam.width"),
        ({"beam": {"depth": 0.1}}, "beam.depth"),
        ({"concrete": {"eps_c0": 0.02}}, "concrete.eps_cu"),
        ({"finish": {"paint": "red"}}, "finish.paint"),
        ({"stories": 2.5}, "stories"),
    ],
)
def test_impossible_buildings_name_the_field(data, needle):
    assert needle in _problem(data)


def test_a_balcony_railing_must_fit_under_the_next_balcony():
    msg = _problem(
        {
            "story_heights": 2.3,
            "beam": {"depth": 0.45},
            "openings": {
                f: {"typical": {"kind": "none"}} for f in ("south", "east", "north", "west")
            },
            "balconies": [
                {"facade": "south", "stories": [2, 3], "thickness": 0.4, "railing": {"height": 2.0}}
            ],
        }
    )
    assert "building.balconies.0.railing.height" in msg
