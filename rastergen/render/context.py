"""The headless OpenGL context: moderngl on EGL (Mesa llvmpipe without a GPU)."""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import sys
from collections.abc import Callable

import moderngl
import numpy as np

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
_GL_UNSIGNED_BYTE = 0x1401
_GL_TEXTURE_MAX_LEVEL = 0x813D
_GL_UNPACK_ALIGNMENT = 0x0CF5
_GL_FORMATS = {1: 0x1903, 2: 0x8227, 3: 0x1907, 4: 0x1908}  # RED, RG, RGB, RGBA
_GL_SIZED = {1: 0x8229, 2: 0x822B, 3: 0x8051, 4: 0x8058}  # R8, RG8, RGB8, RGBA8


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
        self.tex_parameteri = proc("glTexParameteri", u, u, i)
        self.compressed_tex_image_2d = proc("glCompressedTexImage2D", u, i, u, i, i, i, i, p)
        self.pixel_storei = proc("glPixelStorei", u, i)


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


def damage_texture(ctx: moderngl.Context, base_level0: np.ndarray) -> moderngl.Texture:
    """The damage labels of a base map (its alpha: ``rastergen.render.upload.damage_alpha``)
    as their own one-level R8UI texture, fetched texel by texel (``shaders/common/cut.glsl``):
    an integer fetch of one channel, where the base map's RGBA8 texel was converted to
    four floats and back (on llvmpipe half the cost of the cut test, which every
    fragment of a cut mesh runs in the label, depth and shadow passes)."""
    alpha = np.ascontiguousarray(base_level0[..., 3])
    tex = ctx.texture((alpha.shape[1], alpha.shape[0]), 1, alpha, alignment=1, dtype="u1")
    tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
    tex.repeat_x = tex.repeat_y = False
    return tex


def upload_levels(
    tex: moderngl.Texture,
    levels: tuple[np.ndarray, ...],
    components: int,
    srgb: bool,
    internal_format: int | None = None,
) -> None:
    """Specify mip levels 1, 2, ... of ``tex`` (level 0 already uploaded) from
    ``levels`` (uint8, GL orientation), as they are: moderngl uploads level 0 only and
    would make the others with ``glGenerateMipmap``. ``internal_format`` a compressed
    format: the driver compresses each level. The context must be current."""
    gl = _functions()
    tex.use(location=0)  # bound to unit 0's GL_TEXTURE_2D: the target of the calls below
    gl.pixel_storei(_GL_UNPACK_ALIGNMENT, 1)
    internal = internal_format or (0x8C43 if srgb else _GL_SIZED[components])  # SRGB8_ALPHA8
    fmt = _GL_FORMATS[components]
    for k, level in enumerate(levels, start=1):
        a = np.ascontiguousarray(level, np.uint8)
        h, w = a.shape[:2]
        gl.tex_image_2d(_GL_TEXTURE_2D, k, internal, w, h, 0, fmt, _GL_UNSIGNED_BYTE, a.ctypes.data)
    gl.tex_parameteri(_GL_TEXTURE_2D, _GL_TEXTURE_MAX_LEVEL, len(levels))


def upload_compressed_levels(
    tex: moderngl.Texture, blocks: list[bytes], sizes: list[tuple[int, int]], internal: int
) -> None:
    """Specify every mip level of ``tex`` as compressed ``blocks`` (level 0 first) of
    ``sizes`` (width, height) in format ``internal``. The context must be current."""
    gl = _functions()
    tex.use(location=0)
    for k, (data, (w, h)) in enumerate(zip(blocks, sizes, strict=True)):
        buf = ctypes.create_string_buffer(data, len(data))
        gl.compressed_tex_image_2d(
            _GL_TEXTURE_2D, k, internal, w, h, 0, len(data), ctypes.addressof(buf)
        )
    gl.tex_parameteri(_GL_TEXTURE_2D, _GL_TEXTURE_MAX_LEVEL, len(blocks) - 1)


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


@functools.lru_cache(maxsize=1)
def _gl_finish():
    """``glFinish`` of the current context through ctypes (None where EGL lacks it)."""
    try:
        egl = ctypes.CDLL("libEGL.so.1")
        egl.eglGetProcAddress.restype = ctypes.c_void_p
        egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
        address = egl.eglGetProcAddress(b"glFinish")
    except (OSError, AttributeError):
        return None
    return ctypes.CFUNCTYPE(None)(address) if address else None


def finish_without_gil() -> None:
    """Wait for the current context's queued work with Python's GIL released.

    moderngl holds the GIL for the whole of every call, also while a read-back waits
    for llvmpipe's threads to finish the frame: every other Python thread (a writer,
    a web server) stops for that time. ``glFinish`` called through ctypes, which
    releases the GIL around foreign calls, does the waiting first; the read-back then
    returns at once. The frame is the same; only the waiting is shared."""
    finish = _gl_finish()
    if finish is not None:
        finish()
