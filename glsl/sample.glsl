// The interpolant evaluated exactly as the reference does, from a cell's corners.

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
