"""A bounded queue of frame writes: encoding overlaps rendering, and never runs ahead.

``rastergen generate`` renders a frame on the GL (llvmpipe's threads) and hands its
arrays to ``WriteQueue.submit``, which runs the write on one of ``threads`` writer
threads (PNG filtering, deflate and JPEG encoding release the GIL, so two threads use
both cores while the renderer waits on the GL). At most ``depth`` frames are queued or
being written: a producer faster than the writers blocks in ``submit`` until the
oldest write is done (back-pressure), so memory stays at ``depth`` frames whatever the
speed of the disk. Results come back in submission order, which keeps the manifest in
frame order.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from types import TracebackType
from typing import Generic, TypeVar

from rastergen.errors import RastergenError

T = TypeVar("T")


class QueueSizeError(RastergenError):
    """Bad writer sizes (``--write-threads``, ``--write-queue``): exit status 2."""

    exit_code = 2


class WriteQueue(Generic[T]):
    """``threads`` writer threads, at most ``depth`` jobs in flight, results in order."""

    def __init__(self, threads: int = 2, depth: int = 4) -> None:
        if threads < 1:
            raise QueueSizeError(f"write_threads: {threads}; allowed: 1 or more")
        if depth < threads:
            raise QueueSizeError(
                f"write_queue: {depth} frames; allowed: at least write_threads ({threads})"
            )
        self.threads, self.depth = threads, depth
        self._pool = ThreadPoolExecutor(threads, thread_name_prefix="rastergen-writer")
        self._pending: deque[Future[T]] = deque()
        self.most_in_flight = 0  # the largest number of jobs queued or running at once
        self.blocked_s = 0.0  # time producers spent waiting in submit (back-pressure)

    def submit(self, fn: Callable[..., T], *args: object) -> list[T]:
        """Queue ``fn(*args)``, first waiting while ``depth`` jobs are in flight; returns
        the results of the jobs at the head that are done, oldest first (a job's
        exception is raised here, or from ``drain``)."""
        out = []
        if len(self._pending) >= self.depth:
            t = time.perf_counter()
            while len(self._pending) >= self.depth:
                out.append(self._pending.popleft().result())
            self.blocked_s += time.perf_counter() - t
        self._pending.append(self._pool.submit(fn, *args))
        self.most_in_flight = max(self.most_in_flight, len(self._pending))
        while self._pending and self._pending[0].done():
            out.append(self._pending.popleft().result())
        return out

    def drain(self) -> list[T]:
        """Wait for every queued job; their results, oldest first."""
        out = []
        while self._pending:
            out.append(self._pending.popleft().result())
        return out

    def __enter__(self) -> WriteQueue[T]:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        # on an error, writes not yet started are dropped; those running finish (their
        # files are renamed into place whole, and the manifest never lists them)
        self._pool.shutdown(wait=True, cancel_futures=exc_type is not None)
