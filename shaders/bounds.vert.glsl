#version 450 core
// Tight ray bounds (paper 4.3): one point per surface particle, expanded into a box by
// bounds.geom.glsl.
layout(location = 0) in vec3 position;
void main() { gl_Position = vec4(position, 1.0); }
