#version 330 core
// Static (and rigidly moved) meshes: world = u_model * position.

#include "environment.glsl"
#define SHADOW_VERTEX_STAGE
#include "shadows.glsl"
#include "lighting.glsl"

uniform mat4 u_view_proj;
uniform mat4 u_model;
uniform mat3 u_normal_matrix;   // inverse transpose of u_model's 3x3

in vec3 in_position;
in vec3 in_normal;
in vec3 in_color;               // linear RGB

out vec3 v_pos_ws;
out vec3 v_normal_ws;
out vec3 v_color;     // SHADOWS_OFF: the lit colour (see below)
out vec3 v_shadow0;   // shadow lookup points (shadows.glsl)
out vec3 v_shadow1;

void main() {
    vec4 p = u_model * vec4(in_position, 1.0);
    v_pos_ws = p.xyz;
    v_normal_ws = u_normal_matrix * in_normal;
    v_color = in_color;
    vec3 n = normalize(v_normal_ws);
    if (dot(n, u_eye - p.xyz) < 0.0) {
        n = -n;   // as lit.frag: the side the viewer sees (the same for all of a flat face)
    }
#ifdef SHADOWS_OFF
    // a frame without shadows: the light on a flat face (one normal and one colour at all
    // its vertices, lit.frag's contract) is the same all over it, so it is computed per
    // vertex, not per fragment (the ground of a 1280x720 frame: ~5% of its time)
    v_color = in_color * unshadowed_light(n);
#else
    shadow_lookup_points(p.xyz, n, v_shadow0, v_shadow1);
#endif
    gl_Position = u_view_proj * p;
}
