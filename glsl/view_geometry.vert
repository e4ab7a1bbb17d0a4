// The viewer's host geometry (box edges, axes, quads): world position and flat colour,
// projected by the host's clip-from-world matrix (Vulkan clip space, y down, depth [0, 1]).
#version 450

layout(push_constant) uniform Push {
    mat4 clip_from_world;
} PC;

layout(location = 0) in vec3 position;
layout(location = 1) in vec3 color;
layout(location = 0) out vec3 v_color;

void main() {
    gl_Position = PC.clip_from_world * vec4(position, 1.0);
    v_color = color;
}
