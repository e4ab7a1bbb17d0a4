// A bricked volume (src/render/bricks.rs): its cells are split into bricks of 2^shift
// cells per axis, and brick b's buffer holds the samples from b S to min((b + 1) S,
// dims - 1), x fastest: its cells' corners, so that neighbouring bricks share one plane of
// samples. Every sample resolves the brick of its own cell, so a normal's central
// differences or a cell's corners read exactly the samples the unbricked image holds.
// The buffers are read through device addresses, one per brick in the brick table (a
// device with no dynamic indexing of sampled-image arrays, such as lavapipe, can index
// those per lane); filtering is in software.
//
// The includer enables GL_EXT_buffer_reference(_uvec2) and defines BRICK_DIMS (samples per
// axis), BRICK_TABLE (the table's address) and BRICK_SHIFTS (log2 of the cells per brick
// edge, 5 bits per axis; bits 15-16: the samples' encoding, BRICK_SAMPLES_*).

layout(buffer_reference, std430, buffer_reference_align = 8) readonly buffer BrickTable {
    uvec2 address[];
};
layout(buffer_reference, std430, buffer_reference_align = 4) readonly buffer BrickWords {
    uint word[];
};

struct Brick {
    uvec2 address;  // its samples
    ivec3 origin;   // the voxel index of its first sample
    ivec3 size;     // its samples per axis
};

// The brick whose cells hold `cell` (clamped into the volume).
Brick brick_of_cell(ivec3 cell) {
    ivec3 dims = BRICK_DIMS;
    uint shifts = BRICK_SHIFTS;
    ivec3 shift = ivec3(uvec3(shifts, shifts >> 5u, shifts >> 10u) & 31u);
    ivec3 grid = ((dims - 2) >> shift) + 1;
    ivec3 b = clamp(cell, ivec3(0), dims - 2) >> shift;
    ivec3 origin = b << shift;
    ivec3 last = min(origin + (ivec3(1) << shift), dims - 1);
    uvec2 address = BrickTable(BRICK_TABLE).address[b.x + grid.x * (b.y + grid.y * b.z)];
    return Brick(address, origin, last - origin + 1);
}

// Sample `i` of a brick (its linear index there), in GPU units: 16-bit unorm as the
// image's texel fetch converts it, f32, or 8-bit as the 16-bit unorm v * 257 the image
// holds for it.
float brick_sample_at(uvec2 address, uint i) {
    uint samples = (BRICK_SHIFTS >> 15u) & 3u;
    if (samples == BRICK_SAMPLES_F32) {
        return uintBitsToFloat(BrickWords(address).word[i]);
    }
    uint unorm16;
    if (samples == BRICK_SAMPLES_U8) {
        uint w = BrickWords(address).word[i >> 2u];
        unorm16 = ((w >> (8u * (i & 3u))) & 0xffu) * 257u;
    } else {
        uint w = BrickWords(address).word[i >> 1u];
        unorm16 = (w >> (16u * (i & 1u))) & 0xffffu;
    }
    return float(unorm16) * (1.0 / 65535.0);
}

// Sample `c` (a voxel index inside the brick).
float brick_fetch(Brick b, ivec3 c) {
    ivec3 l = c - b.origin;
    return brick_sample_at(b.address, uint(l.x + b.size.x * (l.y + b.size.y * l.z)));
}

// The 8 corners of a cell. Corner index: bit 0 = +x, bit 1 = +y, bit 2 = +z.
void brick_corners(ivec3 cell, out float c[8]) {
    Brick b = brick_of_cell(cell);
    ivec3 l = cell - b.origin;
    uint row = uint(b.size.x), slice = uint(b.size.x * b.size.y);
    uint i = uint(l.x) + row * uint(l.y) + slice * uint(l.z);
    for (int k = 0; k < 8; ++k) {
        uint offset = uint(k & 1) + ((k & 2) != 0 ? row : 0u) + ((k & 4) != 0 ? slice : 0u);
        c[k] = brick_sample_at(b.address, i + offset);
    }
}
