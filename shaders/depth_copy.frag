#version 330 core
// Copies a depth texture texel for texel into the bound depth attachment (used to start
// a frame's shadow map from the cached static one before dynamic casters are drawn).

uniform sampler2D u_depth;

void main() {
    gl_FragDepth = texelFetch(u_depth, ivec2(gl_FragCoord.xy), 0).r;
}
