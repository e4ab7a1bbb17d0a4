// Amanatides & Woo voxel traversal over cells, optionally inside a macrocell DDA that
// leaps over macrocells whose min/max excludes the iso value. With skipping on, the
// per-cell range test reads one precomputed min/max word instead of 8 corners.
//
// Every cell and macrocell boundary crossing is computed the same way, as
// (plane - origin) * inv_dir, so the plain and the skipping traversal hand the methods
// bit-identical segments [t_in, t_out].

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

int argmin3(vec3 v) {
    return v.x <= v.y ? (v.x <= v.z ? 0 : 2) : (v.y <= v.z ? 1 : 2);
}

// Distances at which the ray crosses the next plane of a grid with `size`-wide cells.
vec3 next_crossings(Ray r, vec3 inv_d, ivec3 stp, ivec3 index, int size) {
    vec3 plane = vec3((index + max(stp, ivec3(0))) * size);
    vec3 t = (plane - r.origin) * inv_d;
    return vec3(stp.x != 0 ? t.x : INF, stp.y != 0 ? t.y : INF, stp.z != 0 ? t.z : INF);
}

// Min and max of a cell's 8 corners.
vec2 cell_range(ivec3 cell) {
    if (SKIPPING) {
        int i = cell.x + (P.dims.x - 1) * (cell.y + (P.dims.y - 1) * cell.z);
        if (RANGES_PACKED16) {
            uint v = CR.word[i];
            return vec2(float(v & 0xffffu), float(v >> 16u)) / 65535.0;
        }
        return vec2(uintBitsToFloat(CR.word[2 * i]), uintBitsToFloat(CR.word[2 * i + 1]));
    }
    float c[8];
    fetch_corners(cell, c);
    float lo = min(min(min(c[0], c[1]), min(c[2], c[3])), min(min(c[4], c[5]), min(c[6], c[7])));
    float hi = max(max(max(c[0], c[1]), max(c[2], c[3])), max(max(c[4], c[5]), max(c[6], c[7])));
    return vec2(lo, hi);
}

bool may_cross(Ray r, ivec3 cell, float t_in, float t_out, inout Stats st) {
    float iso = iso_value();
    if (RANGE_TEST == RANGE_ENTRY_EXIT) {
        float fa = sample_hw(r.origin + r.dir * t_in);
        float fb = sample_hw(r.origin + r.dir * t_out);
        st.samples += 2u;
        return min(fa, fb) <= iso && iso <= max(fa, fb);
    }
    vec2 range = cell_range(cell);
    return range.x <= iso && iso <= range.y;
}

// March cells lo..hi (inclusive) over [t_begin, t_end]; true and the bracket when found.
bool march_cells(Ray r, vec3 inv_d, ivec3 stp, ivec3 lo, ivec3 hi, float t_begin, float t_end,
                 inout Bracket br, inout Stats st) {
    ivec3 cell = clamp(ivec3(floor(r.origin + r.dir * t_begin)), lo, hi);
    float t_in = t_begin;
    int guard = (hi.x - lo.x) + (hi.y - lo.y) + (hi.z - lo.z) + 4;
    for (int i = 0; i < guard; ++i) {
        vec3 t_next = next_crossings(r, inv_d, stp, cell, 1);
        float t_out = min(min(t_next.x, t_next.y), min(t_next.z, t_end));
        st.cells_visited += 1u;
        if (t_out >= t_in && may_cross(r, cell, t_in, t_out, st)) {
            st.cells_tested += 1u;
            if (bracket_cell(r, cell, t_in, t_out, br, st.samples)) {
                return true;
            }
        }
        if (t_out >= t_end) {
            break;
        }
        int axis = argmin3(t_next);
        cell[axis] += stp[axis];
        if (cell[axis] < lo[axis] || cell[axis] > hi[axis]) {
            break;
        }
        t_in = t_out;
    }
    return false;
}

bool traverse(Ray r, float t_enter, float t_leave, inout Bracket br, inout Stats st) {
    vec3 inv_d = safe_inverse(r.dir);
    ivec3 stp = ivec3(sign(r.dir));
    ivec3 last_cell = P.dims.xyz - 2;
    if (!SKIPPING) {
        return march_cells(r, inv_d, stp, ivec3(0), last_cell, t_enter, t_leave, br, st);
    }
    int size = P.macro_dims.w;
    ivec3 last_macro = P.macro_dims.xyz - 1;
    vec3 p = r.origin + r.dir * t_enter;
    ivec3 macro = clamp(ivec3(floor(p / float(size))), ivec3(0), last_macro);
    float t_in = t_enter;
    float iso = iso_value();
    int guard = P.macro_dims.x + P.macro_dims.y + P.macro_dims.z + 4;
    for (int i = 0; i < guard; ++i) {
        vec3 t_next = next_crossings(r, inv_d, stp, macro, size);
        float t_out = min(min(t_next.x, t_next.y), min(t_next.z, t_leave));
        st.macro_steps += 1u;
        int index = macro.x + P.macro_dims.x * (macro.y + P.macro_dims.y * macro.z);
        vec2 range = M.range[index];
        if (t_out >= t_in && range.x <= iso && iso <= range.y) {
            ivec3 lo = macro * size;
            ivec3 hi = min(lo + size - 1, last_cell);
            if (march_cells(r, inv_d, stp, lo, hi, t_in, t_out, br, st)) {
                return true;
            }
        }
        if (t_out >= t_leave) {
            break;
        }
        int axis = argmin3(t_next);
        macro[axis] += stp[axis];
        if (macro[axis] < 0 || macro[axis] > last_macro[axis]) {
            break;
        }
        t_in = t_out;
    }
    return false;
}
