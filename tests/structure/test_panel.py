"""Local panel analysis (coarse meshes; the production mesh size is a parameter)."""

from dataclasses import replace

import numpy as np
import pytest

from rastergen.spec import BuildingSpec
from rastergen.structure.panel import analyse_panel, panel_spec

SOLID = BuildingSpec.model_validate(
    {
        "stories": 1,
        "story_heights": 3.0,
        "bays_x": 1,
        "bay_widths_x": 4.0,
        "bays_y": 1,
        "bay_widths_y": 4.0,
        "openings": {f: {"typical": {"kind": "none"}} for f in ("south", "east", "north", "west")},
    }
)
WINDOW = SOLID.model_copy(update={"openings": BuildingSpec().openings})
GRID = (80, 60)


def _coarse(spec):
    return replace(panel_spec(spec, "south", 1, 0, mesh_m=0.25), step_m=1.5e-3)


@pytest.fixture(scope="module")
def solid():
    return analyse_panel(_coarse(SOLID), GRID)


@pytest.fixture(scope="module")
def window():
    return analyse_panel(_coarse(WINDOW), GRID)


def test_fields_are_bounded_and_grow_with_drift(solid, window):
    for r in (solid, window):
        assert r.converged, r.message
        assert r.drifts == (0.00125, 0.0025, 0.0082, 0.015)
        for f in (r.tension_damage, r.compression_damage):
            assert f.shape == (4, GRID[1], GRID[0]) and f.dtype == np.float32
            assert f.min() >= 0 and f.max() <= 1
            assert (np.diff(f, axis=0) >= -1e-3).all()  # damage never heals in a push
        assert (np.diff(r.plastic_strain, axis=0) >= -1e-6).all()
        assert r.compression_damage[-1].max() > r.compression_damage[0].max()


def _corners(shape, frac=0.25):
    ny, nx = shape
    m = np.zeros(shape, bool)
    h, w = int(ny * frac), int(nx * frac)
    m[:h, :w] = True  # top-left (row 0 is the top): the loaded corner of a push to +a
    m[-h:, -w:] = True  # bottom-right: the toe of the compression diagonal
    return m


def test_crushing_concentrates_at_the_loaded_diagonal_corners(solid):
    d = solid.compression_damage[2]  # at 0.82 % drift
    corners = _corners(d.shape)
    assert d[corners].mean() > 1.5 * d[~corners].mean()


def test_damage_concentrates_at_the_opening_corners(window):
    p = _coarse(WINDOW)
    a0, b0, a1, b1 = p.opening
    ny, nx = GRID[1], GRID[0]
    a = (np.arange(nx) + 0.5) / nx * p.width
    b = p.height - (np.arange(ny) + 0.5) / ny * p.height
    near = np.zeros((ny, nx), bool)
    for ca in (a0, a1):
        for cb in (b0, b1):
            near |= (np.abs(b[:, None] - cb) < 0.25) & (np.abs(a[None, :] - ca) < 0.25)
    hole = (b[:, None] > b0) & (b[:, None] < b1) & (a[None, :] > a0) & (a[None, :] < a1)
    # at the first damage-state drift (0.125 %): tension damage saturates in every cracked
    # element, so where the cracks open widest is the tensile plastic strain (the field the
    # crack masks follow); crushing starts at the corners too
    e, d = window.plastic_strain[0], window.compression_damage[0]
    rest = ~near & ~hole
    assert e[near & ~hole].mean() > 1.2 * e[rest].mean()
    assert d[near & ~hole].mean() > 2.0 * d[rest].mean()
    assert (window.tension_damage[:, hole] == 0).all()  # no material in the opening


def test_a_failing_analysis_is_reported_not_raised():
    hung = analyse_panel(_coarse(SOLID), GRID, timeout_s=0.05)
    assert not hung.converged and "time limit" in hung.message and hung.drifts == ()
    # an infill without stiffness: the worker fails building the model; the result is
    # flagged with the reason and no drift level reached, and nothing is raised here
    limp = analyse_panel(replace(_coarse(SOLID), masonry=(0.0, 6e6, 0.3e6, 20.0)), GRID)
    assert not limp.converged and "ZeroDivisionError" in limp.message
    assert limp.drifts == () and limp.tension_damage.shape == (0, GRID[1], GRID[0])


def test_fields_between_drift_levels_are_interpolated(solid):
    d = solid.drifts
    mid = solid.at_drift((d[1] + d[2]) / 2)[1]
    np.testing.assert_allclose(
        mid, (solid.compression_damage[1] + solid.compression_damage[2]) / 2, atol=1e-6
    )
    assert np.array_equal(solid.at_drift(0.05)[0], solid.tension_damage[-1])
    np.testing.assert_allclose(solid.at_drift(d[0] / 2)[2], solid.plastic_strain[0] / 2)
    assert not solid.at_drift(0.0)[0].any()


def test_member_end_regions_are_sampled_too(solid):
    left = solid.members["column_left"]
    assert left.shape[:2] == (4, 3) and left.shape[2] > left.shape[3]  # tall and narrow
    assert solid.members["beam"].shape[3] > solid.members["beam"].shape[2]
    assert left[-1, 1].max() > 0  # the column crushes at its ends by 1.5 % drift


def test_the_cache_returns_the_same_fields_and_misses_on_any_change(tmp_path, solid):
    from rastergen.structure.cache import cached_panel

    p = _coarse(SOLID)
    first, hit1 = cached_panel(p, GRID, tmp_path)
    again, hit2 = cached_panel(p, GRID, tmp_path)
    assert (hit1, hit2) == (False, True)
    for name in ("tension_damage", "compression_damage", "plastic_strain"):
        assert np.array_equal(getattr(first, name), getattr(again, name))
        assert np.array_equal(getattr(first, name), getattr(solid, name))  # = a fresh run
    assert np.array_equal(first.members["beam"], again.members["beam"])
    for change in (
        {"fc": p.fc * 1.1},
        {"mesh_m": 0.3},
        {"drifts": (0.0025, 0.015)},
        {"opening": (1.0, 1.0, 2.0, 2.0)},
    ):
        _, hit = cached_panel(replace(p, **change), GRID, tmp_path)
        assert not hit, change
    _, hit = cached_panel(p, (40, 30), tmp_path)  # another output grid
    assert not hit
