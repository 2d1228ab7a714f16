"""Each building's own ground motion (``structure.ground_motion.draw``) and the damage
target that raises a building's PGA until its damage mix holds a share of a state
(``structure.ground_motion.target``), against the damage stage itself."""

from __future__ import annotations

import numpy as np
import pytest

from rastergen import pipeline
from rastergen.errors import ConfigError
from rastergen.spec import parse_config
from rastergen.structure.ground_motion import building_motion

BUILDING = {
    "stories": 2,
    "story_heights": 3.0,
    "bays_x": 2,
    "bay_widths_x": 4.0,
    "bays_y": 1,
    "bay_widths_y": 4.0,
}
SHORT = {"duration_s": 4.0, "dt_s": 0.02, "rise_s": 0.5, "strong_s": 2.0}
RECORDS = [
    {"record_set": "farfield", "record": 15},
    {"record_set": "nearfield_pulse", "record": 6, "component": "b"},
]


COARSE = {"mesh_m": 0.5, "step_mm": 4.0, "grid": 32}


def _config(gm: dict, local: dict | None = None, **extra):
    return parse_config(
        {
            **({} if "dataset" in extra else {"building": BUILDING}),
            "structure": {"ground_motion": gm, "local": local or {"enabled": False}},
            "geometry": {"texel_mm": 20.0},
            "damage": {"texel_mm": 20.0},
            **extra,
        }
    )


def test_a_drawn_motion_takes_its_record_and_pga_from_the_buildings_stream():
    gm = _config({"draw": {"pga_g": [0.15, 0.3], "records": RECORDS}}).structure.ground_motion
    draws = [building_motion(gm, np.random.default_rng(i)) for i in range(60)]
    pgas = np.array([d.pga_g for d in draws])
    assert (pgas >= 0.15).all() and (pgas <= 0.3).all() and np.ptp(pgas) > 0.1
    chosen = {(d.record_set, d.record, d.component) for d in draws}
    assert chosen == {("farfield", 15, "a"), ("nearfield_pulse", 6, "b")}
    assert all(d.source == "record" and d.draw == gm.draw for d in draws)
    again = building_motion(gm, np.random.default_rng(7))
    assert again == draws[7]
    # without records the source stays the motion's own; without draw nothing changes
    own = _config({"source": "stochastic", "draw": {"pga_g": [0.2, 0.2]}}).structure
    assert building_motion(own.ground_motion, np.random.default_rng(0)).source == "stochastic"
    plain = _config({}).structure.ground_motion
    assert building_motion(plain, np.random.default_rng(0)) is plain


def test_buildings_of_a_dataset_get_their_own_drawn_motion():
    survey = {"plan": {"kind": "uav_survey", "rings": 1, "views_per_ring": 2}}
    config = _config(
        {"draw": {"pga_g": [0.15, 0.3], "records": RECORDS}},
        dataset={"buildings": [BUILDING] * 3, "surveys": [survey]},
    )
    gm = config.structure.ground_motion
    drawn = [
        building_motion(gm, config.building_seeds(k).child("ground_motion", "draw").rng())
        for k in range(3)
    ]
    assert len({d.pga_g for d in drawn}) == 3
    # what the analysis of building 1 ran: its drawn record at its drawn PGA
    motion = pipeline.analyse(config, pipeline.build(config, 1), 1, local=False).motion
    d = drawn[1]
    assert motion.pga == pytest.approx(d.pga_g)
    assert f"{d.record_set} record {d.record}{d.component}" in motion.source


def test_a_pga_range_out_of_order_is_refused_naming_the_field():
    with pytest.raises(ConfigError, match=r"structure\.ground_motion\.draw\.pga_g: \[0\.3, 0\.2\]"):
        _config({"draw": {"pga_g": [0.3, 0.2]}})
    with pytest.raises(ConfigError, match=r"structure\.ground_motion\.target\.state"):
        _config({"target": {"state": 4}})


def test_the_damage_target_raises_the_pga_until_the_damage_stage_holds_the_share(tmp_path):
    """The share each try reports is the share the damage stage (masks and all) then
    draws: the same fragility and streams."""
    target = {"state": 3, "share": 0.25, "max_pga_g": 2.0, "step": 1.5}
    gm = {"source": "stochastic", "stochastic": SHORT, "pga_g": 0.1, "target": target}
    config = _config(gm, {**COARSE, "cache_dir": str(tmp_path)})
    building = pipeline.build(config, 0, damaged=True)
    response = pipeline.analyse(config, building, 0, local=True)
    record = response.target
    assert record is not None and record["met"]
    pgas = [p for p, _ in record["tries"]]
    assert len(pgas) >= 2 and pgas[0] == pytest.approx(0.1)
    assert np.allclose(np.diff(np.log(pgas)), np.log(1.5), atol=1e-3)
    shares = [s for _, s in record["tries"]]
    assert shares[-1] >= 0.25 > max(shares[:-1])
    assert response.motion.pga == pytest.approx(pgas[-1], abs=1e-4)
    damage = pipeline.damage(config, building, response)
    in_state = sum(d.params.state >= 3 for d in damage) / len(damage)
    assert in_state == pytest.approx(shares[-1], abs=1e-4)


def test_a_target_out_of_reach_stops_at_the_largest_pga_and_says_so(caplog):
    target = {"state": 3, "share": 1.0, "max_pga_g": 0.12, "step": 1.1}
    gm = {"source": "stochastic", "stochastic": SHORT, "pga_g": 0.1, "target": target}
    config = _config(gm)
    response = pipeline.analyse(config, pipeline.build(config, 0, damaged=True), 0)
    assert response.target is not None and not response.target["met"]
    assert response.target["tries"][-1][0] == pytest.approx(0.12)
    assert response.motion.pga == pytest.approx(0.12)
    assert "damage target" in caplog.text and "not reached" in caplog.text
