#version 330 core
// Skinned characters, instanced: every instance of one model variant in one draw; the
// joint palettes come from a float texture (skinning.glsl). Feeds skinned.frag (lit like
// the scene) or, with transform feedback, captures the skinned vertices (tests).

#include "skinning.glsl"
#include "environment.glsl"
#define SHADOW_VERTEX_STAGE
#include "shadows.glsl"

uniform mat4 u_view_proj;

in vec3 in_position;
in vec3 in_normal;
#ifndef UNIFORM_COLOR   // (else the draw group's one colour is skinned.frag's u_color)
in vec3 in_color;      // linear RGB: vertex colour * material base colour
#endif
in vec2 in_uv;
in vec4 in_joints;     // palette entries (exact small integers)
in vec4 in_weights;    // sum to 1

out vec3 v_pos_ws;
out vec3 v_normal_ws;
#ifndef UNIFORM_COLOR
out vec3 v_color;
#endif
out vec2 v_uv;
out vec3 v_shadow0;   // shadow lookup points (shadows.glsl)
out vec3 v_shadow1;

void main() {
    vec3 p, n;
    skin_vertex(in_position, in_normal, in_joints, in_weights, p, n);
    v_pos_ws = p;
    v_normal_ws = n;
#ifndef UNIFORM_COLOR
    v_color = in_color;
#endif
    v_uv = in_uv;
    float len = length(n);
    vec3 nu = len > 1e-12 ? n / len : vec3(0.0);   // (a model without normals: no offset here)
    if (dot(nu, u_eye - p) < 0.0) {
        nu = -nu;
    }
    shadow_lookup_points(p, nu, v_shadow0, v_shadow1);
    gl_Position = u_view_proj * vec4(p, 1.0);
}
