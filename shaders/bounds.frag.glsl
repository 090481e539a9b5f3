#version 450 core
in vec3 world_pos;
uniform vec3 cam_pos;
layout(location = 0) out float ray_t;
void main() { ray_t = length(world_pos - cam_pos); }
