#version 330 core
// Soil chunks, the tool and machine parts: world position, normal and colour to mesh.frag.
layout(location = 0) in vec3 a_position;  // local [m]
layout(location = 1) in vec3 a_normal;    // local, zero when the mesh has none
uniform mat4 u_model;          // local -> world
uniform mat3 u_normal_matrix;  // inverse transpose of u_model's 3x3
uniform mat4 u_view_proj;
uniform vec3 u_colour;
out vec3 v_world;
out vec3 v_normal;
out vec3 v_colour;
void main() {
  vec4 w = u_model * vec4(a_position, 1.0);
  v_world = w.xyz;
  v_normal = u_normal_matrix * a_normal;
  v_colour = u_colour;
  gl_Position = u_view_proj * w;
}
