// Amanatides & Woo voxel traversal over cells (the paper's algorithm), and the skipping
// traversal that leaps over empty space using each cell's chessboard distance to the
// nearest candidate cell (distance.comp).
//
// Every cell boundary crossing is computed the same way, as (plane - origin) * inv_dir,
// and a leap lands on the cell the plain traversal would be in, so both hand the methods
// bit-identical segments [t_in, t_out]. (The first cell, where the ray enters the box it
// is clipped to, comes from rounding the entry point, as the plain traversal's does: a ray
// entering within rounding of a cell edge may start in the neighbouring cell. That stays
// safe, distances being lower bounds, and the tests see no pixel change from it.)
//
// On SIMD CPUs such as lavapipe an `if` costs its body whether or not a lane takes it, and
// a loop costs its body at least once: the loop bodies hold nothing expensive, and the
// per-method work (bracket, refinement) runs outside the inner loop.

struct Stats {
    uint cells_visited;
    uint cells_tested;
    uint samples;
    uint leaps;  // steps over more than one cell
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

// Min and max of a cell's 8 corners, fetched (the paper's per-cell test).
vec2 corner_range(ivec3 cell) {
    float c[8];
    fetch_corners(cell, c);
    float lo = min(min(min(c[0], c[1]), min(c[2], c[3])), min(min(c[4], c[5]), min(c[6], c[7])));
    float hi = max(max(max(c[0], c[1]), max(c[2], c[3])), max(max(c[4], c[5]), max(c[6], c[7])));
    return vec2(lo, hi);
}

// Whether [lo, hi] holds the iso value, ends equal to it (within the slack) included.
bool range_holds(vec2 range) {
    float iso = iso_value(), slack = iso_slack();
    return range.x <= iso + slack && iso - slack <= range.y;
}

// The paper's per-cell test: the corners' range, or the values where the ray enters and
// leaves the cell.
bool cell_holds(Ray r, ivec3 cell, float t_in, float t_out) {
    if (RANGE_TEST == RANGE_ENTRY_EXIT) {
        float fa = sample_hw(r.origin + r.dir * t_in);
        float fb = sample_hw(r.origin + r.dir * t_out);
        return range_holds(vec2(min(fa, fb), max(fa, fb)));
    }
    return range_holds(corner_range(cell));
}

// Chessboard distance (cells) from `cell` to the nearest candidate cell the ray can reach,
// or a lower bound of it: 0 for a candidate (distance.comp built the map for this iso
// value). `section` is the first word of the map section of the ray's octant.
int cell_distance(ivec3 cell, uint section) {
    if (DISTANCE_CELLS) {
        ivec3 cells = P.dims - 1;
        uint w = DIST.word[section + (cell.x >> 2) + ((cells.x + 3) >> 2) * (cell.y + cells.y * cell.z)];
        return int((w >> (8u * uint(cell.x & 3))) & 0xffu);
    }
    // Without the per-cell map (over maxStorageBufferRange): the macrocell bound, and the
    // corner test inside active macrocells.
    ivec3 m = min(cell / P.macro_cells, P.macro_dims - 1);
    int d_macro = int(MD.d[m.x + P.macro_dims.x * (m.y + P.macro_dims.y * m.z)]);
    bool holds = range_holds(corner_range(cell));
    return d_macro > 0 ? min(255, (d_macro - 1) * P.macro_cells + 1) : (holds ? 0 : 1);
}

// The traversal: from t_enter to t_leave, stop at each candidate cell and ask the method
// whether the surface crosses there. Plain: every cell, each tested by `cell_holds`.
// Skipping: from each cell, leap to where the ray leaves the cube of cells closer than the
// cell's distance (none of them is a candidate); stop only at candidates.
bool traverse(Ray r, float t_enter, float t_leave, inout Bracket br, inout Stats st) {
    vec3 inv_d = safe_inverse(r.dir);
    // Cells as float vectors (exact integers): the loop is mostly float arithmetic.
    vec3 stp = sign(r.dir);
    vec3 ahead = max(stp, vec3(0.0));  // a cell's exit plane is at cell + ahead
    bvec3 still = equal(stp, vec3(0.0));
    vec3 hi = vec3(P.dims - 2);
    vec3 pos = clamp(floor(r.origin + r.dir * t_enter), vec3(0.0), hi);
    float t_in = t_enter;
    float t_out = t_enter;
    int steps = 2 * (P.dims.x + P.dims.y + P.dims.z) + 2;
    // The octant's section of the distance map (all rays read section 0 of a one-section
    // map): bit a of the octant is set when the ray moves backwards along axis a.
    uint octant = (r.dir.x < 0.0 ? 1u : 0u) | (r.dir.y < 0.0 ? 2u : 0u) | (r.dir.z < 0.0 ? 4u : 0u);
    uint section = uint(P.distance_section_words) * octant;
    // f - iso at the last sample so far, for the one-sample cell test (intersect.glsl):
    // below the iso value, since a ray that enters the volume at or above it is a cap
    // (raycast.comp) and the cells before the clip box hold no candidate.
    float side = -1.0;
    for (int round = 0; round < steps; ++round) {
        // The candidate cell this round stops at, and its segment. Each iteration steps
        // past its cell even when it is a candidate, so a failed bracket resumes at once.
        bool candidate = false;
        bool done = false;
        ivec3 found_cell = ivec3(0);
        float found_in = t_in, found_out = t_in;
        for (int i = 0; i < steps; ++i) {
            ivec3 cell = ivec3(pos);
            int d = SKIPPING ? cell_distance(cell, section) : 0;
            float rad = float(max(d - 1, 0));
            // Where the ray leaves the cube of cells within rad of pos (the cell when 0).
            vec3 t_next = (pos + ahead + stp * rad - r.origin) * inv_d;
            t_next = mix(t_next, vec3(INF), still);
            t_out = min(min(t_next.x, t_next.y), min(t_next.z, t_leave));
            st.cells_visited += rad == 0.0 ? 1u : 0u;
            st.leaps += rad == 0.0 ? 0u : 1u;
            bool test = SKIPPING && RANGE_TEST != RANGE_ENTRY_EXIT;
            candidate = d == 0 && t_out >= t_in && (test || cell_holds(r, cell, t_in, t_out));
            found_cell = cell;
            found_in = t_in;
            found_out = t_out;
            bvec3 exit_axis = bvec3(argmin_mask(t_next));
            vec3 next = mix(pos, pos + stp, exit_axis);
            if (SKIPPING) {
                // The cell the plain traversal is in at t_out, just after crossing the
                // exit axis's plane there: along every other axis it has crossed the
                // planes it meets before t_out, and those met exactly at t_out only when
                // their axis is lower (ties step the lowest axis first). The position
                // at t_out is within rounding of the truth, so only the plane nearest it
                // needs deciding. (For rad 0 this is the plain step.)
                bvec3 lower = lessThan(vec3(0.0, 1.0, 2.0), vec3(dot(vec3(exit_axis), vec3(0.0, 1.0, 2.0))));
                vec3 q = floor(r.origin + r.dir * t_out + 0.5);
                vec3 t_q = (q - r.origin) * inv_d;
                bvec3 crossed = bvec3(uvec3(lessThan(t_q, vec3(t_out))) | (uvec3(equal(t_q, vec3(t_out))) & uvec3(lower)));
                // Moving up, plane q leads from cell q - 1 into q; moving down, from q into q - 1.
                next = mix(q - ahead, q - ahead + stp, crossed);
                next = mix(next, pos, still);
                next = mix(next, pos + stp * (rad + 1.0), exit_axis);
            }
            pos = next;
            t_in = t_out;
            done = any(lessThan(pos, vec3(0.0))) || any(greaterThan(pos, hi)) || t_out >= t_leave;
            if (candidate || done) {
                break;
            }
        }
        if (!candidate) {
            return false;
        }
        st.cells_tested += 1u;
        if (bracket_cell(r, found_cell, found_in, found_out, br, st.samples, side)) {
            return true;
        }
        if (done) {
            return false;
        }
    }
    return false;
}
