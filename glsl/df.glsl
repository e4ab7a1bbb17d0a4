// Double-float arithmetic (hi + lo pairs of f32) for the camera rays (ray.glsl).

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
