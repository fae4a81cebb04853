#version 330 core
// 2D overlay (menu, HUD, reticle, the inspector's draw lists): pixel coordinates, y down.

uniform vec2 u_screen;   // target size in pixels

in vec2 in_pos;          // pixels, (0, 0) = top-left
in vec2 in_uv;
in vec4 in_color;        // sRGB + alpha (the target holds sRGB)

out vec2 v_uv;
out vec4 v_color;

void main() {
    v_uv = in_uv;
    v_color = in_color;
    gl_Position = vec4(in_pos.x / u_screen.x * 2.0 - 1.0, 1.0 - in_pos.y / u_screen.y * 2.0, 0.0, 1.0);
}
