from pathlib import Path

import pytest

from rastergen.errors import ConfigError
from rastergen.spec import load_config, parse_config

REPO = Path(__file__).resolve().parents[2]


def test_default_config_names_a_bundled_preset():
    config = load_config(REPO / "configs" / "default.yaml")
    assert config.building_spec().name == "corner-1"


@pytest.mark.parametrize("name", ["quakecity.yaml", "quakecity-mini.yaml"])
def test_the_quakecity_configs_survey_the_paper_split_with_drawn_motions(name):
    """Twelve buildings, B12 the test split with UAV and ground surveys, and each
    building's motion drawn over g/6 to g/4 from far-field and pulse records."""
    config = load_config(REPO / "configs" / name)
    assert config.building_count() == 12
    assert config.dataset is not None and config.dataset.split.test_buildings == [11]
    gm = config.structure.ground_motion
    assert gm.draw is not None and gm.draw.pga_g == pytest.approx([1 / 6, 1 / 4], abs=1e-4)
    assert {r.record_set for r in gm.draw.records} == {"farfield", "nearfield_pulse"}
    assert gm.target is not None and (gm.target.state, gm.target.share) == (3, 0.1)
    if name == "quakecity.yaml":  # at most 11 x 336 train and 336 + 336 + 332 test frames
        per = [
            s.plan.rings * s.plan.views_per_ring if s.plan.kind == "uav_survey" else s.plan.views
            for s in config.dataset.surveys
        ]
        assert per == [336, 336, 332]
        assert [s.buildings for s in config.dataset.surveys] == [None, [11], [11]]


def test_the_table7_config_surveys_quakecitys_b12_by_uav_and_from_the_ground():
    """One building, QuakeCity's B12 under its motions and target, in the test split,
    with a UAV survey and ground photos: the two strategies of the paper's Table 7."""
    config = load_config(REPO / "configs" / "table7.yaml")
    city = load_config(REPO / "configs" / "quakecity.yaml")
    assert config.building_count() == 1
    assert config.dataset_building_spec(0) == city.dataset_building_spec(11)
    assert config.dataset is not None and config.dataset.split.test_buildings == [0]
    assert [s.plan.kind for s in config.dataset.surveys] == ["uav_survey", "ground"]
    gm, qc = config.structure.ground_motion, city.structure.ground_motion
    assert gm.target == qc.target and gm.draw is not None and qc.draw is not None
    assert gm.draw.pga_g == qc.draw.pga_g


def test_building_by_path_and_family_by_name(tmp_path):
    (tmp_path / "b.yaml").write_text("building: {name: mine, stories: 2}\n")
    (tmp_path / "run.yaml").write_text("building: b.yaml\n")
    assert load_config(tmp_path / "run.yaml").building_spec().name == "mine"
    (tmp_path / "fam.yaml").write_text("seed: 2\nfamily: narrow\n")
    assert load_config(tmp_path / "fam.yaml").building_spec().stories == 5


@pytest.mark.parametrize(
    ("text", "needles"),
    [
        ("building: {stories: 0}\n", ["building.stories", "0", "greater than or equal to 1"]),
        ("building: {stories: four}\n", ["building.stories", "'four'", "integer"]),
        ("buildin: {}\n", ["buildin", "unknown field", "allowed fields here: seed, building"]),
        ("building: {column: {widht: 1}}\n", ["building.column.widht", "width_x, width_y"]),
        ("seed: -1\nbuilding: {}\n", ["seed", "-1"]),
        ("building: {}\nfamily: corner\n", ["exactly one of"]),
        ("{}\n", ["exactly one of"]),
        ("building: nosuchpreset\n", ["nosuchpreset", "corner-1"]),
        ("building: {}\nrender: {windows: glass}\n", ["render.windows", "'glass'", "interior"]),
        ("building: [1, 2\n", ["malformed YAML", ":1:"]),
        ("- 1\n", ["expected a mapping"]),
        ("", ["empty"]),
    ],
)
def test_bad_configs_name_the_problem(tmp_path, text, needles):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    for needle in needles:
        assert needle in str(info.value)
    assert info.value.exit_code == 2


def test_missing_config_file(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_config(tmp_path / "nope.yaml")


def test_geometry_options_are_validated():
    with pytest.raises(ConfigError, match=r"geometry\.texel_mm"):
        parse_config({"building": {}, "geometry": {"texel_mm": 0}})
