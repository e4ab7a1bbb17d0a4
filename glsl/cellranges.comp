// Min/max of each cell's 8 corners, for the one-load range test of the skipping traversal.
#version 450

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;

// 16-bit unorm data: pack min | max << 16 (exact); otherwise two float words.
layout(constant_id = 0) const bool PACKED16 = true;

layout(set = 0, binding = 0) uniform sampler3D volume_tex;
layout(std430, set = 0, binding = 1) writeonly buffer CellRanges {
    uint word[];
} CR;

layout(push_constant) uniform Push {
    ivec4 dims;  // xyz: samples per axis
} PC;

void main() {
    ivec3 cell = ivec3(gl_GlobalInvocationID);
    ivec3 cells = PC.dims.xyz - 1;
    if (any(greaterThanEqual(cell, cells))) {
        return;
    }
    float lo = 1.0 / 0.0;
    float hi = -1.0 / 0.0;
    for (int k = 0; k < 8; ++k) {
        float v = texelFetch(volume_tex, cell + ivec3(k & 1, (k >> 1) & 1, (k >> 2) & 1), 0).r;
        lo = min(lo, v);
        hi = max(hi, v);
    }
    int i = cell.x + cells.x * (cell.y + cells.y * cell.z);
    if (PACKED16) {
        CR.word[i] = uint(round(lo * 65535.0)) | (uint(round(hi * 65535.0)) << 16u);
    } else {
        CR.word[2 * i] = floatBitsToUint(lo);
        CR.word[2 * i + 1] = floatBitsToUint(hi);
    }
}
