#version 330 core
// Depth only: the rasteriser writes the depth; there is no colour attachment.

void main() {
}
