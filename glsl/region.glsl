// The kept region a ray walks (the volume's box cut by the clip faces): where the ray
// enters and leaves it, through which faces, and the caps the definition draws there.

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
    Slabs s = slabs(r, vec3(0.0), vec3(P.dims - 1));
    vec3 tmin = s.tmin;
    vec3 tmax = s.tmax;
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
    vec3 tmax = slabs(r, vec3(0.0), vec3(P.dims - 1)).tmax;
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

// The part of the ray both kernels walk: the traced box (the volume's, or with skipping
// the active macrocells' bounds: outside it no cell holds an iso value) within the kept
// region, ending at the host's geometry (t_limit) and, with clip faces, where the ray
// leaves the kept region. t_enter > t_exit: nothing to walk.
vec2 ray_span(Ray r, Entry e, float t_limit) {
    vec2 span = intersect_box(r, P.box_lo, P.box_hi);
    float t_exit = min(span.y, t_limit);
    if (P.clip_count > 0u) {
        t_exit = min(t_exit, e.t_far);
    }
    return vec2(max(span.x, e.t), t_exit);
}
