#version 330 core

#include "color.glsl"

uniform float u_alpha = 1.0;   // the see-through pass (behind geometry) draws fainter

in vec4 v_color;
out vec4 f_color;

void main() {
    f_color = vec4(linear_to_srgb(v_color.rgb), v_color.a * u_alpha);
}
