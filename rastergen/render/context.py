"""The headless OpenGL context: moderngl on EGL (Mesa llvmpipe without a GPU)."""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

import moderngl

from rastergen.errors import EnvironmentProblem

DEBIAN_PACKAGES = ("libegl1", "libgl1-mesa-dri", "libgbm1")


class HeapTrimmer:
    """Return freed heap memory to the system every ``every`` calls (glibc only).

    Frame read-backs are large, short-lived buffers. glibc raises its mmap threshold
    each time a large mmapped block is freed, so after a few hundred frames they come
    from the heap, where fragmentation holds on to freed memory: the resident memory of
    a long render loop then steps up by several percent (``tools/soak_render.py``: +7 %
    over 2,000 frames) although nothing leaks. ``malloc_trim`` every few dozen frames
    gives it back while keeping the heap's speed (pinning the mmap threshold instead
    cost about 25 ms per 1080p frame in page faults). A no-op without glibc.
    """

    def __init__(self, every: int = 32) -> None:
        self.every, self.count, self._trim = every, 0, None
        if sys.platform.startswith("linux"):
            try:
                libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
                self._trim = libc.malloc_trim
            except (OSError, AttributeError):
                self._trim = None

    def tick(self) -> None:
        self.count += 1
        if self._trim is not None and self.count % self.every == 0:
            self._trim(0)


def create_context() -> moderngl.Context:
    """A standalone OpenGL 3.3+ core context on EGL, or a message naming what is missing."""
    try:
        # moderngl-stubs type each ``**settings`` value as a dict; glcontext takes strings
        ctx = moderngl.create_standalone_context(backend="egl", require=330)  # type: ignore[arg-type]
    except Exception as err:  # glcontext raises plain Exceptions with loader messages
        raise EnvironmentProblem(
            "could not start a headless OpenGL context on EGL "
            f"({type(err).__name__}: {err}).\n"
            "rastergen renders with Mesa's EGL (llvmpipe on a CPU-only machine). On Debian "
            f"or Ubuntu install: apt-get install {' '.join(DEBIAN_PACKAGES)}"
        ) from None
    return ctx
