// Camera rays and the ray/box slab test, in voxel-index space.

struct Ray {
    vec3 dir_world;  // unit direction in world space: t is a world distance
    vec3 origin;     // eye in voxel-index coordinates
    vec3 dir;        // dir_world / spacing, so origin + t * dir is the index position
};

// |d|² − 1 with the squares' rounding errors kept (Dekker's product on Veltkamp halves,
// no fma needed): |d| is 1 within f32 rounding, so the sum's high part minus 1 is exact.
float norm2_minus_one(vec3 d) {
    precise vec3 c = 4097.0 * d;
    precise vec3 hi = c - (c - d);
    precise vec3 lo = d - hi;
    precise vec3 p = d * d;
    precise vec3 e = ((hi * hi - p) + 2.0 * hi * lo) + lo * lo;
    precise float s = p.x + p.y;
    precise float es = (p.x - (s - (s - p.x))) + (p.y - (s - p.x));
    precise float s2 = s + p.z;
    precise float es2 = (s - (s2 - (s2 - s))) + (p.z - (s2 - s));
    return (s2 - 1.0) + (es + es2 + e.x + e.y + e.z);
}

Ray camera_ray(uvec2 pixel) {
    vec2 ndc = (vec2(pixel) + 0.5) / vec2(P.image_size) * 2.0 - 1.0;
    vec3 d = normalize(P.cam_forward + ndc.x * P.cam_right - ndc.y * P.cam_up);
    // normalize() may leave |d| a few ulps off 1 (inversesqrt), which scales every depth:
    // with the eye 600 voxels away, 2e-7 is 1.2e-4 voxel. One Newton step on the exact
    // |d|² − 1 leaves the components' own rounding.
    d *= 1.0 - 0.5 * norm2_minus_one(d);
    Ray r;
    r.dir_world = d;
    r.origin = P.eye * P.inv_spacing;
    r.dir = d * P.inv_spacing;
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

// The definition (README, Conventions): the object is {f >= iso}. Samples equal to the
// iso value in data reach the kernel rounded (an 8-bit 40 is an R16 texel the sampler
// converts to float, up to 1.2e-7 relative off the f32 iso value), so "f >= iso" is
// f - iso >= -iso_slack(). The slack stays inside the 0.01 16-bit units the packed range
// test of the skipping traversal allows, so both traversals see the same candidates.
float iso_slack() {
    return 1.5e-7 * abs(iso_value());
}

bool at_or_above(float f_minus_iso) {
    return f_minus_iso >= -iso_slack();
}

// Where the ray enters the volume's box [0, dims - 1] (t >= 0), and through which face.
struct Entry {
    float t;
    float t_far;  // t > t_far: the ray misses the box
    bool face;    // false: the eye is inside the box
    vec3 axis;    // one-hot entry axis when `face`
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
    e.face = t_near > 0.0;
    e.t = max(t_near, 0.0);
    bool x = tmin.x >= tmin.y && tmin.x >= tmin.z;
    bool y = !x && tmin.y >= tmin.z;
    e.axis = vec3(x ? 1.0 : 0.0, y ? 1.0 : 0.0, (!x && !y) ? 1.0 : 0.0);
    return e;
}

float lerp_exact(float a, float b, float t) {
    return a + (b - a) * t;  // exactly a where a == b, unlike some mix() implementations
}

// The definition's cap: a ray that enters the volume's box where f >= iso hits the box
// there, its normal the face's (an eye inside the object: the hit is the eye, facing the
// viewer). `g` is the normal's gradient direction (into the object), as surface_gradient.
bool starts_inside(Ray r, out float t, out vec3 g) {
    Entry e = volume_entry(r);
    t = e.t;
    g = e.face ? e.axis * sign(r.dir) : r.dir_world;
    if (e.t > e.t_far) {
        return false;
    }
    // The entry point exactly on its face: rounding must not move it into the volume.
    vec3 hi = vec3(P.dims - 1);
    vec3 p = r.origin + r.dir * e.t;
    vec3 face = mix(vec3(0.0), hi, lessThan(r.dir, vec3(0.0)));
    p = clamp(mix(p, face, bvec3(e.face ? e.axis : vec3(0.0))), vec3(0.0), hi);
    ivec3 cell = min(ivec3(p), P.dims - 2);
    vec3 u = p - vec3(cell);
    float c[8];
    for (int k = 0; k < 8; ++k) {
        c[k] = fetch(cell + ivec3(k & 1, (k >> 1) & 1, (k >> 2) & 1));
    }
    float y0 = lerp_exact(lerp_exact(c[0], c[1], u.x), lerp_exact(c[2], c[3], u.x), u.y);
    float y1 = lerp_exact(lerp_exact(c[4], c[5], u.x), lerp_exact(c[6], c[7], u.x), u.y);
    return at_or_above(lerp_exact(y0, y1, u.z) - iso_value());
}
