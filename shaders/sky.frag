#version 330 core
// Sky background: the sky's colour along the view ray, looked up in the frame's table
// (sky_table.py, sky.glsl: the gradient, the horizon's fog band, the fogged endless
// ground below the horizon), and a soft sun glow with its disc. A software rasteriser
// pays for every pow and exp on every sky pixel; the lookup is one square root and one
// filtered fetch. The renderer binds one of the table's two textures as u_sky_lut: with
// SKY_PLAIN (the sky outside sun_glow_rect: no glow there) the colours already encoded for
// output, 8 bits a channel, output as they are; otherwise the linear half-float colours,
// to which the sun is added before encoding here.

#ifndef SUN_GLOW_COS
#error "SUN_GLOW_COS is defined by anima_app/render/shaders.py (GLSL_CONSTANTS)"
#endif

#include "color.glsl"
#include "environment.glsl"
#ifdef SKY_DIRECT
#include "sky.glsl"   // the reference: the sky's colour evaluated per pixel (the tests)
#endif

uniform sampler2D u_sky_lut;   // the table of render/sky_table.py: encoded (SKY_PLAIN) or linear
uniform float u_lut_width;

noperspective in vec3 v_ray;   // the view ray, not normalised (sky.vert)
out vec4 f_color;

void main() {
    vec3 ray = normalize(v_ray);
    float t = ray.y;
    float s = sign(t) * sqrt(abs(t));   // the table's coordinate (t = s |s|)
    float u = ((0.5 + 0.5 * s) * (u_lut_width - 1.0) + 0.5) / u_lut_width;
#ifdef SKY_PLAIN
    f_color = vec4(texture(u_sky_lut, vec2(u, 0.5)).rgb, 1.0);
#else
#ifdef SKY_DIRECT
    vec3 c = sky_color(t);
#else
    vec3 c = texture(u_sky_lut, vec2(u, 0.5)).rgb;
#endif
    // the glow s^48 and the disc s^1500 from one logarithm, only near the sun: below
    // SUN_GLOW_COS (0.85) the glow is under 1e-4 of the sun's radiance (invisible in 8 bits)
    float d = dot(ray, -u_sun_dir);
    if (d > SUN_GLOW_COS && t >= -0.02) {
        float log_d = log2(d);
        c += u_sun_radiance * (0.25 * exp2(48.0 * log_d) + 2.0 * exp2(1500.0 * log_d));
    }
    f_color = vec4(encode_output(c), 1.0);
#endif
}
