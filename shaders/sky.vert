#version 330 core
// The sky's full-screen triangle at the far plane (vertices from gl_VertexID); it also passes
// the homogeneous world position of the far plane, which interpolates linearly across
// the screen, so the fragment shader gets its view ray with one division.

uniform mat4 u_inv_view_proj;

out vec4 v_far_ws;

void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    v_far_ws = u_inv_view_proj * vec4(p, 1.0, 1.0);
    gl_Position = vec4(p, 1.0, 1.0);
}
