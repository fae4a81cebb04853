#version 330 core
// The lit surface shader of the flat-faced meshes: the static scene and rigidly moved
// meshes (static.vert; the skinned characters have skinned.frag). Its vertex shader writes
// v_pos_ws (world position), v_color (the linear albedo times the ambient light), v_sun
// (the albedo times the sunlight reaching the face unshadowed) and the shadow lookup
// points v_shadow0, v_shadow1 (shadows.glsl's shadow_lookup_points). On a flat face the
// light is the same at every point, so only the shadow, the fog and the output encoding
// are left per fragment. With SHADOWS_OFF (frames without shadows) v_color is the whole
// light and v_sun is zero.

#include "color.glsl"
#include "lighting.glsl"

in vec3 v_pos_ws;
FACE_LIGHT in vec3 v_color;   // (flat: one value a face, lighting.glsl)
FACE_LIGHT in vec3 v_sun;
in vec3 v_shadow0;
in vec3 v_shadow1;

out vec4 f_color;

void main() {
#ifdef SHADOWS_OFF
    vec3 c = v_color;
#else
    // (a face turned from the sun has v_sun zero: its lookup does not matter)
    vec3 c = v_color + v_sun * sun_visibility(v_shadow0, v_shadow1);
#endif
    c = apply_fog(c, length(u_eye - v_pos_ws));
    f_color = vec4(encode_output(c), 1.0);
}
