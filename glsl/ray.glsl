// Camera rays (evaluated in double-float, df.glsl) and the one ray/box slab test, in
// voxel-index space.

struct Ray {
    vec3 dir_world;  // unit direction in world space: t is a world distance
    vec3 origin;     // eye in voxel-index coordinates
    vec3 dir;        // dir_world / spacing, so origin + t * dir is the index position
    // The rounding errors of origin and dir (each is hi + lo of a double-float): the
    // traversal steps with the f32 ray, cell_local places Parker's cubic with these too.
    vec3 origin_lo;
    vec3 dir_lo;
};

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

// The slab test, the one for every box a ray meets: per axis, the distances at which the
// ray enters (tmin) and leaves (tmax) the slab [lo, hi].
struct Slabs {
    vec3 tmin;
    vec3 tmax;
};

Slabs slabs(Ray r, vec3 lo, vec3 hi) {
    vec3 inv = 1.0 / r.dir;  // +-inf for axis-parallel rays: the slab test still holds
    vec3 t0 = (lo - r.origin) * inv;
    vec3 t1 = (hi - r.origin) * inv;
    Slabs s;
    s.tmin = min(t0, t1);
    s.tmax = max(t0, t1);
    // NaN (0 * inf) from a ray lying in a slab face is dropped by max/min in GLSL only on
    // some drivers, so handle axis-parallel components explicitly.
    for (int a = 0; a < 3; ++a) {
        if (r.dir[a] == 0.0) {
            bool inside = r.origin[a] >= lo[a] && r.origin[a] <= hi[a];
            s.tmin[a] = inside ? -INF : INF;
            s.tmax[a] = inside ? INF : -INF;
        }
    }
    return s;
}

// Entry and exit distances of the ray with the box [lo, hi]; t_near > t_far means a miss.
vec2 intersect_box(Ray r, vec3 lo, vec3 hi) {
    Slabs s = slabs(r, lo, hi);
    float t_near = max(max(s.tmin.x, s.tmin.y), s.tmin.z);
    float t_far = min(min(s.tmax.x, s.tmax.y), s.tmax.z);
    return vec2(t_near, t_far);
}
