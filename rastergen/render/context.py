"""The headless OpenGL context: moderngl on EGL (Mesa llvmpipe without a GPU)."""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

import moderngl

from rastergen.errors import EnvironmentProblem

DEBIAN_PACKAGES = ("libegl1", "libgl1-mesa-dri", "libgbm1")


_M_MMAP_THRESHOLD = -3  # glibc mallopt parameter
_MMAP_THRESHOLD = 128 * 1024


def pin_large_allocations_to_mmap() -> bool:
    """Keep glibc from moving large buffers (frame read-backs) onto the heap.

    glibc raises its mmap threshold each time a large mmapped block is freed, so after
    a few hundred frames the read-back buffers come from the heap instead, where
    fragmentation holds on to freed memory: resident memory of a long render loop then
    steps up by several percent (measured with ``tools/soak_render.py``: +7 % over 2,000
    frames) although nothing leaks. Pinning the threshold returns every large buffer
    to the system when it is freed. A no-op where the C library is not glibc.
    """
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        return bool(libc.mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD))
    except (OSError, AttributeError):
        return False


def create_context() -> moderngl.Context:
    """A standalone OpenGL 3.3+ core context on EGL, or a message naming what is missing."""
    try:
        ctx = moderngl.create_standalone_context(backend="egl", require=330)
    except Exception as err:  # glcontext raises plain Exceptions with loader messages
        raise EnvironmentProblem(
            "could not start a headless OpenGL context on EGL "
            f"({type(err).__name__}: {err}).\n"
            "rastergen renders with Mesa's EGL (llvmpipe on a CPU-only machine). On Debian "
            f"or Ubuntu install: apt-get install {' '.join(DEBIAN_PACKAGES)}"
        ) from None
    return ctx
