//! The brick level's near distances (glsl/traversal.glsl without the per-cell map): the
//! per-cell min/max ranges, read back once at upload (gpu_volume.rs) and kept on the host
//! brick by brick; at each new iso value one candidate bit per cell of each active brick
//! (the per-cell distance build's range test), and from those each cell's chessboard
//! distance to a candidate up to 2, by 64-bit dilations across brick faces.

use rayon::prelude::*;

use super::range::GpuIsos;

/// The per-cell level regrouped by brick: each brick's S³ entries, x fastest, those past
/// the grid empty (they hold no iso value).
pub(crate) struct BrickCellRanges {
    words: Vec<u32>,
    /// Cells per brick edge (2 or 4: a brick's bits fit two words).
    size: usize,
    /// Packed 16-bit entries (one word), else two float words.
    packed16: bool,
}

impl BrickCellRanges {
    /// Regroups the per-cell level `words` (the cells' entries, x fastest, as the kernels
    /// store them) of a grid of `cells` by bricks of `size` cells.
    pub fn new(
        words: &[u32],
        (cells, packed16): ([u32; 3], bool),
        (brick_dims, size): ([u32; 3], u32),
    ) -> Self {
        let per_entry = if packed16 { 1 } else { 2 };
        let empty: &[u32] = if packed16 {
            &[0xffff]
        } else {
            &[f32::INFINITY.to_bits(), f32::NEG_INFINITY.to_bits()]
        };
        let [cx, cy, cz] = cells.map(|c| c as usize);
        let s = size as usize;
        let bricks = brick_dims.iter().map(|&b| b as usize).product::<usize>();
        let mut out = Vec::with_capacity(bricks * s * s * s * per_entry);
        // Row by row of each brick: whole runs of entries copied, the grid's end padded.
        for bz in 0..brick_dims[2] as usize {
            for by in 0..brick_dims[1] as usize {
                for bx in 0..brick_dims[0] as usize {
                    let x0 = bx * s;
                    let n = s.min(cx - x0);
                    for lz in 0..s {
                        for ly in 0..s {
                            let (y, z) = (by * s + ly, bz * s + lz);
                            let run = if y < cy && z < cz { n } else { 0 };
                            if run > 0 {
                                let i = (x0 + cx * (y + cy * z)) * per_entry;
                                out.extend_from_slice(&words[i..i + run * per_entry]);
                            }
                            for _ in run..s {
                                out.extend_from_slice(empty);
                            }
                        }
                    }
                }
            }
        }
        Self {
            words: out,
            size: s,
            packed16,
        }
    }

    /// Each brick's candidate bits for `iso` (bit lx + S (ly + S lz) of the cell at
    /// (lx, ly, lz) in it); inactive bricks (`bricks`) have none.
    pub fn masks(&self, bricks: &[bool], iso: &GpuIsos) -> Vec<u64> {
        let per_entry = if self.packed16 { 1 } else { 2 };
        let stride = self.size.pow(3) * per_entry;
        // (The active bricks' cells are thousands of range tests: on every core.)
        bricks
            .par_iter()
            .zip(self.words.par_chunks_exact(stride))
            .map(|(&active, cells)| {
                let mut mask = 0u64;
                if active {
                    for (k, entry) in cells.chunks_exact(per_entry).enumerate() {
                        let holds = if self.packed16 {
                            iso.in_packed_range(entry[0])
                        } else {
                            iso.in_float_range(f32::from_bits(entry[0]), f32::from_bits(entry[1]))
                        };
                        mask |= u64::from(holds) << k;
                    }
                }
                mask
            })
            .collect()
    }

    /// Cells per brick edge.
    pub fn brick_size(&self) -> u32 {
        self.size as u32
    }
}

/// Each brick's cells' chessboard distances to a candidate up to 2, packed as the
/// traversal reads them: 2 bits a cell (0, 1, 2 or at least 3), cell k at bits 2 (k % 16)
/// of word k / 16; `masks` are the candidate bits.
pub(crate) fn near_distances(masks: &[u64], brick_dims: [u32; 3], size: u32) -> Vec<[u32; 4]> {
    near_planes(masks, brick_dims, size)
        .into_iter()
        .map(near_distance_words)
        .collect()
}

/// The cells within chessboard distance 0, 1 and 2 of a candidate, per brick (bits as in
/// `masks`, which is distance 0): the candidate bits dilated by the 3 × 3 × 3 cube, one
/// axis at a time, across brick faces, over a grid of `brick_dims` bricks of `size` cells.
/// (A bit past the grid's edge is a cell at that distance too; no walk visits it.)
fn near_planes(masks: &[u64], brick_dims: [u32; 3], size: u32) -> Vec<[u64; 3]> {
    let s = size as usize;
    let bits = s * s * s;
    let full = if bits == 64 {
        u64::MAX
    } else {
        (1u64 << bits) - 1
    };
    // Per axis: the shift of one cell, and the bits of the brick's first and last layer.
    let layer = |axis: usize, at: usize| -> u64 {
        (0..bits)
            .filter(|&k| (k / s.pow(axis as u32)) % s == at)
            .fold(0, |m, k| m | 1 << k)
    };
    let [nx, ny, nz] = brick_dims.map(|d| d as usize);
    let dims = [nx, ny, nz];
    let strides = [1, nx, nx * ny];
    let dilate = |from: &[u64]| -> Vec<u64> {
        let mut cur = from.to_vec();
        let mut next = vec![0u64; cur.len()];
        for axis in 0..3 {
            let step = s.pow(axis as u32);
            let far = (s - 1) * step;
            let (first, last) = (layer(axis, 0), layer(axis, s - 1));
            let stride = strides[axis];
            // Bricks in memory order (whole rows along x: the neighbours along y and z are
            // rows too), each with its neighbours before and after along the axis.
            for z in 0..nz {
                for y in 0..ny {
                    let row = nx * (y + ny * z);
                    for x in 0..nx {
                        let i = row + x;
                        let c = [x, y, z][axis];
                        let m = cur[i];
                        let mut out = m | ((m << step) & !first) | ((m >> step) & !last);
                        if c > 0 {
                            out |= (cur[i - stride] & last) >> far;
                        }
                        if c + 1 < dims[axis] {
                            out |= (cur[i + stride] & first) << far;
                        }
                        next[i] = out & full;
                    }
                }
            }
            std::mem::swap(&mut cur, &mut next);
        }
        cur
    };
    let one = dilate(masks);
    let two = dilate(&one);
    masks
        .iter()
        .zip(one)
        .zip(two)
        .map(|((&m, a), b)| [m, a, b])
        .collect()
}

/// A brick's cells' distances to a candidate from its planes of cells within distance 0,
/// 1 and 2 (each within the next): 0, 1, 2 or 3 (at least), 2 bits a cell, 16 cells a
/// word. The distance is how many planes miss the cell: its low bit is the parity of the
/// three misses and its high bit the middle one (missing plane 1 implies missing plane 0).
fn near_distance_words([p0, p1, p2]: [u64; 3]) -> [u32; 4] {
    let low = !p0 ^ !p1 ^ !p2;
    let high = !p1;
    // The 16 bits of x at the even bit positions of a word.
    let spread = |x: u64| -> u32 {
        let mut v = (x & 0xffff) as u32;
        v = (v | v << 8) & 0x00ff_00ff;
        v = (v | v << 4) & 0x0f0f_0f0f;
        v = (v | v << 2) & 0x3333_3333;
        (v | v << 1) & 0x5555_5555
    };
    [0, 1, 2, 3].map(|w| spread(low >> (16 * w)) | spread(high >> (16 * w)) << 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::{GpuEncoding, VoxelType};

    /// The planes hold exactly the cells within distance 0, 1 and 2 of a candidate, for
    /// random candidates on uneven grids of 2- and 4-cell bricks.
    #[test]
    fn near_planes_are_the_chessboard_distances() {
        use crate::render::skip::oracle::chessboard_distances;
        let mut state = 99u32;
        for (size, cells) in [(4u32, [9u32, 7, 6]), (2, [5, 8, 3]), (4, [4, 4, 4])] {
            let brick_dims = cells.map(|c| c.div_ceil(size));
            let count = (cells[0] * cells[1] * cells[2]) as usize;
            let candidate: Vec<bool> = (0..count)
                .map(|_| {
                    state = state.wrapping_mul(1664525).wrapping_add(1013904223);
                    state >> 28 == 0
                })
                .collect();
            let mut masks = vec![0u64; brick_dims.iter().product::<u32>() as usize];
            let brick_of = |x: u32, y: u32, z: u32| {
                let b = [x / size, y / size, z / size];
                let k = x % size + size * (y % size + size * (z % size));
                (
                    (b[0] + brick_dims[0] * (b[1] + brick_dims[1] * b[2])) as usize,
                    k,
                )
            };
            for i in 0..count as u32 {
                let (x, y, z) = (
                    i % cells[0],
                    (i / cells[0]) % cells[1],
                    i / (cells[0] * cells[1]),
                );
                if candidate[i as usize] {
                    let (b, k) = brick_of(x, y, z);
                    masks[b] |= 1 << k;
                }
            }
            let planes = near_planes(&masks, brick_dims, size);
            let distance = chessboard_distances(&candidate, cells);
            for i in 0..count as u32 {
                let (x, y, z) = (
                    i % cells[0],
                    (i / cells[0]) % cells[1],
                    i / (cells[0] * cells[1]),
                );
                let (b, k) = brick_of(x, y, z);
                for (j, plane) in planes[b].iter().enumerate() {
                    let within = plane >> k & 1 == 1;
                    assert_eq!(
                        within,
                        distance[i as usize] <= j as u32,
                        "size {size} cell {i} plane {j}"
                    );
                }
            }
        }
    }

    /// Each cell's 2 bits are how many of the nested planes miss it.
    #[test]
    fn near_distance_words_count_the_planes_that_miss_each_cell() {
        let mut state = 7u64;
        for _ in 0..200 {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let p0 = state & state >> 17;
            let p1 = p0 | state >> 5;
            let p2 = p1 | state.rotate_left(29);
            let words = near_distance_words([p0, p1, p2]);
            for k in 0..64 {
                let misses = [p0, p1, p2].iter().filter(|p| *p >> k & 1 == 0).count() as u32;
                assert_eq!(words[k / 16] >> (2 * (k % 16)) & 3, misses, "cell {k}");
            }
        }
    }

    /// Every bit is the packed test of its own cell's range; cells past the grid and
    /// inactive bricks have none.
    #[test]
    fn masks_hold_each_cells_own_range_test() {
        let cells = [5u32, 6, 3];
        let (size, brick_dims) = (4u32, [2u32, 2, 1]);
        let count = (cells[0] * cells[1] * cells[2]) as usize;
        let words: Vec<u32> = (0..count as u32)
            .map(|i| {
                let lo = (i * 37) % 200 * 256;
                lo | (lo + (i % 5) * 4000).min(65535) << 16
            })
            .collect();
        let ranges = BrickCellRanges::new(&words, (cells, true), (brick_dims, size));
        let iso = GpuIsos::new(&GpuEncoding::of(VoxelType::U16), [12000.0f32]);
        let bricks = [true, false, true, true];
        let masks = ranges.masks(&bricks, &iso);
        for (b, mask) in masks.iter().enumerate() {
            let origin = [(b % 2) as u32 * size, (b / 2) as u32 * size, 0];
            for k in 0..64u32 {
                let (x, y, z) = (
                    origin[0] + k % 4,
                    origin[1] + (k / 4) % 4,
                    origin[2] + k / 16,
                );
                let inside = x < cells[0] && y < cells[1] && z < cells[2];
                let expected = bricks[b]
                    && inside
                    && iso.in_packed_range(words[(x + cells[0] * (y + cells[1] * z)) as usize]);
                let bit = mask >> k & 1 == 1;
                assert_eq!(bit, expected, "brick {b} cell {k}");
            }
        }
    }
}
