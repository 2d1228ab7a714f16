"""The plugin's helpers score masks as documented, and its fixtures give cameras that
see the damage (the project's own tests use the plugin's fixtures like a user's)."""

from __future__ import annotations

import numpy as np
import pytest

from rastergen.testing import Testbed, assert_detects, assert_labels_equal, label_mask, match


def test_match_counts_a_pixel_within_the_tolerance():
    truth = np.zeros((20, 20), bool)
    truth[10, 2:18] = True  # a 16-pixel line
    shifted = np.roll(truth, 2, axis=0)  # the same line two rows lower
    assert match(shifted, truth, 0).recall == 0.0
    s = match(shifted, truth, 2)
    assert (s.recall, s.precision, s.truth, s.predicted) == (1.0, 1.0, 16, 16)
    assert match(shifted, truth, 1).recall == 0.0
    half = truth.copy()
    half[10, 10:] = False
    s = match(half, truth, 0)
    assert s.recall == 0.5 and s.precision == 1.0 and s.f1 == pytest.approx(2 / 3)
    noise = truth | np.eye(20, dtype=bool)
    assert match(noise, truth, 0).precision == pytest.approx(16 / noise.sum())
    with pytest.raises(ValueError, match="differ in size"):
        match(truth[:5], truth)


@pytest.mark.gl
def test_the_testbed_cameras_look_at_damage_on_walls(rastergen_testbed, rastergen_cameras):
    assert len(rastergen_cameras) == 4
    for camera in rastergen_cameras:
        frame = rastergen_testbed.render(camera)
        damaged = label_mask(frame, "crack") | label_mask(frame, "spall")
        assert damaged.any()
        assert label_mask(frame, "wall").mean() > 0.3
        # a perfect detector passes
        what = "crack" if label_mask(frame, "crack").any() else "spall"
        assert_detects(label_mask(frame, what), frame, what, recall=1.0, precision=1.0)
    states = [row["damage_state"] for row in rastergen_testbed.damage]
    assert max(states) >= 2  # the testbed holds heavy damage to look at
    with pytest.raises(KeyError, match="allowed"):
        label_mask(frame, "crak")


@pytest.mark.gl
def test_assert_labels_equal_names_the_pass_and_pixel(rastergen_testbed, rastergen_cameras):
    frame = rastergen_testbed.render(rastergen_cameras[0])
    assert_labels_equal(frame, rastergen_testbed.render(rastergen_cameras[0]))
    other = rastergen_testbed.render(rastergen_cameras[1])
    with pytest.raises(AssertionError, match=r"pixels differ, first at row \d+, column \d+"):
        assert_labels_equal(frame, other)
    assert isinstance(rastergen_testbed, Testbed)
