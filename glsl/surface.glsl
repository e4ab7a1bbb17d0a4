// The frame's surfaces as the ray-cast kernel reads them (P): their iso values and
// slack, and the definition {f >= iso} (iso.glsl) surface by surface.

// The definition (iso.glsl) for the frame's first surface: "f >= iso" is
// f - iso >= -iso_slack(), the slack the volume's format needs (P.iso_slack_rel).
float iso_slack() {
    return iso_slack_of(iso_value(), P.iso_slack_rel);
}

bool at_or_above(float f_minus_iso) {
    return iso_at_or_above(f_minus_iso, iso_slack());
}

// Composite: surface i of the frame's list (lowest iso value first), its iso value and
// its slack, the same definition surface by surface.
int surface_count() {
    return int(P.surface_count);
}

float surface_iso(int i) {
    return P.surface_iso[i >> 2][i & 3];
}

float surface_slack(int i) {
    return iso_slack_of(surface_iso(i), P.iso_slack_rel);
}

// Whether value f lies in surface i's object.
bool inside_surface(float f, int i) {
    return iso_at_or_above(f - surface_iso(i), surface_slack(i));
}
