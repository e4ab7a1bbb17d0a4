// The surface's definition and the one range test, for every kernel that asks whether a
// value lies in an object or a range can hold a surface (the ray cast's traversal and
// composite, distance.comp). The object is {f >= iso} (README, Conventions). `slack` is
// the iso value's slack in GPU units: ISO_SLACK_UNORM * |iso| where the sampler rounds
// texels (unorm formats: an 8-bit 40 is an R16 texel converted to float, up to 1.2e-7
// relative off the f32 iso value), 0 for float texels, which reach the kernel exactly.
// src/render/skip/range.rs computes the same slack and bounds on the host, bit for bit
// (`precise`: no contraction, so every operation is one correctly rounded f32 operation).

float iso_slack_of(float iso, float slack_rel) {
    precise float slack = slack_rel * abs(iso);
    return slack;
}

// Whether a value whose difference from the iso value is f_minus_iso lies in the object.
bool iso_at_or_above(float f_minus_iso, float slack) {
    return f_minus_iso >= -slack;
}

// The one range test: [lo, hi] can hold the surface when lo <= below && above <= hi, with
// (below, above) = (iso + slack, iso - slack), or the host's bounds of the same test.
bool range_holds_bounds(vec2 range, float below, float above) {
    return range.x <= below && above <= range.y;
}

bool range_holds_iso(vec2 range, float iso, float slack) {
    precise float below = iso + slack;
    precise float above = iso - slack;
    return range_holds_bounds(range, below, above);
}
