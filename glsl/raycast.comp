// Ray casting of the trilinear isosurface: one invocation per pixel (Hagan & Braley, Alg. 1).
#version 450
// variant bricked = BRICKED_VOLUME (build.rs also compiles raycast_bricked.spv, with it defined)
#ifdef BRICKED_VOLUME
#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require
#endif

#include "raycast_interface.glsl"
#include "df.glsl"
#include "distance_layout.glsl"
#include "ray.glsl"
#include "surface.glsl"
#include "sample.glsl"
#include "region.glsl"
#include "part.glsl"
#include "intersect.glsl"
#include "traversal.glsl"
#include "normals.glsl"
#include "shading.glsl"
#include "composite.glsl"

layout(local_size_x_id = SPEC_RAYCAST_WORKGROUP_X, local_size_y_id = SPEC_RAYCAST_WORKGROUP_Y, local_size_z = 1) in;

// The invocation's pixel within its workgroup's tile. Invocations run in SIMD groups of
// consecutive local indices (8 on lavapipe): map each group of 8 to a 4x2 block rather
// than a row of 8, so that its rays stay closer together and diverge less.
uvec2 local_pixel() {
    uvec2 size = gl_WorkGroupSize.xy;
    if (size.x % 4u != 0u || size.y % 2u != 0u) {
        return gl_LocalInvocationID.xy;
    }
    uint l = gl_LocalInvocationIndex;
    uint block = l >> 3u, blocks_per_row = size.x / 4u;
    return uvec2(4u * (block % blocks_per_row) + (l & 3u), 2u * (block / blocks_per_row) + ((l >> 2u) & 1u));
}

void main() {
    // Where the ray's walk may begin (a tiled dispatch's block says how far on).
    float t_start = 0.0;
    // Only the rectangle the volume's box projects to is dispatched; the rest was cleared.
    uvec2 pixel = gl_WorkGroupID.xy * gl_WorkGroupSize.xy + local_pixel() + P.rect_lo;
    // (A tiled dispatch lists 4x2 blocks; its workgroup size is a multiple of 4x2.)
    if (TILED) {
        // Each SIMD group of 8 traces one listed 4x2 block (the unit of culling).
        uint groups_per_workgroup = (gl_WorkGroupSize.x * gl_WorkGroupSize.y) / 8u;
        uint workgroup = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
        uint index = workgroup * groups_per_workgroup + (gl_LocalInvocationIndex >> 3u);
        if (index >= P.tile_count) {
            return;
        }
        uint packed = TL.tile[2 * index];
        t_start = uintBitsToFloat(TL.tile[2 * index + 1]);
        uint l = gl_LocalInvocationIndex;
        pixel = uvec2(packed & 0xffffu, packed >> 16u) * uvec2(4u, 2u) + uvec2(l & 3u, (l >> 2u) & 1u);
    }
    if (pixel.x >= P.rect_hi.x || pixel.y >= P.rect_hi.y) {
        return;
    }
    Ray r = camera_ray(pixel);
    Stats st = Stats(0u, 0u, 0u, 0u);
    vec4 color = P.background;
    vec4 premultiplied = vec4(0.0);
    float depth = INF;
    vec3 g = vec3(0.0);
    bool hit = false;
    int hit_surface = 0;
    int hit_face = -2;  // as composite.glsl's first_face
    // Depth compositing: the ray ends at the host's geometry.
    float t_limit = RAY_LIMIT ? imageLoad(ray_limit, ivec2(pixel)).r : INF;
    if (COMPOSITE) {
        composite_ray(r, pixel, t_limit, color, premultiplied, depth, g, hit_surface, hit_face, st);
        hit = depth < INF;
    } else {
        Bracket br;
        bool found = false;
        // A ray entering the volume at or above the iso value hits its box there (ray.glsl).
        bool cap = false;
        float t_cap = INF;
        vec3 g_cap = vec3(0.0);
        if (all(greaterThanEqual(P.dims, ivec3(2)))) {
            Entry e = volume_entry(r);
            bool entered_inside = false;
            if (PART) {
                // The whole volume's cap is the part's whose cell the whole walk is in
                // there (elsewhere its samples may not be stored); a ray entering the part
                // later inside the object crossed into it in an earlier part, which has
                // that hit.
                bool entry_here = part_owns(whole_walk_cell(r, e.t, false));
                cap = entry_here && starts_inside(r, e, t_cap, g_cap);
                float f;
                entered_inside = !entry_here && part_entry_value(r, e, f)
                                 && f - iso_value() > part_margin(iso_value());
            } else {
                cap = starts_inside(r, e, t_cap, g_cap);
            }
            hit_face = cap ? e.clip_in : -2;
            // (A frame with clip faces and no caps takes the composite kernel, so a ray
            // here never starts inside uncapped.)
            vec2 span = ray_span(r, e, t_limit);
            if (!cap && !entered_inside && span.x <= span.y) {
                found = traverse(r, span.x, span.y, t_start, br, st);
            }
        }
        depth = cap ? t_cap : INF;
        g = cap ? g_cap : vec3(0.0);
        // Refinement and shading after the loop: all rays of a SIMD group that found a
        // bracket refine together instead of each at its own loop iteration.
        if (found) {
            float t = refine(r, br, st.samples);
            vec3 p = r.origin + r.dir * t;
            g = surface_gradient(r, p, br.cell, br.c);
            depth = t;
        }
        // Depth compositing: a hit behind the host's geometry (a cap, or the far end of
        // the last cell's bracket) is hidden by it.
        if (RAY_LIMIT && depth > t_limit) {
            found = false;
            cap = false;
            depth = INF;
        }
        hit = found || cap;
        if (hit) {
            color = vec4(phong(g, r.dir_world), 1.0);
            premultiplied = color;
        }
    }
    if (PICK) {
        PK.gradient = g;
        PK.t = hit ? depth : INF;
        PK.value = hit ? value_at(r.origin + r.dir * depth) : 0.0;
        PK.kind = !hit ? PICK_MISS : (hit_face == -2 ? PICK_SURFACE : PICK_CAP);
        PK.surface = hit_surface;
        PK.face = hit_face;
    }
    if (WRITE_PREMULTIPLIED) {
        imageStore(out_premultiplied, ivec2(pixel), premultiplied);
    }
    if (WRITE_NORMALS) {
        float len = length(g);
        imageStore(out_normal, ivec2(pixel), vec4(len > 0.0 ? g / len : vec3(0.0), 0.0));
    }
    imageStore(out_color, ivec2(pixel), clamp(color, 0.0, 1.0));
    imageStore(out_depth, ivec2(pixel), vec4(depth));
    if (COUNTERS) {
        atomicAdd(C.rays, 1u);
        atomicAdd(C.cells_visited, st.cells_visited);
        atomicAdd(C.cells_tested, st.cells_tested);
        atomicAdd(C.samples, st.samples);
        atomicAdd(C.leaps, st.leaps);
        atomicAdd(C.hits, hit ? 1u : 0u);
    }
}
