#version 330 core

#include "color.glsl"

in vec4 v_color;
out vec4 f_color;

void main() {
    f_color = vec4(linear_to_srgb(v_color.rgb), v_color.a);
}
