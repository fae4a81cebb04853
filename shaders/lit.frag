#version 330 core
// The lit surface shader of every opaque mesh (static scene now; skinned characters reuse
// it with their own vertex shader). A vertex shader feeding it writes, in world space:
//   v_pos_ws (position), v_normal_ws (face normal), v_color (linear RGB albedo), and the
//   shadow lookup points v_shadow0, v_shadow1 (shadows.glsl's shadow_lookup_points).
// With SHADOWS_OFF (frames without shadows), v_color is already lit (static.vert: exact
// for flat faces) and only the fog and the output encoding are left per fragment.

#include "color.glsl"
#include "lighting.glsl"

in vec3 v_pos_ws;
in vec3 v_normal_ws;
in vec3 v_color;
in vec3 v_shadow0;
in vec3 v_shadow1;

out vec4 f_color;

void main() {
    vec3 to_eye = u_eye - v_pos_ws;
#ifdef SHADOWS_OFF
    vec3 c = v_color;
#else
    vec3 n = normalize(v_normal_ws);
    if (dot(n, to_eye) < 0.0) {
        n = -n;   // single-sided geometry seen from behind: light the side we see
    }
    vec3 c = shade_surface(v_color, n, v_shadow0, v_shadow1);
#endif
    c = apply_fog(c, length(to_eye));
    f_color = vec4(encode_output(c), 1.0);
}
