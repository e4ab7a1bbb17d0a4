// Amanatides & Woo voxel traversal over cells, optionally with a macrocell level that
// leaps over macrocells whose min/max excludes the iso value.
//
// Every cell and macrocell boundary crossing is computed the same way, as
// (plane - origin) * inv_dir, so the plain and the skipping traversal hand the methods
// bit-identical segments [t_in, t_out].
//
// The loop body is the same for both levels (one DDA step, one range load, one
// compare) and holds nothing expensive: on SIMD CPUs such as lavapipe an `if` costs its
// body whether or not a lane takes it, so the per-method work (bracket, refinement) runs
// outside the loop, once per candidate cell.

struct Stats {
    uint cells_visited;
    uint cells_tested;
    uint samples;
    uint macro_steps;
};

vec3 safe_inverse(vec3 d) {
    return vec3(d.x != 0.0 ? 1.0 / d.x : INF, d.y != 0.0 ? 1.0 / d.y : INF,
                d.z != 0.0 ? 1.0 / d.z : INF);
}

// One-hot mask of the smallest component (ties to the lowest axis). Vector masks instead of
// a dynamic component index: per-lane dynamic indexing spills vectors to memory on SIMD CPUs.
ivec3 argmin_mask(vec3 v) {
    bool x = v.x <= v.y && v.x <= v.z;
    bool y = !x && v.y <= v.z;
    return ivec3(x ? 1 : 0, y ? 1 : 0, (!x && !y) ? 1 : 0);
}

// Distances at which the ray crosses the next plane of a grid with `size`-wide cells.
vec3 next_crossings(Ray r, vec3 inv_d, ivec3 stp, ivec3 index, int size) {
    vec3 plane = vec3((index + max(stp, ivec3(0))) * size);
    vec3 t = (plane - r.origin) * inv_d;
    return vec3(stp.x != 0 ? t.x : INF, stp.y != 0 ? t.y : INF, stp.z != 0 ? t.z : INF);
}

// Whether range entry `index` of the skipping structure (cells first, then macrocells)
// holds the iso value. Packed 16-bit entries compare in 16-bit units with a slack of 1e-3
// unit, so they never reject what the plain traversal's float test accepts
// (src/render/params.rs mirrors this test on the host).
bool stored_range_holds(int index) {
    if (RANGES_PACKED16) {
        uint v = CR.word[index];
        float iso16 = P.inv_dims.w;
        return float(v & 0xffffu) <= iso16 + 1e-3 && iso16 - 1e-3 <= float(v >> 16u);
    }
    float iso = iso_value();
    return uintBitsToFloat(CR.word[2 * index]) <= iso && iso <= uintBitsToFloat(CR.word[2 * index + 1]);
}

// Min and max of a cell's 8 corners, fetched (the paper's per-cell test).
vec2 corner_range(ivec3 cell) {
    float c[8];
    fetch_corners(cell, c);
    float lo = min(min(min(c[0], c[1]), min(c[2], c[3])), min(min(c[4], c[5]), min(c[6], c[7])));
    float hi = max(max(max(c[0], c[1]), max(c[2], c[3])), max(max(c[4], c[5]), max(c[6], c[7])));
    return vec2(lo, hi);
}

// Where a ray is in the grid hierarchy.
struct Walk {
    ivec3 pos;      // cell, or macrocell when size > 1
    int size;       // cells per edge of pos: 1, or the macrocell size
    ivec3 lo;       // bounds of pos at this level
    ivec3 hi;
    ivec3 macro;    // the macrocell holding pos, when size == 1 and skipping
    float t_in;     // where the ray entered pos
    float t_limit;  // where it leaves the enclosing macrocell (or the volume)
    float t_out;    // where it leaves pos (valid after a candidate is found)
    int base;       // range entry of pos = base + dot(pos, stride)
    ivec3 stride;
    vec3 macro_next;  // the enclosing macrocell's next crossings, for backing up to it
};

void set_macro_level(inout Walk w) {
    ivec3 cells = P.dims.xyz - 1;
    w.size = P.macro_dims.w;
    w.lo = ivec3(0);
    w.hi = P.macro_dims.xyz - 1;
    w.base = CELL_RANGES ? cells.x * cells.y * cells.z : 0;
    w.stride = ivec3(1, P.macro_dims.x, P.macro_dims.x * P.macro_dims.y);
}

void set_cell_level(inout Walk w, ivec3 lo, ivec3 hi) {
    ivec3 cells = P.dims.xyz - 1;
    w.size = 1;
    w.lo = lo;
    w.hi = hi;
    w.base = 0;
    w.stride = ivec3(1, cells.x, cells.x * cells.y);
}

Walk start_walk(Ray r, float t_enter, float t_leave) {
    Walk w;
    vec3 p = r.origin + r.dir * t_enter;
    if (SKIPPING) {
        set_macro_level(w);
        w.pos = clamp(ivec3(floor(p / float(w.size))), w.lo, w.hi);
    } else {
        set_cell_level(w, ivec3(0), P.dims.xyz - 2);
        w.pos = clamp(ivec3(floor(p)), w.lo, w.hi);
    }
    w.macro = w.pos;
    w.macro_next = vec3(INF);
    w.t_in = t_enter;
    w.t_limit = t_leave;
    w.t_out = t_enter;
    return w;
}

// Moves past `w.pos`, which the ray leaves at t_out; back up to the macrocell level
// when the cells of a macrocell are done. False once the ray has left the volume.
bool advance(Ray r, vec3 inv_d, ivec3 stp, float t_leave, vec3 t_next, float t_out, bool at_cell, inout Walk w) {
    w.pos += stp * argmin_mask(t_next);
    w.t_in = t_out;
    bool outside = any(lessThan(w.pos, w.lo)) || any(greaterThan(w.pos, w.hi)) || t_out >= w.t_limit;
    if (outside && SKIPPING && at_cell && w.t_limit < t_leave) {
        set_macro_level(w);
        w.pos = w.macro + stp * argmin_mask(w.macro_next);
        w.t_in = w.t_limit;
        w.t_limit = t_leave;
        outside = any(lessThan(w.pos, w.lo)) || any(greaterThan(w.pos, w.hi));
    }
    return !outside;
}

// Steps to the next candidate cell: one whose range contains the iso value. False when
// the ray leaves the volume first.
bool next_candidate(Ray r, vec3 inv_d, ivec3 stp, float t_leave, inout Walk w, inout Stats st) {
    ivec3 cells = P.dims.xyz - 1;
    int guard = (cells.x + cells.y + cells.z) * 2 + 3 * (P.macro_dims.x + P.macro_dims.y + P.macro_dims.z) + 8;
    for (int i = 0; i < guard; ++i) {
        bool at_cell = w.size == 1;
        vec3 t_next = next_crossings(r, inv_d, stp, w.pos, w.size);
        float t_out = min(min(t_next.x, t_next.y), min(t_next.z, w.t_limit));
        bool holds;
        if (RANGE_TEST == RANGE_ENTRY_EXIT) {
            // The paper's test: values where the ray enters and leaves the cell.
            float fa = sample_hw(r.origin + r.dir * w.t_in);
            float fb = sample_hw(r.origin + r.dir * t_out);
            float iso = iso_value();
            holds = at_cell ? min(fa, fb) <= iso && iso <= max(fa, fb) : stored_range_holds(w.base + w.pos.x + w.pos.y * w.stride.y + w.pos.z * w.stride.z);
        } else if (SKIPPING && (CELL_RANGES || !at_cell)) {
            holds = stored_range_holds(w.base + w.pos.x + w.pos.y * w.stride.y + w.pos.z * w.stride.z);
        } else {
            vec2 range = corner_range(w.pos);
            holds = range.x <= iso_value() && iso_value() <= range.y;
        }
        bool hit_range = t_out >= w.t_in && holds;
        st.cells_visited += at_cell ? 1u : 0u;
        st.macro_steps += at_cell ? 0u : 1u;
        if (hit_range && at_cell) {
            w.t_out = t_out;
            return true;
        }
        if (hit_range) {
            // Descend into the macrocell's cells.
            w.macro = w.pos;
            w.macro_next = t_next;
            ivec3 lo = w.pos * w.size;
            set_cell_level(w, lo, min(lo + w.size - 1, P.dims.xyz - 2));
            w.t_limit = t_out;
            w.pos = clamp(ivec3(floor(r.origin + r.dir * w.t_in)), w.lo, w.hi);
            continue;
        }
        if (!advance(r, inv_d, stp, t_leave, t_next, t_out, at_cell, w)) {
            return false;
        }
    }
    return false;
}

bool traverse(Ray r, float t_enter, float t_leave, inout Bracket br, inout Stats st) {
    vec3 inv_d = safe_inverse(r.dir);
    ivec3 stp = ivec3(sign(r.dir));
    Walk w = start_walk(r, t_enter, t_leave);
    // Each round: walk to a candidate cell, then ask the method whether it crosses there.
    int rounds = P.dims.x + P.dims.y + P.dims.z;
    for (int i = 0; i < rounds; ++i) {
        if (!next_candidate(r, inv_d, stp, t_leave, w, st)) {
            return false;
        }
        st.cells_tested += 1u;
        if (bracket_cell(r, w.pos, w.t_in, w.t_out, br, st.samples)) {
            return true;
        }
        // No crossing in this candidate: move on to the next cell.
        vec3 t_next = next_crossings(r, inv_d, stp, w.pos, 1);
        if (!advance(r, inv_d, stp, t_leave, t_next, w.t_out, true, w)) {
            return false;
        }
    }
    return false;
}
