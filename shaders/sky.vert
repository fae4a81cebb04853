#version 330 core
// The sky's full-screen triangle at the far plane (vertices from gl_VertexID). It passes
// the view ray unnormalised: the far plane's homogeneous world point is affine across the
// screen and its w is the same at every vertex, so far.xyz - eye * far.w (times the sign
// of w) is the ray direction, affine too, and interpolates exactly. The fragment shader
// is left with one normalisation (no division, no matrix).

uniform mat4 u_inv_view_proj;
uniform vec3 u_eye;

noperspective out vec3 v_ray;

void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    vec4 far_ws = u_inv_view_proj * vec4(p, 1.0, 1.0);
    v_ray = (far_ws.xyz - u_eye * far_ws.w) * sign(far_ws.w);
    gl_Position = vec4(p, 1.0, 1.0);
}
