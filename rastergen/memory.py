"""Small pages for rastergen's large short-lived arrays (``small_pages``).

numpy asks the kernel for transparent huge pages (``madvise(MADV_HUGEPAGE)``) on every
array of 4 MB or more. Where the kernel's THP defrag setting is ``madvise`` (the
default on many distributions, and this project's machines), each first touch of such
an array's 2 MB page may compact memory synchronously. Making a damaged building
allocates and frees gigabytes of texture arrays; with huge pages on, the quickstart's
materials stage took 16.5 s and its upload plan 14.7 s of mostly system time in one
run, against 10.8 s and 2.5 s with them off (``tools/bench_open.py``; numpy's own
switch ``NUMPY_MADVISE_HUGEPAGE=0`` gave the same). The command line turns them off for
its whole run; ``BuildingRun`` turns them off while it makes or opens a scene, and
restores the caller's setting after.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager


def _switch() -> Callable[[bool], bool] | None:
    """numpy's private switch of its huge-page advice (numpy >= 1.20), if it has one."""
    import importlib

    for name in ("numpy._core.multiarray", "numpy.core.multiarray"):
        try:
            module = importlib.import_module(name)
        except ImportError:
            continue
        switch = getattr(module, "_set_madvise_hugepage", None)
        if switch is not None:
            return switch
    return None


def set_huge_pages(enabled: bool) -> bool | None:
    """Turn numpy's huge-page advice on or off; returns the previous setting (None
    where this numpy has no such switch)."""
    switch = _switch()
    if switch is None:
        return None
    return bool(switch(enabled))


@contextmanager
def small_pages() -> Iterator[None]:
    """numpy's huge-page advice off inside the block, as it was after."""
    before = set_huge_pages(False)
    try:
        yield
    finally:
        if before is not None:
            set_huge_pages(before)
