#version 450 core
// One triangle covering the viewport; uv in [0, 1]^2 with v = 0 at the bottom row.
out vec2 uv;
void main() {
  const vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);
  uv = p;
  gl_Position = vec4(2.0 * p - 1.0, 0.0, 1.0);
}
