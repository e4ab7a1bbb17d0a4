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
};

bool composite_full(Composite acc) {
    return acc.alpha >= P.alpha_stop;
}

void add_crossing(inout Composite acc, Ray r, int surface, float t, vec3 g) {
    if (composite_full(acc)) {
        return;
    }
    vec4 s = P.surface_rgba[surface];
    if (acc.depth == INF) {
        acc.depth = t;
        acc.first_g = g;
    }
    float w = (1.0 - acc.alpha) * s.a;
    acc.rgb += w * phong_colored(g, r.dir_world, s.rgb);
    acc.alpha = s.a >= 1.0 ? 1.0 : acc.alpha + w;
    if (WRITE_SURFACE_DEPTHS && (acc.recorded & (1u << uint(surface))) == 0u) {
        acc.recorded |= 1u << uint(surface);
        SD.depth[acc.pixel * uint(MAX_SURFACES) + uint(surface)] = t;
    }
}

bool in_mask(uint mask, int i) {
    return ((mask >> uint(i)) & 1u) != 0u;
}

// Midpoint and Neubauer: a surface crosses a cell when the cell's exit sample lies on the
// other side of it than the ray did so far (the sign-change test: two crossings of one
// surface inside one cell are not seen). Refined between entry and exit.
void crossings_sampled(Ray r, ivec3 cell, float c[8], float t_in, float t_out, inout uint mask, inout Composite acc, inout Stats st) {
    float fb = sample_value(r, cell, c, t_out);
    st.samples += 1u;
    uint mask_b = 0u;
    for (int i = 0; i < MAX_SURFACES; ++i) {
        mask_b |= (i < surface_count() && inside_surface(fb, i)) ? (1u << uint(i)) : 0u;
    }
    uint changed = mask ^ mask_b;
    if (changed == 0u) {
        return;
    }
    float fa = sample_value(r, cell, c, t_in);
    st.samples += 1u;
    bool up = fb >= fa;
    for (int j = 0; j < MAX_SURFACES; ++j) {
        int i = up ? j : MAX_SURFACES - 1 - j;
        if (!in_mask(changed, i) || composite_full(acc)) {
            continue;
        }
        float iso = surface_iso(i), slack = surface_slack(i);
        bool rising = in_mask(mask_b, i);
        float t = 0.5 * (t_in + t_out);
        if (METHOD != METHOD_MIDPOINT) {
            t = ((fa - iso >= -slack) == rising)
                ? t_in
                : refine_linear_crossing(r, cell, c, t_in, t_out, fa - iso, fb - iso, iso, slack, rising, st.samples);
        }
        vec3 g = surface_gradient_for(r, r.origin + r.dir * t, cell, c, iso);
        add_crossing(acc, r, i, t, g);
    }
    mask = mask_b;
}

// Parker: every root of each surface's cubic in the cell. The cubic is monotone between
// the extrema of f along the ray (the same for every surface: its derivative does not
// depend on the iso value), so the pieces [0, e0], [e0, e1], [e1, len] each hold at most
// one crossing per surface, in iso order up or down the piece: crossings come out in ray
// order without sorting. Each surface's cubic is built from its corners minus its iso
// value, as the single-surface kernel's is.
void crossings_parker(Ray r, ivec3 cell, float c[8], float t_in, float t_out, inout uint mask, inout Composite acc, inout Stats st) {
    float len = t_out - t_in;
    vec3 qa = cell_local(r, cell, t_in);
    vec4 k_raw = parker_cubic(c, qa, r.dir);
    float e0, e1;
    int n = cubic_extrema(k_raw, len, e0, e1);
    float lo = c[0], hi = c[0];
    for (int k = 1; k < 8; ++k) {
        lo = min(lo, c[k]);
        hi = max(hi, c[k]);
    }
    float a = 0.0;
    // Piece -1 is the entry point itself: where the cell's own cubic disagrees with the
    // mask (rounding at the previous cell's exit), the crossing is at the entry.
    for (int piece = -1; piece <= 2; ++piece) {
        if (piece > n || composite_full(acc)) {
            break;
        }
        float b = piece < 0 ? 0.0 : (piece == n ? len : (piece == 0 ? e0 : e1));
        bool up = eval_cubic(k_raw, b) >= eval_cubic(k_raw, a);
        for (int j = 0; j < MAX_SURFACES; ++j) {
            int i = up ? j : MAX_SURFACES - 1 - j;
            float iso = surface_iso(i);
            float slack = surface_slack(i);
            if (i >= surface_count() || !(lo <= iso + slack && iso - slack <= hi)) {
                continue;
            }
            float d[8];
            for (int k = 0; k < 8; ++k) {
                d[k] = c[k] - iso;
            }
            vec4 kc = parker_cubic(d, qa, r.dir);
            float gb = eval_cubic(kc, b);
            st.samples += 1u;
            bool inside_b = gb >= -parker_slack_for(d, slack);
            if (inside_b == in_mask(mask, i)) {
                continue;
            }
            mask ^= 1u << uint(i);
            float s = piece < 0 ? 0.0 : bisect_cubic(kc, a, b, eval_cubic(kc, a), gb, inside_b, st.samples);
            float t = t_in + s;
            vec3 g = surface_gradient_for(r, r.origin + r.dir * t, cell, c, iso);
            add_crossing(acc, r, i, t, g);
        }
        a = b;
    }
}

// The whole ray: caps where it enters the box inside objects, the crossings cell by
// cell, caps where it leaves the box inside objects; composited over the background.
void composite_ray(Ray r, uvec2 pixel, out vec4 color, out float depth, out vec3 first_g, inout Stats st) {
    Composite acc = Composite(vec3(0.0), 0.0, INF, vec3(0.0), 0u, pixel.y * P.image_size.x + pixel.x);
    if (all(greaterThanEqual(P.dims, ivec3(2)))) {
        Entry e = volume_entry(r);
        if (e.t <= e.t_far) {
            float f0 = entry_value(r, e);
            vec3 g_entry = entry_cap_gradient(r, e);
            uint mask = 0u;
            for (int i = 0; i < MAX_SURFACES; ++i) {
                if (i < surface_count() && inside_surface(f0, i)) {
                    mask |= 1u << uint(i);
                    add_crossing(acc, r, i, e.t, g_entry);
                }
            }
            // The walk over the traced box: outside it no cell holds an iso value, so the
            // mask is the same at its entry as at the volume's.
            vec2 span = intersect_box(r, P.box_lo, P.box_hi);
            float t_enter = max(span.x, e.t);
            if (t_enter <= span.y && !composite_full(acc)) {
                Walk w = start_walk(r, t_enter, span.y);
                for (int round = 0; round < w.steps; ++round) {
                    ivec3 cell;
                    float c_in, c_out;
                    bool done;
                    if (composite_full(acc) || !next_candidate(r, w, cell, c_in, c_out, done, st)) {
                        break;
                    }
                    st.cells_tested += 1u;
                    float c[8];
                    if (NEEDS_CORNERS) {
                        fetch_corners(cell, c);
                    }
                    if (METHOD == METHOD_PARKER) {
                        crossings_parker(r, cell, c, c_in, c_out, mask, acc, st);
                    } else {
                        crossings_sampled(r, cell, c, c_in, c_out, mask, acc, st);
                    }
                    if (done) {
                        break;
                    }
                }
            }
            vec3 g_exit = -volume_exit_axis(r) * sign(r.dir);
            for (int j = MAX_SURFACES - 1; j >= 0; --j) {
                if (in_mask(mask, j)) {
                    add_crossing(acc, r, j, e.t_far, g_exit);
                }
            }
        }
    }
    color = vec4(acc.rgb + (1.0 - acc.alpha) * P.background.rgb, acc.alpha + (1.0 - acc.alpha) * P.background.a);
    depth = acc.depth;
    first_g = acc.first_g;
}
