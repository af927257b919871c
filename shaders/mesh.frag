#version 330 core
// Shading for a still figure (paper Figure 3): a directional key light plus a sky/ground
// hemisphere light, computed in linear space from display-space colours.
// Soil gets three shape cues: steep faces darken a little, thin contour lines every
// u_contour_spacing metres of height (offset by half a spacing, so flat ground at a round
// height carries none; faded out on near-flat faces, where a contour would smear over the
// whole face), and an optional faint x/y grid every u_grid_spacing metres on near-flat
// faces, a scale for the reader. Tools and parts use flat per-face normals.
in vec3 v_world;
in vec3 v_normal;
in vec3 v_colour;
uniform int u_kind;              // 0 soil, 1 tool, 2 part, 3 particle
uniform vec3 u_eye;              // [m]
uniform vec3 u_light_dir;        // unit, towards the light (world)
uniform float u_contour_spacing; // [m], 0 = off
uniform float u_grid_spacing;    // [m], 0 = off
out vec4 frag_colour;

vec3 toLinear(vec3 c) { return pow(c, vec3(2.2)); }
vec3 toDisplay(vec3 c) { return pow(clamp(c, 0.0, 1.0), vec3(1.0 / 2.2)); }

// Coverage (0..1) of lines at coord = (k + offset) * spacing, about one pixel wide,
// faded where the lines get denser than a few pixels apart.
float lines(float coord, float spacing, float offset) {
  float x = coord / spacing - offset;
  float w = max(fwidth(x), 1e-6);
  float d = abs(fract(x + 0.5) - 0.5);
  float m = 1.0 - smoothstep(0.5 * w, 1.5 * w, d);
  return m * (1.0 - smoothstep(0.15, 0.35, w));
}

void main() {
  // Geometric normal of the face, towards the viewer.
  vec3 nf = normalize(cross(dFdx(v_world), dFdy(v_world)));
  if (dot(nf, u_eye - v_world) < 0.0) nf = -nf;
  vec3 n = nf;
  if ((u_kind == 0 || u_kind == 3) && dot(v_normal, v_normal) > 0.25) {
    n = normalize(v_normal);
    if (dot(n, nf) < 0.0) n = -n;  // seen from behind (e.g. under an overhang)
  }
  vec3 base = toLinear(v_colour);
  float diffuse = max(dot(n, u_light_dir), 0.0);
  vec3 ambient = mix(vec3(0.28, 0.26, 0.24), vec3(0.55, 0.60, 0.68), 0.5 + 0.5 * n.z);
  vec3 c = base * (0.5 * ambient + 0.95 * vec3(1.0, 0.97, 0.92) * diffuse);

  if (u_kind == 0) {
    float steep = 1.0 - n.z;
    c *= mix(vec3(1.0), vec3(0.80, 0.73, 0.68), smoothstep(0.2, 0.8, steep));
    float horiz = length(n.xy);  // sin of the slope angle
    if (u_contour_spacing > 0.0)
      c *= 1.0 - 0.22 * lines(v_world.z, u_contour_spacing, 0.5) * smoothstep(0.03, 0.12, horiz);
    if (u_grid_spacing > 0.0) {
      float g = max(lines(v_world.x, u_grid_spacing, 0.0), lines(v_world.y, u_grid_spacing, 0.0));
      c *= 1.0 - 0.08 * g * smoothstep(0.6, 0.9, n.z);
    }
  } else {
    vec3 h = normalize(u_light_dir + normalize(u_eye - v_world));
    float spec = pow(max(dot(n, h), 0.0), u_kind == 3 ? 16.0 : 48.0);
    c += vec3(u_kind == 3 ? 0.05 : 0.22) * spec;
  }
  frag_colour = vec4(toDisplay(c), 1.0);
}
