"""Shader files: every program compiles, includes resolve, errors name file and line, and
the constants shared with Python arrive as generated defines of their Python values."""

import re

import numpy as np
import pytest

from rastergen import constants
from rastergen.constants import LABEL_TARGETS, SHARED, Shared
from rastergen.materials import cracks
from rastergen.render.context import create_context
from rastergen.render.shaders import ShaderError, glsl_literal, load_program, stage_source
from rastergen.resources import data_dir

pytestmark = pytest.mark.gl

PROGRAMS = sorted(
    p.relative_to(data_dir("shaders")).as_posix()
    for p in data_dir("shaders").rglob("*.glsl")
    if p.read_text().startswith("#version")
)


@pytest.fixture(scope="module")
def ctx():
    context = create_context()
    yield context
    context.release()


def test_there_are_programs():
    assert "preview.glsl" in PROGRAMS


@pytest.mark.parametrize("name", PROGRAMS)
def test_every_program_compiles(ctx, name):
    load_program(ctx, name).release()


def test_errors_name_the_included_file_and_its_line(ctx, tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "helper.glsl").write_text(
        "// helper\nfloat twice(float x) {\n    return x * undefined_thing;\n}\n"
    )
    (tmp_path / "prog.glsl").write_text(
        "#version 330 core\n"
        "#if defined(VERTEX_SHADER)\n"
        "void main() { gl_Position = vec4(0.0); }\n"
        "#endif\n"
        "#if defined(FRAGMENT_SHADER)\n"
        '#include "lib/helper.glsl"\n'
        "out vec4 color;\n"
        "void main() { color = vec4(twice(1.0) + missing_too); }\n"
        "#endif\n"
    )
    with pytest.raises(ShaderError) as info:
        load_program(ctx, "prog.glsl", root=tmp_path)
    msg = str(info.value)
    assert "lib/helper.glsl:3: error" in msg and "undefined_thing" in msg
    assert "prog.glsl:8: error" in msg and "missing_too" in msg


def test_include_cycles_and_missing_files(ctx, tmp_path):
    (tmp_path / "a.glsl").write_text('#version 330 core\n#include "b.glsl"\n')
    (tmp_path / "b.glsl").write_text('#include "a.glsl"\n')
    with pytest.raises(ShaderError, match=r"cycle: a\.glsl -> b\.glsl -> a\.glsl"):
        load_program(ctx, "a.glsl", root=tmp_path)
    (tmp_path / "c.glsl").write_text('#version 330 core\n#include "nope.glsl"\n')
    with pytest.raises(ShaderError, match=r"nope\.glsl \(included from c\.glsl\)"):
        load_program(ctx, "c.glsl", root=tmp_path)


@pytest.mark.parametrize(
    "defines",
    [(), ("BASE_MAP", "SURFACE_MAP", "NORMAL_MAP", "GLOSSY", "SHADOW"), ("GLOSSY",), ("SHADOW",)],
)
def test_every_pbr_variant_compiles(ctx, defines):
    load_program(ctx, "pbr.glsl", defines=defines).release()


def test_the_shared_constants_come_first_as_defines_of_their_python_values():
    src, files = stage_source("label.glsl", "fragment_shader")
    lines = src.splitlines()
    assert lines[0].startswith("#version") and lines[1] == "#define FRAGMENT_SHADER"
    defines = dict(line.split()[1:3] for line in lines[2 : 2 + len(SHARED)])
    assert list(defines) == [c.name for c in SHARED]
    for c in SHARED:
        text = defines[c.name]
        assert text.endswith("u") == (c.glsl == "uint"), c.name
        assert ("." in text or "e" in text) == (c.glsl == "float"), c.name
        assert float(text.rstrip("u")) == c.value, c.name
    # the values themselves: one source (rastergen.constants) for Python and GLSL
    assert defines["DAMAGE_NONE"] == "0u" and defines["DAMAGE_REBAR"] == "3u"
    assert [defines[f"LOC_{n.upper()}"] for n in LABEL_TARGETS] == [
        str(k) for k in range(len(LABEL_TARGETS))
    ]
    assert defines["CORNER_SLACK"] == repr(cracks.CORNER_SLACK) == "0.75"
    assert defines["FOOT_SPREAD"] == repr(cracks.FOOT_SPREAD)
    assert defines["GLOSSY_BELOW"] == repr(constants.GLOSSY_BELOW) == "0.3"
    assert float(defines["CRACK_ZERO"]) + float(defines["CRACK_STEPS"]) == constants.CRACK_FAR
    # the file's own numbering resumes right after them
    assert lines[2 + len(SHARED)] == "#line 2 0" and files[0] == "label.glsl"


def test_glsl_literals_keep_the_type_and_refuse_what_glsl_cannot_spell():
    assert glsl_literal(Shared("A", 3, "uint")) == "3u"
    assert glsl_literal(Shared("A", -2, "int")) == "(-2)"
    assert glsl_literal(Shared("A", 128, "float")) == "128.0"
    assert glsl_literal(Shared("A", 1e-6, "float")) == "1e-06"
    assert glsl_literal(Shared("A", -0.5, "float")) == "(-0.5)"
    for bad in (Shared("A", 0.5, "int"), Shared("A", -1, "uint"), Shared("A", np.inf, "float")):
        with pytest.raises(ShaderError, match="shared constant A"):
            glsl_literal(bad)


def test_no_shader_declares_a_shared_constant_itself():
    names = "|".join(c.name for c in SHARED)
    own = re.compile(rf"^\s*(const\s+\w+\s+({names})\b|#define\s+({names})\b)", re.M)
    for path in data_dir("shaders").rglob("*.glsl"):
        assert not own.search(path.read_text()), path.name


def test_the_gl_reads_the_shared_constants_as_python_has_them(ctx, tmp_path):
    """Every shared constant, as the compiled shader sees it, written to an R32F image."""
    values = ", ".join(f"float({c.name})" for c in SHARED)
    (tmp_path / "values.glsl").write_text(
        "#version 330 core\n"
        "#if defined(VERTEX_SHADER)\n"
        "in vec2 in_pos;\n"
        "void main() { gl_Position = vec4(in_pos, 0.0, 1.0); }\n"
        "#endif\n"
        "#if defined(FRAGMENT_SHADER)\n"
        "out float out_value;\n"
        f"const float VALUES[{len(SHARED)}] = float[]({values});\n"
        "void main() { out_value = VALUES[int(gl_FragCoord.x)]; }\n"
        "#endif\n"
    )
    prog = load_program(ctx, "values.glsl", root=tmp_path)
    n = len(SHARED)
    tex = ctx.texture((n, 1), 1, dtype="f4")
    fbo = ctx.framebuffer([tex])
    quad = ctx.buffer(np.array([-1, -1, 3, -1, -1, 3], np.float32).tobytes())
    vao = ctx.vertex_array(prog, [(quad, "2f", "in_pos")])
    try:
        fbo.use()
        fbo.viewport = (0, 0, n, 1)
        vao.render()
        got = np.frombuffer(tex.read(), np.float32)
    finally:
        for obj in (vao, quad, fbo, tex, prog):
            obj.release()
    np.testing.assert_array_equal(got, np.array([c.value for c in SHARED], np.float32))


def test_an_error_on_the_line_after_version_names_that_line(ctx, tmp_path):
    (tmp_path / "early.glsl").write_text(
        "#version 330 core\n"
        "float broken = CORNER_SLACK * nowhere;\n"
        "#if defined(VERTEX_SHADER)\n"
        "void main() { gl_Position = vec4(broken); }\n"
        "#endif\n"
        "#if defined(FRAGMENT_SHADER)\n"
        "out vec4 color;\n"
        "void main() { color = vec4(broken); }\n"
        "#endif\n"
    )
    with pytest.raises(ShaderError) as info:
        load_program(ctx, "early.glsl", root=tmp_path)
    assert "early.glsl:2: error" in str(info.value) and "nowhere" in str(info.value)
