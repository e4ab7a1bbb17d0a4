//! The per-cell distance map computed on the host at a new iso value, from the brick
//! level's candidate bits (cell_masks.rs): the values glsl/distance.comp builds (a test
//! compares them byte for byte), ready for the first frame at the iso value instead of
//! after the GPU build's slices have run over tens to hundreds of frames.
//!
//! The same four stages: candidates 0, every other cell the cap R; the 1D transform
//! d(c) = min over r of max(|r|, d(c + r e)) along x, y and z (for an octant section
//! only the r of its signs), capped at R; cells of macrocells D ≥ 2 from an active one
//! the cap, and every cell of a macrocell D ≥ 1 away raised to (D − 1) S + 1. Along y and
//! z a stage is a min of maxima of whole rows, which the compiler vectorizes.

use super::map_layout::MapLayout;
use super::{MAX_DISTANCE, OCTANTS};

/// What the map is computed from, one iso value's.
pub(crate) struct HostMapInput<'a> {
    /// Per brick (x fastest) its candidate bits: cell (lx, ly, lz) at bit lx + S (ly + S lz).
    pub masks: &'a [u64],
    pub brick_dims: [u32; 3],
    /// Cells per brick edge S_b.
    pub brick_size: u32,
    pub cell_dims: [u32; 3],
    /// Per macrocell (x fastest) its chessboard distance to an active macrocell.
    pub macro_distance: &'a [u32],
    pub macro_dims: [u32; 3],
    /// Cells per macrocell edge S.
    pub macro_size: u32,
    /// The transforms' cap R.
    pub cap: u32,
    /// 1 (all directions) or `OCTANTS`.
    pub sections: u32,
}

/// The map's sections, one after another, each in `MapLayout` order (padding 255).
pub(crate) fn host_distance_map(input: &HostMapInput) -> Vec<u8> {
    let layout = MapLayout::new(input.cell_dims);
    let section_bytes = 4 * layout.section_words() as usize;
    let (candidates, candidate_rows) = candidate_grid(input);
    let mut out = vec![MAX_DISTANCE as u8; section_bytes * input.sections as usize];
    for (section, bytes) in out.chunks_exact_mut(section_bytes).enumerate() {
        // Octant k moves backwards along axis a when bit a of k is set: it reaches the
        // candidates on that side only.
        let side = |axis: usize| match (input.sections == OCTANTS, section & (1 << axis) != 0) {
            (false, _) => 0,
            (true, false) => 1,
            (true, true) => -1,
        };
        let grid = transform_x(&candidates, &candidate_rows, input, side(0));
        let (grid, close) = transform_rows(&grid, &candidate_rows, input, 1, side(1));
        let (mut grid, _) = transform_rows(&grid, &close, input, 2, side(2));
        finish(&mut grid, input);
        write_layout(&grid, &layout, input.cell_dims, bytes);
    }
    out
}

/// One flag per cell (x fastest), a candidate; and one per row of cells along x (y
/// fastest, then z), whether it holds one.
fn candidate_grid(input: &HostMapInput) -> (Vec<bool>, Vec<bool>) {
    let [cx, cy, cz] = input.cell_dims.map(|d| d as usize);
    let [bx, by, _] = input.brick_dims.map(|d| d as usize);
    let s = input.brick_size as usize;
    let mut grid = vec![false; cx * cy * cz];
    let mut rows = vec![false; cy * cz];
    for (brick, &mask) in input.masks.iter().enumerate().filter(|(_, &m)| m != 0) {
        let origin = [brick % bx, (brick / bx) % by, brick / (bx * by)].map(|b| b * s);
        for k in (0..s * s * s).filter(|&k| mask >> k & 1 == 1) {
            let c = [
                origin[0] + k % s,
                origin[1] + (k / s) % s,
                origin[2] + k / (s * s),
            ];
            if c[0] < cx && c[1] < cy && c[2] < cz {
                grid[c[0] + cx * (c[1] + cy * c[2])] = true;
                rows[c[1] + cy * c[2]] = true;
            }
        }
    }
    (grid, rows)
}

/// Stage 1: per row, the distance to the nearest candidate along x (on the section's
/// side), capped; rows without one are the cap throughout.
fn transform_x(candidates: &[bool], rows: &[bool], input: &HostMapInput, side: i32) -> Vec<u8> {
    let cx = input.cell_dims[0] as usize;
    let cap = input.cap as u8;
    let mut out = vec![cap; candidates.len()];
    let rows = out
        .chunks_exact_mut(cx)
        .zip(candidates.chunks_exact(cx))
        .zip(rows);
    for ((row, flags), _) in rows.filter(|(_, &has)| has) {
        // Candidates ahead (r ≥ 0): scan backwards; behind (r ≤ 0): forwards.
        if side >= 0 {
            let mut run = u32::from(cap);
            for x in (0..cx).rev() {
                run = if flags[x] {
                    0
                } else {
                    (run + 1).min(u32::from(cap))
                };
                row[x] = row[x].min(run as u8);
            }
        }
        if side <= 0 {
            let mut run = u32::from(cap);
            for x in 0..cx {
                run = if flags[x] {
                    0
                } else {
                    (run + 1).min(u32::from(cap))
                };
                row[x] = row[x].min(run as u8);
            }
        }
    }
    out
}

/// Stages 2 and 3: d(c) = min over 1 ≤ r < R of max(r, d(c ± r e_axis)) along y (axis 1)
/// or z (axis 2), row by row; outside the grid the cap. `close`: the rows of `grid` that
/// hold a value below the cap (every other row is the cap throughout); returns the
/// transformed grid and its rows that may (those within R of a close row).
fn transform_rows(
    grid: &[u8],
    close: &[bool],
    input: &HostMapInput,
    axis: usize,
    side: i32,
) -> (Vec<u8>, Vec<bool>) {
    let [cx, cy, cz] = input.cell_dims.map(|d| d as usize);
    let (n, stride) = if axis == 1 { (cy, 1) } else { (cz, cy) };
    let mut out = grid.to_vec();
    let mut close_out = vec![false; close.len()];
    let cap = input.cap as usize;
    for (start, row) in out.chunks_exact_mut(cx).enumerate() {
        let i = if axis == 1 { start % cy } else { start / cy };
        // Row start + k stride is the row k cells on along the axis.
        let reach = |r: usize| {
            let ahead = (side >= 0 && i + r < n).then(|| start + r * stride);
            let behind = (side <= 0 && i >= r).then(|| start - r * stride);
            [ahead, behind]
        };
        let near =
            close[start] || (1..cap).any(|r| reach(r).into_iter().flatten().any(|j| close[j]));
        if !near {
            continue;
        }
        close_out[start] = true;
        for r in 1..cap {
            for j in reach(r).into_iter().flatten().filter(|&j| close[j]) {
                let other = &grid[j * cx..][..cx];
                for (v, &o) in row.iter_mut().zip(other) {
                    *v = (*v).min(o.max(r as u8));
                }
            }
        }
    }
    (out, close_out)
}

/// The last stage's macrocell bounds: cells D ≥ 2 away the cap (no candidate within S ≥ R;
/// small volumes, whose cap exceeds S, compute them), and every cell D ≥ 1 away raised to
/// (D − 1) S + 1.
fn finish(grid: &mut [u8], input: &HostMapInput) {
    let far = if input.cap <= input.macro_size {
        2
    } else {
        u32::MAX
    };
    let [cx, cy, _] = input.cell_dims.map(|d| d as usize);
    let [mx, my, mz] = input.macro_dims.map(|d| d as usize);
    let s = input.macro_size as usize;
    for (start, row) in grid.chunks_exact_mut(cx).enumerate() {
        let (y, z) = (start % cy, start / cy);
        let macro_row = mx * ((y / s).min(my - 1) + my * (z / s).min(mz - 1));
        for (m, cells) in row.chunks_mut(s).enumerate() {
            let d = input.macro_distance[macro_row + m.min(mx - 1)];
            if d == 0 {
                continue;
            }
            let bound = ((d - 1) * input.macro_size + 1).min(MAX_DISTANCE);
            for v in cells {
                let value = if d >= far { input.cap } else { u32::from(*v) };
                *v = value.max(bound) as u8;
            }
        }
    }
}

/// One section's cells into `bytes` in the map's layout (a word's cells past the row's
/// end 255, as the GPU build writes them).
fn write_layout(grid: &[u8], layout: &MapLayout, [cx, cy, cz]: [u32; 3], bytes: &mut [u8]) {
    for z in 0..cz {
        for y in 0..cy {
            let row = &grid[(cx * (y + cy * z)) as usize..][..cx as usize];
            for (wx, cells) in row.chunks(4).enumerate() {
                let mut word = [MAX_DISTANCE as u8; 4];
                word[..cells.len()].copy_from_slice(cells);
                let at = 4 * layout.word_index(wx as u32, y, z);
                bytes[at..at + 4].copy_from_slice(&word);
            }
        }
    }
}
