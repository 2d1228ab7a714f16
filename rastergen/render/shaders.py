"""GLSL programs from ``.glsl`` files under ``shaders/``, with ``#include`` and real line numbers.

A program file holds every stage; the loader prepends ``#define VERTEX_SHADER``
(or ``FRAGMENT_SHADER``) after the ``#version`` line, so one file uses
``#if defined(VERTEX_SHADER)`` sections. After it come the constants that Python
shares with the shaders (``rastergen.constants.SHARED``: damage ids, label output
locations, crack-field constants, ...) as ``#define NAME literal`` lines generated
from their Python values, so no shader spells those numbers itself.
``#include "name.glsl"`` is resolved recursively from the shader folder. A ``#line``
directive at each include boundary numbers the lines of file ``k`` from ``k * 100000``,
so the line number alone tells file and line (Mesa reports the wrong source-string
number for some errors inside included files, but always the right line); compile
errors are rewritten to name the file and its own line.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import moderngl

from rastergen.constants import SHARED, Shared
from rastergen.errors import RastergenError
from rastergen.resources import data_dir

_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$')
_FILE_STRIDE = 100_000  # line numbers of source file k start at k * _FILE_STRIDE
_STAGES = {"vertex_shader": "VERTEX_SHADER", "fragment_shader": "FRAGMENT_SHADER"}


class ShaderError(RastergenError):
    pass


@dataclass
class _Source:
    root: Path
    files: list[str] = field(default_factory=list)  # source id -> file name

    def expand(self, name: str, stack: tuple[str, ...] = ()) -> list[str]:
        if name in stack:
            raise ShaderError(f"shader include cycle: {' -> '.join((*stack, name))}")
        path = self.root / name
        if not path.is_file():
            where = f" (included from {stack[-1]})" if stack else ""
            raise ShaderError(f"shader file not found: {name}{where}")
        sid = len(self.files)
        self.files.append(name)
        out: list[str] = [_line(sid, 1)] if stack else []
        for lineno, line in enumerate(path.read_text().splitlines(), start=1):
            m = _INCLUDE.match(line)
            if m:
                out.extend(self.expand(m.group(1), (*stack, name)))
                out.append(_line(sid, lineno + 1))
            else:
                out.append(line)
        return out


def stage_source(
    name: str, stage: str, root: Path | None = None, defines: tuple[str, ...] = ()
) -> tuple[str, list[str]]:
    """Full source of one stage of program ``name``, and the file of each source id.

    After the ``#version`` line come ``#define`` lines: the stage, the shared constants
    (``shared_defines``) and ``defines`` (feature variants of one program); a ``#line``
    directive after them keeps the file's own line numbers.
    """
    src = _Source(root or data_dir("shaders"))
    lines = src.expand(name)
    if not lines or not lines[0].startswith("#version"):
        raise ShaderError(f"{name}:1: a program file must start with a #version line")
    extra = [f"#define {d}" for d in (_STAGES[stage], *shared_defines(), *defines)]
    body = [lines[0], *extra, _line(0, 2), *lines[1:]]
    return "\n".join(body) + "\n", src.files


def shared_defines() -> tuple[str, ...]:
    """``NAME literal`` of every shared constant (``rastergen.constants.SHARED``)."""
    return tuple(f"{c.name} {glsl_literal(c)}" for c in SHARED)


def glsl_literal(c: Shared) -> str:
    """The GLSL literal of a shared constant's value, in its GLSL type."""
    if c.glsl == "float":
        v = float(c.value)
        if not math.isfinite(v):
            raise ShaderError(f"shared constant {c.name}: {v} has no GLSL literal")
        text = repr(v)  # the shortest text that reads back as this double: "0.75", "1e-06"
    else:
        i = int(c.value)
        if i != c.value or (c.glsl == "uint" and i < 0):
            raise ShaderError(f"shared constant {c.name}: {c.value!r} is not a GLSL {c.glsl}")
        text = f"{i}u" if c.glsl == "uint" else str(i)
    return f"({text})" if text.startswith("-") else text


def _line(sid: int, lineno: int) -> str:
    return f"#line {sid * _FILE_STRIDE + lineno} {sid}"


def _rename(message: str, files: list[str]) -> str:
    """Rewrite ``S:L(C)`` (Mesa) or ``S(L)`` (NVIDIA) locations as ``file:line``."""

    def sub(m: re.Match) -> str:
        sid, line = divmod(int(m.group(1) or m.group(2)), _FILE_STRIDE)
        fname = files[sid] if sid < len(files) else f"source {sid}"
        return f"{fname}:{line}"

    return re.sub(r"\b\d+(?::(\d+)\(\d+\)|\((\d+)\))", sub, message)


def load_program(
    ctx: moderngl.Context, name: str, root: Path | None = None, defines: tuple[str, ...] = ()
) -> moderngl.Program:
    """Compile and link the program in ``shaders/<name>``; errors name file and line."""
    sources: dict[str, str] = {}
    files: list[str] = []
    for stage in _STAGES:
        sources[stage], files = stage_source(name, stage, root, defines)
    try:
        return ctx.program(
            vertex_shader=sources["vertex_shader"], fragment_shader=sources["fragment_shader"]
        )
    except moderngl.Error as err:
        raise ShaderError(f"shader {name} failed to compile:\n{_rename(str(err), files)}") from None


def uniform(prog: moderngl.Program, name: str) -> moderngl.Uniform:
    """The uniform ``name`` of ``prog`` (``KeyError`` if the compiler dropped it, as for
    ``prog[name]``); a member of another kind (a block, an attribute) is an error."""
    member = prog[name]
    if not isinstance(member, moderngl.Uniform):
        raise ShaderError(f"{name}: a {type(member).__name__} of the program, not a uniform")
    return member
