"""Running one OpenSees analysis in a fresh process, with a time limit.

OpenSees keeps global state (and some materials keep static storage across ``wipe``),
so every analysis gets a new spawned process; the caller's process never loads
OpenSees. A run past its time limit is killed, so that a hung analysis can never hang
a dataset job.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Any, TypeVar

from rastergen.errors import RastergenError

T = TypeVar("T")


class AnalysisTimeout(RastergenError):
    """An analysis ran past its time limit and was stopped."""


def in_worker(fn: Callable[..., T], *args: Any, timeout_s: float | None = None) -> T:
    """``fn(*args)`` in a fresh process; its exceptions propagate; ``AnalysisTimeout``
    after ``timeout_s`` seconds (the process is killed)."""
    pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
    future = pool.submit(fn, *args)
    try:
        result = future.result(timeout=timeout_s)
    except FutureTimeout:
        for proc in list(getattr(pool, "_processes", {}).values()):
            proc.kill()
        pool.shutdown(wait=False, cancel_futures=True)
        raise AnalysisTimeout(f"time limit of {timeout_s:g} s reached") from None
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return result
