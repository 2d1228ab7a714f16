"""``rastergen.cluster.admission``: the driver's queue, against schedules worked by hand.

The case it exists for: on 2 CPUs a 2-CPU prepare or render task must not wait while
1-CPU panels take each CPU as it frees."""

from __future__ import annotations

import pytest

from rastergen.cluster.admission import Admission, Work


def test_a_ready_large_task_keeps_the_cpus_that_free_for_itself():
    work = [
        Work("panel", 0, 1),  # 0
        Work("panel", 0, 1),  # 1
        Work("panel", 1, 1),  # 2
        Work("panel", 1, 1),  # 3
        Work("prepare", 0, 2, (0, 1)),  # 4
        Work("prepare", 1, 2, (2, 3)),  # 5
        Work("frames", 0, 2, (4,)),  # 6
        Work("frames", 1, 2, (5,)),  # 7
    ]
    q = Admission(work)
    assert q.admit(2) == [0, 1]
    q.done(0)
    assert q.admit(2) == [2]  # building 0's prepare is not ready: a panel of b1 runs
    q.done(1)
    assert q.admit(2) == []  # the prepare is ready and needs 2: panel 3 must not start
    q.done(2)
    assert q.admit(2) == [4]
    q.done(4)
    assert q.admit(2) == [6]  # b0's frames before b1's last panel
    q.done(6)
    assert q.admit(2) == [3]
    q.done(3)
    assert q.admit(2) == [5]
    q.done(5)
    assert q.admit(2) == [7]
    q.done(7)
    assert q.admit(2) == [] and q.unfinished == 0 and not q.stuck


def test_ready_work_goes_by_kind_then_in_order_while_it_fits():
    work = [Work("panel", 0, 1), Work("frames", 1, 2), Work("prepare", 2, 2), Work("frames", 0, 2)]
    q = Admission(work)
    assert q.admit(5) == [2, 1]  # prepare, then the first frames; the next 2 does not fit
    assert q.admit(8) == [3, 0]  # nodes joined: the rest
    assert q.running == 7


def test_work_larger_than_the_pool_starts_when_nothing_runs():
    q = Admission([Work("frames", 0, 4), Work("panel", 0, 1)])
    assert q.admit(2) == [0]  # Ray places it or says why; the driver never waits forever
    q.done(0)
    assert q.admit(2) == [1]


def test_a_cycle_is_seen_and_bad_work_is_refused():
    q = Admission([Work("prepare", 0, 2, (1,)), Work("panel", 0, 1, (0,))])
    assert q.admit(2) == [] and q.stuck
    with pytest.raises(ValueError, match="kind 'render'"):
        Admission([Work("render", 0, 2)])
    with pytest.raises(ValueError, match="needs 3"):
        Admission([Work("prepare", 0, 2, (3,))])
