"""Progress of the long stages, and how the library logs.

The library never prints: every module logs through ``logging.getLogger(__name__)``,
a child of the ``rastergen`` logger (``log``), and the command line decides what
reaches the terminal (``configure_logging``). A long stage reports its progress
through ``task``::

    with progress.task("panels", total=n, unit="panel") as bar:
        for ...:
            bar.update(cached=hits)

On a terminal that is a tqdm bar on stderr (count, rate and ETA); elsewhere (a pipe,
a log file, CI) it is a log line on ``rastergen.progress`` at INFO every
``interval_s`` seconds and one at the end. With progress switched off (``enabled=False``
for one task, ``set_enabled(False)`` for all) the same lines go at DEBUG, so that a
library caller sees nothing unless it asks for debug logging.

This module sits in the bottom layer: it imports nothing from the pipeline stages.
"""

from __future__ import annotations

import logging
import os
import sys
import threading
import time
import weakref
from collections.abc import Iterator
from contextlib import contextmanager
from types import TracebackType

from tqdm import tqdm

log = logging.getLogger("rastergen")
_log = logging.getLogger(__name__)

LOG_INTERVAL_S = 10.0  # between log lines when there is no bar
_BAR_REFRESH_S = 1.0  # a bar's clock keeps running between updates

_default: bool | None = None  # None: a bar when stderr is a terminal
_open_bars = 0  # bars on screen: a stage inside another one clears its bar when done
_open_lock = threading.Lock()


def set_enabled(enabled: bool | None) -> None:
    """Progress for every task that does not choose: ``False`` only logs at DEBUG,
    ``True`` or ``None`` (the default) shows a bar on a terminal and INFO lines elsewhere."""
    global _default
    _default = enabled


def _mode(enabled: bool | None) -> tuple[bool, int]:
    """(show a bar, level of the log lines) for a task's ``enabled``."""
    choice = _default if enabled is None else enabled
    if choice is False:
        return False, logging.DEBUG
    return _is_terminal(), logging.INFO


def _is_terminal() -> bool:
    """Whether stderr is a terminal a bar can be drawn on (one that says how wide it is)."""
    try:
        return sys.stderr.isatty() and os.get_terminal_size(sys.stderr.fileno()).columns > 0
    except (AttributeError, ValueError, OSError):  # replaced or closed stderr
        return False


def _seconds(s: float) -> str:
    if s == float("inf"):
        return "?"
    s = round(s)
    return f"{s // 60}:{s % 60:02d}" if s >= 60 else f"{s} s"


class Task:
    """One stage's progress; made by ``task``. ``update`` is safe from any thread."""

    def __init__(
        self,
        desc: str,
        total: int | None,
        unit: str,
        initial: int = 0,
        enabled: bool | None = None,
        interval_s: float = LOG_INTERVAL_S,
        logger: logging.Logger | None = None,
    ) -> None:
        global _open_bars
        self.desc, self.total, self.unit = desc, total, unit
        self.n, self.made = initial, 0
        self.postfix: dict[str, object] = {}
        self.interval_s = interval_s
        self._logger = logger or _log
        show_bar, self._level = _mode(enabled)
        self._t0 = self._last = time.perf_counter()
        self._lock = threading.Lock()
        self._closed = True  # until fully made
        self._bar: tqdm | None = None
        if show_bar:
            with _open_lock:
                nested = _open_bars > 0
                _open_bars += 1
            self._bar = tqdm(
                total=total,
                initial=initial,
                desc=desc,
                unit=unit,
                file=sys.stderr,
                leave=not nested,
                dynamic_ncols=True,
                mininterval=0.2,
                smoothing=0,  # the mean rate since the start, as the log lines give it
            )
        self._stop = threading.Event()
        wait = _BAR_REFRESH_S if self._bar is not None else interval_s
        self._ticker = threading.Thread(
            target=_tick,
            args=(weakref.ref(self), self._stop, wait),
            name=f"progress {desc}",
            daemon=True,
        )
        self._closed = False
        self._ticker.start()

    # -- reporting --

    def update(self, n: int = 1, **postfix: object) -> None:
        """``n`` more done; ``postfix`` (e.g. ``cached=3``) is shown after the count."""
        with self._lock:
            self.n += n
            self.made += n
            self.postfix.update(postfix)
            if self._bar is not None:
                if postfix:
                    self._bar.set_postfix(self.postfix, refresh=False)
                self._bar.update(n)
                return
            now = time.perf_counter()
            if now - self._last >= self.interval_s and not self._finished():
                self._emit(now)

    def set_description(self, desc: str) -> None:
        with self._lock:
            self.desc = desc
            if self._bar is not None:
                self._bar.set_description(desc, refresh=False)

    def set_postfix(self, **postfix: object) -> None:
        """Change what is shown after the count without counting anything."""
        self.update(0, **postfix)

    def close(self) -> None:
        global _open_bars
        self._stop.set()
        if threading.current_thread() is not self._ticker:
            self._ticker.join()
        with self._lock:
            now = time.perf_counter()
            if self._bar is not None:
                self._bar.close()
                self._bar = None
                with _open_lock:
                    _open_bars -= 1
                self._logger.debug("%s", self.line(now))
            elif not self._closed:
                self._emit(now)
            self._closed = True

    def __del__(self) -> None:  # a task left open by an exception still clears its bar
        if not getattr(self, "_closed", True):
            self.close()

    def __enter__(self) -> Task:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        err: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # -- text --

    def rate(self, now: float | None = None) -> float:
        """Items per second made by this task (not counting ``initial``)."""
        elapsed = (now or time.perf_counter()) - self._t0
        return self.made / max(elapsed, 1e-9)

    def line(self, now: float | None = None) -> str:
        """``desc: n/total unit, rate unit/s, ETA, elapsed [postfix]``, as logged."""
        now = now or time.perf_counter()
        elapsed = now - self._t0
        count = f"{self.n}/{self.total}" if self.total is not None else f"{self.n}"
        parts = [f"{self.desc}: {count} {self.unit}"]
        if self.made:
            rate = self.rate(now)
            parts.append(f"{rate:.3g} {self.unit}/s")
            if self.total is not None and not self._finished():
                left = (self.total - self.n) / rate if rate > 0 else float("inf")
                parts.append(f"ETA {_seconds(left)}")
        parts.append(f"{_seconds(elapsed)} elapsed")
        extra = ", ".join(f"{k}={v}" for k, v in self.postfix.items())
        return ", ".join(parts) + (f" [{extra}]" if extra else "")

    def _finished(self) -> bool:
        return self.total is not None and self.n >= self.total

    def _emit(self, now: float) -> None:
        self._last = now
        self._logger.log(self._level, "%s", self.line(now))

    def _heartbeat(self) -> None:
        with self._lock:
            now = time.perf_counter()
            if self._bar is not None:
                self._bar.refresh()
            elif not self._closed and now - self._last >= self.interval_s:
                self._emit(now)


def _tick(ref: weakref.ref[Task], stop: threading.Event, wait: float) -> None:
    """Keep a bar's clock running, and log a stage that goes long without updates; ends
    when the task is closed or forgotten (held weakly: a task dropped by an exception
    does not tick on)."""
    while not stop.wait(wait):
        task = ref()
        if task is None:
            return
        task._heartbeat()
        del task


@contextmanager
def task(
    desc: str,
    total: int | None = None,
    unit: str = "it",
    initial: int = 0,
    enabled: bool | None = None,
    interval_s: float = LOG_INTERVAL_S,
) -> Iterator[Task]:
    """A ``Task`` for one stage of ``total`` items (``None``: unknown), closed on exit.
    ``enabled``: ``None`` follows ``set_enabled``; ``False`` logs at DEBUG only."""
    t = Task(desc, total, unit, initial, enabled, interval_s)
    try:
        yield t
    finally:
        t.close()


class LogHandler(logging.Handler):
    """Log records on stderr (as it is now), written past any progress bar on screen."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            tqdm.write(self.format(record), file=sys.stderr)
        except Exception:
            self.handleError(record)


def configure_logging(verbose: bool = False) -> None:
    """What the command line shows on stderr: warnings from everyone, rastergen's own
    messages and progress from INFO up (from DEBUG with ``verbose``, which includes
    the captured output of the OpenSees worker processes), as ``rastergen: message``."""
    root = logging.getLogger()
    for h in [h for h in root.handlers if isinstance(h, LogHandler)]:
        root.removeHandler(h)
    handler = LogHandler()
    fmt = "rastergen: [%(name)s] %(message)s" if verbose else "rastergen: %(message)s"
    handler.setFormatter(logging.Formatter(fmt))
    root.addHandler(handler)
    root.setLevel(logging.WARNING)
    log.setLevel(logging.DEBUG if verbose else logging.INFO)
