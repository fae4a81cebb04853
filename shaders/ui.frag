#version 330 core
// Text and solid fills from one texture: a coverage atlas (red channel) or an RGBA image.

uniform sampler2D u_texture;
uniform int u_coverage;  // 1: the texture is a one-channel coverage atlas

in vec2 v_uv;
in vec4 v_color;

out vec4 f_color;

void main() {
    vec4 t = texture(u_texture, v_uv);
    f_color = u_coverage == 1 ? vec4(v_color.rgb, v_color.a * t.r) : v_color * t;
}
