"""``tools/project_cluster.py``: the list scheduler against schedules worked by hand,
and the per-building costs it reads from a Ray run's ``timing.json``."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from rastergen.cluster.admission import Work

TOOL = Path(__file__).resolve().parents[2] / "tools" / "project_cluster.py"


@pytest.fixture(scope="module")
def pc():
    spec = importlib.util.spec_from_file_location("project_cluster", TOOL)
    module = importlib.util.module_from_spec(spec)
    sys.modules["project_cluster"] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_the_scheduler_packs_tasks_as_worked_by_hand(pc):
    def panels(*seconds):
        return [(Work("panel", 0, 1), s) for s in seconds]

    assert pc.schedule(panels(1.0, 1.0, 1.0, 1.0), 2) == 2.0
    assert pc.schedule(panels(1.0, 1.0, 1.0, 1.0), 8) == 1.0
    chain = [(Work("panel", 0, 1), 1.0), (Work("prepare", 0, 1, (0,)), 2.0)]
    assert pc.schedule(chain, 4) == 3.0
    # a ready 2-CPU task keeps the CPU that frees: the panel behind it waits
    mix = [(Work("panel", 0, 1), 1.0), (Work("frames", 0, 2), 1.0), (Work("panel", 0, 1), 1.0)]
    assert pc.schedule(mix, 2) == 2.0  # frames at 0 (nothing ran), then both panels
    # panels -> prepare -> frames of one building on plenty of CPUs: the critical path
    b = pc.Building(panels=[3.0, 5.0], prepare=10.0, frames=32, frame_s=0.5)
    tasks = pc.tasks_of([b], chunk=16, render_cpus=2)
    assert [w.cpus for w, _ in tasks] == [1, 1, 2, 2, 2]
    assert pc.schedule(tasks, 64) == pytest.approx(5.0 + 10.0 + 8.0)
    # on 2 CPUs: both panels at once, the prepare, then the two 8 s chunks one by one
    assert pc.schedule(tasks, 2) == pytest.approx(5.0 + 10.0 + 16.0)
    # two buildings on 2 CPUs. 0-3 b0's 3 s panel, 0-5 its 5 s one, 3-6 b1's 3 s one;
    # b0's prepare is ready at 5 and keeps the CPU: 6-16; its frames before b1's last
    # panel: 16-32; then b1's 5 s panel 32-37, prepare 37-47, frames 47-63
    two = pc.tasks_of([b, b], chunk=16, render_cpus=2)
    assert pc.schedule(two, 2) == pytest.approx(63.0)


def test_costs_are_read_per_building_over_every_part(pc):
    def task(kind, k, start, end, frames=0):
        return {"kind": kind, "building": k, "frames": frames, "start": start, "end": end}

    timing = {
        "ray": [
            {"cpus": 2, "tasks": [task("panel", 0, 0, 4), task("prepare", 0, 4, 10)]},
            {"cpus": 2, "tasks": [task("frames", 0, 100, 108, 16), task("frames", 0, 108, 112, 8)]},
        ]
    }
    per, wall, cpus = pc.measured(timing)
    assert cpus == 2 and wall == pytest.approx(10 + 12)
    assert per[0].panels == [4] and per[0].prepare == 6
    assert per[0].frames == 24 and per[0].frame_s == pytest.approx(12 / 24)
