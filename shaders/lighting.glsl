// Surface lighting of the flat-colour style: one directional sun (shadowed) plus a
// hemispheric ambient term (sky colour from above, ground colour from below).

#include "environment.glsl"
#include "shadows.glsl"

// static.vert's light on a flat face is the same at its three vertices, so lit.frag takes
// it as a flat input (no interpolation per fragment: about 7 % of the static scene's lit
// pass on llvmpipe). SMOOTH_LIGHT interpolates it instead, for meshes drawn with these
// shaders whose normals vary across a face (the crowd bench's CPU-skinned baselines).
#ifdef SMOOTH_LIGHT
#define FACE_LIGHT
#else
#define FACE_LIGHT flat
#endif

vec3 hemisphere_ambient(vec3 n) {
    return mix(u_ambient_ground, u_ambient_sky, n.y * 0.5 + 0.5);
}

// The light without shadows reaching a surface of unit normal n (facing the viewer).
vec3 unshadowed_light(vec3 n) {
    return hemisphere_ambient(n) + u_sun_radiance * max(dot(n, -u_sun_dir), 0.0);
}

#ifndef SHADOW_VERTEX_STAGE   // (a vertex shader has no shadow lookups)
// albedo: linear base colour; n: unit normal facing the viewer; sc0, sc1: the surface
// point's shadow lookup points (shadow_lookup_points).
vec3 shade_surface(vec3 albedo, vec3 n, vec3 sc0, vec3 sc1) {
    vec3 to_sun = -u_sun_dir;
    float ndotl = max(dot(n, to_sun), 0.0);
    float vis = ndotl > 0.0 ? sun_visibility(sc0, sc1) : 0.0;
    vec3 light = hemisphere_ambient(n) + u_sun_radiance * (ndotl * vis);
    return albedo * light;
}
#endif
