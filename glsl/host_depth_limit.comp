// The host's depth buffer to the ray cast's per-pixel ray length: the world distance from
// the eye to the point the host drew at each pixel centre (+inf where it drew nothing).
#version 450

#include "host_depth.glsl"

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = 0) uniform sampler2D host_depth;
layout(set = 0, binding = 1, r32f) uniform writeonly image2D ray_limit;

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (pixel.x >= PC.size.x || pixel.y >= PC.size.y) {
        return;
    }
    float z = texelFetch(host_depth, ivec2(pixel), 0).r;
    float t = 1.0 / 0.0;
    if (z != PC.cleared_depth) {
        t = length(host_point(pixel, z) - PC.eye);
    }
    imageStore(ray_limit, ivec2(pixel), vec4(t));
}
