"""The building box, image size and camera the plan tests share, and a plan runner."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from pydantic import TypeAdapter

from rastergen.cameras.plans import plan_views
from rastergen.cameras.poses import View
from rastergen.spec.plans import PlanSpec
from rastergen.spec.render import CameraSpec

BOUNDS = np.array([[0.0, 0.0, 0.0], [12.0, 7.6, 9.2]])
W, HT = 64, 48
PINHOLE = CameraSpec(sensor=None, hfov_deg=70.0)
PLAN = TypeAdapter(PlanSpec)


@pytest.fixture(scope="session")
def views_of() -> Callable[..., list[View]]:
    """``views_of(plan data, camera=PINHOLE, seed=0, **plan_views options)``: the views
    of a plan (validated from plain data) of the 12 x 7.6 x 9.2 m box at 64 x 48."""

    def run(data: dict, camera: CameraSpec = PINHOLE, seed: int = 0, **kw) -> list[View]:
        return plan_views(
            PLAN.validate_python(data), BOUNDS, camera, W, HT, np.random.default_rng(seed), **kw
        )

    return run
