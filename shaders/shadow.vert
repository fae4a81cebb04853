#version 330 core
// Depth-only pass of a static mesh into one shadow cascade.

uniform mat4 u_light_vp;
uniform mat4 u_model;

in vec3 in_position;

void main() {
    gl_Position = u_light_vp * (u_model * vec4(in_position, 1.0));
}
