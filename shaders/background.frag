#version 330 core
// Plain sky: a soft vertical gradient from a pale horizon to a light blue top, in display
// space so the two end colours are exactly what the renderer asks for.
in float v_height;
uniform vec3 u_sky_top;
uniform vec3 u_sky_horizon;
out vec4 frag_colour;
void main() {
  frag_colour = vec4(mix(u_sky_horizon, u_sky_top, clamp(v_height, 0.0, 1.0)), 1.0);
}
