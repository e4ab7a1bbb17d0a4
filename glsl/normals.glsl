// Surface normals at a hit: O(h^2) and O(h^4) central differences of hardware samples,
// or the analytic gradient of the cell's trilinear interpolant. Where that vanishes (a
// plateau f == iso, a critical point) the normal is the face through which the ray
// entered the hit cell (README, Conventions), never zero or a direction made of rounding.

vec3 gradient_central2(vec3 p, float h) {
    vec3 g;
    for (int a = 0; a < 3; ++a) {
        vec3 e = vec3(0.0);
        e[a] = h;
        g[a] = (sample_filtered(p + e) - sample_filtered(p - e)) / (2.0 * h);
    }
    return g;
}

vec3 gradient_central4(vec3 p, float h) {
    vec3 g;
    for (int a = 0; a < 3; ++a) {
        vec3 e = vec3(0.0);
        e[a] = h;
        g[a] = (-sample_filtered(p + 2.0 * e) + 8.0 * sample_filtered(p + e) - 8.0 * sample_filtered(p - e)
                + sample_filtered(p - 2.0 * e)) / (12.0 * h);
    }
    return g;
}

vec3 gradient_trilinear(float c[8], vec3 u) {
    // d/dx: difference of the x-edges, interpolated in y and z; likewise for y and z.
    float dx00 = c[1] - c[0], dx10 = c[3] - c[2], dx01 = c[5] - c[4], dx11 = c[7] - c[6];
    float gx = mix(mix(dx00, dx10, u.y), mix(dx01, dx11, u.y), u.z);
    float y0z0 = mix(c[0], c[1], u.x), y1z0 = mix(c[2], c[3], u.x);
    float y0z1 = mix(c[4], c[5], u.x), y1z1 = mix(c[6], c[7], u.x);
    float gy = mix(y1z0 - y0z0, y1z1 - y0z1, u.z);
    float gz = mix(y0z1, y1z1, u.y) - mix(y0z0, y1z0, u.y);
    return vec3(gx, gy, gz);
}

// The gradient direction of the face through which the ray entered `cell`: of the
// planes it enters the cell through, the one it meets last.
vec3 entry_face_gradient(Ray r, ivec3 cell) {
    vec3 plane = vec3(cell) + mix(vec3(1.0), vec3(0.0), greaterThan(r.dir, vec3(0.0)));
    vec3 t = mix((plane - r.origin) / r.dir, vec3(-INF), equal(r.dir, vec3(0.0)));
    bool x = t.x >= t.y && t.x >= t.z;
    bool y = !x && t.y >= t.z;
    return vec3(x ? 1.0 : 0.0, y ? 1.0 : 0.0, (!x && !y) ? 1.0 : 0.0) * sign(r.dir);
}

// Gradient in world units (d/dx_world = d/di / spacing) at index position p, or the entry
// face's direction where it is below rounding (1e-6 of the iso value per voxel: a real
// surface's gradient is orders of magnitude steeper).
vec3 surface_gradient_for(Ray r, vec3 p, ivec3 cell, float c[8], float iso) {
    vec3 g;
    float h = P.normal_step;
    if (NORMALS == NORMALS_CENTRAL4) {
        g = gradient_central4(p, h);
    } else if (NORMALS == NORMALS_GRADIENT) {
        g = gradient_trilinear(c, clamp(p - vec3(cell), 0.0, 1.0));
    } else {
        g = gradient_central2(p, h);
    }
    bool vanishes = !(length(g) > 1e-6 * abs(iso) + 1e-30);
    return vanishes ? entry_face_gradient(r, cell) : g * P.inv_spacing;
}

vec3 surface_gradient(Ray r, vec3 p, ivec3 cell, float c[8]) {
    return surface_gradient_for(r, p, cell, c, iso_value());
}
