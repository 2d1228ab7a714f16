"""Running one OpenSees analysis in a fresh process, with a time limit.

OpenSees keeps global state (and some materials keep static storage across ``wipe``),
so every analysis gets a new spawned process; the caller's process never loads
OpenSees. A run past its time limit is killed, so that a hung analysis can never hang
a dataset job.

OpenSees writes to the process's stdout and stderr from C++ (its banner, warnings,
"Process 0 Terminating" at exit); the worker's file descriptors 1 and 2 go to a
temporary file from its start to its exit, and the parent logs that text at DEBUG
(``rastergen.structure.worker``), shown by ``rastergen --verbose``.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import tempfile
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from pathlib import Path
from typing import Any, TypeVar

from rastergen.errors import RastergenError

T = TypeVar("T")
log = logging.getLogger(__name__)


class AnalysisTimeout(RastergenError):
    """An analysis ran past its time limit and was stopped."""


def in_worker(fn: Callable[..., T], *args: Any, timeout_s: float | None = None) -> T:
    """``fn(*args)`` in a fresh process; its exceptions propagate; ``AnalysisTimeout``
    after ``timeout_s`` seconds (the process is killed). What the process writes to
    stdout and stderr is logged at DEBUG once it has ended."""
    fd, name = tempfile.mkstemp(prefix="rastergen-worker-", suffix=".log")
    os.close(fd)
    output = Path(name)
    pool = ProcessPoolExecutor(
        max_workers=1,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_redirect_output,
        initargs=(name,),
    )
    try:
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
        pool.shutdown(wait=True)  # the process has exited: its output is complete
        return result
    finally:
        _log_output(output, getattr(fn, "__name__", "worker"))


def _redirect_output(path: str) -> None:
    """In the worker, before anything runs: file descriptors 1 and 2 (C and C++ code
    included) append to ``path``."""
    fd = os.open(path, os.O_WRONLY | os.O_APPEND)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)


def _log_output(path: Path, name: str) -> None:
    try:
        text = path.read_bytes().decode("utf-8", "replace")
        path.unlink()
    except OSError:
        return
    for line in text.splitlines():
        if line.strip():
            log.debug("%s: %s", name, line.rstrip())
