"""The headless OpenGL context: moderngl on EGL (Mesa llvmpipe without a GPU)."""

from __future__ import annotations

import moderngl

from rastergen.errors import EnvironmentProblem

DEBIAN_PACKAGES = ("libegl1", "libgl1-mesa-dri", "libgbm1")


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
