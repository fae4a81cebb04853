#version 330 core
// Depth-only pass of instanced skinned characters into one shadow cascade.

#include "skinning.glsl"

uniform mat4 u_light_vp;

in vec3 in_position;
in vec4 in_joints;
in vec4 in_weights;

void main() {
    vec3 p, n;
    skin_vertex(in_position, vec3(0.0, 1.0, 0.0), in_joints, in_weights, p, n);
    gl_Position = u_light_vp * vec4(p, 1.0);
}
