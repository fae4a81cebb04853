#version 330 core
// Static (and rigidly moved) meshes: world = u_model * position.

uniform mat4 u_view_proj;
uniform mat4 u_model;
uniform mat3 u_normal_matrix;   // inverse transpose of u_model's 3x3

in vec3 in_position;
in vec3 in_normal;
in vec3 in_color;               // linear RGB

out vec3 v_pos_ws;
out vec3 v_normal_ws;
out vec3 v_color;

void main() {
    vec4 p = u_model * vec4(in_position, 1.0);
    v_pos_ws = p.xyz;
    v_normal_ws = u_normal_matrix * in_normal;
    v_color = in_color;
    gl_Position = u_view_proj * p;
}
