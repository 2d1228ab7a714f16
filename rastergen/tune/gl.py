"""The tuner's OpenGL thread: one thread owns the EGL context and everything drawn with it.

An EGL context is current on one thread, so the tuner's ``ScoringSession`` (its raster
renderer, the occlusion pass) is made on ``GLThread`` and used only there. Other
threads (the web server's callbacks, tests) hand it work:

* ``call(fn)`` runs ``fn(session)`` there and returns its result (or raises its error);
* ``live(key, fn)`` asks for a live frame; requests replace one another, so a drag that
  sends moves faster than frames render always gets the newest pose drawn next and
  never a queue of stale ones;
* ``later(fn, delay_s)`` runs ``fn`` ``delay_s`` after the last such request, when no
  other work waits (the metrics after an edit: a drag re-scores when it pauses, not per
  move), or ahead of live frames once it is ``STARVED_S`` overdue (a long drag still
  refreshes the metrics every second or so).

Calls run first, then the newest live frame, then delayed work that is due.
``Latest`` is the same newest-wins hand-over for work off that thread (sending frames,
summing metrics).
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any, Generic, TypeVar

S = TypeVar("S")
T = TypeVar("T")

log = logging.getLogger(__name__)

#: delayed work this overdue runs before live frames
STARVED_S = 1.0


class Latest(Generic[T]):
    """A thread that hands the newest item put to ``handle``: items put while it is busy
    replace one another, so it never works through a backlog of stale ones (the tuner's
    frame sender and its metric sums)."""

    def __init__(self, handle: Callable[[T], Any], name: str) -> None:
        self._handle = handle
        self._cond = threading.Condition()
        self._item: T | None = None
        self._closed = False
        threading.Thread(target=self._loop, name=name, daemon=True).start()

    def put(self, item: T) -> None:
        with self._cond:
            self._item = item
            self._cond.notify()

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify()

    def _loop(self) -> None:
        while True:
            with self._cond:
                while self._item is None and not self._closed:
                    self._cond.wait()
                if self._closed:
                    return
                item, self._item = self._item, None
            assert item is not None
            try:
                self._handle(item)
            except Exception:  # one item's failure must not end the thread
                log.exception("tuner: %s failed", threading.current_thread().name)


class GLThread(Generic[S]):
    """A thread that owns ``make()``'s result (module docstring)."""

    def __init__(self, make: Callable[[], S], close: Callable[[S], None]) -> None:
        self._make, self._close = make, close
        self._cond = threading.Condition()
        self._calls: deque[tuple[Callable[[S], Any], Future]] = deque()
        self._live: Callable[[S], Any] | None = None
        self._later: Callable[[S], Any] | None = None
        self._later_at = self._later_first = 0.0
        self._stop = False
        self._ready: Future[None] = Future()
        self._thread = threading.Thread(target=self._loop, name="rastergen-gl", daemon=True)
        self._thread.start()

    def wait_ready(self) -> None:
        """Block until the session is made (raises what making it raised)."""
        self._ready.result()

    # -- requests ----------------------------------------------------------------------
    def call(self, fn: Callable[[S], T], timeout: float | None = None) -> T:
        fut: Future[T] = Future()
        with self._cond:
            if self._stop:
                raise RuntimeError("the tuner's OpenGL thread has stopped")
            self._calls.append((fn, fut))
            self._cond.notify()
        return fut.result(timeout)

    def live(self, fn: Callable[[S], Any]) -> None:
        with self._cond:
            self._live = fn
            self._cond.notify()

    def later(self, fn: Callable[[S], Any], delay_s: float) -> None:
        with self._cond:
            if self._later is None:
                self._later_first = time.monotonic()
            self._later = fn
            self._later_at = time.monotonic() + delay_s
            self._cond.notify()

    def stop(self, timeout: float = 30.0) -> None:
        with self._cond:
            self._stop = True
            self._cond.notify()
        self._thread.join(timeout)

    # -- the loop ------------------------------------------------------------------------
    def _next(self) -> tuple[str, Any] | None:
        with self._cond:
            while True:
                if self._stop:
                    return None
                if self._calls:
                    return "call", self._calls.popleft()
                waited = time.monotonic() - self._later_first
                if self._later is not None and waited > STARVED_S:
                    fn, self._later = self._later, None
                    return "later", fn
                if self._live is not None:
                    fn, self._live = self._live, None
                    return "live", fn
                if self._later is not None:
                    wait = self._later_at - time.monotonic()
                    if wait <= 0:
                        fn, self._later = self._later, None
                        return "later", fn
                    self._cond.wait(wait)
                else:
                    self._cond.wait()

    def _loop(self) -> None:
        try:
            session = self._make()
        except BaseException as err:  # handed to wait_ready's caller
            self._ready.set_exception(err)
            return
        self._ready.set_result(None)
        try:
            while (job := self._next()) is not None:
                kind, item = job
                if kind == "call":
                    fn, fut = item
                    if not fut.set_running_or_notify_cancel():
                        continue
                    try:
                        fut.set_result(fn(session))
                    except BaseException as err:
                        fut.set_exception(err)
                else:
                    try:
                        item(session)
                    except Exception:  # a live frame or a refresh must not end the thread
                        log.exception("tuner: %s work failed", kind)
        finally:
            with self._cond:
                pending = list(self._calls)
                self._calls.clear()
            for _, fut in pending:
                fut.cancel()
            self._close(session)
