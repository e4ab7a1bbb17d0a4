// Several surfaces in one frame: every crossing of every surface along the ray,
// composited front to back in ray order (README, Conventions, "Several surfaces"):
//  - surface i's object is {f >= iso_i} within the volume's box; a crossing is where the
//    ray enters or leaves it, box faces included (caps where the ray enters or leaves
//    the box inside the object, shaded with the face's normal);
//  - each crossing is shaded with its own normal in its surface's colour and composited
//    with the surface's opacity, until the accumulated opacity reaches P.alpha_stop; an
//    opaque surface's crossing ends the ray.
// The surfaces come sorted by iso value. Which objects the ray is inside is a bit mask
// carried along the ray: cells the walk passes over hold no iso value in their range, so
// only candidate cells change it. Coincident crossings (caps, several iso values in one
// cell with the sampling methods) go outer surface first on the way in, inner first on
// the way out.

struct Composite {
    vec3 rgb;        // premultiplied colour so far
    float alpha;     // accumulated opacity
    float depth;     // the first crossing (+inf: none)
    vec3 first_g;    // its gradient direction, for the normals output
    uint recorded;   // surfaces whose first crossing is written (WRITE_SURFACE_DEPTHS)
    uint pixel;      // row-major pixel index
    int first_surface;  // the first crossing's surface
    int first_face;     // and what it is: -2 the surface, -1 a box cap, k a cap on clip face k
    uvec4 counts[MAX_SURFACES / 4];  // crossings used per surface (WRITE_SURFACE_DEPTHS)
};

bool composite_full(Composite acc) {
    return acc.alpha >= P.alpha_stop;
}

// A crossing of `surface` at t: `face` -2 on the surface itself, -1 a cap on the box, k a
// cap on clip face k.
void add_crossing(inout Composite acc, Ray r, int surface, float t, vec3 g, int face) {
    if (composite_full(acc)) {
        return;
    }
    vec4 s = P.surface_rgba[surface];
    if (acc.depth == INF) {
        acc.depth = t;
        acc.first_g = g;
        acc.first_surface = surface;
        acc.first_face = face;
    }
    float w = (1.0 - acc.alpha) * s.a;
    acc.rgb += w * phong_colored(g, r.dir_world, s.rgb);
    acc.alpha = s.a >= 1.0 ? 1.0 : acc.alpha + w;
    if (WRITE_SURFACE_DEPTHS) {
        acc.counts[surface >> 2][surface & 3] += 1u;
        if ((acc.recorded & (1u << uint(surface))) == 0u) {
            acc.recorded |= 1u << uint(surface);
            SD.depth[acc.pixel * uint(2 * MAX_SURFACES) + uint(surface)] = t;
        }
    }
}

bool in_mask(uint mask, int i) {
    return ((mask >> uint(i)) & 1u) != 0u;
}

// The candidate cell being searched for crossings, and how far the search got. On SIMD
// CPUs a branch costs its body for every lane whenever one lane takes it, so the search
// hands over one crossing at a time and the expensive part (refinement, normal, shading)
// is written once, after composite_ray's search loop, instead of once per piece and
// surface or once per cell.
struct CellSearch {
    ivec3 cell;
    float c[8];
    float t_in;
    float t_out;
    // Parker: the cell-local entry point, the extrema of f along the ray (n of them,
    // e0 < e1), and the pieces between them: piece -1 is the entry point itself (where
    // the cell's own cubic disagrees with the mask: rounding at the last cell's exit).
    vec3 qa;
    vec4 k_raw;  // the cubic of f itself (no iso value subtracted): its extrema and slopes
    int n;
    float e0;
    float e1;
    float lo;   // the corners' range
    float hi;
    int piece;
    int next;   // the position in the piece's order of surfaces to look at next
    // Midpoint and Neubauer: f at the entry and exit, and the surfaces still to hand over.
    float fa;
    float fb;
    uint pending;
};

// One crossing found in a cell: the surface, the way it goes, and its bracket (Parker:
// the piece [a, b] of the cubic k, with k at both ends).
struct Flip {
    int surface;
    bool entering;
    vec4 k;
    float a;
    float b;
    float ga;
    float gb;
};

float piece_end(CellSearch cs, int piece) {
    return piece < 0 ? 0.0 : (piece == cs.n ? cs.t_out - cs.t_in : (piece == 0 ? cs.e0 : cs.e1));
}

CellSearch start_cell(Ray r, ivec3 cell, float t_in, float t_out, uint mask, inout Stats st) {
    CellSearch cs;
    cs.cell = cell;
    cs.t_in = t_in;
    cs.t_out = t_out;
    if (needs_corners()) {
        fetch_corners(cell, cs.c);
    }
    cs.piece = -1;
    cs.next = 0;
    cs.pending = 0u;
    if (METHOD == METHOD_PARKER) {
        cs.qa = cell_local(r, cell, t_in);
        cs.k_raw = parker_cubic(cs.c, cs.qa, r.dir);
        cs.n = cubic_extrema(cs.k_raw, t_out - t_in, cs.e0, cs.e1);
        cs.lo = cs.c[0];
        cs.hi = cs.c[0];
        for (int k = 1; k < 8; ++k) {
            cs.lo = min(cs.lo, cs.c[k]);
            cs.hi = max(cs.hi, cs.c[k]);
        }
    } else {
        // The sign-change test: a surface crosses the cell when its exit sample lies on
        // the other side than the ray did so far (two crossings of one surface inside one
        // cell are not seen).
        cs.fb = sample_value(r, cell, cs.c, t_out);
        st.samples += 1u;
        uint mask_b = 0u;
        for (int i = 0; i < surface_count(); ++i) {
            mask_b |= inside_surface(cs.fb, i) ? (1u << uint(i)) : 0u;
        }
        cs.pending = mask ^ mask_b;
        cs.fa = cs.fb;
        if (cs.pending != 0u) {
            cs.fa = sample_value(r, cell, cs.c, t_in);
            st.samples += 1u;
        }
    }
    return cs;
}

// The next crossing in the cell after those handed over, updating the mask; false when
// the cell has no more.
bool next_flip(Ray r, inout CellSearch cs, inout uint mask, out Flip f, inout Stats st) {
    int count = surface_count();
    f.k = vec4(0.0);
    f.a = 0.0;
    f.b = 0.0;
    f.ga = 0.0;
    f.gb = 0.0;
    if (METHOD != METHOD_PARKER) {
        // Up the field: lower iso values first; down: higher first.
        bool up = cs.fb >= cs.fa;
        for (int j = 0; j < count; ++j) {
            int i = up ? j : count - 1 - j;
            if (in_mask(cs.pending, i)) {
                cs.pending &= ~(1u << uint(i));
                mask ^= 1u << uint(i);
                f.surface = i;
                f.entering = in_mask(mask, i);
                return true;
            }
        }
        return false;
    }
    // The cubic is monotone on each piece, so a piece holds at most one crossing per
    // surface, in iso order up or down the piece: crossings come in ray order unsorted.
    // Each surface's cubic is built from the corners minus its iso value, as the single
    // surface's is (exact differences near the iso value).
    for (int step = 0; step < 4 * (MAX_SURFACES + 1); ++step) {
        if (cs.piece > cs.n) {
            return false;
        }
        float a = cs.piece <= 0 ? 0.0 : piece_end(cs, cs.piece - 1);
        float b = piece_end(cs, cs.piece);
        if (cs.next >= count) {
            cs.piece += 1;
            cs.next = 0;
            continue;
        }
        bool up = eval_cubic(cs.k_raw, b) >= eval_cubic(cs.k_raw, a);
        int i = up ? cs.next : count - 1 - cs.next;
        cs.next += 1;
        float iso = surface_iso(i), slack = surface_slack(i);
        if (!range_holds_iso(vec2(cs.lo, cs.hi), iso, slack)) {
            continue;
        }
        float d[8];
        for (int k = 0; k < 8; ++k) {
            d[k] = cs.c[k] - iso;
        }
        vec4 kc = parker_cubic(d, cs.qa, r.dir);
        float gb = eval_cubic(kc, b);
        st.samples += 1u;
        bool inside_b = gb >= -parker_slack_for(d, slack);
        if (inside_b != in_mask(mask, i)) {
            mask ^= 1u << uint(i);
            f.surface = i;
            f.entering = inside_b;
            f.k = kc;
            f.a = a;
            f.b = b;
            f.ga = eval_cubic(kc, a);
            f.gb = gb;
            return true;
        }
    }
    return false;
}

// Where exactly the crossing is.
float refine_flip(Ray r, CellSearch cs, Flip f, inout uint samples) {
    if (METHOD == METHOD_PARKER) {
        return cs.t_in + (f.a == f.b ? f.a : bisect_cubic(f.k, f.a, f.b, f.ga, f.gb, f.entering, samples));
    }
    if (METHOD == METHOD_MIDPOINT) {
        return 0.5 * (cs.t_in + cs.t_out);
    }
    float iso = surface_iso(f.surface), slack = surface_slack(f.surface);
    if (iso_at_or_above(cs.fa - iso, slack) == f.entering) {
        return cs.t_in;
    }
    return refine_linear_crossing(r, cs.cell, cs.c, cs.t_in, cs.t_out, cs.fa - iso, cs.fb - iso, iso, slack, f.entering, samples);
}

// The whole ray: caps where it enters the box inside objects, the crossings cell by
// cell, caps where it leaves the box inside objects; composited over the background.
// Crossings beyond t_limit (the host's geometry, depth compositing) are not composited.
void composite_ray(Ray r, uvec2 pixel, float t_limit, out vec4 color, out vec4 premultiplied, out float depth, out vec3 first_g, out int first_surface, out int first_face, inout Stats st) {
    Composite acc;
    acc.rgb = vec3(0.0);
    acc.alpha = 0.0;
    acc.depth = INF;
    acc.first_g = vec3(0.0);
    acc.recorded = 0u;
    acc.pixel = pixel.y * P.image_size.x + pixel.x;
    acc.first_surface = 0;
    acc.first_face = -2;
    for (int i = 0; i < MAX_SURFACES / 4; ++i) {
        acc.counts[i] = uvec4(0u);
    }
    if (all(greaterThanEqual(P.dims, ivec3(2)))) {
        Entry e = volume_entry(r);
        if (e.t <= e.t_far) {
            // The walk over the traced box: outside it no cell holds an iso value, so the
            // mask is the same at its entry as at the volume's.
            vec2 span = ray_span(r, e, t_limit);
            float t_enter = span.x;
            // A part (PART) draws the caps in its cells. Where the ray enters the
            // kept region in another part, the surfaces it is inside of are read where it
            // enters this part, clearly inside only: an earlier part then has the ray's
            // first crossing, and this part's hits are behind it.
            // (Each cap is drawn by the one part whose cell the whole walk is in there:
            // transparent caps must not be composited twice.)
            bool entry_here = !PART || part_owns(whole_walk_cell(r, e.t, false));
            bool exit_here = !PART || part_owns(whole_walk_cell(r, e.t_far, true));
            float f0;
            if (entry_here) {
                f0 = entry_value(r, e);
            } else {
                part_entry_value(r, e, f0);
            }
            vec3 g_entry = entry_cap_gradient(r, e);
            uint mask = 0u;
            for (int i = 0; i < surface_count(); ++i) {
                bool inside = entry_here ? inside_surface(f0, i)
                                         : f0 - surface_iso(i) > part_margin(surface_iso(i));
                if (inside) {
                    mask |= 1u << uint(i);
                    if (entry_here && e.t <= t_limit && entry_capped(e)) {
                        add_crossing(acc, r, i, e.t, g_entry, e.clip_in);
                    }
                }
            }
            if (t_enter <= span.y) {
                Walk w = start_walk(r, t_enter, span.y);
                CellSearch cs;
                bool searching = false;  // a cell is being searched
                bool walked = false;     // the walk has no cell left
                // Each round finds the next crossing (the cheap part: walk, cell tests)
                // and then refines and shades it, once per round for every SIMD lane.
                int rounds = w.steps * 4 * surface_count() + 4;
                for (int round = 0; round < rounds; ++round) {
                    if (composite_full(acc)) {
                        break;
                    }
                    Flip f;
                    bool found = false;
                    for (int step = 0; step <= w.steps; ++step) {
                        if (!searching) {
                            ivec3 cell;
                            float c_in, c_out;
                            if (walked || !next_candidate(r, w, cell, c_in, c_out, walked, st)) {
                                break;
                            }
                            st.cells_tested += 1u;
                            cs = start_cell(r, cell, c_in, c_out, mask, st);
                            searching = true;
                        }
                        if (next_flip(r, cs, mask, f, st)) {
                            found = true;
                            break;
                        }
                        searching = false;
                    }
                    if (!found) {
                        break;
                    }
                    float t = refine_flip(r, cs, f, st.samples);
                    if (t > t_limit) {
                        break;
                    }
                    float iso = surface_iso(f.surface);
                    vec3 g = surface_gradient_for(r, r.origin + r.dir * t, cs.cell, cs.c, iso);
                    add_crossing(acc, r, f.surface, t, g, -2);
                }
            }
            vec3 g_exit = exit_cap_gradient(r, e);
            for (int j = surface_count() - 1; j >= 0; --j) {
                if (exit_here && in_mask(mask, j) && e.t_far <= t_limit && exit_capped(e)) {
                    add_crossing(acc, r, j, e.t_far, g_exit, e.clip_out);
                }
            }
        }
    }
    if (WRITE_SURFACE_DEPTHS) {
        for (int i = 0; i < surface_count(); ++i) {
            SD.depth[acc.pixel * uint(2 * MAX_SURFACES) + uint(MAX_SURFACES + i)] = float(acc.counts[i >> 2][i & 3]);
        }
    }
    premultiplied = vec4(acc.rgb, acc.alpha);
    color = vec4(acc.rgb + (1.0 - acc.alpha) * P.background.rgb, acc.alpha + (1.0 - acc.alpha) * P.background.a);
    depth = acc.depth;
    first_g = acc.first_g;
    first_surface = acc.first_surface;
    first_face = acc.first_face;
}
