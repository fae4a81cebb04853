#version 330 core
// Debug lines (casts, hits, targets, skeletons): world-space segments with a colour each.

uniform mat4 u_view_proj;

in vec3 in_position;
in vec4 in_color;      // linear RGB + alpha

out vec4 v_color;

void main() {
    v_color = in_color;
    gl_Position = u_view_proj * vec4(in_position, 1.0);
}
