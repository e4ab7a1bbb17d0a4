// A part of a split volume (src/render/gpu_volume/part.rs): where a ray's walk in the
// part starts and which objects it is inside there.

// How far above an iso value a part's entry value must be to count as inside the object
// (rounding between the parts' evaluations of the same point is far smaller).
float part_margin(float iso) {
    return 1e-4 * max(abs(iso), 1e-2);
}

// A part (PART) whose cells the ray enters after the kept region's entry (which another
// part owns): the value where it enters the part's box, in `f`; false where the ray does
// not meet the part inside the kept region. Which surfaces the ray is inside of there is
// read from it, clearly inside only (`part_margin`): within the margin of an iso value
// the part traces on, and an earlier part finds the same crossing first, or none is there.
bool part_entry_value(Ray r, Entry e, out float f) {
    vec2 span = intersect_box(r, vec3(P.part_cell_lo), vec3(P.part_cell_hi + 1));
    float t = max(span.x, e.t);
    f = 0.0;
    if (t > min(span.y, e.t_far)) {
        return false;
    }
    f = value_at(r.origin + r.dir * t);
    return true;
}
