//! The numbers the host and the kernels must agree on, written once: each kernel's
//! specialization-constant ids, the values of the enumerated constants (`METHOD_PARKER` …)
//! and the ray-cast kernel's descriptor bindings. The renderer uses them by name, and
//! build.rs writes the GLSL header `kernel_ids.glsl` from the same tables (kernels declare
//! `layout(constant_id = SPEC_<KERNEL>_<NAME>)` and `binding = RAYCAST_BINDING_<NAME>`).
//!
//!
//! Plain data with no dependencies: build.rs includes this file with `#[path]`.

/// A kernel's specialization constants: GLSL name and id.
pub(crate) struct SpecTable {
    /// The kernel, upper case, as the GLSL prefix (`SPEC_RAYCAST_METHOD`).
    pub kernel: &'static str,
    /// Each constant's name and id, ids dense from 0.
    pub constants: &'static [(&'static str, u32)],
}

/// Ids of glsl/raycast.comp's constants.
pub(crate) mod raycast {
    pub const METHOD: u32 = 0;
    pub const NORMALS: u32 = 1;
    pub const RANGE_TEST: u32 = 2;
    pub const SKIPPING: u32 = 3;
    pub const COUNTERS: u32 = 4;
    pub const SECANT_FINISH: u32 = 5;
    pub const WRITE_NORMALS: u32 = 6;
    pub const DISTANCE_CELLS: u32 = 7;
    pub const TILED: u32 = 8;
    pub const WORKGROUP_X: u32 = 9;
    pub const WORKGROUP_Y: u32 = 10;
    pub const COMPOSITE: u32 = 11;
    pub const WRITE_SURFACE_DEPTHS: u32 = 12;
    /// Rays stop at the host's per-pixel ray length (depth compositing, host_depth.rs).
    pub const RAY_LIMIT: u32 = 13;
    /// The one dispatched pixel's hit is written to the pick record (pick.rs).
    pub const PICK: u32 = 14;
    /// Samples between texels are the software trilinear interpolant of the cell's
    /// corners, not the sampler's (settings.rs `Filter`; always for bricked volumes).
    pub const SOFTWARE_FILTER: u32 = 15;
    /// The volume is one part of a split volume (parts.rs): rays walk only its cells.
    pub const PART: u32 = 16;
    /// The premultiplied target holds each pixel's colour premultiplied by its opacity,
    /// before the background.
    pub const WRITE_PREMULTIPLIED: u32 = 17;
    /// Without the per-cell map, cells take their host-computed distance to a candidate up
    /// to 2 beside the brick's word (src/render/skip/cell_masks.rs) instead of fetching
    /// corners.
    pub const NEAR_CELLS: u32 = 18;
}

/// Ids of glsl/ranges.comp's constants.
pub(crate) mod ranges {
    pub const PACKED16: u32 = 0;
    pub const CELL_LEVEL: u32 = 1;
}

/// Ids of glsl/distance.comp's constants.
pub(crate) mod distance {
    pub const PACKED16: u32 = 0;
    pub const CELL_RANGES: u32 = 1;
    pub const STAGE: u32 = 2;
}

/// Every kernel's table, for the generated header.
pub(crate) const TABLES: &[SpecTable] = &[
    SpecTable {
        kernel: "RAYCAST",
        constants: &[
            ("METHOD", raycast::METHOD),
            ("NORMALS", raycast::NORMALS),
            ("RANGE_TEST", raycast::RANGE_TEST),
            ("SKIPPING", raycast::SKIPPING),
            ("COUNTERS", raycast::COUNTERS),
            ("SECANT_FINISH", raycast::SECANT_FINISH),
            ("WRITE_NORMALS", raycast::WRITE_NORMALS),
            ("DISTANCE_CELLS", raycast::DISTANCE_CELLS),
            ("TILED", raycast::TILED),
            ("WORKGROUP_X", raycast::WORKGROUP_X),
            ("WORKGROUP_Y", raycast::WORKGROUP_Y),
            ("COMPOSITE", raycast::COMPOSITE),
            ("WRITE_SURFACE_DEPTHS", raycast::WRITE_SURFACE_DEPTHS),
            ("RAY_LIMIT", raycast::RAY_LIMIT),
            ("PICK", raycast::PICK),
            ("SOFTWARE_FILTER", raycast::SOFTWARE_FILTER),
            ("PART", raycast::PART),
            ("WRITE_PREMULTIPLIED", raycast::WRITE_PREMULTIPLIED),
            ("NEAR_CELLS", raycast::NEAR_CELLS),
        ],
    },
    SpecTable {
        kernel: "RANGES",
        constants: &[
            ("PACKED16", ranges::PACKED16),
            ("CELL_LEVEL", ranges::CELL_LEVEL),
        ],
    },
    SpecTable {
        kernel: "DISTANCE",
        constants: &[
            ("PACKED16", distance::PACKED16),
            ("CELL_RANGES", distance::CELL_RANGES),
            ("STAGE", distance::STAGE),
        ],
    },
];

/// The most surfaces one frame composites (the uniform block's arrays are this long).
pub const MAX_SURFACES: usize = 8;
/// The most clip planes a frame takes (besides the crop box's six faces).
pub const MAX_CLIP_PLANES: usize = 6;
/// The most faces the kernel cuts rays with: the planes and the crop box's faces.
pub const MAX_CLIP_FACES: usize = MAX_CLIP_PLANES + 6;

/// The iso value's slack per unit of its magnitude where the sampler rounds texels (unorm
/// formats): the definition {f >= iso} compares f - iso >= -slack (glsl/iso.glsl). Float
/// texels reach the kernel exactly and compare with no slack.
pub const ISO_SLACK_UNORM: f32 = 1.5e-7;

/// Float constants by GLSL name (written with a decimal point or exponent).
pub(crate) const FLOAT_VALUES: &[(&str, f32)] = &[("ISO_SLACK_UNORM", ISO_SLACK_UNORM)];

/// Values of the enumerated constants: `(GLSL name, value)`. `Method::constant` and the
/// other settings' conversions return these.
pub(crate) mod values {
    pub const METHOD_MIDPOINT: u32 = 0;
    pub const METHOD_NEUBAUER: u32 = 1;
    pub const METHOD_NEUBAUER_SOFT: u32 = 2;
    pub const METHOD_PARKER: u32 = 3;
    pub const NORMALS_CENTRAL2: u32 = 0;
    pub const NORMALS_CENTRAL4: u32 = 1;
    pub const NORMALS_GRADIENT: u32 = 2;
    pub const RANGE_CORNERS: u32 = 0;
    pub const RANGE_ENTRY_EXIT: u32 = 1;
    pub const PICK_MISS: u32 = 0;
    pub const PICK_SURFACE: u32 = 1;
    pub const PICK_CAP: u32 = 2;
    pub const BRICK_SAMPLES_UNORM16: u32 = 0;
    pub const BRICK_SAMPLES_F32: u32 = 1;
    pub const BRICK_SAMPLES_U8: u32 = 2;
}

/// The enumerated values by GLSL name.
pub(crate) const VALUES: &[(&str, u32)] = &[
    ("METHOD_MIDPOINT", values::METHOD_MIDPOINT),
    ("METHOD_NEUBAUER", values::METHOD_NEUBAUER),
    ("METHOD_NEUBAUER_SOFT", values::METHOD_NEUBAUER_SOFT),
    ("METHOD_PARKER", values::METHOD_PARKER),
    ("NORMALS_CENTRAL2", values::NORMALS_CENTRAL2),
    ("NORMALS_CENTRAL4", values::NORMALS_CENTRAL4),
    ("NORMALS_GRADIENT", values::NORMALS_GRADIENT),
    ("RANGE_CORNERS", values::RANGE_CORNERS),
    ("RANGE_ENTRY_EXIT", values::RANGE_ENTRY_EXIT),
    ("PICK_MISS", values::PICK_MISS),
    ("PICK_SURFACE", values::PICK_SURFACE),
    ("PICK_CAP", values::PICK_CAP),
    ("BRICK_SAMPLES_UNORM16", values::BRICK_SAMPLES_UNORM16),
    ("BRICK_SAMPLES_F32", values::BRICK_SAMPLES_F32),
    ("BRICK_SAMPLES_U8", values::BRICK_SAMPLES_U8),
    ("MAX_SURFACES", MAX_SURFACES as u32),
    ("DISTANCE_ISO_WORDS", 2 * MAX_SURFACES as u32),
    ("SURFACE_ISO_VECTORS", MAX_SURFACES as u32 / 4),
    ("MAX_CLIP_FACES", MAX_CLIP_FACES as u32),
];

/// The ray-cast kernel's descriptor set (set 0), by binding number.
pub(crate) mod raycast_binding {
    pub const PARAMS: u32 = 0;
    pub const VOLUME: u32 = 1;
    pub const COLOR: u32 = 2;
    pub const DEPTH: u32 = 3;
    pub const COUNTERS: u32 = 4;
    pub const CELL_DISTANCE: u32 = 5;
    pub const NORMAL: u32 = 6;
    pub const TILES: u32 = 7;
    pub const SKIP_BLOCKS: u32 = 8;
    pub const SURFACE_DEPTHS: u32 = 9;
    /// r32f: the host's ray length per pixel (read when `RAY_LIMIT`).
    pub const RAY_LIMIT: u32 = 10;
    /// The pick record (written when `PICK`).
    pub const PICK: u32 = 11;
    /// rgba32f: the colour premultiplied by its opacity, before the background (written
    /// when `WRITE_PREMULTIPLIED`).
    pub const PREMULTIPLIED: u32 = 12;
}

/// The ray-cast bindings by GLSL name.
pub(crate) const RAYCAST_BINDINGS: &[(&str, u32)] = &[
    ("PARAMS", raycast_binding::PARAMS),
    ("VOLUME", raycast_binding::VOLUME),
    ("COLOR", raycast_binding::COLOR),
    ("DEPTH", raycast_binding::DEPTH),
    ("COUNTERS", raycast_binding::COUNTERS),
    ("CELL_DISTANCE", raycast_binding::CELL_DISTANCE),
    ("NORMAL", raycast_binding::NORMAL),
    ("TILES", raycast_binding::TILES),
    ("SKIP_BLOCKS", raycast_binding::SKIP_BLOCKS),
    ("SURFACE_DEPTHS", raycast_binding::SURFACE_DEPTHS),
    ("RAY_LIMIT", raycast_binding::RAY_LIMIT),
    ("PICK", raycast_binding::PICK),
    ("PREMULTIPLIED", raycast_binding::PREMULTIPLIED),
];

/// The min/max kernel's set (glsl/ranges.comp), by binding number.
pub(crate) mod ranges_binding {
    pub const VOLUME: u32 = 0;
    pub const RANGES: u32 = 1;
}

/// The distance kernel's set (glsl/distance.comp), by binding number.
pub(crate) mod distance_binding {
    pub const VOLUME: u32 = 0;
    pub const RANGES: u32 = 1;
    pub const MACRO_DISTANCE: u32 = 2;
    pub const SOURCE: u32 = 3;
    pub const DESTINATION: u32 = 4;
}

/// The other kernels' bindings by GLSL name: `<KERNEL>_BINDING_<NAME>`.
pub(crate) const BINDINGS: &[(&str, &[(&str, u32)])] = &[
    (
        "RANGES",
        &[
            ("VOLUME", ranges_binding::VOLUME),
            ("RANGES", ranges_binding::RANGES),
        ],
    ),
    (
        "DISTANCE",
        &[
            ("VOLUME", distance_binding::VOLUME),
            ("RANGES", distance_binding::RANGES),
            ("MACRO_DISTANCE", distance_binding::MACRO_DISTANCE),
            ("SOURCE", distance_binding::SOURCE),
            ("DESTINATION", distance_binding::DESTINATION),
        ],
    ),
];

/// The GLSL header: one `#define` per id, value and binding.
#[allow(dead_code)] // used by build.rs and the crate's tests
pub(crate) fn glsl_header() -> String {
    let mut out =
        String::from("// Generated by build.rs from src/render/kernels/ids.rs: do not edit.\n");
    for table in TABLES {
        for (name, id) in table.constants {
            out += &format!("#define SPEC_{}_{} {}\n", table.kernel, name, id);
        }
    }
    for (name, value) in VALUES {
        out += &format!("#define {name} {value}\n");
    }
    for (name, value) in FLOAT_VALUES {
        out += &format!("#define {name} {value:?}\n");
    }
    for (name, binding) in RAYCAST_BINDINGS {
        out += &format!("#define RAYCAST_BINDING_{name} {binding}\n");
    }
    for (kernel, bindings) in BINDINGS {
        for (name, binding) in *bindings {
            out += &format!("#define {kernel}_BINDING_{name} {binding}\n");
        }
    }
    out
}
