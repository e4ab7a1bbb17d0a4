// The ray-cast kernel's interface: specialization constants, bindings and the uniform
// block, plus the volume-sampling helpers every include uses. Ids, enumerated values and
// binding numbers come from kernel_ids.glsl, generated from src/render/kernels/ids.rs; the
// uniform block mirrors `RaycastParams` in src/render/kernels/layout.rs (a test compares them).

#include "kernel_ids.glsl"
#include "iso.glsl"

layout(constant_id = SPEC_RAYCAST_METHOD) const int METHOD = METHOD_NEUBAUER;
layout(constant_id = SPEC_RAYCAST_NORMALS) const int NORMALS = NORMALS_CENTRAL2;
layout(constant_id = SPEC_RAYCAST_RANGE_TEST) const int RANGE_TEST = RANGE_CORNERS;
layout(constant_id = SPEC_RAYCAST_SKIPPING) const bool SKIPPING = false;
layout(constant_id = SPEC_RAYCAST_COUNTERS) const bool COUNTERS = false;
layout(constant_id = SPEC_RAYCAST_SECANT_FINISH) const bool SECANT_FINISH = false;
layout(constant_id = SPEC_RAYCAST_WRITE_NORMALS) const bool WRITE_NORMALS = false;
// Skipping has the per-cell distance map (false when it would exceed
// maxStorageBufferRange: cells then take their macrocell's bound, and cells inside active
// macrocells test their corners).
layout(constant_id = SPEC_RAYCAST_DISTANCE_CELLS) const bool DISTANCE_CELLS = true;
// One SIMD group per listed 4x2 block (blocks that see no candidate are not dispatched).
layout(constant_id = SPEC_RAYCAST_TILED) const bool TILED = false;
// Several surfaces (or a transparent one): every crossing composited in ray order
// (composite.glsl). Off: the first hit on the one opaque surface of `iso`.
layout(constant_id = SPEC_RAYCAST_COMPOSITE) const bool COMPOSITE = false;
// Composite: also write each surface's first crossing (SD below).
layout(constant_id = SPEC_RAYCAST_WRITE_SURFACE_DEPTHS) const bool WRITE_SURFACE_DEPTHS = false;
// Depth compositing: each ray ends at the host's geometry (ray_limit, a world distance
// along the unit ray; +inf where the host drew nothing).
layout(constant_id = SPEC_RAYCAST_RAY_LIMIT) const bool RAY_LIMIT = false;
// Picking: the one dispatched pixel's hit is written to PK below.
layout(constant_id = SPEC_RAYCAST_PICK) const bool PICK = false;
// Filtered samples in software from the cell's corners (a bricked volume always is).
layout(constant_id = SPEC_RAYCAST_SOFTWARE_FILTER) const bool SOFTWARE_FILTER = false;
// The volume is one part of a split one (src/render/parts.rs): rays walk only the part's
// cells, and a cap or hit at the part's faces is drawn only where the whole volume has one.
layout(constant_id = SPEC_RAYCAST_PART) const bool PART = false;
// out_premultiplied holds the colour premultiplied by its opacity, before the background
// (what ordered compositing of a split volume's parts and compositing over a host's
// geometry take).
layout(constant_id = SPEC_RAYCAST_WRITE_PREMULTIPLIED) const bool WRITE_PREMULTIPLIED = false;
// Skipping without the per-cell map: the brick level comes with each brick's cells within
// distance 2 of a candidate (MD below), so cells near a surface leap as with the per-cell
// map and fetch no corners.
layout(constant_id = SPEC_RAYCAST_NEAR_CELLS) const bool NEAR_CELLS = false;
#ifdef BRICKED_VOLUME
#define FILTER_IN_SOFTWARE true
#else
#define FILTER_IN_SOFTWARE SOFTWARE_FILTER
#endif

// std140; every vec3 row is completed by a scalar of its own name.
layout(std140, set = 0, binding = RAYCAST_BINDING_PARAMS) uniform Params {
    // The camera as double-floats (value = hi + lo, each an f32; the lo parts follow
    // pad3): ray.glsl evaluates the rays from them in double-float arithmetic.
    vec3 origin;                 // eye in voxel-index units
    float iso;                   // iso value in GPU units
    vec3 cam_corner;             // forward - right + up: towards the image's top-left corner
    float tolerance;             // stop when |f - iso| is below this (GPU units)
    vec3 cam_step_x;             // 2 right / width: one pixel to the right
    float normal_step;           // finite-difference step in voxels
    vec3 cam_step_y;             // -2 up / height: one pixel down
    int bisections;              // refinement steps of Neubauer and Parker
    vec3 inv_spacing;            // 1 / voxel spacing
    uint headlight;              // 1: the light comes from the eye
    vec3 light_dir;              // unit direction towards the light (no headlight)
    float ambient;               // ambient factor
    vec3 diffuse;                // diffuse colour
    float shininess;             // Phong exponent
    vec3 specular;               // specular colour
    int macro_cells;             // cells per brick edge (the leap level without the per-cell map)
    vec4 background;             // rgba of rays that miss
    ivec3 dims;                  // samples per axis
    uint tile_count;             // blocks listed for a tiled dispatch
    ivec3 macro_dims;            // bricks per axis
    uint distance_section_words; // words per octant section of the distance map (0: one)
    vec3 box_lo;                 // the traced box in voxel-index units: the whole volume,
    float iso_slack_rel;         // the iso values' slack per unit (iso.glsl): 0 for float texels
    vec3 box_hi;                 // or with skipping the bounds of the active macrocells
    uint pad1;
    vec3 inv_dims;               // 1 / samples per axis
    uint pad2;
    uvec2 image_size;            // width, height
    uvec2 rect_lo;               // first pixel of the dispatched rectangle
    uvec2 rect_hi;               // one past its last pixel
    uvec2 pad3;
    vec3 origin_lo;
    uint pad4;
    vec3 cam_corner_lo;
    uint pad5;
    vec3 cam_step_x_lo;
    uint pad6;
    vec3 cam_step_y_lo;
    uint pad7;
    vec3 inv_spacing_lo;
    uint pad8;
    // Composite: the surfaces, lowest iso value first (src/render/surfaces.rs).
    vec4 surface_rgba[MAX_SURFACES];      // diffuse colour and opacity
    vec4 surface_iso[SURFACE_ISO_VECTORS]; // iso values in GPU units, four per vector
    uint surface_count;
    float alpha_stop;                     // stop once the accumulated opacity reaches it
    uvec2 pad9;
    // Clipping (src/render/clip.rs), in the kernel's world frame: face k keeps the points
    // x with dot(clip[k].xyz, x - eye) <= clip[k].w: its unit outward normal and the eye's
    // distance inside it (negative: the eye is cut away).
    vec4 clip[MAX_CLIP_FACES];
    uint clip_count;
    uint clip_caps;                       // 1: cut faces through an object are drawn
    uvec2 pad10;
    // A bricked volume (bricks.glsl): the device address of its brick table, and log2 of
    // the cells per brick edge, 5 bits per axis.
    uvec2 brick_table;
    uint brick_shifts;
    uint pad11;
    // A part of a split volume (PART, src/render/parts.rs): the cells it owns, first and
    // last (inclusive); the whole volume's cells otherwise.
    ivec3 part_cell_lo;
    uint pad12;
    ivec3 part_cell_hi;
    uint pad13;
} P;

// The volume's image (a bricked volume's samples are in its bricks instead, bricks.glsl).
layout(set = 0, binding = RAYCAST_BINDING_VOLUME) uniform sampler3D volume_tex;
layout(set = 0, binding = RAYCAST_BINDING_COLOR, rgba8) uniform writeonly image2D out_color;
layout(set = 0, binding = RAYCAST_BINDING_DEPTH, r32f) uniform writeonly image2D out_depth;

// Counters mode: per-frame totals for the performance note (`FrameCounters` in
// src/render/frame.rs).
layout(std430, set = 0, binding = RAYCAST_BINDING_COUNTERS) buffer Counters {
    uint rays;
    uint cells_visited;
    uint cells_tested;   // cells whose range contains the iso value
    uint samples;        // volume samples (hardware or fetch) taken by the method
    uint leaps;          // traversal steps over more than one cell
    uint hits;
} C;

// Skipping: each cell's chessboard distance to the nearest candidate cell, one byte per
// cell, 4 cells per word along x, words in blocks of 4^3 cells (distance.comp,
// distance_layout.glsl). Read as
// texels of a word view: llvmpipe gathers a texel fetch's lanes, where it loads a
// storage buffer's per-lane addresses one lane at a time through memory.
layout(set = 0, binding = RAYCAST_BINDING_CELL_DISTANCE) uniform usamplerBuffer distance_words;

// Unit gradient direction (world) at each hit, for accuracy measurements.
layout(set = 0, binding = RAYCAST_BINDING_NORMAL, rgba32f) uniform writeonly image2D out_normal;
layout(set = 0, binding = RAYCAST_BINDING_PREMULTIPLIED, rgba32f) uniform writeonly image2D out_premultiplied;

// Blocks of a tiled dispatch, two words each: x | y << 16 in 4x2-pixel units, and the bits
// of the distance where the block's rays start walking (no candidate is nearer: the
// nearest box that marked the block, src/render/frame/cull.rs).
layout(std430, set = 0, binding = RAYCAST_BINDING_TILES) readonly buffer Tiles {
    uint tile[];
} TL;

// Skipping without the per-cell map: per brick of the brick level, host-computed per set
// of iso values, eight words: its chessboard distance (bricks) to the nearest active
// brick with face flags (src/render/skip/bricks.rs), then with NEAR_CELLS each cell's
// chessboard distance to a candidate, 0, 1, 2 or (at least) 3 (cell_masks.rs), 2 bits a
// cell: cell k = lx + S (ly + S lz) at bits 2 (k % 16) of word 1 + k / 16.
// (A word view, as the distance map's.)
layout(set = 0, binding = RAYCAST_BINDING_SKIP_BLOCKS) uniform usamplerBuffer skip_block_words;

// Composite with WRITE_SURFACE_DEPTHS: per pixel (row-major), 2 * MAX_SURFACES floats:
// each surface's first crossing in the kernel's order (+inf, filled by the host, where
// none), then how many of its crossings the composite used.
layout(std430, set = 0, binding = RAYCAST_BINDING_SURFACE_DEPTHS) writeonly buffer SurfaceDepths {
    float depth[];
} SD;
// Depth compositing: the world distance along each pixel's unit ray to the host's nearest
// geometry (+inf: none), written by host_depth.comp from the host's depth buffer.
layout(set = 0, binding = RAYCAST_BINDING_RAY_LIMIT, r32f) uniform readonly image2D ray_limit;

// Picking: what the dispatched pixel's ray hit first. Mirrors `PickRecord` in
// src/render/kernels/layout.rs (a test compares them).
layout(std430, set = 0, binding = RAYCAST_BINDING_PICK) writeonly buffer Pick {
    vec3 gradient;  // the normal's gradient direction (into the object), kernel frame
    float t;        // world distance along the unit ray (+inf: a miss)
    float value;    // the interpolated value at the hit, GPU units
    int kind;       // PICK_MISS, PICK_SURFACE or PICK_CAP
    int surface;    // the surface, in the kernel's order
    int face;       // a cap's face: -1 the volume's box (or the eye), k clip face k
} PK;

const float INF = 1.0 / 0.0;

float iso_value() { return P.iso; }

#ifdef BRICKED_VOLUME
#define BRICK_DIMS P.dims
#define BRICK_TABLE P.brick_table
#define BRICK_SHIFTS P.brick_shifts
#include "bricks.glsl"
#endif

float fetch(ivec3 c) {
#ifdef BRICKED_VOLUME
    return brick_fetch(brick_of_cell(min(c, P.dims - 2)), c);
#else
    return texelFetch(volume_tex, c, 0).r;
#endif
}

// The 8 corner samples of a cell. Corner index: bit 0 = +x, bit 1 = +y, bit 2 = +z.
void fetch_corners(ivec3 cell, out float c[8]) {
#ifdef BRICKED_VOLUME
    brick_corners(cell, c);
#else
    for (int k = 0; k < 8; ++k) {
        c[k] = fetch(cell + ivec3(k & 1, (k >> 1) & 1, (k >> 2) & 1));
    }
#endif
}

// Software trilinear from the 8 corners; u is the cell-local position in [0,1]^3.
float trilinear(float c[8], vec3 u) {
    float x00 = mix(c[0], c[1], u.x);
    float x10 = mix(c[2], c[3], u.x);
    float x01 = mix(c[4], c[5], u.x);
    float x11 = mix(c[6], c[7], u.x);
    return mix(mix(x00, x10, u.y), mix(x01, x11, u.y), u.z);
}

// The trilinear interpolant at index position p (clamped into the volume, as the
// image's clamp-to-edge sampler does), from the corners of the cell holding p. The same
// function of the same samples in a bricked volume and one image: bytes agree.
float software_sample(vec3 p) {
    vec3 hi = vec3(P.dims - 1);
    p = clamp(p, vec3(0.0), hi);
    ivec3 cell = min(ivec3(p), P.dims - 2);
    float c[8];
    fetch_corners(cell, c);
    return trilinear(c, p - vec3(cell));
}

// The volume's value at a position in voxel-index coordinates, filtered: the sampler's
// trilinear filter (sample (i,j,k) sits at (i,j,k); texel centers are at +0.5 in texel
// space), or software_sample.
float sample_filtered(vec3 p) {
#ifdef BRICKED_VOLUME
    return software_sample(p);
#else
    if (SOFTWARE_FILTER) {
        return software_sample(p);
    }
    return textureLod(volume_tex, (p + 0.5) * P.inv_dims, 0.0).r;
#endif
}
