// Ray-isosurface intersection inside one cell, in two phases so that the expensive part
// runs once per ray, after the traversal loop, instead of diverging inside it:
//   bracket_cell: does this cell hold a crossing? (inside the loop)
//   refine:       where exactly? (after the loop)
// Methods: midpoint, Neubauer's repeated linear interpolation (hardware or software
// trilinear), and Parker's cubic with Marmitt's root isolation.

#include "cubic.glsl"

// The sampling methods evaluate the candidate cell's own trilinear from its corners:
// neubauer-soft always, midpoint and Neubauer when filtering is in software anyway (there
// a filtered sample costs the cell's 8 corner loads, and a bricked one its brick lookup
// too, so the cell's corners are loaded once for its test and every refinement step).
// (Functions, not spec-constant expressions: glslang's optimizer loses the ids of a nested
// && inside ||. After specialization the driver folds them all the same.)
bool cell_samples() {
    return METHOD == METHOD_NEUBAUER_SOFT
           || (FILTER_IN_SOFTWARE && (METHOD == METHOD_NEUBAUER || METHOD == METHOD_MIDPOINT));
}

// Corners are needed by the cell's own trilinear, by Parker's cubic and by gradient normals.
bool needs_corners() {
    return cell_samples() || METHOD == METHOD_PARKER || NORMALS == NORMALS_GRADIENT;
}

// A cell known to hold a crossing, and the bracket around its first root.
struct Bracket {
    ivec3 cell;
    float c[8];
    float t_in;  // cell entry: Parker's parameter s is t - t_in
    float a;     // bracket [a, b]: t for the sampling methods, s for Parker
    float b;
    float fa;
    float fb;
    vec4 k;      // Parker's cubic (D - iso, C, B, A)
};

// f(t) along the ray, by the method's sampling path.
float sample_value(Ray r, ivec3 cell, float c[8], float t) {
    vec3 p = r.origin + r.dir * t;
    if (cell_samples()) {
        return trilinear(c, clamp(p - vec3(cell), 0.0, 1.0));
    }
    return sample_filtered(p);
}

// f(t) - iso along the ray.
float field(Ray r, ivec3 cell, float c[8], float t) {
    return sample_value(r, cell, c, t) - iso_value();
}

// Real roots of the cubic's derivative inside (0, len), sorted: Marmitt et al. 2004.
int cubic_extrema(vec4 k, float len, out float e0, out float e1) {
    float qa = 3.0 * k.w, qb = 2.0 * k.z, qc = k.y;
    float r0 = len, r1 = len;
    if (abs(qa) > 1e-12) {
        float disc = qb * qb - 4.0 * qa * qc;
        if (disc > 0.0) {
            float q = -0.5 * (qb + (qb >= 0.0 ? sqrt(disc) : -sqrt(disc)));
            r0 = q / qa;
            r1 = (q != 0.0) ? qc / q : r0;
        }
    } else if (abs(qb) > 1e-12) {
        r0 = -qc / qb;
    }
    float lo = min(r0, r1), hi = max(r0, r1);
    int n = 0;
    e0 = len;
    e1 = len;
    if (lo > 0.0 && lo < len) {
        e0 = lo;
        n = 1;
    }
    if (hi > 0.0 && hi < len && hi != lo) {
        if (n == 0) {
            e0 = hi;
        } else {
            e1 = hi;
        }
        n += 1;
    }
    return n;
}

// The sampling methods test a cell with one sample, at its exit: the ray is below the iso
// value at every candidate's entry (it starts below: a ray that enters the volume at or
// above it is a cap, raycast.comp; and it stops at the first cell whose exit is at or
// above it), so a cell brackets the surface when its exit sample is at or above the iso
// value. Refinement samples the entry itself.
const bool ONE_SAMPLE_TEST = METHOD == METHOD_MIDPOINT || METHOD == METHOD_NEUBAUER;

// Slack of Parker's tests at the pieces' ends: the iso value's own (a sample equal to it),
// and the rounding of the cubic's f32 coefficients and evaluation, a few ulps of the
// cell's values relative to the iso value.
float parker_slack_for(float c_minus_iso[8], float slack) {
    float m = 0.0;
    for (int k = 0; k < 8; ++k) {
        m = max(m, abs(c_minus_iso[k]));
    }
    return slack + 2.4e-7 * m;
}

float parker_slack(float c_minus_iso[8]) {
    return parker_slack_for(c_minus_iso, iso_slack());
}

// The cell-local position of the ray at t_in, correctly rounded to f32: its error, times
// the field's slope over the slope along the ray, is the depth error of grazing rays.
vec3 cell_local(Ray r, ivec3 cell, float t) {
    // origin + dir * t - cell with the ray's double-float parts: the position ~256 has an
    // f32 ulp of 1.5e-5 voxel, which a grazing ray would turn into depth. The products and
    // sums of the high parts are error-free; s − cell is exact (s is within the cell,
    // Sterbenz), and the small terms add up to ~1e-12.
    precise vec3 p = r.dir * t;
    precise vec3 s = r.origin + p;
    precise vec3 u = s - vec3(cell);
    precise vec3 small = (sum_err(r.origin, p, s) + prod_err(r.dir, vec3(t), p))
                         + (r.origin_lo + r.dir_lo * t);
    precise vec3 result = u + small;
    return result;
}

// Parker's test of one cell from its entry point `qa`: whether its cubic reaches the iso
// value within [0, len] (the bracket filled when it does).
bool parker_bracket(Ray r, float d[8], vec3 qa, float len, inout Bracket br, inout uint samples) {
    vec4 k = parker_cubic(d, qa, r.dir);
    br.k = k;
    float slack = parker_slack(d);
    // At or above the iso value already at the entry (a plateau, a value equal to it
    // on the entry face, or rounding at the previous cell's exit): the hit is there.
    br.a = 0.0;
    br.b = 0.0;
    br.fa = k.x;
    br.fb = k.x;
    if (k.x >= -slack) {
        return true;
    }
    float e0, e1;
    int n = cubic_extrema(k, len, e0, e1);
    // Pieces [0, e0], [e0, e1], [e1, len] (only the first n + 1 are real); the cubic is
    // monotone on each, so the first end at or above the iso value closes the piece
    // holding the first such point.
    float a = 0.0;
    float ga = k.x;
    for (int i = 0; i <= n; ++i) {
        float b = i == n ? len : (i == 0 ? e0 : e1);
        float gb = eval_cubic(k, b);
        samples += 1u;
        if (gb >= -slack) {
            // Above: bisect [a, b]. Within the slack below, or a maximum within the
            // slack above: a touch at the extremum b (or the exit), which is the hit
            // itself. (The cubic's rounding puts a touch's maximum up to the slack
            // either side of the iso value; bisecting a maximum above by ε would move
            // the hit by √(ε / curvature), 2e-4 voxel for ε = 1.6e-7.)
            bool cross = gb >= (i < n ? slack : 0.0);
            br.a = cross ? a : b;
            br.b = b;
            br.fa = cross ? ga : gb;
            br.fb = gb;
            return true;
        }
        a = b;
        ga = gb;
    }
    return false;
}

// Whether [t_in, t_out] of this cell holds the first point where f >= iso; fills the
// bracket when it does.
bool bracket_cell(Ray r, ivec3 cell, float t_in, float t_out, inout Bracket br, inout uint samples, inout float side) {
    br.cell = cell;
    br.t_in = t_in;
    if (needs_corners()) {
        fetch_corners(cell, br.c);
    }
    if (METHOD == METHOD_PARKER) {
        // The cubic of f - iso from the corners minus the iso value (exact for values near
        // it): its rounding is then relative to |f - iso|, not to |f|, which matters where
        // the field is nearly flat at the iso value and the root is ill-conditioned.
        float d[8];
        for (int j = 0; j < 8; ++j) {
            d[j] = br.c[j] - iso_value();
        }
        float len = t_out - t_in;
        // The f32 entry point (one fma) decides which cells to look at; the cell that
        // holds the crossing is decided again, and its cubic built, from the correctly
        // rounded entry point (double-float, once per ray: it would cost 13 % per cell).
        if (!parker_bracket(r, d, fma(r.dir, vec3(t_in), r.origin - vec3(cell)), len, br, samples)) {
            return false;
        }
        // Where the two disagree (a ray grazing a touch within rounding) the f32 bracket
        // stands: the hit is then as before.
        Bracket f32_bracket = br;
        if (!parker_bracket(r, d, cell_local(r, cell, t_in), len, br, samples)) {
            br = f32_bracket;
        }
        return true;
    }
    float fa = ONE_SAMPLE_TEST ? side : field(r, cell, br.c, t_in);
    float fb = field(r, cell, br.c, t_out);
    samples += ONE_SAMPLE_TEST ? 1u : 2u;
    if (!at_or_above(fa) && !at_or_above(fb)) {
        side = fb;
        return false;
    }
    br.a = t_in;
    br.b = t_out;
    br.fa = fa;
    br.fb = fb;
    return true;
}

// The early stop of --tolerance. Off at 0: a value exactly at the iso value may lie
// inside a plateau, past the first point at it.
bool within_tolerance(float f_minus_iso) {
    return P.tolerance > 0.0 && abs(f_minus_iso) <= P.tolerance;
}

// The linear interpolation's weight of b in [a, b], kept inside the bracket.
float falsi_weight(float fa, float fb) {
    return fa != fb ? clamp(fa / (fa - fb), 0.0, 1.0) : 0.5;
}

// Neubauer et al. 2002: split [a, b] at the linearly interpolated crossing N times,
// keeping the part that holds the crossing (rising: below the iso value at a, at or
// above at b; falling: the other way round); stop early once |f| <= tolerance. fa, fb:
// f - iso at the ends.
float refine_linear_crossing(Ray r, ivec3 cell, float c[8], float ta, float tb, float fa, float fb, float iso, float slack, bool rising, inout uint samples) {
    int n = P.bisections;
    for (int i = 0; i < n; ++i) {
        // An end at the iso value itself may be the rim of a plateau reaching back towards
        // a, where the secant would stay at b: bisect instead.
        float w = abs(fb) <= slack ? 0.5 : falsi_weight(fa, fb);
        float tm = ta + (tb - ta) * w;
        float fm = sample_value(r, cell, c, tm) - iso;
        samples += 1u;
        if (within_tolerance(fm)) {
            return tm;
        }
        if (iso_at_or_above(fm, slack) == rising) {
            tb = tm;
            fb = fm;
        } else {
            ta = tm;
            fa = fm;
        }
    }
    return ta + (tb - ta) * falsi_weight(fa, fb);
}

float refine_linear(Ray r, Bracket br, inout uint samples) {
    float ta = br.a, tb = br.b, fa = br.fa, fb = br.fb;
    if (ONE_SAMPLE_TEST) {
        fa = field(r, br.cell, br.c, ta);
        samples += 1u;
    }
    if (at_or_above(fa)) {
        return ta;
    }
    return refine_linear_crossing(r, br.cell, br.c, ta, tb, fa, fb, iso_value(), iso_slack(), true, samples);
}

// Parker: N bisections of the cubic k on the piece [a, b] that holds one crossing (rising:
// below at a, at or above at b; falling: the other way round), then the midpoint (or a
// secant step between the final ends).
float bisect_cubic(vec4 k, float a, float b, float ga, float gb, bool rising, inout uint samples) {
    int n = P.bisections;
    for (int j = 0; j < n; ++j) {
        float m = 0.5 * (a + b);
        float gm = eval_cubic(k, m);
        samples += 1u;
        if (within_tolerance(gm)) {
            return m;
        }
        if ((gm >= 0.0) == rising) {
            b = m;
            gb = gm;
        } else {
            a = m;
            ga = gm;
        }
    }
    return SECANT_FINISH ? a + (b - a) * falsi_weight(ga, gb) : 0.5 * (a + b);
}

// The single surface's hit in its bracket. A bracket of zero width is a hit at its point
// (the entry, or a touch).
float refine_parker(Bracket br, inout uint samples) {
    if (br.a == br.b) {
        return br.t_in + br.a;
    }
    return br.t_in + bisect_cubic(br.k, br.a, br.b, br.fa, br.fb, true, samples);
}

float refine(Ray r, Bracket br, inout uint samples) {
    if (METHOD == METHOD_PARKER) {
        return refine_parker(br, samples);
    }
    if (METHOD == METHOD_MIDPOINT) {
        return 0.5 * (br.a + br.b);
    }
    return refine_linear(r, br, samples);
}
