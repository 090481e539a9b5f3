#version 450 core
// A cube of half-width box_r around every surface particle, as one 14-vertex triangle strip.
// The fragments write the distance along the camera ray; with depth test LESS the nearest box
// gives the ray's entry, with GREATER the farthest gives its exit.
layout(points) in;
layout(triangle_strip, max_vertices = 14) out;
uniform mat4 view_proj;
uniform float box_r;
out vec3 world_pos;
const vec3 corners[14] = vec3[14](
    vec3(-1, 1, 1), vec3(1, 1, 1), vec3(-1, -1, 1), vec3(1, -1, 1), vec3(1, -1, -1),
    vec3(1, 1, 1), vec3(1, 1, -1), vec3(-1, 1, 1), vec3(-1, 1, -1), vec3(-1, -1, 1),
    vec3(-1, -1, -1), vec3(1, -1, -1), vec3(-1, 1, -1), vec3(1, 1, -1));
void main() {
  const vec3 c = gl_in[0].gl_Position.xyz;
  for (int i = 0; i < 14; ++i) {
    world_pos = c + box_r * corners[i];
    gl_Position = view_proj * vec4(world_pos, 1.0);
    EmitVertex();
  }
  EndPrimitive();
}
