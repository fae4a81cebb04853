// The sky's colour along a view ray of height t = ray.y, without the sun (render/sky_table.py,
// the same formulas in numpy, tabulates it when the eye moves; sky.frag looks it up and adds the sun;
// compiled with SKY_DIRECT it evaluates it per pixel, the tests' reference). A vertical gradient horizon ->
// zenith; below the horizon an endless ground plane at u_ground_height in the sky's ground
// colour (an albedo, lit by the sun and the sky's ambient light like a flat floor,
// unshadowed), fogged by its distance exactly as real geometry is, so the fogged far
// ground, the end of the scene's ground mesh and the horizon meet without a seam. The fog
// colour also gathers in a thin band just above the horizon.

#include "environment.glsl"

uniform vec3 u_sky_zenith_srgb;    // the gradient is interpolated in sRGB (perceptual) space:
uniform vec3 u_sky_horizon_srgb;   // in linear space blue and sand meet in a dull grey
uniform vec3 u_sky_ground;         // linear albedo of the endless ground
uniform float u_horizon_fog;   // 0..1: how much fog colour gathers just above the horizon
uniform float u_ground_height; // height of the endless ground below the horizon

vec3 sky_color(float t) {
    if (t >= 0.0) {
        vec3 c = pow(mix(u_sky_horizon_srgb, u_sky_zenith_srgb, sqrt(t)), vec3(2.2));
        float band = 1.0 - smoothstep(0.0, 0.15, t);
        return mix(c, u_fog_color, band * mix(u_horizon_fog, 1.0, band * band));
    }
    float h = u_eye.y - u_ground_height;
    float dist = h > 0.0 ? h / -t : 1e9;
    vec3 lit = u_ambient_sky + u_sun_radiance * max(-u_sun_dir.y, 0.0);
    return apply_fog(u_sky_ground * lit, dist);
}
