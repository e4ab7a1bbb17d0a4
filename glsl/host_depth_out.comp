// isocast's depth (world distance along the pixel's unit ray, +inf for a miss) to the
// host's NDC depth, which the host depth-tests its own geometry against.
#version 450

#include "host_depth.glsl"

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = 0, r32f) uniform readonly image2D ray_depth;
layout(set = 0, binding = 1, r32f) uniform writeonly image2D host_depth;

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (pixel.x >= PC.size.x || pixel.y >= PC.size.y) {
        return;
    }
    float t = imageLoad(ray_depth, ivec2(pixel)).r;
    float z = PC.cleared_depth;
    if (!isinf(t)) {
        // The pixel's unit ray (through its centre, as isocast's) and the hit on it.
        vec3 dir = normalize(host_point(pixel, 0.5) - PC.eye);
        vec4 p = vec4(PC.eye + t * dir, 1.0);
        z = clamp(dot(PC.clip_z_row, p) / dot(PC.clip_w_row, p), 0.0, 1.0);
    }
    imageStore(host_depth, ivec2(pixel), vec4(z));
}
