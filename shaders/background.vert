#version 330 core
// One triangle that covers the screen; no vertex buffer (positions from gl_VertexID).
out float v_height;  // 0 at the bottom edge of the image, 1 at the top
void main() {
  vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
  v_height = 0.5 * p.y + 0.5;
  gl_Position = vec4(p, 1.0, 1.0);
}
