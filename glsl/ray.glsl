// Camera rays and the ray/box slab test, in voxel-index space.

struct Ray {
    vec3 dir_world;  // unit direction in world space: t is a world distance
    vec3 origin;     // eye in voxel-index coordinates
    vec3 dir;        // dir_world / spacing, so origin + t * dir is the index position
};

Ray camera_ray(uvec2 pixel) {
    vec2 ndc = (vec2(pixel) + 0.5) / vec2(P.image_size) * 2.0 - 1.0;
    vec3 d = normalize(P.cam_forward + ndc.x * P.cam_right - ndc.y * P.cam_up);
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
