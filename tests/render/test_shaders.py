"""Shader files: every program compiles, includes resolve, errors name file and line."""

import pytest

from rastergen.render.context import create_context
from rastergen.render.shaders import ShaderError, load_program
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
