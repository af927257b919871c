#version 330 core
// Slope lines as screen-space quads of constant pixel width (core profile has no wide
// lines). One quad per instance: a_corner.x picks the end (0 = a, 1 = b), a_corner.y the
// side (-1, +1). The end points are pulled towards the eye by u_depth_bias of their
// distance, so a line lying on the soil stays in front of it but behind the tool.
layout(location = 0) in vec2 a_corner;
layout(location = 1) in vec3 a_a;       // per instance, world [m]
layout(location = 2) in vec3 a_b;       // per instance, world [m]
layout(location = 3) in vec3 a_colour;  // per instance
uniform mat4 u_view;
uniform mat4 u_proj;
uniform vec2 u_viewport;    // [px]
uniform float u_width_px;   // [px]
uniform float u_depth_bias; // fraction of the eye distance
out vec3 v_colour;
void main() {
  vec4 va = u_view * vec4(a_a, 1.0);
  vec4 vb = u_view * vec4(a_b, 1.0);
  va.xyz *= 1.0 - u_depth_bias;  // the eye is the origin of view space
  vb.xyz *= 1.0 - u_depth_bias;
  vec4 ca = u_proj * va;
  vec4 cb = u_proj * vb;
  vec2 sa = ca.xy / ca.w * 0.5 * u_viewport;  // [px] from the centre
  vec2 sb = cb.xy / cb.w * 0.5 * u_viewport;
  vec2 d = sb - sa;
  d = dot(d, d) > 1e-12 ? normalize(d) : vec2(1.0, 0.0);
  vec2 side = vec2(-d.y, d.x);
  vec4 c = a_corner.x < 0.5 ? ca : cb;
  float along = a_corner.x < 0.5 ? -1.0 : 1.0;  // square caps: extend by half a width
  vec2 offset_px = 0.5 * u_width_px * (a_corner.y * side + along * d);
  c.xy += offset_px / (0.5 * u_viewport) * c.w;
  v_colour = a_colour;
  gl_Position = c;
}
