// Bindings, specialization constants and small helpers shared by the kernels.

// Intersection method (src/render/settings.rs: Method).
#define METHOD_MIDPOINT 0
#define METHOD_NEUBAUER 1
#define METHOD_NEUBAUER_SOFT 2
#define METHOD_PARKER 3
// Normal scheme (Normals).
#define NORMALS_CENTRAL2 0
#define NORMALS_CENTRAL4 1
#define NORMALS_GRADIENT 2
// Per-cell range test (RangeTest).
#define RANGE_CORNERS 0
#define RANGE_ENTRY_EXIT 1

layout(constant_id = 0) const int METHOD = METHOD_NEUBAUER;
layout(constant_id = 1) const int NORMALS = NORMALS_CENTRAL2;
layout(constant_id = 2) const int RANGE_TEST = RANGE_CORNERS;
layout(constant_id = 3) const bool SKIPPING = false;
layout(constant_id = 4) const bool COUNTERS = false;
layout(constant_id = 5) const bool SECANT_FINISH = false;
layout(constant_id = 6) const bool WRITE_NORMALS = false;
// Skipping has the per-cell distance map (false when it would exceed
// maxStorageBufferRange: cells then take their macrocell's bound, and cells inside active
// macrocells test their corners). Constant 7 is unused.
layout(constant_id = 8) const bool DISTANCE_CELLS = true;
// One workgroup per listed tile (tiles that see no active macrocell are not dispatched).
layout(constant_id = 9) const bool TILED = false;

// Mirrors `GpuParams` in src/render/params.rs (std140).
layout(std140, set = 0, binding = 0) uniform Params {
    vec4 eye;            // xyz: eye in world units
    vec4 cam_right;      // xyz: right * tan(fov/2) * aspect
    vec4 cam_up;         // xyz: up * tan(fov/2)
    vec4 cam_forward;    // xyz: unit view direction
    vec4 inv_spacing;    // xyz: 1 / voxel spacing; w: iso value in GPU units
    vec4 light_dir;      // xyz: unit direction towards the light; w > 0.5: headlight
    vec4 diffuse_color;  // rgb: diffuse colour; w: ambient factor
    vec4 specular;       // rgb: specular colour; w: shininess
    vec4 background;     // rgba for rays that miss
    ivec4 dims;          // xyz: samples per axis; w: bisections
    uvec4 image_size;    // x: width, y: height; zw: first pixel of the dispatched rectangle
    vec4 tuning;         // x: tolerance on |f - iso| (GPU units); y: normal step in voxels
    ivec4 macro_dims;    // xyz: macrocells per axis; w: cells per macrocell edge
    uvec4 rect_end;      // xy: one past the last pixel of the dispatched rectangle; z: tiles listed;
                         // w: words per octant section of the distance map (0: one section)
    vec4 box_lo;         // xyz: the traced box in voxel-index units: the whole volume, or with
    vec4 box_hi;         //      skipping the bounds of the macrocells that hold the iso value
    vec4 inv_dims;       // xyz: 1 / samples per axis; w: iso value in 16-bit units (iso * 65535)
} P;

layout(set = 0, binding = 1) uniform sampler3D volume_tex;
layout(set = 0, binding = 2, rgba8) uniform writeonly image2D out_color;
layout(set = 0, binding = 3, r32f) uniform writeonly image2D out_depth;

// Counters mode: per-frame totals for the performance note (src/render/counters.rs).
layout(std430, set = 0, binding = 4) buffer Counters {
    uint rays;
    uint cells_visited;
    uint cells_tested;   // cells whose range contains the iso value
    uint samples;        // volume samples (hardware or fetch) taken by the method
    uint leaps;          // traversal steps over more than one cell
    uint hits;
} C;

// Skipping: each cell's chessboard distance to the nearest candidate cell, one byte per
// cell, 4 cells per word along x, rows padded to whole words (distance.comp).
layout(std430, set = 0, binding = 5) readonly buffer Distance {
    uint word[];
} DIST;

// Unit gradient direction (world) at each hit, for accuracy measurements.
layout(set = 0, binding = 6, rgba32f) uniform writeonly image2D out_normal;

// Tiles of a tiled dispatch: x | y << 16, in workgroup units.
layout(std430, set = 0, binding = 7) readonly buffer Tiles {
    uint tile[];
} TL;

// Skipping: each macrocell's chessboard distance (macrocells) to the nearest macrocell
// whose range holds the iso value.
layout(std430, set = 0, binding = 8) readonly buffer MacroDistance {
    uint d[];
} MD;

const float INF = 1.0 / 0.0;

float iso_value() { return P.inv_spacing.w; }

// Hardware trilinear sample at a position in voxel-index coordinates
// (sample (i,j,k) sits at (i,j,k); texel centers are at +0.5 in texel space).
float sample_hw(vec3 p) {
    return textureLod(volume_tex, (p + 0.5) * P.inv_dims.xyz, 0.0).r;
}

float fetch(ivec3 c) {
    return texelFetch(volume_tex, c, 0).r;
}
