// Chessboard (L-infinity) distance, in cells, from every cell to the nearest candidate
// cell (one whose corner range holds the iso value): how far the skipping traversal may
// leap (traversal.glsl). Either one map over all directions, or one per octant of ray
// directions, counting only candidates the ray can reach: those ahead of the cell along
// every axis, c - p with the signs of the direction (a leap only ever crosses the cube's
// forward faces). Built once per iso value (and octant), in four stages over the grid:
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

layout(local_size_x = 4, local_size_y = 4, local_size_z = 4) in;

// Where candidates come from: the per-cell ranges (packed 16-bit or float), or the corners.
layout(constant_id = 0) const bool PACKED16 = true;
layout(constant_id = 1) const bool CELL_RANGES = true;
// 0: candidates; 1, 2, 3: the transform along x, y, z (one pipeline each: on SIMD CPUs
// every branch's body costs, taken or not).
layout(constant_id = 2) const int STAGE = 0;

layout(set = 0, binding = 0) uniform sampler3D volume_tex;
layout(std430, set = 0, binding = 1) readonly buffer Ranges {
    uint word[];
} CR;
layout(std430, set = 0, binding = 2) readonly buffer MacroDistance {
    uint d[];
} MD;
layout(std430, set = 0, binding = 3) readonly buffer Source {
    uint word[];
} SRC;
layout(std430, set = 0, binding = 4) writeonly buffer Destination {
    uint word[];
} DST;

layout(push_constant) uniform Push {
    ivec4 cells;   // xyz: cells per axis; w: words per row, (cells.x + 3) / 4
    ivec4 macro;   // xyz: macrocells per axis; w: cells per macrocell edge S
    vec4 iso;      // x: iso value in GPU units; y, z: the 16-bit bounds a packed range
                   // [min, max] holds it within: min <= y && z <= max (src/render/params.rs)
    ivec4 cap;     // x: the transforms' cap R (at most S, or no shortcut below)
    ivec4 side;    // xyz: per axis, +1 or -1: only candidates on that side; 0: both
    ivec4 base;    // x: first word of the source map section; y: of the destination's
} PC;

uint macro_distance(ivec3 cell) {
    ivec3 m = min(cell / PC.macro.w, PC.macro.xyz - 1);
    return MD.d[m.x + PC.macro.x * (m.y + PC.macro.y * m.z)];
}

// The plain traversal's per-cell test (traversal.glsl), or a superset of it.
bool is_candidate(ivec3 cell) {
    int index = cell.x + PC.cells.x * (cell.y + PC.cells.y * cell.z);
    if (CELL_RANGES && PACKED16) {
        uint v = CR.word[index];
        return float(v & 0xffffu) <= PC.iso.y && PC.iso.z <= float(v >> 16u);
    }
    if (CELL_RANGES) {
        return uintBitsToFloat(CR.word[2 * index]) <= PC.iso.x && PC.iso.x <= uintBitsToFloat(CR.word[2 * index + 1]);
    }
    float lo = 1.0 / 0.0, hi = -1.0 / 0.0;
    for (int k = 0; k < 8; ++k) {
        float v = texelFetch(volume_tex, cell + ivec3(k & 1, (k >> 1) & 1, (k >> 2) & 1), 0).r;
        lo = min(lo, v);
        hi = max(hi, v);
    }
    return lo <= PC.iso.x && PC.iso.x <= hi;
}

// The previous stage's word of 4 cells at (word x, y, z), one value per cell; outside the
// grid: the cap (no candidate there).
uvec4 source_word(ivec3 w, uint cap) {
    if (any(lessThan(w, ivec3(0))) || any(greaterThanEqual(w, PC.cells.wyz))) {
        return uvec4(cap);
    }
    uint v = SRC.word[PC.base.x + w.x + PC.cells.w * (w.y + PC.cells.y * w.z)];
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
    ivec3 g = ivec3(gl_GlobalInvocationID);
    if (g.x >= PC.cells.w || g.y >= PC.cells.y || g.z >= PC.cells.z) {
        return;
    }
    uint cap = uint(PC.cap.x);
    // Cells of macrocells with D >= 2 are more than S from any candidate: when R <= S their
    // value is the cap at every stage. (Small volumes use R > S and compute them.)
    uint far = cap <= uint(PC.macro.w) ? 2u : 0xffffffffu;
    uvec4 d_macro;
    bvec4 inside;
    for (int i = 0; i < 4; ++i) {
        ivec3 cell = ivec3(4 * g.x + i, g.y, g.z);
        inside[i] = cell.x < PC.cells.x;
        d_macro[i] = macro_distance(min(cell, PC.cells.xyz - 1));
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
        uvec4 bound = min(uvec4(255u), (max(d_macro, uvec4(1u)) - 1u) * uint(PC.macro.w) + 1u);
        v = mix(v, max(v, bound), greaterThanEqual(d_macro, uvec4(1u)));
    }
    v = mix(uvec4(255u), v, inside);
    DST.word[PC.base.y + g.x + PC.cells.w * (g.y + PC.cells.y * g.z)] = v.x | (v.y << 8u) | (v.z << 16u) | (v.w << 24u);
}
