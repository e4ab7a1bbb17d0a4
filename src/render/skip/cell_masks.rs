//! The brick level's candidate bits (glsl/traversal.glsl without the per-cell map): the
//! per-cell min/max ranges, read back once at upload (gpu_volume.rs) and kept on the host
//! brick by brick,
//! and at each new iso value one bit per cell of each active brick whose range holds an
//! iso value, tested as the per-cell distance build tests it.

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
        for bz in 0..brick_dims[2] as usize {
            for by in 0..brick_dims[1] as usize {
                for bx in 0..brick_dims[0] as usize {
                    for k in 0..s * s * s {
                        let (x, y, z) =
                            (bx * s + k % s, by * s + (k / s) % s, bz * s + k / (s * s));
                        if x < cx && y < cy && z < cz {
                            let i = (x + cx * (y + cy * z)) * per_entry;
                            out.extend_from_slice(&words[i..i + per_entry]);
                        } else {
                            out.extend_from_slice(empty);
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
    /// (lx, ly, lz) in it, low word first); inactive bricks (`bricks`) have none.
    pub fn masks(&self, bricks: &[bool], iso: &GpuIsos) -> Vec<[u32; 2]> {
        let per_entry = if self.packed16 { 1 } else { 2 };
        let stride = self.size.pow(3) * per_entry;
        bricks
            .iter()
            .zip(self.words.chunks_exact(stride))
            .map(|(&active, cells)| {
                let mut mask = [0u32; 2];
                if active {
                    for (k, entry) in cells.chunks_exact(per_entry).enumerate() {
                        let holds = if self.packed16 {
                            iso.in_packed_range(entry[0])
                        } else {
                            iso.in_float_range(f32::from_bits(entry[0]), f32::from_bits(entry[1]))
                        };
                        mask[k / 32] |= u32::from(holds) << (k % 32);
                    }
                }
                mask
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::volume::{GpuEncoding, VoxelType};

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
                let bit = mask[(k / 32) as usize] >> (k % 32) & 1 == 1;
                assert_eq!(bit, expected, "brick {b} cell {k}");
            }
        }
    }
}
