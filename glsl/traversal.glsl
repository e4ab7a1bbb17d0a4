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

// Whether [lo, hi] holds the iso value, ends equal to it (within the slack) included;
// composite: any surface's.
bool range_holds(vec2 range) {
    if (COMPOSITE) {
        bool holds = false;
        for (int i = 0; i < surface_count(); ++i) {
            holds = holds || range_holds_iso(range, surface_iso(i), surface_slack(i));
        }
        return holds;
    }
    return range_holds_iso(range, iso_value(), iso_slack());
}

// The paper's per-cell test: the corners' range, or the values where the ray enters and
// leaves the cell.
bool cell_holds(Ray r, ivec3 cell, float t_in, float t_out) {
    if (RANGE_TEST == RANGE_ENTRY_EXIT) {
        float fa = sample_filtered(r.origin + r.dir * t_in);
        float fb = sample_filtered(r.origin + r.dir * t_out);
        return range_holds(vec2(min(fa, fb), max(fa, fb)));
    }
    return range_holds(corner_range(cell));
}

// What the skipping traversal knows at a cell: whether it is a candidate (or may be one),
// and how many cells past it along each axis, in the ray's direction `stp`, hold none:
// the ray leaves that box without meeting a candidate.
struct Leap {
    bool candidate;
    vec3 reach;
};

// From the per-cell map: the cell's chessboard distance d (cells) to the nearest candidate
// the ray can reach, or a lower bound of it (distance.comp built the map for this iso
// value); the cube of cells closer than d. `section` is the first word of the map section
// of the ray's octant.
Leap cell_leap(ivec3 cell, uint section, vec3 stp) {
    if (DISTANCE_CELLS) {
        uint w = texelFetch(distance_words, int(section) + distance_word_index(ivec3(cell.x >> 2, cell.yz), P.dims - 1)).r;
        int d = int((w >> (8u * uint(cell.x & 3))) & 0xffu);
        return Leap(d == 0, vec3(float(max(d - 1, 0))));
    }
    // Without the per-cell map (over maxStorageBufferRange, or not yet built for this iso
    // value): the bound of the brick level (P.macro_cells, P.macro_dims and MD are the
    // bricks', host-computed per iso value), and inside active bricks their candidate
    // bits (or the corners). A candidate D >= 1 bricks away is in a brick D away along
    // some axis, so at least (D - 1) S cells plus the cell's distance to its own brick's
    // face on that side: the nearest face, or at D = 1 the nearest face with an active
    // brick across it (the flags above the distance byte, src/render/skip/bricks.rs).
    ivec3 m = min(cell / P.macro_cells, P.macro_dims - 1);
    int brick = m.x + P.macro_dims.x * (m.y + P.macro_dims.y * m.z);
    uint word = texelFetch(skip_block_words, 8 * brick).r;
    int d_macro = int(word & 0xffu);
    ivec3 l = cell - m * P.macro_cells;
    ivec3 up = ivec3(P.macro_cells) - l;   // cells to the next macrocell along +a
    ivec3 down = l + 1;                    // and to the previous one along -a
    uvec3 faces = (uvec3(word >> 8u) >> uvec3(0u, 2u, 4u)) & 3u;
    bvec3 flag_up = d_macro == 1 ? notEqual(faces & 1u, uvec3(0u)) : bvec3(true);
    bvec3 flag_down = d_macro == 1 ? notEqual(faces & 2u, uvec3(0u)) : bvec3(true);
    ivec3 near = min(mix(ivec3(255), up, flag_up), mix(ivec3(255), down, flag_down));
    int face = min(near.x, min(near.y, near.z));
    int bound = d_macro > 0 ? min(255, (d_macro - 1) * P.macro_cells + face) : 0;
    if (NEAR_CELLS) {
        // The cell's distance to a candidate, exact up to 2, else at least 3 (2 bits, one
        // word load); the larger of that and the brick bound.
        int k = l.x + P.macro_cells * (l.y + P.macro_cells * l.z);
        uint near = (texelFetch(skip_block_words, 8 * brick + 1 + (k >> 4)).r >> uint(2 * (k & 15))) & 3u;
        int d = max(bound, int(near));
        return Leap(d == 0, vec3(float(max(d - 1, 0))));
    }
    bool holds = range_holds(corner_range(cell));
    return Leap(d_macro == 0 && holds, vec3(float(max(bound - 1, 0))));
}

// A ray's walk over the cells from t_enter to t_leave, resumable: each next_candidate
// stops at one candidate cell and hands it over with its segment [t_in, t_out].
// Plain: every cell, each tested by `cell_holds`. Skipping: from each cell, leap to where
// the ray leaves the box of cells `cell_leap` knows hold no candidate; stop only at
// candidates.
struct Walk {
    vec3 inv_d;
    vec3 stp;
    vec3 ahead;   // a cell's exit plane is at cell + ahead
    bvec3 still;
    vec3 lo;      // the cells walked: the volume's, or a part's (PART)
    vec3 hi;
    vec3 pos;     // the current cell, as a float vector (exact integers)
    float t_in;   // where the ray enters it
    float t_leave;
    int steps;
    uint section; // first word of the distance map section of the ray's octant
};

// A part of a split volume (PART): the cell the whole volume's walk is in at t (just
// after t, or with `before` just before it), decided by the walk's own plane times, so
// every part computes the same cell from the same floats. The point at t can round across
// a plane the walk crosses at about t (entering at an edge, running along a face): along
// each moving axis the cell moves on where its exit plane is already passed and back
// where its entry plane is not yet reached. A ray lying in a plane of cell faces (still
// along an axis) is in the cells above it (floor), as in the walk.
vec3 whole_walk_cell(Ray r, float t, bool before) {
    vec3 stp = sign(r.dir);
    bvec3 up = greaterThan(r.dir, vec3(0.0));
    bvec3 still = equal(r.dir, vec3(0.0));
    vec3 inv = safe_inverse(r.dir);
    vec3 cell = clamp(floor(r.origin + r.dir * t), vec3(0.0), vec3(P.dims - 2));
    vec3 t_lo = (cell - r.origin) * inv;
    vec3 t_hi = (cell + 1.0 - r.origin) * inv;
    vec3 t_entry = mix(t_hi, t_lo, up);
    vec3 t_exit = mix(t_lo, t_hi, up);
    bvec3 passed = before ? lessThan(t_exit, vec3(t)) : lessThanEqual(t_exit, vec3(t));
    bvec3 ahead = before ? greaterThanEqual(t_entry, vec3(t)) : greaterThan(t_entry, vec3(t));
    vec3 moved = mix(vec3(0.0), stp, passed) - mix(vec3(0.0), stp, ahead);
    return clamp(cell + mix(moved, vec3(0.0), still), vec3(0.0), vec3(P.dims - 2));
}

// Whether a cell is one of the part's.
bool part_owns(vec3 cell) {
    return all(greaterThanEqual(cell, vec3(P.part_cell_lo))) && all(lessThanEqual(cell, vec3(P.part_cell_hi)));
}

Walk start_walk(Ray r, float t_enter, float t_leave) {
    Walk w;
    w.inv_d = safe_inverse(r.dir);
    // Cells as float vectors (exact integers): the loop is mostly float arithmetic.
    w.stp = sign(r.dir);
    w.ahead = max(w.stp, vec3(0.0));
    w.still = equal(w.stp, vec3(0.0));
    w.lo = PART ? vec3(P.part_cell_lo) : vec3(0.0);
    w.hi = PART ? vec3(P.part_cell_hi) : vec3(P.dims - 2);
    w.pos = clamp(floor(r.origin + r.dir * t_enter), w.lo, w.hi);
    w.t_in = t_enter;
    w.t_leave = t_leave;
    w.steps = 2 * (P.dims.x + P.dims.y + P.dims.z) + 2;
    if (PART) {
        // Where the whole volume's walk is in another part at t_enter, it does not come
        // into this one: the part has none of the ray's cells.
        vec3 whole = whole_walk_cell(r, t_enter, false);
        if (!part_owns(whole)) {
            w.steps = 0;
        }
        w.pos = clamp(whole, w.lo, w.hi);
    }
    // The octant's section of the distance map (all rays read section 0 of a one-section
    // map): bit a of the octant is set when the ray moves backwards along axis a.
    uint octant = (r.dir.x < 0.0 ? 1u : 0u) | (r.dir.y < 0.0 ? 2u : 0u) | (r.dir.z < 0.0 ? 4u : 0u);
    w.section = uint(P.distance_section_words) * octant;
    return w;
}

// The cell the plain traversal is in just after t, where the ray crosses a plane of the
// one-hot `axis` into the cell at `along` on that axis: along every other axis it has
// crossed the planes it meets before t, and those met exactly at t only when their axis
// is lower (ties step the lowest axis first). The position at t is within rounding of the
// truth, so only the plane nearest it needs deciding.
vec3 landing_cell(Ray r, Walk w, float t, bvec3 axis, vec3 along) {
    bvec3 lower = lessThan(vec3(0.0, 1.0, 2.0), vec3(dot(vec3(axis), vec3(0.0, 1.0, 2.0))));
    vec3 q = floor(r.origin + r.dir * t + 0.5);
    vec3 t_q = (q - r.origin) * w.inv_d;
    bvec3 crossed = bvec3(uvec3(lessThan(t_q, vec3(t))) | (uvec3(equal(t_q, vec3(t))) & uvec3(lower)));
    // Moving up, plane q leads from cell q - 1 into q; moving down, from q into q - 1.
    vec3 next = mix(q - w.ahead, q - w.ahead + w.stp, crossed);
    next = mix(next, w.pos, w.still);
    return mix(next, along, axis);
}

// Moves a fresh walk on to the ray's last crossing, at or before t, of a cell plane of
// its fastest axis, onto the cell the plain traversal is in there: the caller knows no
// candidate lies before t (its block's nearest box, raycast.comp), so the walk goes on
// with the segments the plain traversal would hand over. False when the ray has left the
// walked box by then.
bool start_walk_at(Ray r, inout Walk w, float t) {
    vec3 speed = abs(r.dir);
    bool ax = speed.x >= speed.y && speed.x >= speed.z;
    bool ay = !ax && speed.y >= speed.z;
    bvec3 axis = bvec3(ax, ay, !ax && !ay);
    float o = ax ? r.origin.x : (ay ? r.origin.y : r.origin.z);
    float d = ax ? r.dir.x : (ay ? r.dir.y : r.dir.z);
    float inv = ax ? w.inv_d.x : (ay ? w.inv_d.y : w.inv_d.z);
    float s = sign(d);
    // The plane the ray is at or past at t (within rounding), one back if it is not yet.
    float p = o + d * t;
    float k = d > 0.0 ? floor(p) : ceil(p);
    float t_k = (k - o) * inv;
    if (t_k > t) {
        k -= s;
        t_k = (k - o) * inv;
    }
    if (!(t_k > w.t_in)) {
        return true;
    }
    // Moving up, plane k leads into cell k; moving down, into k - 1.
    w.pos = landing_cell(r, w, t_k, axis, vec3(k) - w.ahead + w.stp);
    w.t_in = t_k;
    return all(greaterThanEqual(w.pos, w.lo)) && all(lessThanEqual(w.pos, w.hi)) && t_k < w.t_leave;
}

// Steps to the next candidate cell: true with the cell and its segment; false when the
// ray leaves the box first. `done`: no cell follows the one handed over. Each call steps
// past its cell even when it is a candidate, so a failed bracket resumes at once.
bool next_candidate(Ray r, inout Walk w, out ivec3 found_cell, out float found_in, out float found_out, out bool done, inout Stats st) {
    bool candidate = false;
    done = false;
    found_cell = ivec3(0);
    found_in = w.t_in;
    found_out = w.t_in;
    for (int i = 0; i < w.steps; ++i) {
        ivec3 cell = ivec3(w.pos);
        Leap leap = SKIPPING ? cell_leap(cell, w.section, w.stp) : Leap(true, vec3(0.0));
        vec3 reach = leap.reach;
        // Where the ray leaves the box of cells up to reach past pos (the cell when 0).
        vec3 t_next = (w.pos + w.ahead + w.stp * reach - r.origin) * w.inv_d;
        t_next = mix(t_next, vec3(INF), w.still);
        float t_out = min(min(t_next.x, t_next.y), min(t_next.z, w.t_leave));
        bool one_cell = all(equal(reach, vec3(0.0)));
        st.cells_visited += one_cell ? 1u : 0u;
        st.leaps += one_cell ? 0u : 1u;
        bool test = SKIPPING && RANGE_TEST != RANGE_ENTRY_EXIT;
        candidate = leap.candidate && t_out >= w.t_in && (test || cell_holds(r, cell, w.t_in, t_out));
        found_cell = cell;
        found_in = w.t_in;
        found_out = t_out;
        bvec3 exit_axis = bvec3(argmin_mask(t_next));
        vec3 next = mix(w.pos, w.pos + w.stp, exit_axis);
        if (SKIPPING) {
            // (For reach 0 this is the plain step.)
            next = landing_cell(r, w, t_out, exit_axis, w.pos + w.stp * (reach + 1.0));
        }
        w.pos = next;
        w.t_in = t_out;
        done = any(lessThan(w.pos, w.lo)) || any(greaterThan(w.pos, w.hi)) || t_out >= w.t_leave;
        if (candidate || done) {
            break;
        }
    }
    return candidate;
}

// The single surface's first hit: stop at each candidate cell and ask the method
// whether the surface crosses there. No candidate lies before t_start.
bool traverse(Ray r, float t_enter, float t_leave, float t_start, inout Bracket br, inout Stats st) {
    Walk w = start_walk(r, t_enter, t_leave);
    if (SKIPPING && !PART && t_start > t_enter && !start_walk_at(r, w, t_start)) {
        return false;
    }
    // f - iso at the last sample so far, for the one-sample cell test (intersect.glsl):
    // below the iso value, since a ray that enters the volume at or above it is a cap
    // (raycast.comp) and the cells before the clip box hold no candidate.
    float side = -1.0;
    for (int round = 0; round < w.steps; ++round) {
        ivec3 cell;
        float c_in, c_out;
        bool done;
        if (!next_candidate(r, w, cell, c_in, c_out, done, st)) {
            return false;
        }
        st.cells_tested += 1u;
        if (bracket_cell(r, cell, c_in, c_out, br, st.samples, side)) {
            return true;
        }
        if (done) {
            return false;
        }
    }
    return false;
}
