#version 330 core
// Lit surface of skinned characters: lit.frag's lighting, with the material's base-colour
// texture (#define BASE_TEXTURE; an sRGB texture, so it samples linear) and, for models
// without normals (#define FLAT_NORMALS), per-face normals from screen derivatives; a draw
// group whose vertices share one colour takes it as a uniform (#define UNIFORM_COLOR).

#include "color.glsl"
#include "lighting.glsl"

in vec3 v_pos_ws;
in vec3 v_normal_ws;
#ifdef UNIFORM_COLOR
uniform vec3 u_color;   // a draw group whose vertices all have one colour: no varying
#else
in vec3 v_color;
#endif
in vec2 v_uv;
in vec3 v_shadow0;
in vec3 v_shadow1;

#ifdef BASE_TEXTURE
uniform sampler2D u_base_texture;
#endif

out vec4 f_color;

void main() {
#ifdef FLAT_NORMALS
    vec3 n = normalize(cross(dFdx(v_pos_ws), dFdy(v_pos_ws)));
#else
    vec3 n = normalize(v_normal_ws);
#endif
    vec3 to_eye = u_eye - v_pos_ws;
    if (dot(n, to_eye) < 0.0) {
        n = -n;
    }
#ifdef UNIFORM_COLOR
    vec3 albedo = u_color;
#else
    vec3 albedo = v_color;
#endif
#ifdef BASE_TEXTURE
    albedo *= texture(u_base_texture, v_uv).rgb;
#endif
#ifdef FLAT_NORMALS
    vec3 sc0, sc1;   // the normal is the fragment's own: so are the lookup points
    shadow_lookup_points(v_pos_ws, n, sc0, sc1);
    vec3 c = shade_surface(albedo, n, sc0, sc1);
#else
    vec3 c = shade_surface(albedo, n, v_shadow0, v_shadow1);
#endif
    c = apply_fog(c, length(to_eye));
    f_color = vec4(encode_output(c), 1.0);
}
