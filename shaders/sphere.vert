#version 330 core
// Particles: one unit icosphere, instanced; per instance a centre, a radius and a colour.
layout(location = 0) in vec3 a_position;        // unit sphere (= its normal)
layout(location = 2) in vec4 a_centre_radius;   // per instance: centre [m], radius [m]
layout(location = 3) in vec3 a_colour;          // per instance
uniform mat4 u_view_proj;
out vec3 v_world;
out vec3 v_normal;
out vec3 v_colour;
void main() {
  v_world = a_centre_radius.xyz + a_centre_radius.w * a_position;
  v_normal = a_position;
  v_colour = a_colour;
  gl_Position = u_view_proj * vec4(v_world, 1.0);
}
