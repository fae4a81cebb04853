#version 330 core
// The sky's colour (sky.glsl) tabulated for sky.frag: a u_lut_width x 1 target, texel i at
// s = 2 i / (width - 1) - 1, ray height t = s |s| (the table is densest at the horizon,
// where the gradient, the fog band and the fogged endless ground change fastest).

#include "sky.glsl"

uniform float u_lut_width;
out vec4 f_color;

void main() {
    float s = 2.0 * (gl_FragCoord.x - 0.5) / (u_lut_width - 1.0) - 1.0;
    f_color = vec4(sky_color(s * abs(s)), 1.0);
}
