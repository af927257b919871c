#version 330 core
// u_alpha < 1 in the second pass, which draws the hidden parts of the lines translucent.
in vec3 v_colour;
uniform float u_alpha;
out vec4 frag_colour;
void main() { frag_colour = vec4(v_colour, u_alpha); }
