"""The elastic global frame against closed forms (slope-deflection, SDOF period)."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rastergen.spec import BuildingSpec
from rastergen.structure.frame2d import analyse_elastic, concrete_modulus_pa, frame_model

PORTAL = {
    "stories": 1,
    "story_heights": 3.2,
    "bays_x": 1,
    "bay_widths_x": 5.0,
    "bays_y": 1,
    "bay_widths_y": 4.0,
}


def _portal_stiffness(model, h, span):
    """Fixed-base portal, sway: k = (24 E Ic / h^3) (1 + 6 g) / (4 + 6 g), g = (Ib/L)/(Ic/h)."""
    g = (model.beam_I / span) / (model.column_I / h)
    return model.n_frames * 24 * model.E * model.column_I / h**3 * (1 + 6 * g) / (4 + 6 * g)


@pytest.mark.parametrize("direction", ["x", "y"])
def test_portal_frame_stiffness_and_period(direction):
    spec = BuildingSpec.model_validate(PORTAL)
    model = frame_model(spec, direction)
    span = 5.0 if direction == "x" else 4.0
    k = _portal_stiffness(model, 3.2, span)
    result = analyse_elastic(model, 1)
    assert result.stiffness[0] == pytest.approx(k, rel=0.02)
    assert result.periods[0] == pytest.approx(
        2 * np.pi * np.sqrt(model.floor_mass[0] / k), rel=0.02
    )


def test_columns_with_a_limp_beam_are_cantilevers():
    model = replace(frame_model(BuildingSpec.model_validate(PORTAL), "x"), beam_I=1e-12)
    result = analyse_elastic(model, 1)
    h = 3.2
    cantilever = 3 * model.E * model.column_I / h**3  # tip load P: deflection P h^3 / 3EI
    n_columns = 2 * model.n_frames
    assert result.stiffness[0] == pytest.approx(n_columns * cantilever, rel=0.02)


def test_modes_of_a_four_story_frame():
    result = analyse_elastic(frame_model(BuildingSpec(), "x"), 3)
    assert (np.diff(result.periods) < 0).all()  # T1 > T2 > T3
    first = result.shapes[0] * np.sign(result.shapes[0][-1])
    assert (np.diff(first) > 0).all()  # the first mode sways more with height
    assert (np.diff(np.sign(result.shapes[1])) != 0).sum() == 1  # one node in mode 2
    assert 0.2 < result.periods[0] < 1.0


def test_concrete_modulus_after_aci():
    assert concrete_modulus_pa(41.36) == pytest.approx(30.23e9, rel=1e-3)


@pytest.mark.parametrize("direction", ["x", "y"])
def test_one_2d_frame_per_direction_drifts_like_the_3d_frame(direction):
    from rastergen.spec import load_config
    from rastergen.structure.frame3d import story_drifts

    spec = load_config(
        Path(__file__).parents[2] / "configs/buildings/corner-1.yaml"
    ).building_spec()
    d3, d2 = story_drifts(spec, direction)
    assert (d3 > 0).all()
    np.testing.assert_allclose(d2, d3, rtol=0.10)  # the condition for 2D frames
