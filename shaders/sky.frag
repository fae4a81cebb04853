#version 330 core
// Sky background: a vertical gradient horizon -> zenith along the view ray and a soft
// sun glow. Below the horizon the sky is an endless ground plane at u_ground_height in the
// sky's ground colour (an albedo, lit by the sun and the sky's ambient light like a flat
// floor, unshadowed), fogged by its distance exactly as real geometry is; so the fogged
// far ground, the end of the scene's ground mesh and the horizon meet without a seam. The
// fog colour also gathers in a thin band just above the horizon.

#include "color.glsl"
#include "environment.glsl"

uniform vec3 u_sky_zenith_srgb;    // the gradient is interpolated in sRGB (perceptual) space:
uniform vec3 u_sky_horizon_srgb;   // in linear space blue and sand meet in a dull grey
uniform vec3 u_sky_ground;         // linear albedo of the endless ground
uniform float u_horizon_fog;   // 0..1: how much fog colour gathers just above the horizon
uniform float u_ground_height; // height of the endless ground below the horizon

in vec4 v_far_ws;   // homogeneous world position on the far plane (sky.vert)
out vec4 f_color;

void main() {
    vec3 ray = normalize(v_far_ws.xyz / v_far_ws.w - u_eye);
    float t = ray.y;
    vec3 c;
    if (t >= 0.0) {
        c = pow(mix(u_sky_horizon_srgb, u_sky_zenith_srgb, sqrt(t)), vec3(2.2));
        float band = 1.0 - smoothstep(0.0, 0.15, t);
        c = mix(c, u_fog_color, band * mix(u_horizon_fog, 1.0, band * band));
    } else {
        float h = u_eye.y - u_ground_height;
        float dist = h > 0.0 ? h / -t : 1e9;
        vec3 lit = u_ambient_sky + u_sun_radiance * max(-u_sun_dir.y, 0.0);
        c = apply_fog(u_sky_ground * lit, dist);
    }
    // the glow s^48 and the disc s^1500 from one logarithm (a software rasteriser pays for
    // every pow on every sky pixel)
    float log_s = log2(max(dot(ray, -u_sun_dir), 1e-6));
    c += u_sun_radiance * (0.25 * exp2(48.0 * log_s) + 2.0 * exp2(1500.0 * log_s)) * step(-0.02, t);
    f_color = vec4(encode_output(c), 1.0);
}
