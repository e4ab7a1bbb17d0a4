// The skipping structure: min/max of the samples of each cell (level 0: its 8 corners) or
// of each macrocell (level 1: its cells' corners, one-sample border included).
#version 450
// variant bricked = BRICKED_VOLUME (build.rs also compiles ranges_bricked.spv, with it defined)
#ifdef BRICKED_VOLUME
#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require
#endif

#include "kernel_ids.glsl"

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;

// 16-bit unorm data: pack min | max << 16 (exact); otherwise two float words per entry.
layout(constant_id = SPEC_RANGES_PACKED16) const bool PACKED16 = true;
// The cell level, 4 cells along x per invocation (neighbours share 2 of their 4 texel
// columns: 20 fetches for 4 cells instead of 32). Otherwise one macrocell per invocation.
layout(constant_id = SPEC_RANGES_CELL_LEVEL) const bool CELL_LEVEL = false;

// The volume's image (a bricked volume's samples are in its bricks instead, bricks.glsl).
layout(set = 0, binding = RANGES_BINDING_VOLUME) uniform sampler3D volume_tex;
layout(std430, set = 0, binding = RANGES_BINDING_RANGES) writeonly buffer Ranges {
    uint word[];
} R;

// Mirrors `RangesPush` in src/render/kernels/layout.rs (a test compares them).
layout(push_constant) uniform Push {
    ivec3 dims;            // samples per axis
    int first;             // index of this level's first entry in the buffer
    ivec3 grid;            // entries per axis at this level
    int cells_per_entry;   // cells per entry edge (1 or the macrocell size)
    uvec2 brick_table;     // a bricked volume's brick table (device address, bricks.glsl)
    uint brick_shifts;     // and log2 of its cells per brick edge, 5 bits per axis
    uint pad;
    // The cells this volume owns, first and last (all of them, or a part's,
    // src/render/parts.rs): entries outside hold no value (their bricks may be absent).
    ivec3 part_cell_lo;
    uint pad1;
    ivec3 part_cell_hi;
    uint pad2;
} PC;

#ifdef BRICKED_VOLUME
#define BRICK_DIMS PC.dims
#define BRICK_TABLE PC.brick_table
#define BRICK_SHIFTS PC.brick_shifts
#include "bricks.glsl"
#endif

// Samples are read relative to a home cell whose brick holds them all: a bricked volume's
// bricks are at least 4 cells along x and a whole number of macrocells per edge
// (src/render/bricks.rs), so an invocation's samples are in the brick of its first cell.
#ifdef BRICKED_VOLUME
#define HOME_BRICK(cell) Brick home = brick_of_cell(cell)
#define FETCH(c) brick_fetch(home, c)
#else
#define HOME_BRICK(cell)
#define FETCH(c) texelFetch(volume_tex, c, 0).r
#endif

// An empty range (vmin > vmax: no owned samples) holds no iso value: packed, min 65535
// above max 0.
void store(int i, float vmin, float vmax) {
    if (PACKED16) {
        R.word[i] = vmin > vmax ? 0xffffu
                                : uint(round(vmin * 65535.0)) | (uint(round(vmax * 65535.0)) << 16u);
    } else {
        R.word[2 * i] = floatBitsToUint(vmin);
        R.word[2 * i + 1] = floatBitsToUint(vmax);
    }
}

// Whether a cell is one of the owned ones (a part's entries are whole bricks, and bricks
// whole entries, so an entry's first cell decides for all of it).
bool owned(ivec3 cell) {
    return all(greaterThanEqual(cell, PC.part_cell_lo)) && all(lessThanEqual(cell, PC.part_cell_hi));
}

void main() {
    ivec3 entry = ivec3(gl_GlobalInvocationID);
    if (CELL_LEVEL) {
        ivec3 cell = ivec3(4 * entry.x, entry.y, entry.z);
        if (any(greaterThanEqual(cell, PC.grid))) {
            return;
        }
        if (!owned(cell)) {
            int row = PC.grid.x * (cell.y + PC.grid.y * cell.z);
            for (int i = 0; i < 4; ++i) {
                if (cell.x + i < PC.grid.x) {
                    store(PC.first + row + cell.x + i, 1.0 / 0.0, -1.0 / 0.0);
                }
            }
            return;
        }
        // Min and max of each texel column (x, y..y+1, z..z+1) for x = cell.x .. cell.x + 4.
        HOME_BRICK(cell);
        float col_min[5], col_max[5];
        for (int k = 0; k < 5; ++k) {
            int x = min(cell.x + k, PC.dims.x - 1);
            float a = FETCH(ivec3(x, cell.y, cell.z));
            float b = FETCH(ivec3(x, cell.y + 1, cell.z));
            float c = FETCH(ivec3(x, cell.y, cell.z + 1));
            float d = FETCH(ivec3(x, cell.y + 1, cell.z + 1));
            col_min[k] = min(min(a, b), min(c, d));
            col_max[k] = max(max(a, b), max(c, d));
        }
        int row = PC.grid.x * (cell.y + PC.grid.y * cell.z);
        for (int i = 0; i < 4; ++i) {
            if (cell.x + i < PC.grid.x) {
                store(PC.first + row + cell.x + i, min(col_min[i], col_min[i + 1]), max(col_max[i], col_max[i + 1]));
            }
        }
        return;
    }
    if (any(greaterThanEqual(entry, PC.grid))) {
        return;
    }
    ivec3 lo = entry * PC.cells_per_entry;
    ivec3 hi = min(lo + PC.cells_per_entry, PC.dims - 1);
    float vmin = 1.0 / 0.0;
    float vmax = -1.0 / 0.0;
    if (!owned(lo)) {
        store(PC.first + entry.x + PC.grid.x * (entry.y + PC.grid.y * entry.z), vmin, vmax);
        return;
    }
    HOME_BRICK(lo);
#ifdef BRICKED_VOLUME
    if (((BRICK_SHIFTS >> 15u) & 3u) == BRICK_SAMPLES_U8) {
        // 8-bit bricks: min/max of the bytes, a word (4 samples) per load, decoded once.
        uint bmin = 255u, bmax = 0u;
        BrickWords words = BrickWords(home.address);
        ivec3 l = lo - home.origin;
        uint n = uint(hi.x - lo.x);
        for (int z = l.z; z <= hi.z - home.origin.z; ++z) {
            for (int y = l.y; y <= hi.y - home.origin.y; ++y) {
                uint first = uint(l.x + home.size.x * (y + home.size.y * z));
                uint last = first + n;
                for (uint w = first >> 2u; w <= last >> 2u; ++w) {
                    uint word = words.word[w];
                    for (uint b = 0u; b < 4u; ++b) {
                        uint i = 4u * w + b;
                        if (i >= first && i <= last) {
                            uint v = (word >> (8u * b)) & 0xffu;
                            bmin = min(bmin, v);
                            bmax = max(bmax, v);
                        }
                    }
                }
            }
        }
        vmin = float(bmin * 257u) * (1.0 / 65535.0);
        vmax = float(bmax * 257u) * (1.0 / 65535.0);
        store(PC.first + entry.x + PC.grid.x * (entry.y + PC.grid.y * entry.z), vmin, vmax);
        return;
    }
#endif
    for (int z = lo.z; z <= hi.z; ++z) {
        for (int y = lo.y; y <= hi.y; ++y) {
            for (int x = lo.x; x <= hi.x; ++x) {
                float v = FETCH(ivec3(x, y, z));
                vmin = min(vmin, v);
                vmax = max(vmax, v);
            }
        }
    }
    store(PC.first + entry.x + PC.grid.x * (entry.y + PC.grid.y * entry.z), vmin, vmax);
}
