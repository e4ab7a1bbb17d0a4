//! Where the per-cell distance map keeps each cell's byte: words of 4 cells along x, in
//! blocks of 4 × 4 words along y and z (4³ cells, one 64-byte cache line), the blocks x
//! fastest. A ray's steps and the 8 rays of a SIMD group's 4×2 pixels then mostly read
//! lines they already read; in rows of whole words (x fastest) a step along y or z read a
//! new line each time, and those misses were most of what a map read cost on llvmpipe.
//! `glsl/distance_layout.glsl` computes the same index; the GPU map read back through
//! this layout is checked against the host's exact distances (gpu_tests.rs).

/// The layout of one section of a map over `cells` cells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct MapLayout {
    words_x: u32,
    blocks_y: u32,
    blocks_z: u32,
}

impl MapLayout {
    pub fn new(cells: [u32; 3]) -> Self {
        Self {
            words_x: cells[0].div_ceil(4),
            blocks_y: cells[1].div_ceil(4),
            blocks_z: cells[2].div_ceil(4),
        }
    }

    /// Words of one section (blocks are whole: y and z padded to multiples of 4).
    pub fn section_words(&self) -> u32 {
        16 * self.words_x * self.blocks_y * self.blocks_z
    }

    /// Words across x (the distance kernel's invocations along x).
    pub fn words_x(&self) -> u32 {
        self.words_x
    }

    /// The word holding cells 4 wx … 4 wx + 3 of row y, slice z.
    pub fn word_index(&self, wx: u32, y: u32, z: u32) -> usize {
        let block = wx + self.words_x * ((y >> 2) + self.blocks_y * (z >> 2));
        ((block << 4) | ((z & 3) << 2) | (y & 3)) as usize
    }

    /// The byte of cell (x, y, z) within its section.
    pub fn byte_index(&self, [x, y, z]: [u32; 3]) -> usize {
        4 * self.word_index(x >> 2, y, z) + (x & 3) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_cell_has_its_own_byte_within_the_section() {
        let cells = [7u32, 5, 9];
        let layout = MapLayout::new(cells);
        let mut seen = vec![false; 4 * layout.section_words() as usize];
        for z in 0..cells[2] {
            for y in 0..cells[1] {
                for x in 0..cells[0] {
                    let b = layout.byte_index([x, y, z]);
                    assert!(!seen[b], "cell {x} {y} {z} shares byte {b}");
                    seen[b] = true;
                }
            }
        }
    }

    #[test]
    fn a_block_of_4_cubed_cells_is_one_cache_line() {
        let layout = MapLayout::new([64, 64, 64]);
        let first = layout.byte_index([8, 4, 12]);
        assert_eq!(first % 64, 0);
        for z in 12..16 {
            for y in 4..8 {
                for x in 8..12 {
                    assert_eq!(layout.byte_index([x, y, z]) / 64, first / 64);
                }
            }
        }
    }
}
