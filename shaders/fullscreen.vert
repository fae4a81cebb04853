#version 330 core
// One triangle that covers the viewport (no vertex buffer: gl_VertexID 0..2).
// It sits at the far plane (depth 1), so with depth test LEQUAL it fills only the pixels
// no geometry covered.

out vec2 v_ndc;

void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    v_ndc = p;
    gl_Position = vec4(p, 1.0, 1.0);
}
