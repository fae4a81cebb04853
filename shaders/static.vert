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
FACE_LIGHT out vec3 v_color;   // the albedo times the ambient light; SHADOWS_OFF: the lit colour
FACE_LIGHT out vec3 v_sun;     // the albedo times the sunlight (before shadowing)
out vec3 v_shadow0;   // shadow lookup points (shadows.glsl)
out vec3 v_shadow1;

void main() {
    vec4 p = u_model * vec4(in_position, 1.0);
    v_pos_ws = p.xyz;
    vec3 n = normalize(u_normal_matrix * in_normal);
    if (dot(n, u_eye - p.xyz) < 0.0) {
        n = -n;   // single-sided geometry seen from behind: light the side the viewer sees
    }             // (the same all over a flat face: the eye is on one side of its plane)
    // The light on a flat face (one normal at all its vertices, lit.frag's contract) is the
    // same all over it, so it is computed per vertex, not per fragment, and the albedo
    // interpolated with it: the fragment is left with the shadow, the fog and the output
    // (the light per fragment cost a quarter of the static scene's lit pass on llvmpipe).
#ifdef SHADOWS_OFF
    v_color = in_color * unshadowed_light(n);
    v_sun = vec3(0.0);
#else
    v_color = in_color * hemisphere_ambient(n);
    v_sun = in_color * (u_sun_radiance * max(dot(n, -u_sun_dir), 0.0));
    shadow_lookup_points(p.xyz, n, v_shadow0, v_shadow1);
#endif
    gl_Position = u_view_proj * p;
}
