"""glTF samplers: read and checked by the loader, kept by the writer, and applied to the
GL texture (filters and wrap modes, sampled through a small shader and compared texel by
texel)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from gltf_checks import shared_assets

from anima_app.assets.gltf import load_gltf, write_glb
from anima_app.assets.model import (
    CLAMP_TO_EDGE,
    LINEAR,
    LINEAR_MIPMAP_LINEAR,
    MIRRORED_REPEAT,
    NEAREST,
    NEAREST_MIPMAP_LINEAR,
    REPEAT,
    Material,
    Model,
    TextureSampler,
)
from anima_app.errors import AssetError
from anima_app.render.texture_sampling import apply_sampler, gl_filters
from tests.test_gltf_write import authored_model

SAMPLERS = (TextureSampler(NEAREST, NEAREST_MIPMAP_LINEAR, CLAMP_TO_EDGE, MIRRORED_REPEAT),
            TextureSampler(None, None, MIRRORED_REPEAT, REPEAT),
            TextureSampler(LINEAR, NEAREST))


def _with_samplers(samplers) -> Model:
    """The authored test model with one textured material per sampler (same image): the
    body's material takes the first, the others follow the hat's (untextured) material."""
    m = authored_model()
    skins = [Material(f"skin{i}", m.materials[0].base_color, texture=0, sampler=s) for i, s in enumerate(samplers)]
    mats = (skins[0], m.materials[1], *skins[1:])
    return Model(name=m.name, skeleton=m.skeleton, skins=m.skins, primitives=m.primitives, clips=m.clips,
                 materials=mats, images=m.images, extras=m.extras)


def test_samplers_round_trip_and_pass_the_validator(tmp_path, gltf_validator):
    path = write_glb(_with_samplers(SAMPLERS), tmp_path / "samplers.glb")
    back = load_gltf(path)
    assert [back.materials[i].sampler for i in (0, 2, 3)] == list(SAMPLERS)
    assert back.materials[1].sampler == TextureSampler() and back.materials[1].texture is None
    assert len(back.images) == 1, "one image shared by the three textures"
    (report,) = gltf_validator(path)
    bad = [(m["code"], m.get("pointer")) for m in report["issues"]["messages"] if m["severity"] <= 1]
    assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0, bad


def test_default_sampler_writes_no_sampler(tmp_path):
    path = write_glb(authored_model(), tmp_path / "plain.glb")
    raw = path.read_bytes()
    doc = json.loads(raw[20:20 + int.from_bytes(raw[12:16], "little")])
    assert "samplers" not in doc and "sampler" not in doc["textures"][0]


def test_writer_refuses_a_sampler_value_outside_gltf(tmp_path):
    with pytest.raises(AssetError, match=r"/materials/0.*minFilter 1234"):
        write_glb(_with_samplers([TextureSampler(min_filter=1234)]), tmp_path / "bad.glb")


def _gltf_with_sampler(tmp_path, sampler: dict, used: bool = True):
    path = write_glb(authored_model(), tmp_path / "m.glb")
    raw = path.read_bytes()
    n = int.from_bytes(raw[12:16], "little")
    doc = json.loads(raw[20:20 + n])
    doc["samplers"] = [sampler]
    if used:
        doc["textures"][0]["sampler"] = 0
    body = json.dumps(doc).encode()
    body += b" " * (-len(body) % 4)
    rest = raw[20 + n:]
    out = tmp_path / "edited.glb"
    total = 12 + 8 + len(body) + len(rest)
    out.write_bytes(raw[:8] + total.to_bytes(4, "little") + len(body).to_bytes(4, "little") + raw[16:20]
                    + body + rest)
    return out


@pytest.mark.parametrize("key,value", [("magFilter", 9986), ("minFilter", 1), ("wrapS", 10496),
                                       ("wrapT", 10497.5)])
def test_loader_refuses_a_bad_value_in_a_used_sampler(tmp_path, key, value):
    path = _gltf_with_sampler(tmp_path, {key: value})
    with pytest.raises(AssetError) as err:
        load_gltf(path)
    msg = str(err.value)
    assert "edited.glb" in msg and f"/samplers/0/{key}" in msg, msg


def test_an_unused_sampler_warns_of_an_unknown_value_and_refuses_a_wrong_type(tmp_path):
    m = load_gltf(_gltf_with_sampler(tmp_path, {"magFilter": 9986}, used=False))
    assert any("/samplers/0/magFilter" in w and "unused" in w for w in m.warnings), m.warnings
    assert m.materials[0].sampler == TextureSampler()
    with pytest.raises(AssetError, match=r"/samplers/0/wrapT.*must be an integer"):
        load_gltf(_gltf_with_sampler(tmp_path, {"wrapT": "REPEAT"}, used=False))


def test_loader_reads_the_files_samplers():
    assets = shared_assets()
    if assets is None:
        pytest.skip("third-party assets (../shared/assets) not found")
    cesium = load_gltf(assets / "external" / "CesiumMan.gltf").materials[0].sampler
    assert cesium == TextureSampler(LINEAR, NEAREST_MIPMAP_LINEAR, REPEAT, REPEAT)
    fox = load_gltf(assets / "external" / "Fox.glb").materials[0].sampler
    assert gl_filters(fox) == (LINEAR_MIPMAP_LINEAR, LINEAR)


# -- on the GPU ------------------------------------------------------------------------------

_VERT = """#version 330 core
void main() { vec2 p = vec2(gl_VertexID == 1 ? 3.0 : -1.0, gl_VertexID == 2 ? 3.0 : -1.0);
              gl_Position = vec4(p, 0.0, 1.0); }"""
_FRAG = """#version 330 core
uniform sampler2D u_tex;
uniform vec2 u_uv[16];
uniform float u_lod;
out vec4 f;
void main() { f = textureLod(u_tex, u_uv[int(gl_FragCoord.x)], u_lod); }"""
# a 4 x 2 texture: columns red, green, blue, white; the second row a darker copy
_TEXELS = np.array([[[255, 0, 0, 255], [0, 255, 0, 255], [0, 0, 255, 255], [255, 255, 255, 255]],
                    [[128, 0, 0, 255], [0, 128, 0, 255], [0, 0, 128, 255], [128, 128, 128, 255]]], np.uint8)


def _sample(gl, sampler: TextureSampler, uvs, lod: float = 0.0) -> np.ndarray:
    tex = gl.texture((4, 2), 4, _TEXELS.tobytes())
    apply_sampler(tex, sampler)
    prog = gl.program(vertex_shader=_VERT, fragment_shader=_FRAG)
    fbo = gl.simple_framebuffer((16, 1))
    vao = gl.vertex_array(prog, [])
    try:
        fbo.use()
        fbo.clear()
        tex.use(0)
        prog["u_tex"].value = 0
        uv = np.zeros((16, 2), np.float32)
        uv[:len(uvs)] = uvs
        prog["u_uv"].write(uv.tobytes())
        prog["u_lod"].value = lod
        vao.render(vertices=3)
        px = np.frombuffer(fbo.read(components=4), np.uint8).reshape(16, 4)
        return px[:len(uvs)].astype(int)
    finally:
        for o in (vao, fbo, prog, tex):
            o.release()


def _texel(col: int, row: int = 0) -> np.ndarray:
    return _TEXELS[row, col].astype(int)


def test_wrap_modes_sample_as_gltf_says(gl):
    # texel centres in u: 0.125, 0.375, 0.625, 0.875; one past the edge is texel 4 or -1
    beyond = [(1.125, 0.25), (1.375, 0.25), (-0.125, 0.25)]
    near = TextureSampler(NEAREST, NEAREST)
    rep = _sample(gl, near, beyond)
    assert (rep == [_texel(0), _texel(1), _texel(3)]).all()
    clamp = _sample(gl, TextureSampler(NEAREST, NEAREST, CLAMP_TO_EDGE, CLAMP_TO_EDGE), beyond)
    assert (clamp == [_texel(3), _texel(3), _texel(0)]).all()
    mirror = _sample(gl, TextureSampler(NEAREST, NEAREST, MIRRORED_REPEAT, REPEAT), beyond)
    assert (mirror == [_texel(3), _texel(2), _texel(0)]).all()
    # wrapT mirrored, wrapS repeat: v just past 1 mirrors back into the second row
    mixed = _sample(gl, TextureSampler(NEAREST, NEAREST, REPEAT, MIRRORED_REPEAT), [(1.125, 1.2)])
    assert (mixed == [_texel(0, 1)]).all()


def test_filters_sample_as_gltf_says(gl):
    between = [(0.25, 0.25)]   # halfway between the red and the green texel centres
    nearest = _sample(gl, TextureSampler(NEAREST, NEAREST), between)
    assert (nearest == [_texel(0)]).all() or (nearest == [_texel(1)]).all()
    linear = _sample(gl, TextureSampler(LINEAR, LINEAR), between)
    assert abs(linear[0, 0] - 128) <= 1 and abs(linear[0, 1] - 128) <= 1, linear
    # minification halfway between mip levels 0 and 1: NEAREST_MIPMAP_LINEAR takes one texel of
    # each and blends them; LINEAR_MIPMAP_LINEAR filters within each level as well
    at = [(0.125, 0.25)]
    nml = _sample(gl, TextureSampler(LINEAR, NEAREST_MIPMAP_LINEAR), at, lod=0.5)
    level1 = (_TEXELS[:, :2].astype(float).mean(axis=(0, 1)))   # mip 1's texel (0, 0)
    assert np.abs(nml[0, :3] - (0.5 * _texel(0)[:3] + 0.5 * level1[:3])).max() <= 2, nml
    trilinear = _sample(gl, TextureSampler(LINEAR, LINEAR_MIPMAP_LINEAR), at, lod=0.5)
    assert np.abs(trilinear - nml).max() >= 8, "the two minification filters must differ here"


def test_character_textures_take_their_materials_sampler(gl_ctx):
    assets = shared_assets()
    if assets is None:
        pytest.skip("third-party assets (../shared/assets) not found")
    import moderngl

    from anima_app.render.renderer import Renderer
    from anima_app.render.skinned import CharacterRenderer

    cr = CharacterRenderer(Renderer(gl_ctx), "lbs")
    gpu = cr.upload(load_gltf(assets / "external" / "CesiumMan.gltf"))
    (tex,) = gpu.textures.values()
    assert tex.filter == (moderngl.NEAREST_MIPMAP_LINEAR, moderngl.LINEAR)
    fox = cr.upload(load_gltf(assets / "external" / "Fox.glb"))
    assert [t.filter for t in fox.textures.values()] == [(moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)]
