"""The headless OpenGL context: moderngl on EGL (Mesa llvmpipe without a GPU)."""

from __future__ import annotations

import ctypes
import ctypes.util
import sys
from collections.abc import Callable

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


_GL_TEXTURE_2D = 0x0DE1
_GL_DEPTH_COMPONENT = 0x1902
_GL_DEPTH_COMPONENT32F = 0x8CAC
_GL_FLOAT = 0x1406
_GL_TEXTURE_INTERNAL_FORMAT = 0x1003
_GL_LOWER_LEFT = 0x8CA1
_GL_NEGATIVE_ONE_TO_ONE = 0x935E
_GL_ZERO_TO_ONE = 0x935F


class _GL:
    """The raw GL entry points moderngl does not wrap: float depth textures (its
    ``depth_texture`` is always 24-bit fixed point) and the clip depth range, looked up
    through EGL (``eglGetProcAddress`` finds core functions on Mesa)."""

    def __init__(self) -> None:
        egl = ctypes.CDLL("libEGL.so.1")
        egl.eglGetProcAddress.restype = ctypes.c_void_p
        egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]

        def proc(name: str, *argtypes: type) -> Callable[..., None]:
            address = egl.eglGetProcAddress(name.encode())
            if not address:
                raise EnvironmentProblem(f"the EGL driver has no {name}")
            return ctypes.CFUNCTYPE(None, *argtypes)(address)

        u, i, p = ctypes.c_uint, ctypes.c_int, ctypes.c_void_p
        self.tex_image_2d = proc("glTexImage2D", u, i, i, i, i, i, u, u, p)
        self.get_tex_level_parameteriv = proc("glGetTexLevelParameteriv", u, i, u, p)
        self.clip_control = proc("glClipControl", u, u)


_gl: _GL | None = None


def _functions() -> _GL:
    global _gl
    if _gl is None:
        _gl = _GL()
    return _gl


def clip_depth_zero_to_one(on: bool) -> None:
    """Clip depth from 0 to 1 (``GL_ZERO_TO_ONE``, for reversed z: window depth is the
    clip depth itself, no ``0.5 z + 0.5`` that would round away the bits of far
    depths) or from -1 to 1 (GL's default), on the current context."""
    _functions().clip_control(_GL_LOWER_LEFT, _GL_ZERO_TO_ONE if on else _GL_NEGATIVE_ONE_TO_ONE)


def float_depth_texture(ctx: moderngl.Context, size: tuple[int, int]) -> moderngl.Texture:
    """A 32-bit float depth texture (``GL_DEPTH_COMPONENT32F``) of ``size``, for the
    reversed-z depth test (``Camera.gl_projection(reversed_z=True)``). moderngl makes
    24-bit depth textures only, so its texture's storage is specified again as float;
    ``ctx`` must be current."""
    gl = _functions()
    tex = ctx.depth_texture(size)
    tex.use(location=0)  # bound to unit 0's GL_TEXTURE_2D: the target of the calls below
    gl.tex_image_2d(
        _GL_TEXTURE_2D, 0, _GL_DEPTH_COMPONENT32F, size[0], size[1], 0,
        _GL_DEPTH_COMPONENT, _GL_FLOAT, None,
    )  # fmt: skip
    got = ctypes.c_int(0)
    gl.get_tex_level_parameteriv(
        _GL_TEXTURE_2D, 0, _GL_TEXTURE_INTERNAL_FORMAT, ctypes.addressof(got)
    )
    if got.value != _GL_DEPTH_COMPONENT32F:
        tex.release()
        raise EnvironmentProblem(
            f"the GL driver made a depth texture of format {got.value:#x}, not "
            "GL_DEPTH_COMPONENT32F: rastergen's exact depth test needs float depth"
        )
    return tex


def create_context() -> moderngl.Context:
    """A standalone OpenGL 3.3+ core context on EGL, or a message naming what is missing."""
    try:
        # moderngl's type hints take each ``**settings`` value as a dict; glcontext takes strings
        ctx = moderngl.create_standalone_context(backend="egl", require=330)  # type: ignore[arg-type]
    except Exception as err:  # glcontext raises plain Exceptions with loader messages
        raise EnvironmentProblem(
            "could not start a headless OpenGL context on EGL "
            f"({type(err).__name__}: {err}).\n"
            "rastergen renders with Mesa's EGL (llvmpipe on a CPU-only machine). On Debian "
            f"or Ubuntu install: apt-get install {' '.join(DEBIAN_PACKAGES)}"
        ) from None
    return ctx
