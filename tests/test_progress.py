"""The progress helper off a terminal (log lines), and the logging set-up of the CLI."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Iterator

import pytest

from rastergen import progress
from rastergen.generate import Progress


@pytest.fixture(autouse=True)
def _default_progress() -> Iterator[None]:
    progress.set_enabled(None)
    yield
    progress.set_enabled(None)


def _lines(caplog: pytest.LogCaptureFixture, level: int = logging.INFO) -> list[str]:
    return [
        r.getMessage()
        for r in caplog.records
        if r.name == "rastergen.progress" and r.levelno == level
    ]


def test_off_a_terminal_a_task_logs_lines_at_an_interval_and_at_the_end(caplog):
    caplog.set_level(logging.DEBUG, logger="rastergen")
    with progress.task("panels", total=4, unit="panel", interval_s=0.05) as bar:
        bar.update(cached=1)  # right after the start: no line
        time.sleep(0.08)  # one line from the update or the clock, not both
        bar.update(cached=1)
        bar.update(2)
    lines = _lines(caplog)
    assert len(lines) == 2, lines
    assert lines[0].startswith("panels: ") and "/4 panel, " in lines[0] and "ETA" in lines[0]
    assert "panel/s" in lines[0] and lines[0].endswith("[cached=1]")
    assert lines[1].startswith("panels: 4/4 panel,") and "ETA" not in lines[1]


def test_many_quick_updates_give_one_line(caplog):
    caplog.set_level(logging.INFO, logger="rastergen")
    with progress.task("frames", total=1000, unit="frame") as bar:
        for _ in range(1000):
            bar.update()
    assert len(_lines(caplog)) == 1


def test_a_long_stage_without_updates_still_logs(caplog):
    caplog.set_level(logging.INFO, logger="rastergen")
    with progress.task("global analysis", total=2, unit="direction", interval_s=0.05):
        time.sleep(0.3)
    lines = _lines(caplog)
    assert len(lines) >= 3 and all(s.startswith("global analysis: 0/2 direction") for s in lines)


def test_progress_switched_off_logs_at_debug_only(caplog):
    caplog.set_level(logging.DEBUG, logger="rastergen")
    with progress.task("textures", total=3, unit="component", enabled=False) as bar:
        bar.update(3)
    progress.set_enabled(False)
    with progress.task("damage", total=1, unit="component") as bar:
        bar.update()
    with progress.task("forced", total=1, unit="component", enabled=True) as bar:
        bar.update()
    assert _lines(caplog) == [_lines(caplog)[0]] and _lines(caplog)[0].startswith("forced: 1/1")
    debug = _lines(caplog, logging.DEBUG)
    assert [s.split(":")[0] for s in debug] == ["textures", "damage"]


def test_updates_from_many_threads_all_count(caplog):
    caplog.set_level(logging.INFO, logger="rastergen")
    with progress.task("components", total=800, unit="component") as bar:
        threads = [
            threading.Thread(target=lambda: [bar.update() for _ in range(200)]) for _ in range(4)
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert bar.n == 800
    assert _lines(caplog)[-1].startswith("components: 800/800 component")


def test_the_frames_of_generate_name_the_building_in_progress(caplog):
    caplog.set_level(logging.INFO, logger="rastergen")
    bar = Progress(4, 1, True, buildings=[0, 1, 1], count=2)
    bar.task.interval_s = 0.0
    for _ in range(3):
        bar.tick()
    lines = _lines(caplog)
    assert lines[0].startswith("frames, building 2/2: 2/4 frame,") and "frame/s" in lines[0]
    assert lines[-1].startswith("frames: 4/4 frame,")
    quiet = Progress(2, 2, False)  # nothing left to make: closed at once, nothing at INFO
    quiet.tick(0)
    assert len(_lines(caplog)) == len(lines)


def test_configure_logging_writes_plain_rastergen_lines(capsys):
    root, pkg = logging.getLogger(), logging.getLogger("rastergen")
    saved = (root.level, pkg.level, list(root.handlers))
    try:
        progress.configure_logging(False)
        logging.getLogger("rastergen.structure").info("hello")
        logging.getLogger("rastergen.structure").debug("hidden")
        logging.getLogger("other").info("third-party chatter")
        logging.getLogger("other").warning("third-party warning")
        assert capsys.readouterr().err.splitlines() == [
            "rastergen: hello",
            "rastergen: third-party warning",
        ]
        progress.configure_logging(True)  # again: one handler, now with debug messages
        logging.getLogger("rastergen.structure").debug("shown")
        assert capsys.readouterr().err == "rastergen: [rastergen.structure] shown\n"
    finally:
        for h in [h for h in root.handlers if h not in saved[2]]:
            root.removeHandler(h)
        root.setLevel(saved[0])
        pkg.setLevel(saved[1])
