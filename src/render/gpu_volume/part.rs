//! The parts of a split volume for sort-last rendering: a volume cut into parts (a k-d
//! split along whole bricks), each part uploaded on its own (its bricks and one layer of
//! neighbour bricks for the samples its normals reach, nothing else) and ray cast for the
//! whole camera; the parts' frames are composited by crate::render::sort_last.
//!
//! Every part renders in the whole volume's index space (its rays, cells and samples are
//! the whole volume's, bricks.rs), walks only the cells it owns, and draws a cap only
//! where the whole volume has one in its cells. So each opaque hit is found by the part
//! that owns its cell, with the whole volume's arithmetic, and the nearest hit over the
//! parts is the whole volume's hit, byte for byte (against one image, or bricks, filtered
//! in software: the parts' bricks always are). Transparent crossings are each found by
//! one part too, and the parts' premultiplied colours composite in view order.

use crate::error::{Error, Result};
use crate::render::camera::Camera;
use crate::render::gpu_volume::bricks::BrickLayout;
use crate::render::world::VolumeFrame;
use crate::volume::Volume;

/// The cells one part of a split volume owns, `[lo, hi)` per axis, in bricks of
/// `brick_cells` cells per edge (its faces are brick faces or the volume's).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct VolumePart {
    /// First owned cell along x, y and z.
    pub lo: [u32; 3],
    /// One past the last owned cell.
    pub hi: [u32; 3],
    /// Cells per brick edge of the part's storage (a power of two, at least 4).
    pub brick_cells: u32,
}

impl VolumePart {
    /// A k-d split of a volume of `dims` samples into `parts` boxes of whole bricks of
    /// `brick_cells`: the longest side (in bricks) is cut in proportion to the parts on
    /// each side, recursively. Part order is the split's (row-major neither guaranteed nor
    /// needed: compositing takes the nearest hit).
    pub fn split(dims: [u32; 3], parts: usize, brick_cells: u32) -> Result<Vec<Self>> {
        crate::render::gpu_volume::bricks::check_brick_cells(brick_cells)?;
        if dims.iter().any(|&d| d < 2) || parts == 0 {
            return Err(invalid(format!(
                "cannot split {dims:?} samples into {parts} parts"
            )));
        }
        let cells = dims.map(|d| d - 1);
        let grid = cells.map(|c| c.div_ceil(brick_cells));
        let bricks = grid.iter().map(|&g| g as usize).product::<usize>();
        if parts > bricks {
            return Err(invalid(format!(
                "{parts} parts of a volume of {bricks} bricks of {brick_cells} cells: at most one part per brick"
            )));
        }
        let mut boxes = Vec::with_capacity(parts);
        split_bricks([[0; 3], grid], parts, &mut boxes);
        Ok(boxes
            .into_iter()
            .map(|[lo, hi]| Self {
                lo: lo.map(|b| b * brick_cells),
                hi: [0, 1, 2].map(|a| (hi[a] * brick_cells).min(cells[a])),
                brick_cells,
            })
            .collect())
    }

    /// Checks the part against a volume of `dims` samples: inside it, not empty, its
    /// faces on brick faces.
    pub fn validate(&self, dims: [u32; 3]) -> Result<()> {
        crate::render::gpu_volume::bricks::check_brick_cells(self.brick_cells)?;
        let cells = dims.map(|d| d.saturating_sub(1));
        for a in 0..3 {
            let (lo, hi) = (self.lo[a], self.hi[a]);
            let on_face = |c: u32| c % self.brick_cells == 0 || c == cells[a];
            if lo >= hi || hi > cells[a] || !on_face(lo) || !on_face(hi) {
                return Err(invalid(format!(
                    "part cells {:?}..{:?} of a volume of {cells:?} cells: each axis must be a non-empty range of whole {}-cell bricks",
                    self.lo, self.hi, self.brick_cells
                )));
            }
        }
        Ok(())
    }

    /// The kernels' owned cells, first and last (inclusive).
    pub(crate) fn cell_range(&self) -> [[u32; 3]; 2] {
        [self.lo, self.hi.map(|h| h - 1)]
    }

    /// The cells a volume of `dims` samples renders, first and last (inclusive): `part`'s
    /// own, else all of them.
    pub(crate) fn owned_cells(part: Option<Self>, dims: [u32; 3]) -> [[u32; 3]; 2] {
        part.map_or([[0; 3], dims.map(|d| d - 2)], |p| p.cell_range())
    }

    /// Which bricks of `layout` the part stores: its own and those next to them (the
    /// samples its normals and cap values reach across its faces; a brick is at least 4
    /// cells, and central differences reach 2 normal steps).
    pub(crate) fn present_bricks(&self, layout: &BrickLayout) -> Vec<bool> {
        let size = layout.brick_cells;
        let lo = [0, 1, 2].map(|a| (self.lo[a] / size[a]).saturating_sub(1));
        let hi = [0, 1, 2].map(|a| ((self.hi[a] - 1) / size[a] + 1).min(layout.grid[a] - 1));
        (0..layout.count())
            .map(|i| {
                let origin = layout.brick(i).origin;
                (0..3).all(|a| {
                    let b = origin[a] / size[a];
                    (lo[a]..=hi[a]).contains(&b)
                })
            })
            .collect()
    }
}

/// Splits `[lo, hi)` (in bricks) into `parts` boxes.
fn split_bricks(b: [[u32; 3]; 2], parts: usize, out: &mut Vec<[[u32; 3]; 2]>) {
    if parts == 1 {
        out.push(b);
        return;
    }
    let (first, second, left) = cut(b, parts);
    split_bricks(first, left, out);
    split_bricks(second, parts - left, out);
}

/// How `split_bricks` cuts box `b` (in bricks) of `parts` parts: the two halves and the
/// parts the first gets.
fn cut(b: [[u32; 3]; 2], parts: usize) -> ([[u32; 3]; 2], [[u32; 3]; 2], usize) {
    let [lo, hi] = b;
    // Ties cut z before y before x: a part of whole slices, or of whole rows, is a few
    // contiguous ranges of a file (bricks.rs reads only the rows its bricks hold).
    let axis = (0..3).max_by_key(|&a| (hi[a] - lo[a], a)).unwrap_or(0);
    let len = hi[axis] - lo[axis];
    // In proportion to the parts; then each side gets no more parts than it has bricks
    // (the total was checked, so some count between the two bounds fits both sides).
    let cut = (u64::from(len) * (parts / 2) as u64 / parts as u64) as u32;
    let cut = cut.clamp(1, len - 1);
    let across: usize = (0..3)
        .filter(|&a| a != axis)
        .map(|a| (hi[a] - lo[a]) as usize)
        .product();
    let left = (parts / 2)
        .min(cut as usize * across)
        .max(parts.saturating_sub((len - cut) as usize * across));
    let mut first = b;
    first[1][axis] = lo[axis] + cut;
    let mut second = b;
    second[0][axis] = lo[axis] + cut;
    (first, second, left)
}

/// The parts of `VolumePart::split(dims, parts, brick_cells)` front to back as seen
/// from `eye` (index position in the volume's kernel frame, [`eye_index`]): at each cut
/// of the k-d split the side holding the eye comes first, so a part can only be hidden
/// by parts before it. Transparent frames composite in this order
/// ([`composite_in_view_order`](crate::render::sort_last::composite_in_view_order)).
pub fn view_order(
    dims: [u32; 3],
    parts: usize,
    brick_cells: u32,
    eye: [f64; 3],
) -> Result<Vec<usize>> {
    VolumePart::split(dims, parts, brick_cells)?;
    let grid = dims.map(|d| (d - 1).div_ceil(brick_cells));
    let mut order = Vec::with_capacity(parts);
    view_order_of([[0; 3], grid], parts, 0, brick_cells, eye, &mut order);
    Ok(order)
}

fn view_order_of(
    b: [[u32; 3]; 2],
    parts: usize,
    first_index: usize,
    brick_cells: u32,
    eye: [f64; 3],
    out: &mut Vec<usize>,
) {
    if parts == 1 {
        out.push(first_index);
        return;
    }
    let (first, second, left) = cut(b, parts);
    let axis = (0..3).find(|&a| first[1][a] != b[1][a]).unwrap_or(0);
    let plane = f64::from(first[1][axis] * brick_cells);
    let near_first = (first, left, first_index);
    let near_second = (second, parts - left, first_index + left);
    let (near, far) = if eye[axis] < plane {
        (near_first, near_second)
    } else {
        (near_second, near_first)
    };
    view_order_of(near.0, near.1, near.2, brick_cells, eye, out);
    view_order_of(far.0, far.1, far.2, brick_cells, eye, out);
}

/// The camera's eye as an index position in `volume`'s kernel frame (where parts are
/// defined: sample (i, j, k) at index (i, j, k), after any mirrored upload).
pub fn eye_index(volume: &Volume, camera: &Camera) -> Result<[f64; 3]> {
    let frame = VolumeFrame::new(volume)?;
    let p = frame.point_to_frame(camera.eye.as_dvec3());
    let spacing = volume.spacing.map(f64::from);
    Ok([p.x / spacing[0], p.y / spacing[1], p.z / spacing[2]])
}

fn invalid(why: String) -> Error {
    crate::error::invalid("volume part", why)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::gpu_volume::bricks::BrickSamples;

    #[test]
    fn a_split_covers_every_cell_once_along_brick_faces() {
        for (dims, parts, brick) in [
            ([257u32, 257, 257], 3usize, 32u32),
            ([41, 41, 41], 4, 8),
            ([100, 20, 9], 7, 4),
            ([9, 9, 9], 8, 4),
            ([13, 13, 5], 8, 4),
            ([97, 97, 33], 8, 32),
        ] {
            let split = VolumePart::split(dims, parts, brick).unwrap();
            assert_eq!(split.len(), parts);
            let cells = dims.map(|d| d - 1);
            let mut owner = vec![0u32; cells.iter().map(|&c| c as usize).product()];
            for p in &split {
                p.validate(dims).unwrap();
                for z in p.lo[2]..p.hi[2] {
                    for y in p.lo[1]..p.hi[1] {
                        for x in p.lo[0]..p.hi[0] {
                            owner[(x + cells[0] * (y + cells[1] * z)) as usize] += 1;
                        }
                    }
                }
            }
            assert!(owner.iter().all(|&n| n == 1), "{dims:?} into {parts}");
        }
        assert!(VolumePart::split([9, 9, 9], 9, 4).is_err());
        // Every count up to one part per brick, on small grids of uneven sides.
        for dims in [[13u32, 13, 5], [17, 9, 5], [9, 5, 21]] {
            let bricks: usize = dims.iter().map(|&d| (d - 1).div_ceil(4) as usize).product();
            for parts in 1..=bricks {
                let split = VolumePart::split(dims, parts, 4).unwrap();
                assert_eq!(split.len(), parts, "{dims:?} into {parts}");
                split.iter().for_each(|p| p.validate(dims).unwrap());
            }
        }
    }

    #[test]
    fn a_part_stores_its_bricks_and_their_neighbours() {
        let layout = BrickLayout::new([33, 17, 9], [8, 8, 8], BrickSamples::U8).unwrap();
        let part = VolumePart {
            lo: [8, 0, 0],
            hi: [16, 8, 8],
            brick_cells: 8,
        };
        let present = part.present_bricks(&layout);
        let stored: Vec<[u32; 3]> = (0..layout.count())
            .filter(|&i| present[i])
            .map(|i| layout.brick(i).origin)
            .collect();
        // x bricks 0..=2, y bricks 0..=1, z brick 0.
        assert_eq!(stored.len(), 6, "{stored:?}");
        assert!(stored.iter().all(|o| o[0] <= 16 && o[1] <= 8 && o[2] == 0));
    }
}
