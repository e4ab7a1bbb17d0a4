// Ray-isosurface intersection inside one cell: midpoint, Neubauer's repeated linear
// interpolation (hardware or software trilinear), and Parker's cubic with Marmitt's
// root isolation. Each returns true and the hit distance when the cell holds a crossing.

// Software trilinear from the 8 corners; u is the cell-local position in [0,1]^3.
// Corner index: bit 0 = +x, bit 1 = +y, bit 2 = +z.
float trilinear(float c[8], vec3 u) {
    float x00 = mix(c[0], c[1], u.x);
    float x10 = mix(c[2], c[3], u.x);
    float x01 = mix(c[4], c[5], u.x);
    float x11 = mix(c[6], c[7], u.x);
    return mix(mix(x00, x10, u.y), mix(x01, x11, u.y), u.z);
}

// f(t) - iso along the ray, by the method's sampling path.
float field(Ray r, ivec3 cell, float c[8], float t) {
    vec3 p = r.origin + r.dir * t;
    if (METHOD == METHOD_NEUBAUER_SOFT) {
        return trilinear(c, clamp(p - vec3(cell), 0.0, 1.0)) - iso_value();
    }
    return sample_hw(p) - iso_value();
}

// Neubauer et al. 2002: split [ta, tb] at the linearly interpolated crossing N times,
// keeping the half that still brackets the iso value; stop early once |f| <= tolerance.
float refine_linear(Ray r, ivec3 cell, float c[8], float ta, float tb, float fa, float fb,
                    inout uint samples) {
    int n = P.dims.w;
    for (int i = 0; i < n; ++i) {
        float tm = ta + (tb - ta) * (fa / (fa - fb));
        float fm = field(r, cell, c, tm);
        samples += 1u;
        if (abs(fm) <= P.tuning.x) {
            return tm;
        }
        if ((fm < 0.0) == (fa < 0.0)) {
            ta = tm;
            fa = fm;
        } else {
            tb = tm;
            fb = fm;
        }
    }
    return ta + (tb - ta) * (fa / (fa - fb));
}

#include "cubic.glsl"

// First root of the cubic in [0, len]: the derivative's real roots split the segment into
// monotonic pieces (Marmitt et al. 2004); the first piece whose ends bracket zero is bisected.
bool parker_root(vec4 k, float len, out float s_hit, inout uint samples) {
    float split[4];
    int count = 0;
    split[count++] = 0.0;
    float qa = 3.0 * k.w, qb = 2.0 * k.z, qc = k.y;
    float e0 = len, e1 = len;
    if (abs(qa) > 1e-12) {
        float disc = qb * qb - 4.0 * qa * qc;
        if (disc > 0.0) {
            float q = -0.5 * (qb + (qb >= 0.0 ? sqrt(disc) : -sqrt(disc)));
            e0 = q / qa;
            e1 = (q != 0.0) ? qc / q : e0;
        }
    } else if (abs(qb) > 1e-12) {
        e0 = -qc / qb;
    }
    float lo = min(e0, e1), hi = max(e0, e1);
    if (lo > 0.0 && lo < len) split[count++] = lo;
    if (hi > 0.0 && hi < len && hi != lo) split[count++] = hi;
    split[count++] = len;

    float a = split[0];
    float ga = eval_cubic(k, a);
    for (int i = 1; i < count; ++i) {
        float b = split[i];
        float gb = eval_cubic(k, b);
        if (ga == 0.0) {
            s_hit = a;
            return true;
        }
        if ((ga < 0.0) != (gb < 0.0)) {
            int n = P.dims.w;
            for (int j = 0; j < n; ++j) {
                float m = 0.5 * (a + b);
                float gm = eval_cubic(k, m);
                samples += 1u;
                if (abs(gm) <= P.tuning.x) {
                    s_hit = m;
                    return true;
                }
                if ((gm < 0.0) == (ga < 0.0)) {
                    a = m;
                    ga = gm;
                } else {
                    b = m;
                    gb = gm;
                }
            }
            s_hit = SECANT_FINISH ? a + (b - a) * (ga / (ga - gb)) : 0.5 * (a + b);
            return true;
        }
        a = b;
        ga = gb;
    }
    return false;
}

bool intersect_cell(Ray r, ivec3 cell, float c[8], float ta, float tb, out float t_hit,
                    inout uint samples) {
    t_hit = INF;
    if (METHOD == METHOD_PARKER) {
        vec3 qa = r.origin + r.dir * ta - vec3(cell);
        vec4 k = parker_cubic(c, qa, r.dir);
        k.x -= iso_value();
        float s;
        if (parker_root(k, tb - ta, s, samples)) {
            t_hit = ta + s;
            return true;
        }
        return false;
    }
    float fa = field(r, cell, c, ta);
    float fb = field(r, cell, c, tb);
    samples += 2u;
    if (fa == 0.0) {
        t_hit = ta;
        return true;
    }
    if ((fa < 0.0) == (fb < 0.0) && fb != 0.0) {
        return false;
    }
    if (METHOD == METHOD_MIDPOINT) {
        t_hit = 0.5 * (ta + tb);
    } else {
        t_hit = refine_linear(r, cell, c, ta, tb, fa, fb, samples);
    }
    return true;
}
