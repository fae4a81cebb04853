"""Shader loader: #include resolution, include-once, errors that name the file and line."""

from __future__ import annotations

import pytest

from anima_app.render.shaders import ShaderError, ShaderLibrary, load_source
from anima_app.resources import shaders_dir

FRAG_OK = """#version 330 core
#include "common.glsl"
out vec4 f_color;
void main() { f_color = vec4(tint(vec3(0.5)), 1.0); }
"""
COMMON = """// shared helpers
#include "inner/base.glsl"
vec3 tint(vec3 c) { return c * BASE; }
"""
BASE = """const float BASE = 0.5;
"""
VERT = """#version 330 core
in vec2 in_pos;
void main() { gl_Position = vec4(in_pos, 0.0, 1.0); }
"""


@pytest.fixture
def shader_dir(tmp_path):
    (tmp_path / "inner").mkdir()
    (tmp_path / "ok.frag").write_text(FRAG_OK)
    (tmp_path / "common.glsl").write_text(COMMON)
    (tmp_path / "inner" / "base.glsl").write_text(BASE)
    (tmp_path / "plain.vert").write_text(VERT)
    return tmp_path


def test_includes_are_inlined_recursively_and_mapped_to_their_lines(shader_dir):
    src = load_source("ok.frag", shader_dir)
    assert "#include" not in src.text
    assert "const float BASE = 0.5;" in src.text and "vec3 tint" in src.text
    lines = src.text.splitlines()
    i = next(k for k, line in enumerate(lines, 1) if "const float BASE" in line)
    assert src.where(i) == ("inner/base.glsl", 1)
    j = next(k for k, line in enumerate(lines, 1) if "vec3 tint" in line)
    assert src.where(j) == ("common.glsl", 3)
    k = next(k for k, line in enumerate(lines, 1) if "void main" in line)
    assert src.where(k) == ("ok.frag", 4)


def test_a_file_is_included_once_per_stage(shader_dir):
    (shader_dir / "twice.frag").write_text(
        '#version 330 core\n#include "common.glsl"\n#include "common.glsl"\n'
        "out vec4 c;\nvoid main() { c = vec4(tint(vec3(1.0)), 1.0); }\n")
    src = load_source("twice.frag", shader_dir)
    assert src.text.count("vec3 tint(") == 1


def test_missing_include_names_the_including_file_and_line(shader_dir):
    (shader_dir / "bad.frag").write_text('#version 330 core\n\n#include "nope.glsl"\nvoid main() {}\n')
    with pytest.raises(ShaderError, match=r'bad\.frag:3: #include "nope\.glsl": file not found'):
        load_source("bad.frag", shader_dir)


def test_include_cycle_is_an_error(shader_dir):
    (shader_dir / "a.glsl").write_text('#include "b.glsl"\n')
    (shader_dir / "b.glsl").write_text('#include "a.glsl"\n')
    (shader_dir / "cyc.frag").write_text('#version 330 core\n#include "a.glsl"\nvoid main() {}\n')
    with pytest.raises(ShaderError, match="cycle"):
        load_source("cyc.frag", shader_dir)


def test_stage_without_version_and_malformed_include(shader_dir):
    (shader_dir / "nover.frag").write_text("void main() {}\n")
    with pytest.raises(ShaderError, match=r"nover\.frag:1: .*#version"):
        load_source("nover.frag", shader_dir)
    (shader_dir / "mal.frag").write_text("#version 330 core\n#include <x.glsl>\nvoid main() {}\n")
    with pytest.raises(ShaderError, match=r"mal\.frag:2: malformed #include"):
        load_source("mal.frag", shader_dir)


def test_compile_error_in_an_included_file_names_that_file_and_line(gl, shader_dir):
    (shader_dir / "broken.glsl").write_text("// helpers\nvec3 broken(vec3 c) {\n    return c * undefined_thing;\n}\n")
    (shader_dir / "uses_broken.frag").write_text(
        '#version 330 core\n#include "broken.glsl"\nout vec4 c;\nvoid main() { c = vec4(broken(vec3(1.0)), 1.0); }\n')
    lib = ShaderLibrary(gl, shader_dir)
    with pytest.raises(ShaderError) as info:
        lib.program("plain.vert", "uses_broken.frag")
    msg = str(info.value)
    assert "broken.glsl:3" in msg and "undefined_thing" in msg
    assert "fragment shader" in msg


def test_program_cache_returns_the_same_program(gl, shader_dir):
    lib = ShaderLibrary(gl, shader_dir)
    p1 = lib.program("plain.vert", "ok.frag")
    p2 = lib.program("plain.vert", "ok.frag")
    assert p1 is p2 and len(lib) == 1
    p3 = lib.program("plain.vert", "ok.frag", defines={"UNUSED": 1})
    assert p3 is not p1 and len(lib) == 2
    lib.release()


def test_every_shipped_stage_loads():
    stages = sorted(p for p in shaders_dir().iterdir() if p.suffix in (".vert", ".frag"))
    assert {p.name for p in stages} >= {"static.vert", "lit.frag", "shadow.vert", "shadow.frag",
                                         "sky.vert", "sky.frag", "lines.vert", "lines.frag"}
    for p in stages:
        assert load_source(p.name).text.startswith("#version 330")
