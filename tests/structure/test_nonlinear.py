"""Nonlinear time history of the fibre frame with infill struts (short runs)."""

import time

import numpy as np
import pytest

from rastergen.spec import BuildingSpec
from rastergen.structure.ground_motion import kanai_tajimi
from rastergen.structure.nonlinear import nonlinear_model, run_time_history, strut_areas

SPEC = BuildingSpec.model_validate(
    {
        "stories": 2,
        "story_heights": 3.0,
        "bays_x": 2,
        "bay_widths_x": 4.0,
        "bays_y": 1,
        "bay_widths_y": 4.0,
    }
)


@pytest.fixture(scope="module")
def quake():
    return kanai_tajimi(np.random.default_rng(11), duration=8.0, dt=0.01, pga_g=0.05)


def test_struts_shrink_with_openings():
    solid = BuildingSpec.model_validate(
        {
            **SPEC.model_dump(),
            "openings": {
                f: {"typical": {"kind": "none"}} for f in ("south", "north", "east", "west")
            },
        }
    )
    open_ = strut_areas(SPEC, "x")
    closed = strut_areas(solid, "x")
    assert len(closed) == 2 * 2  # stories x bays along x
    assert all(0 < a.area < b.area for a, b in zip(open_, closed, strict=True))


def test_infill_stiffens_and_drift_scales_with_intensity(quake):
    bare = run_time_history(nonlinear_model(SPEC, "x", infill=False), quake)
    infilled = run_time_history(nonlinear_model(SPEC, "x"), quake)
    assert bare.converged and infilled.converged
    assert infilled.periods[0] < 0.8 * bare.periods[0]
    assert infilled.peak_drift.max() < bare.peak_drift.max()
    # twice the excitation: at least twice the drift (concrete without tension cracks
    # and softens from the start), but no collapse at these small intensities
    half = run_time_history(nonlinear_model(SPEC, "x", infill=False), quake.scaled_to_pga(0.025))
    ratio = bare.peak_drift / half.peak_drift
    assert (ratio > 1.9).all() and (ratio < 3.0).all()
    assert bare.drift.shape == (len(quake.accel_g), 2) and bare.time[-1] == pytest.approx(8.0)


def test_a_global_run_past_its_time_limit_is_flagged_not_raised(quake):
    r = run_time_history(nonlinear_model(SPEC, "x"), quake, timeout_s=0.05)
    assert not r.converged and "time limit" in r.message and r.drift.shape == (0, 2)


def test_workers_propagate_errors_and_time_out():
    from rastergen.structure.worker import AnalysisTimeout, in_worker

    with pytest.raises(ZeroDivisionError):
        in_worker(divmod, 1, 0)
    with pytest.raises(AnalysisTimeout, match="time limit"):
        in_worker(time.sleep, 5, timeout_s=0.5)
