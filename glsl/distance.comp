// Chessboard (L-infinity) distance, in cells, from every cell to the nearest candidate
// cell (one whose corner range holds one of the frame's iso values): how far the skipping traversal may
// leap (traversal.glsl). Either one map over all directions, or one per octant of ray
// directions, counting only candidates the ray can reach: those ahead of the cell along
// every axis, c - p with the signs of the direction (a leap only ever crosses the cube's
// forward faces). Built once per set of iso values (and octant), in four stages over the grid (each
// whole, or slab by slab along z over several frames):
//   0: candidates get 0, other cells the cap;
//   1, 2, 3: the 1D transform d(c) = min over r of max(r, d(c +- r e_axis)) along x, y
//      and z (L-infinity distance is separable this way; an octant's takes only its own
//      sign of r), capped at R;
//   3 also raises each cell to the bound of its macrocell: D >= 1 macrocells (chessboard,
//      host-computed) from the nearest active macrocell means no candidate closer than
//      (D - 1) * S + 1 cells (a bound for every octant too).
// Cells in macrocells with D >= 2 are at least S + 1 from any candidate, so when R <= S
// every stage's exact capped value for them is R: they are written without a search.
// Each invocation owns one word: 4 consecutive cells along x, one byte each.
#version 450

#include "kernel_ids.glsl"
#include "iso.glsl"
#include "distance_layout.glsl"

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;

// Where candidates come from: the per-cell ranges (packed 16-bit or float), or the corners.
layout(constant_id = SPEC_DISTANCE_PACKED16) const bool PACKED16 = true;
layout(constant_id = SPEC_DISTANCE_CELL_RANGES) const bool CELL_RANGES = true;
// 0: candidates; 1, 2, 3: the transform along x, y, z (one pipeline each: on SIMD CPUs
// every branch's body costs, taken or not).
layout(constant_id = SPEC_DISTANCE_STAGE) const int STAGE = 0;

layout(set = 0, binding = DISTANCE_BINDING_VOLUME) uniform sampler3D volume_tex;
layout(std430, set = 0, binding = DISTANCE_BINDING_RANGES) readonly buffer Ranges {
    uint word[];
} CR;
layout(std430, set = 0, binding = DISTANCE_BINDING_MACRO_DISTANCE) readonly buffer MacroDistance {
    uint d[];
} MD;
layout(std430, set = 0, binding = DISTANCE_BINDING_SOURCE) readonly buffer Source {
    uint word[];
} SRC;
layout(std430, set = 0, binding = DISTANCE_BINDING_DESTINATION) writeonly buffer Destination {
    uint word[];
} DST;

// Mirrors `DistancePush` in src/render/kernels/layout.rs (a test compares them).
layout(push_constant) uniform Push {
    ivec3 cells;           // cells per axis
    int words_per_row;     // (cells.x + 3) / 4
    ivec3 macro_dims;      // macrocells per axis
    int macro_cells;       // cells per macrocell edge S
    ivec3 side;            // per axis, +1 or -1: only candidates on that side; 0: both
    int source_base;       // first word of the source map section
    int cap;               // the transforms' cap R (at most S, or no shortcut below)
    int destination_base;  // first word of the destination's
    int iso_count;         // the frame's iso values (one per surface, equal ones once)
    int z_first;           // the first cell along z of this dispatch's slab
    // Per iso value the bounds of the one range test (iso.glsl, src/render/skip/range.rs):
    // [min, max] can hold it when min <= word[2i] && word[2i + 1] <= max. Packed ranges:
    // 16-bit bounds; float ranges and corners: the iso value -/+ its slack, GPU units.
    float iso_words[DISTANCE_ISO_WORDS];
} PC;

uint macro_distance(ivec3 cell) {
    ivec3 m = min(cell / PC.macro_cells, PC.macro_dims - 1);
    return MD.d[m.x + PC.macro_dims.x * (m.y + PC.macro_dims.y * m.z)];
}

// The plain traversal's per-cell test (traversal.glsl), or a superset of it: the range
// holds one of the iso values.
bool is_candidate(ivec3 cell) {
    int index = cell.x + PC.cells.x * (cell.y + PC.cells.y * cell.z);
    float lo, hi;
    if (CELL_RANGES && PACKED16) {
        uint v = CR.word[index];
        lo = float(v & 0xffffu);
        hi = float(v >> 16u);
    } else if (CELL_RANGES) {
        lo = uintBitsToFloat(CR.word[2 * index]);
        hi = uintBitsToFloat(CR.word[2 * index + 1]);
    } else {
        lo = 1.0 / 0.0;
        hi = -1.0 / 0.0;
        for (int k = 0; k < 8; ++k) {
            float v = texelFetch(volume_tex, cell + ivec3(k & 1, (k >> 1) & 1, (k >> 2) & 1), 0).r;
            lo = min(lo, v);
            hi = max(hi, v);
        }
    }
    bool holds = false;
    for (int i = 0; i < MAX_SURFACES; ++i) {
        if (i < PC.iso_count) {
            holds = holds || range_holds_bounds(vec2(lo, hi), PC.iso_words[2 * i], PC.iso_words[2 * i + 1]);
        }
    }
    return holds;
}

// The previous stage's word of 4 cells at (word x, y, z), one value per cell; outside the
// grid: the cap (no candidate there).
uvec4 source_word(ivec3 w, uint cap) {
    if (any(lessThan(w, ivec3(0))) || any(greaterThanEqual(w, ivec3(PC.words_per_row, PC.cells.yz)))) {
        return uvec4(cap);
    }
    uint v = SRC.word[PC.source_base + distance_word_index(w, PC.cells)];
    return uvec4(v, v >> 8u, v >> 16u, v >> 24u) & 0xffu;
}

// Stage 1: the transform along x for the 4 cells of word w, from whole words: cell j of
// the word k words away is |4k + j - i| cells from cell i of this one.
uvec4 transform_x(ivec3 w, uvec4 start, uint cap) {
    int side = PC.side.x;
    ivec4 lane = ivec4(0, 1, 2, 3);
    uvec4 own = source_word(w, cap);
    uvec4 best = start;
    for (int j = 0; j < 4; ++j) {
        // Cell j is j - lane cells along x from each lane's cell.
        bvec4 reachable = greaterThanEqual(ivec4(side) * (j - lane), ivec4(0));
        best = min(best, mix(uvec4(cap), max(uvec4(abs(j - lane)), uvec4(own[j])), reachable));
    }
    // The nearest cell of the words k away is 4k - 3 cells from this word.
    for (int k = 1; any(greaterThan(best, uvec4(4 * k - 3))); ++k) {
        uvec4 left = side <= 0 ? source_word(w - ivec3(k, 0, 0), cap) : uvec4(cap);
        uvec4 right = side >= 0 ? source_word(w + ivec3(k, 0, 0), cap) : uvec4(cap);
        for (int j = 0; j < 4; ++j) {
            best = min(best, max(uvec4(4 * k + lane - j), uvec4(left[j])));
            best = min(best, max(uvec4(4 * k + j - lane), uvec4(right[j])));
        }
    }
    return best;
}

// Stages 2 and 3: the transform along y or z, all 4 cells of the word at once.
uvec4 transform_yz(ivec3 w, uvec4 start, ivec3 axis, int side, uint cap) {
    uvec4 best = start;
    for (uint r = 1u; any(lessThan(uvec4(r), best)); ++r) {
        ivec3 e = axis * int(r);
        uvec4 behind = side <= 0 ? source_word(w - e, cap) : uvec4(cap);
        uvec4 ahead = side >= 0 ? source_word(w + e, cap) : uvec4(cap);
        best = min(best, max(uvec4(r), min(behind, ahead)));
    }
    return best;
}

void main() {
    // A build may be dispatched slab by slab along z (src/render/skip/schedule.rs).
    ivec3 g = ivec3(gl_GlobalInvocationID) + ivec3(0, 0, PC.z_first);
    if (g.x >= PC.words_per_row || g.y >= PC.cells.y || g.z >= PC.cells.z) {
        return;
    }
    uint cap = uint(PC.cap);
    // Cells of macrocells with D >= 2 are more than S from any candidate: when R <= S their
    // value is the cap at every stage. (Small volumes use R > S and compute them.)
    uint far = cap <= uint(PC.macro_cells) ? 2u : 0xffffffffu;
    uvec4 d_macro;
    bvec4 inside;
    for (int i = 0; i < 4; ++i) {
        ivec3 cell = ivec3(4 * g.x + i, g.y, g.z);
        inside[i] = cell.x < PC.cells.x;
        d_macro[i] = macro_distance(min(cell, PC.cells - 1));
    }
    bvec4 is_far = greaterThanEqual(d_macro, uvec4(far));
    uvec4 v = uvec4(cap);
    // A word of far cells needs no search: the transforms' loops then stop at once.
    if (STAGE == 0) {
        for (int i = 0; i < 4; ++i) {
            v[i] = inside[i] && d_macro[i] == 0u && is_candidate(ivec3(4 * g.x + i, g.y, g.z)) ? 0u : cap;
        }
    } else if (!all(is_far)) {
        // Padding past the row's end searches nothing (it starts at 0 and is written 255).
        uvec4 start = mix(uvec4(0u), source_word(g, cap), inside);
        v = STAGE == 1 ? transform_x(g, start, cap)
                       : transform_yz(g, start, ivec3(0, STAGE == 2 ? 1 : 0, STAGE == 3 ? 1 : 0),
                                      STAGE == 2 ? PC.side.y : PC.side.z, cap);
    }
    v = mix(v, uvec4(cap), is_far);
    if (STAGE == 3) {
        uvec4 bound = min(uvec4(255u), (max(d_macro, uvec4(1u)) - 1u) * uint(PC.macro_cells) + 1u);
        v = mix(v, max(v, bound), greaterThanEqual(d_macro, uvec4(1u)));
    }
    v = mix(uvec4(255u), v, inside);
    DST.word[PC.destination_base + distance_word_index(g, PC.cells)] = v.x | (v.y << 8u) | (v.z << 16u) | (v.w << 24u);
}
