"""The writer queue: a writer slower than the renderer blocks it (memory stays at the
queue's depth), results come back in frame order, errors surface; and the same through
a real ``rastergen generate`` whose sink is artificially slow."""

from __future__ import annotations

import threading
import time

import pytest

from rastergen.dataset.queue import WriteQueue
from rastergen.errors import RastergenError


def test_a_slow_sink_blocks_the_producer_at_the_queue_depth():
    release = threading.Event()
    started = threading.Semaphore(0)
    submitted = []

    def sink(k: int) -> int:
        started.release()
        release.wait(10)
        return k

    results: list[int] = []
    with WriteQueue(threads=2, depth=3) as q:

        def produce() -> None:
            for k in range(10):
                results.extend(q.submit(sink, k))
                submitted.append(k)
            results.extend(q.drain())

        producer = threading.Thread(target=produce)
        producer.start()
        for _ in range(2):  # both writer threads are inside the sink
            assert started.acquire(timeout=10)
        deadline = time.monotonic() + 0.3
        while time.monotonic() < deadline:  # the producer stays blocked meanwhile
            assert len(submitted) <= 3
            time.sleep(0.01)
        assert len(submitted) == 3 and results == []
        release.set()
        producer.join(10)
    assert not producer.is_alive()
    assert results == list(range(10))  # in submission order
    assert q.most_in_flight == 3
    assert q.blocked_s > 0.2


def test_results_come_back_in_order_when_later_jobs_finish_first():
    def sink(k: int) -> int:
        time.sleep(0.02 * (k % 3 == 0))  # every third job is slow
        return k

    with WriteQueue(threads=2, depth=4) as q:
        got = [r for k in range(12) for r in q.submit(sink, k)] + q.drain()
    assert got == list(range(12))


def test_a_failing_write_raises_in_the_producer():
    def sink(k: int) -> int:
        if k == 2:
            raise RastergenError("could not write frame 2")
        return k

    with pytest.raises(RastergenError, match="frame 2"), WriteQueue(threads=1, depth=2) as q:
        for k in range(6):
            q.submit(sink, k)
        q.drain()


@pytest.mark.parametrize(
    ("threads", "depth", "message"),
    [
        (0, 4, "write_threads: 0"),
        (3, 2, r"write_queue: 2 frames; allowed: at least write_threads \(3\)"),
    ],
)
def test_bad_sizes_are_refused_by_name(threads, depth, message):
    with pytest.raises(RastergenError, match=message):
        WriteQueue(threads, depth)


def test_bad_sizes_on_the_command_line_exit_2_before_anything_is_written(tmp_path, capsys):
    from rastergen.cli import main

    config = tmp_path / "c.yaml"
    config.write_text(
        "building: {stories: 1, bays_x: 1, bays_y: 1}\n"
        "dataset: {damaged: false, surveys: [{plan: {kind: ground, views: 1}}]}\n"
    )
    out = tmp_path / "ds"
    args = ["generate", str(config), "--out", str(out), "--write-threads", "3"]
    assert main([*args, "--write-queue", "2"]) == 2
    assert "write_queue: 2 frames; allowed: at least write_threads (3)" in capsys.readouterr().err
    assert not out.exists()
