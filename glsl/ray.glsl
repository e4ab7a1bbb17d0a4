// Camera rays and the ray/box slab test, in voxel-index space.

struct Ray {
    vec3 dir_world;  // unit direction in world space: t is a world distance
    vec3 origin;     // eye in voxel-index coordinates
    vec3 dir;        // dir_world / spacing, so origin + t * dir is the index position
    // The rounding errors of origin and dir (each is hi + lo of a double-float): the
    // traversal steps with the f32 ray, cell_local places Parker's cubic with these too.
    vec3 origin_lo;
    vec3 dir_lo;
};

// Double-float arithmetic: a value is hi + lo with |lo| <= ulp(hi) / 2, ~48 bits. The
// error-free transforms need IEEE f32 sums and products as written: `precise` forbids
// fma contraction and reassociation. Products split into 12-bit halves (Veltkamp), so no
// fused multiply-add is needed (Vulkan does not promise a fused one).
struct DF3 {
    vec3 hi;
    vec3 lo;
};

// The rounding error of a * b == p (Dekker).
vec3 prod_err(vec3 a, vec3 b, vec3 p) {
    precise vec3 ca = 4097.0 * a;
    precise vec3 ah = ca - (ca - a);
    precise vec3 al = a - ah;
    precise vec3 cb = 4097.0 * b;
    precise vec3 bh = cb - (cb - b);
    precise vec3 bl = b - bh;
    precise vec3 e = ((ah * bh - p) + ah * bl + al * bh) + al * bl;
    return e;
}

// The rounding error of a + b == s (Knuth's two-sum).
vec3 sum_err(vec3 a, vec3 b, vec3 s) {
    precise vec3 bb = s - a;
    precise vec3 e = (a - (s - bb)) + (b - bb);
    return e;
}

DF3 df_renorm(vec3 s, vec3 l) {
    precise vec3 h = s + l;
    precise vec3 lo = l - (h - s);
    return DF3(h, lo);
}

DF3 df_add(DF3 a, DF3 b) {
    precise vec3 s = a.hi + b.hi;
    precise vec3 l = sum_err(a.hi, b.hi, s) + (a.lo + b.lo);
    return df_renorm(s, l);
}

DF3 df_mul(DF3 a, DF3 b) {
    precise vec3 p = a.hi * b.hi;
    precise vec3 l = prod_err(a.hi, b.hi, p) + (a.hi * b.lo + a.lo * b.hi);
    return df_renorm(p, l);
}

DF3 df_scale(DF3 a, float b) {
    return df_mul(a, DF3(vec3(b), vec3(0.0)));
}

// |q|² − 1 of a double-float q with |q| within f32 rounding of 1: the squares' errors are
// kept and the sum's high part minus 1 is exact (Sterbenz).
float norm2_minus_one(DF3 q) {
    precise vec3 p = q.hi * q.hi;
    precise vec3 e = prod_err(q.hi, q.hi, p) + 2.0 * q.hi * q.lo;
    precise float s = p.x + p.y;
    precise float es = sum_err(vec3(p.x), vec3(p.y), vec3(s)).x;
    precise float s2 = s + p.z;
    precise float es2 = sum_err(vec3(s), vec3(p.z), vec3(s2)).x;
    return (s2 - 1.0) + (es + es2 + e.x + e.y + e.z);
}

// The ray through the centre of `pixel`, as the f64 reference builds it: the host passes
// the camera as double-floats (an f32 basis and eye put the ray ~2e-5 voxel off sideways
// 600 voxels from the eye, which a grazing ray turns into 1e-3 voxel of depth), and the
// direction, its normalization and the index-space ray are evaluated in double-float.
Ray camera_ray(uvec2 pixel) {
    vec2 c = vec2(pixel) + 0.5;  // exact
    DF3 p = df_add(df_add(DF3(P.cam_corner, P.cam_corner_lo),
                          df_scale(DF3(P.cam_step_x, P.cam_step_x_lo), c.x)),
                   df_scale(DF3(P.cam_step_y, P.cam_step_y_lo), c.y));
    // An approximate 1/|p|, then one Newton step on the exact |q|² − 1 (its error, 3/8 of
    // the square of inversesqrt's, is ~1e-13).
    DF3 q = df_scale(p, inversesqrt(dot(p.hi, p.hi)));
    float eps = norm2_minus_one(q);
    precise vec3 corr = q.hi * (-0.5 * eps);
    DF3 d = df_add(q, DF3(corr, vec3(0.0)));
    DF3 di = df_mul(d, DF3(P.inv_spacing, P.inv_spacing_lo));
    Ray r;
    r.dir_world = d.hi;
    r.origin = P.origin;
    r.origin_lo = P.origin_lo;
    r.dir = di.hi;
    r.dir_lo = di.lo;
    return r;
}

// Entry and exit distances of the ray with the box [lo, hi]; t_near > t_far means a miss.
vec2 intersect_box(Ray r, vec3 lo, vec3 hi) {
    vec3 inv = 1.0 / r.dir;  // +-inf for axis-parallel rays: the slab test still holds
    vec3 t0 = (lo - r.origin) * inv;
    vec3 t1 = (hi - r.origin) * inv;
    vec3 tmin = min(t0, t1);
    vec3 tmax = max(t0, t1);
    // NaN (0 * inf) from a ray lying in a slab face is dropped by max/min in GLSL only on
    // some drivers, so handle axis-parallel components explicitly.
    for (int a = 0; a < 3; ++a) {
        if (r.dir[a] == 0.0) {
            bool inside = r.origin[a] >= lo[a] && r.origin[a] <= hi[a];
            tmin[a] = inside ? -INF : INF;
            tmax[a] = inside ? INF : -INF;
        }
    }
    float t_near = max(max(tmin.x, tmin.y), tmin.z);
    float t_far = min(min(tmax.x, tmax.y), tmax.z);
    return vec2(t_near, t_far);
}

// The definition (iso.glsl) for the frame's first surface: "f >= iso" is
// f - iso >= -iso_slack(), the slack the volume's format needs (P.iso_slack_rel).
float iso_slack() {
    return iso_slack_of(iso_value(), P.iso_slack_rel);
}

bool at_or_above(float f_minus_iso) {
    return iso_at_or_above(f_minus_iso, iso_slack());
}

// Composite: surface i of the frame's list (lowest iso value first), its iso value and
// its slack, the same definition surface by surface.
int surface_count() {
    return int(P.surface_count);
}

float surface_iso(int i) {
    return P.surface_iso[i >> 2][i & 3];
}

float surface_slack(int i) {
    return iso_slack_of(surface_iso(i), P.iso_slack_rel);
}

// Whether value f lies in surface i's object.
bool inside_surface(float f, int i) {
    return iso_at_or_above(f - surface_iso(i), surface_slack(i));
}

// Where the ray enters the kept region (the volume's box [0, dims - 1] cut by the clip
// faces, src/render/clip.rs; t >= 0) and leaves it, and through which faces.
struct Entry {
    float t;
    float t_far;  // t > t_far: the ray misses the region
    bool face;    // false: the eye is inside the region
    vec3 axis;    // one-hot entry axis when `face` on a box face
    int clip_in;  // the clip face it enters through (-1: a box face, or the eye)
    int clip_out; // the clip face it leaves through (-1: a box face)
};

Entry volume_entry(Ray r) {
    vec3 hi = vec3(P.dims - 1);
    vec3 inv = 1.0 / r.dir;
    vec3 t0 = -r.origin * inv;
    vec3 t1 = (hi - r.origin) * inv;
    vec3 tmin = min(t0, t1);
    vec3 tmax = max(t0, t1);
    for (int a = 0; a < 3; ++a) {
        if (r.dir[a] == 0.0) {
            bool inside = r.origin[a] >= 0.0 && r.origin[a] <= hi[a];
            tmin[a] = inside ? -INF : INF;
            tmax[a] = inside ? INF : -INF;
        }
    }
    float t_near = max(max(tmin.x, tmin.y), tmin.z);
    Entry e;
    e.t_far = min(min(tmax.x, tmax.y), tmax.z);
    e.clip_in = -1;
    e.clip_out = -1;
    // The clip faces cut [t_near, t_far] analytically: face k bounds t from below when the
    // ray moves into its kept side, from above when it moves out (ties keep the box face).
    for (uint k = 0u; k < P.clip_count; ++k) {
        vec4 c = P.clip[k];
        float across = dot(c.xyz, r.dir_world);
        float t = c.w / across;
        if (across < 0.0 && t > t_near) {
            t_near = t;
            e.clip_in = int(k);
        } else if (across > 0.0 && t < e.t_far) {
            e.t_far = t;
            e.clip_out = int(k);
        } else if (across == 0.0 && c.w < 0.0) {
            e.t_far = -INF;  // parallel to the face, on its cut side
        }
    }
    e.face = t_near > 0.0;
    e.t = max(t_near, 0.0);
    e.clip_in = e.face ? e.clip_in : -1;
    bool x = tmin.x >= tmin.y && tmin.x >= tmin.z;
    bool y = !x && tmin.y >= tmin.z;
    e.axis = vec3(x ? 1.0 : 0.0, y ? 1.0 : 0.0, (!x && !y) ? 1.0 : 0.0);
    return e;
}

// Whether a crossing at the ray's entry (exit) into the kept region is drawn: box faces
// always, clip faces when caps are on.
bool entry_capped(Entry e) {
    return e.clip_in < 0 || P.clip_caps != 0u;
}

bool exit_capped(Entry e) {
    return e.clip_out < 0 || P.clip_caps != 0u;
}

float lerp_exact(float a, float b, float t) {
    return a + (b - a) * t;  // exactly a where a == b, unlike some mix() implementations
}

// The interpolated value at index position p (clamped into the volume), from the 8
// corner samples as the reference interpolates.
float value_at(vec3 p) {
    vec3 hi = vec3(P.dims - 1);
    p = clamp(p, vec3(0.0), hi);
    ivec3 cell = min(ivec3(p), P.dims - 2);
    vec3 u = p - vec3(cell);
    float c[8];
    fetch_corners(cell, c);
    float y0 = lerp_exact(lerp_exact(c[0], c[1], u.x), lerp_exact(c[2], c[3], u.x), u.y);
    float y1 = lerp_exact(lerp_exact(c[4], c[5], u.x), lerp_exact(c[6], c[7], u.x), u.y);
    return lerp_exact(y0, y1, u.z);
}

// The definition's cap: a ray that enters the volume's box where f >= iso hits the box
// there, its normal the face's (an eye inside the object: the hit is the eye, facing the
// viewer). `g` is the normal's gradient direction (into the object), as surface_gradient.
// The interpolated value where the ray enters the volume's box (e from volume_entry,
// not a miss).
float entry_value(Ray r, Entry e) {
    // The entry point exactly on its face: rounding must not move it into the volume.
    vec3 hi = vec3(P.dims - 1);
    vec3 p = r.origin + r.dir * e.t;
    vec3 face = mix(vec3(0.0), hi, lessThan(r.dir, vec3(0.0)));
    bool box_face = e.face && e.clip_in < 0;
    return value_at(mix(p, face, bvec3(box_face ? e.axis : vec3(0.0))));
}

// The entry cap's gradient direction: the entry face's inward normal (into the object),
// or the view direction for an eye inside the region.
vec3 entry_cap_gradient(Ray r, Entry e) {
    if (e.clip_in >= 0) {
        return -P.clip[e.clip_in].xyz;
    }
    return e.face ? e.axis * sign(r.dir) : r.dir_world;
}

bool starts_inside(Ray r, Entry e, out float t, out vec3 g) {
    t = e.t;
    g = entry_cap_gradient(r, e);
    if (e.t > e.t_far) {
        return false;
    }
    return at_or_above(entry_value(r, e) - iso_value());
}

// Where the ray leaves the volume's box: the one-hot axis of its exit face.
vec3 volume_exit_axis(Ray r) {
    vec3 hi = vec3(P.dims - 1);
    vec3 inv = 1.0 / r.dir;
    vec3 tmax = max(-r.origin * inv, (hi - r.origin) * inv);
    tmax = mix(tmax, vec3(INF), equal(r.dir, vec3(0.0)));
    bool x = tmax.x <= tmax.y && tmax.x <= tmax.z;
    bool y = !x && tmax.y <= tmax.z;
    return vec3(x ? 1.0 : 0.0, y ? 1.0 : 0.0, (!x && !y) ? 1.0 : 0.0);
}

// The exit cap's gradient direction: the exit face's inward normal.
vec3 exit_cap_gradient(Ray r, Entry e) {
    if (e.clip_out >= 0) {
        return -P.clip[e.clip_out].xyz;
    }
    return -volume_exit_axis(r) * sign(r.dir);
}

// How far above an iso value a part's entry value must be to count as inside the object
// (rounding between the parts' evaluations of the same point is far smaller).
float part_margin(float iso) {
    return 1e-4 * max(abs(iso), 1e-2);
}

// A part (PART) whose cells the ray enters after the kept region's entry (which another
// part owns): the value where it enters the part's box, in `f`; false where the ray does
// not meet the part inside the kept region. Which surfaces the ray is inside of there is
// read from it, clearly inside only (`part_margin`): within the margin of an iso value
// the part traces on, and an earlier part finds the same crossing first, or none is there.
bool part_entry_value(Ray r, Entry e, out float f) {
    vec2 span = intersect_box(r, vec3(P.part_cell_lo), vec3(P.part_cell_hi + 1));
    float t = max(span.x, e.t);
    f = 0.0;
    if (t > min(span.y, e.t_far)) {
        return false;
    }
    f = value_at(r.origin + r.dir * t);
    return true;
}
