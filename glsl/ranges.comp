// The skipping structure: min/max of the samples of each cell (level 0: its 8 corners) or
// of each macrocell (level 1: its cells' corners, one-sample border included).
#version 450

#include "kernel_ids.glsl"

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;

// 16-bit unorm data: pack min | max << 16 (exact); otherwise two float words per entry.
layout(constant_id = SPEC_RANGES_PACKED16) const bool PACKED16 = true;
// The cell level, 4 cells along x per invocation (neighbours share 2 of their 4 texel
// columns: 20 fetches for 4 cells instead of 32). Otherwise one macrocell per invocation.
layout(constant_id = SPEC_RANGES_CELL_LEVEL) const bool CELL_LEVEL = false;

layout(set = 0, binding = 0) uniform sampler3D volume_tex;
layout(std430, set = 0, binding = 1) writeonly buffer Ranges {
    uint word[];
} R;

// Mirrors `RangesPush` in src/render/gpu_layout.rs (a test compares them).
layout(push_constant) uniform Push {
    ivec3 dims;            // samples per axis
    int first;             // index of this level's first entry in the buffer
    ivec3 grid;            // entries per axis at this level
    int cells_per_entry;   // cells per entry edge (1 or the macrocell size)
} PC;

void store(int i, float vmin, float vmax) {
    if (PACKED16) {
        R.word[i] = uint(round(vmin * 65535.0)) | (uint(round(vmax * 65535.0)) << 16u);
    } else {
        R.word[2 * i] = floatBitsToUint(vmin);
        R.word[2 * i + 1] = floatBitsToUint(vmax);
    }
}

void main() {
    ivec3 entry = ivec3(gl_GlobalInvocationID);
    if (CELL_LEVEL) {
        ivec3 cell = ivec3(4 * entry.x, entry.y, entry.z);
        if (any(greaterThanEqual(cell, PC.grid))) {
            return;
        }
        // Min and max of each texel column (x, y..y+1, z..z+1) for x = cell.x .. cell.x + 4.
        float col_min[5], col_max[5];
        for (int k = 0; k < 5; ++k) {
            int x = min(cell.x + k, PC.dims.x - 1);
            float a = texelFetch(volume_tex, ivec3(x, cell.y, cell.z), 0).r;
            float b = texelFetch(volume_tex, ivec3(x, cell.y + 1, cell.z), 0).r;
            float c = texelFetch(volume_tex, ivec3(x, cell.y, cell.z + 1), 0).r;
            float d = texelFetch(volume_tex, ivec3(x, cell.y + 1, cell.z + 1), 0).r;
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
    for (int z = lo.z; z <= hi.z; ++z) {
        for (int y = lo.y; y <= hi.y; ++y) {
            for (int x = lo.x; x <= hi.x; ++x) {
                float v = texelFetch(volume_tex, ivec3(x, y, z), 0).r;
                vmin = min(vmin, v);
                vmax = max(vmax, v);
            }
        }
    }
    store(PC.first + entry.x + PC.grid.x * (entry.y + PC.grid.y * entry.z), vmin, vmax);
}
