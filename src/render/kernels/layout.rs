//! The kernels' uniform and push-constant blocks as `#[repr(C)]` Pod structs: one Rust field
//! per GLSL member, in order. Each vec3 is completed to 16 bytes by the scalar after it, as
//! std140 (uniforms) and std430 (push constants) place it, so `repr(C)` has no padding of
//! its own. The tests parse the GLSL declarations and compare every member's offset and
//! the block's size with these structs.

use bytemuck::{Pod, Zeroable};

use crate::render::kernels::ids::{MAX_CLIP_FACES, MAX_SURFACES};

/// glsl/raycast_interface.glsl `Params` (std140).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct RaycastParams {
    pub origin: [f32; 3],
    pub iso: f32,
    pub cam_corner: [f32; 3],
    pub tolerance: f32,
    pub cam_step_x: [f32; 3],
    pub normal_step: f32,
    pub cam_step_y: [f32; 3],
    pub bisections: i32,
    pub inv_spacing: [f32; 3],
    pub headlight: u32,
    pub light_dir: [f32; 3],
    pub ambient: f32,
    pub diffuse: [f32; 3],
    pub shininess: f32,
    pub specular: [f32; 3],
    pub macro_cells: i32,
    pub background: [f32; 4],
    pub dims: [i32; 3],
    pub tile_count: u32,
    pub macro_dims: [i32; 3],
    pub distance_section_words: u32,
    pub box_lo: [f32; 3],
    pub iso_slack_rel: f32,
    pub box_hi: [f32; 3],
    pub pad1: u32,
    pub inv_dims: [f32; 3],
    pub pad2: u32,
    pub image_size: [u32; 2],
    pub rect_lo: [u32; 2],
    pub rect_hi: [u32; 2],
    pub pad3: [u32; 2],
    pub origin_lo: [f32; 3],
    pub pad4: u32,
    pub cam_corner_lo: [f32; 3],
    pub pad5: u32,
    pub cam_step_x_lo: [f32; 3],
    pub pad6: u32,
    pub cam_step_y_lo: [f32; 3],
    pub pad7: u32,
    pub inv_spacing_lo: [f32; 3],
    pub pad8: u32,
    pub surface_rgba: [[f32; 4]; MAX_SURFACES],
    pub surface_iso: [[f32; 4]; MAX_SURFACES / 4],
    pub surface_count: u32,
    pub alpha_stop: f32,
    pub pad9: [u32; 2],
    pub clip: [[f32; 4]; MAX_CLIP_FACES],
    pub clip_count: u32,
    pub clip_caps: u32,
    pub pad10: [u32; 2],
    pub brick_table: [u32; 2],
    pub brick_shifts: u32,
    pub pad11: u32,
    pub part_cell_lo: [i32; 3],
    pub pad12: u32,
    pub part_cell_hi: [i32; 3],
    pub pad13: u32,
}

/// glsl/raycast_interface.glsl `Pick` (std430): the picked pixel's first hit.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct PickRecord {
    pub gradient: [f32; 3],
    pub t: f32,
    pub value: f32,
    pub kind: i32,
    pub surface: i32,
    pub face: i32,
}

/// glsl/ranges.comp `Push` (std430).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct RangesPush {
    pub dims: [i32; 3],
    pub first: i32,
    pub grid: [i32; 3],
    pub cells_per_entry: i32,
    pub brick_table: [u32; 2],
    pub brick_shifts: u32,
    pub pad: u32,
    pub part_cell_lo: [i32; 3],
    pub pad1: u32,
    pub part_cell_hi: [i32; 3],
    pub pad2: u32,
}

/// glsl/distance.comp `Push` (std430).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct DistancePush {
    pub cells: [i32; 3],
    pub words_per_row: i32,
    pub macro_dims: [i32; 3],
    pub macro_cells: i32,
    pub side: [i32; 3],
    pub source_base: i32,
    pub cap: i32,
    pub destination_base: i32,
    pub iso_count: i32,
    pub z_first: i32,
    pub iso_words: [f32; 2 * MAX_SURFACES],
}

/// glsl/host_depth.glsl `Push` (std430): the host-depth passes (host_depth.rs).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct HostDepthPush {
    pub world_from_clip0: [f32; 4],
    pub world_from_clip1: [f32; 4],
    pub world_from_clip2: [f32; 4],
    pub world_from_clip3: [f32; 4],
    pub clip_z_row: [f32; 4],
    pub clip_w_row: [f32; 4],
    pub eye: [f32; 3],
    pub cleared_depth: f32,
    pub size: [u32; 2],
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    /// (name, offset) of each member of the block that opens with `opening` in `source`,
    /// laid out by the std140/std430 rules for scalars and vectors (the two agree there),
    /// and the block's size.
    fn glsl_layout(source: &str, opening: &str) -> (Vec<(String, usize)>, usize) {
        let std140 = !opening.contains("Push");
        let start = source.find(opening).expect("block opening") + opening.len();
        let body = &source[start..start + source[start..].find('}').expect("block end")];
        let mut members = Vec::new();
        let mut offset = 0usize;
        for declaration in body
            .lines()
            .map(|line| line.split("//").next().unwrap_or(""))
            .flat_map(|line| line.split(';'))
            .map(str::trim)
            .filter(|d| !d.is_empty())
        {
            let mut words = declaration.split_whitespace();
            let (ty, declared) = (words.next().unwrap(), words.next().unwrap());
            // `name[N]`, N a literal or a generated constant: std140 strides every element
            // to 16 bytes, std430 packs scalars.
            let (name, count) = match declared.split_once('[') {
                Some((name, len)) => {
                    let len = len.trim_end_matches(']');
                    let len = len.parse().unwrap_or_else(|_| constant(len));
                    (name, Some(len))
                }
                None => (declared, None),
            };
            let components = match ty.chars().last().unwrap() {
                c @ '2'..='4' if ty.contains("vec") => c.to_digit(10).unwrap() as usize,
                _ => 1,
            };
            assert!(
                matches!(ty, "float" | "int" | "uint" | "bool") || ty.contains("vec"),
                "unexpected member type {ty}"
            );
            let align = match components {
                1 => 4,
                2 => 8,
                _ => 16,
            };
            let align = if count.is_some() && std140 { 16 } else { align };
            offset = offset.div_ceil(align) * align;
            members.push((name.to_string(), offset));
            offset += match count {
                Some(n) => n * (4 * components).div_ceil(align) * align,
                None => 4 * components,
            };
        }
        (members, offset)
    }

    /// A constant of the generated header (kernel_ids.rs), by name.
    fn constant(name: &str) -> usize {
        crate::render::kernels::ids::VALUES
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap_or_else(|| panic!("unknown array length {name}"))
            .1 as usize
    }

    macro_rules! rust_layout {
        ($ty:ty: $($field:ident),* $(,)?) => {
            vec![$((stringify!($field).to_string(), offset_of!($ty, $field))),*]
        };
    }

    fn check(glsl: &str, opening: &str, rust: Vec<(String, usize)>, rust_size: usize) {
        let (members, size) = glsl_layout(glsl, opening);
        assert_eq!(members, rust, "members and offsets of {opening}");
        // A uniform block's size rounds up to 16 bytes in std140; the structs have no tail.
        assert_eq!(size, rust_size, "size of {opening}");
    }

    #[test]
    fn raycast_params_match_the_glsl_block() {
        let glsl = include_str!("../../../glsl/raycast_interface.glsl");
        let rust = rust_layout!(RaycastParams: origin, iso, cam_corner, tolerance,
            cam_step_x, normal_step, cam_step_y, bisections, inv_spacing, headlight, light_dir, ambient,
            diffuse, shininess, specular, macro_cells, background, dims, tile_count, macro_dims,
            distance_section_words, box_lo, iso_slack_rel, box_hi, pad1, inv_dims, pad2, image_size,
            rect_lo, rect_hi, pad3, origin_lo, pad4, cam_corner_lo, pad5, cam_step_x_lo, pad6,
            cam_step_y_lo, pad7, inv_spacing_lo, pad8, surface_rgba, surface_iso, surface_count,
            alpha_stop, pad9, clip, clip_count, clip_caps, pad10, brick_table, brick_shifts, pad11,
            part_cell_lo, pad12, part_cell_hi, pad13);
        check(glsl, "uniform Params {", rust, size_of::<RaycastParams>());
        assert_eq!(size_of::<RaycastParams>() % 16, 0);
    }

    #[test]
    fn pick_record_matches_the_glsl_block() {
        let glsl = include_str!("../../../glsl/raycast_interface.glsl");
        let rust = rust_layout!(PickRecord: gradient, t, value, kind, surface, face);
        check(glsl, "buffer Pick {", rust, size_of::<PickRecord>());
    }

    #[test]
    fn ranges_push_matches_the_glsl_block() {
        let glsl = include_str!("../../../glsl/ranges.comp");
        let rust = rust_layout!(RangesPush: dims, first, grid, cells_per_entry,
            brick_table, brick_shifts, pad, part_cell_lo, pad1, part_cell_hi, pad2);
        check(glsl, "uniform Push {", rust, size_of::<RangesPush>());
    }

    #[test]
    fn distance_push_matches_the_glsl_block() {
        let glsl = include_str!("../../../glsl/distance.comp");
        let rust = rust_layout!(DistancePush: cells, words_per_row, macro_dims, macro_cells,
            side, source_base, cap, destination_base, iso_count, z_first, iso_words);
        check(glsl, "uniform Push {", rust, size_of::<DistancePush>());
        // Vulkan guarantees 128 bytes of push constants.
        assert!(size_of::<DistancePush>() <= 128);
    }

    #[test]
    fn host_depth_push_matches_the_glsl_block() {
        let glsl = include_str!("../../../glsl/host_depth.glsl");
        let rust = rust_layout!(HostDepthPush: world_from_clip0, world_from_clip1,
            world_from_clip2, world_from_clip3, clip_z_row, clip_w_row, eye, cleared_depth, size);
        check(glsl, "uniform Push {", rust, size_of::<HostDepthPush>());
    }

    /// The parser itself: a vec3 after a float moves to the next 16 bytes.
    #[test]
    fn layout_parser_aligns_vectors() {
        let (members, size) = glsl_layout(
            "uniform B { float a; vec3 b; uvec2 c; int d; }",
            "uniform B {",
        );
        let expected = [("a", 0), ("b", 16), ("c", 32), ("d", 40)];
        assert_eq!(members, expected.map(|(n, o)| (n.to_string(), o)).to_vec());
        assert_eq!(size, 44);
    }
}
