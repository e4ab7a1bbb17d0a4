// The host-depth passes' push block (`HostDepthPush` in src/render/kernels/layout.rs) and the
// pixel's point at a host depth. The host's conventions: NDC x right, y down, its depth
// z/w in [0, 1] after the divide (any projection: reversed-Z or not, the matrices say).

layout(std430, push_constant) uniform Push {
    vec4 world_from_clip0;  // the inverse of the host's clip-from-world matrix, by column
    vec4 world_from_clip1;
    vec4 world_from_clip2;
    vec4 world_from_clip3;
    vec4 clip_z_row;        // row 2 of clip-from-world: clip z = dot(row, (p, 1))
    vec4 clip_w_row;        // row 3: clip w
    vec3 eye;               // isocast's eye (world units)
    float cleared_depth;    // the host's depth where it drew nothing
    uvec2 size;             // width, height in pixels
} PC;

// The world point the host's pixel centre shows at NDC depth `z`.
vec3 host_point(uvec2 pixel, float z) {
    vec2 ndc = (vec2(pixel) + 0.5) / vec2(PC.size) * 2.0 - 1.0;
    mat4 world_from_clip = mat4(PC.world_from_clip0, PC.world_from_clip1, PC.world_from_clip2, PC.world_from_clip3);
    vec4 p = world_from_clip * vec4(ndc, z, 1.0);
    return p.xyz / p.w;
}
