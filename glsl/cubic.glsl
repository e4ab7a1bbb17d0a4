// Parker's cubic: the trilinear interpolant of one cell restricted to a ray.
// Depends on nothing else, so probes can include it alone.

// Cubic A s^3 + B s^2 + C s + D (returned as vec4(D, C, B, A)) of the trilinear interpolant
// along q(s) = qa + d s, qa the cell-local entry point, s = t - t_in.
vec4 times_linear(vec4 p, float l0, float l1) {
    return l0 * p + l1 * vec4(0.0, p.xyz);
}

vec4 parker_cubic(float c[8], vec3 qa, vec3 d) {
    vec4 e00 = vec4(c[0] + (c[1] - c[0]) * qa.x, (c[1] - c[0]) * d.x, 0.0, 0.0);
    vec4 e10 = vec4(c[2] + (c[3] - c[2]) * qa.x, (c[3] - c[2]) * d.x, 0.0, 0.0);
    vec4 e01 = vec4(c[4] + (c[5] - c[4]) * qa.x, (c[5] - c[4]) * d.x, 0.0, 0.0);
    vec4 e11 = vec4(c[6] + (c[7] - c[6]) * qa.x, (c[7] - c[6]) * d.x, 0.0, 0.0);
    vec4 g0 = e00 + times_linear(e10 - e00, qa.y, d.y);
    vec4 g1 = e01 + times_linear(e11 - e01, qa.y, d.y);
    return g0 + times_linear(g1 - g0, qa.z, d.z);
}

float eval_cubic(vec4 k, float s) {
    return ((k.w * s + k.z) * s + k.y) * s + k.x;
}
