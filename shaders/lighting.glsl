// Surface lighting of the flat-colour style: one directional sun (shadowed) plus a
// hemispheric ambient term (sky colour from above, ground colour from below).

#include "environment.glsl"
#include "shadows.glsl"

vec3 hemisphere_ambient(vec3 n) {
    return mix(u_ambient_ground, u_ambient_sky, n.y * 0.5 + 0.5);
}

// albedo: linear base colour; n: unit normal facing the viewer; sc0, sc1: the surface
// point's shadow lookup points (shadow_lookup_points).
vec3 shade_surface(vec3 albedo, vec3 n, vec3 sc0, vec3 sc1) {
    vec3 to_sun = -u_sun_dir;
    float ndotl = max(dot(n, to_sun), 0.0);
    float vis = ndotl > 0.0 ? sun_visibility(sc0, sc1) : 0.0;
    vec3 light = hemisphere_ambient(n) + u_sun_radiance * (ndotl * vis);
    return albedo * light;
}
