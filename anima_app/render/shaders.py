"""Shader files: loading with ``#include``, a per-context program cache, readable errors.

Shaders live as files in ``shaders/`` (``anima_app.resources.shaders_dir()``). A stage file
(``*.vert``, ``*.frag``) starts with ``#version``; it may pull in shared code with
``#include "name.glsl"`` (resolved relative to the including file, then to the shader folder).
Each file is included at most once per stage (like ``#pragma once``); an include cycle or a
missing file is an error.

The assembled source keeps a line map, so that a compile error reported by the driver as
"0:57(3): error: ..." is rewritten as "lighting.glsl:12: error: ..." and names the file and
line the user wrote. :class:`ShaderLibrary` caches linked programs per context: asking twice
for the same pair of stages returns the same ``moderngl.Program``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import moderngl

from ..errors import AnimaError
from ..resources import shaders_dir

_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*(?://.*)?$')
# driver log formats: Mesa "0:12(3): error", AMD/Intel "ERROR: 0:12: ...", NVIDIA "0(12) : error"
_LOG_LINE = re.compile(
    r"^(?P<pre>\s*(?:ERROR:\s*|WARNING:\s*)?)(?:\d+:(?P<a>\d+)(?:\(\d+\))?|\d+\((?P<b>\d+)\))"
)


# Constants the Python side and the shaders share, defined once here and put into every
# stage as #defines (after #version): the shadow maps leave casters out of cascade 1 by the
# same hand-over band that shadows.glsl blends across, the sky draws the sun's glow only
# inside the box where the view ray's cosine to the sun can exceed the shader's bound, and
# the sky's table is encoded for output with the shader's highlight shoulder.
GLSL_CONSTANTS: dict[str, object] = {
    "CASCADE_BLEND": 0.08,   # width (uv of cascade 0) of the band where cascade 0 hands over to 1
    "SUN_GLOW_COS": 0.85,    # sky.frag adds the sun's glow where the ray's cosine to it is above
    "TONEMAP_KNEE": 0.8,     # color.glsl's highlight shoulder starts here (color.output_encoding too)
}


class ShaderError(AnimaError):
    """A shader file is missing, has a bad ``#include``, or does not compile / link."""


@dataclass(frozen=True)
class ShaderSource:
    """A stage's assembled source and, for each of its lines, (file name, line number)."""

    text: str
    line_map: tuple[tuple[str, int], ...]
    files: tuple[Path, ...]

    def where(self, line: int) -> tuple[str, int]:
        """Map a 1-based line of the assembled source back to (file, line)."""
        if 1 <= line <= len(self.line_map):
            return self.line_map[line - 1]
        return (self.line_map[-1][0] if self.line_map else "?", line)

    def explain(self, log: str) -> str:
        """Rewrite a driver log so that each message names the shader file and its line."""
        out = []
        for raw in log.splitlines():
            m = _LOG_LINE.match(raw)
            if not m:
                out.append(raw)
                continue
            n = int(m.group("a") or m.group("b"))
            name, line = self.where(n)
            rest = raw[m.end() :].lstrip(" :")
            out.append(f"{m.group('pre')}{name}:{line}: {rest}")
        return "\n".join(out)


def load_source(path: str | Path, root: str | Path | None = None) -> ShaderSource:
    """Read a shader stage file and resolve its ``#include`` lines."""
    root = Path(root) if root is not None else shaders_dir()
    path = Path(path)
    if not path.is_absolute():
        path = root / path
    lines: list[str] = []
    line_map: list[tuple[str, int]] = []
    seen: list[Path] = []

    def display(p: Path) -> str:
        try:
            return str(p.resolve().relative_to(root.resolve()))
        except ValueError:
            return str(p)

    def expand(p: Path, stack: tuple[Path, ...], included_from: tuple[str, int] | None) -> None:
        rp = p.resolve()
        if rp in stack:
            chain = " -> ".join(display(s) for s in (*stack, rp))
            raise ShaderError(f"{included_from[0]}:{included_from[1]}: #include cycle: {chain}")
        if rp in seen:
            return  # included once per stage
        try:
            text = p.read_text(encoding="utf-8")
        except FileNotFoundError:
            if included_from is None:
                raise ShaderError(f"shader file not found: {p}") from None
            raise ShaderError(
                f"{included_from[0]}:{included_from[1]}: #include \"{p.name}\": file not found ({p})"
            ) from None
        seen.append(rp)
        name = display(p)
        for i, line in enumerate(text.splitlines(), start=1):
            m = _INCLUDE.match(line)
            if m:
                target = p.parent / m.group(1)
                if not target.exists() and (root / m.group(1)).exists():
                    target = root / m.group(1)
                expand(target, (*stack, rp), (name, i))
                continue
            if line.lstrip().startswith("#include"):
                raise ShaderError(f'{name}:{i}: malformed #include (use #include "file.glsl")')
            lines.append(line)
            line_map.append((name, i))

    expand(path, (), None)
    if not lines or not lines[0].lstrip().startswith("#version"):
        raise ShaderError(f"{display(path)}:1: a shader stage must start with #version")
    return ShaderSource("\n".join(lines) + "\n", tuple(line_map), tuple(seen))


class ShaderLibrary:
    """Programs built from shader files, cached per context.

    ``program("static.vert", "lit.frag")`` compiles and links once and then returns the
    cached ``moderngl.Program``. ``defines`` (name -> value) are inserted after ``#version``
    and are part of the cache key; ``GLSL_CONSTANTS`` are inserted into every stage.
    """

    def __init__(self, ctx: moderngl.Context, root: str | Path | None = None):
        self.ctx = ctx
        self.root = Path(root) if root is not None else shaders_dir()
        self._cache: dict[tuple, moderngl.Program] = {}

    def program(
        self,
        vertex: str,
        fragment: str | None = None,
        *,
        defines: dict[str, object] | None = None,
        varyings: tuple[str, ...] = (),
    ) -> moderngl.Program:
        """``varyings``: vertex outputs to capture with transform feedback (no fragment stage)."""
        key = (vertex, fragment, tuple(sorted((defines or {}).items())), tuple(varyings))
        prog = self._cache.get(key)
        if prog is not None:
            return prog
        stages = {"vertex_shader": vertex}
        if fragment is not None:
            stages["fragment_shader"] = fragment
        sources = {k: _with_defines(load_source(v, self.root), defines) for k, v in stages.items()}
        prog = self._link(sources, tuple(varyings))
        self._cache[key] = prog
        return prog

    def _link(self, sources: dict[str, ShaderSource], varyings: tuple[str, ...] = ()) -> moderngl.Program:
        extra = {"varyings": list(varyings)} if varyings else {}
        try:
            return self.ctx.program(**{k: s.text for k, s in sources.items()}, **extra)
        except moderngl.Error as exc:
            raise ShaderError(_explain_failure(str(exc), sources)) from None

    def release(self) -> None:
        for prog in self._cache.values():
            prog.release()
        self._cache.clear()

    def __len__(self) -> int:
        return len(self._cache)


def _with_defines(src: ShaderSource, defines: dict[str, object] | None) -> ShaderSource:
    defines = {**GLSL_CONSTANTS, **(defines or {})}
    lines = src.text.splitlines()
    extra = [f"#define {k} {v}" for k, v in sorted(defines.items())]
    name = src.line_map[0][0]
    new_map = [src.line_map[0]] + [(f"<define {name}>", 0)] * len(extra) + list(src.line_map[1:])
    return ShaderSource("\n".join([lines[0], *extra, *lines[1:]]) + "\n", tuple(new_map), src.files)


def _explain_failure(message: str, sources: dict[str, ShaderSource]) -> str:
    """Turn moderngl's "GLSL Compiler failed ... vertex_shader ===== log" into file:line form."""
    stage_names = {"vertex_shader": "vertex", "fragment_shader": "fragment", "geometry_shader": "geometry"}
    blocks = re.split(r"^(vertex_shader|fragment_shader|geometry_shader)\s*\n=+\s*$", message, flags=re.M)
    if len(blocks) < 3:  # a link error or an unknown format: name the files involved
        files = ", ".join(s.line_map[0][0] for s in sources.values() if s.line_map)
        return f"shader program ({files}) failed: {message.strip()}"
    parts = []
    for stage, log in zip(blocks[1::2], blocks[2::2]):
        src = sources.get(stage)
        text = src.explain(log.strip()) if src else log.strip()
        parts.append(f"{stage_names.get(stage, stage)} shader {src.line_map[0][0] if src else ''}:\n{text}")
    return "shader compile failed\n" + "\n".join(parts)
