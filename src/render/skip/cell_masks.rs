//! The brick level's candidate bits (glsl/traversal.glsl without the per-cell map): the
//! per-cell min/max ranges, read back once at upload and kept on the host brick by brick,
//! and at each new iso value one bit per cell of each active brick whose range holds an
//! iso value, tested as the per-cell distance build tests it.

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::range::GpuIsos;
use crate::error::Result;
use crate::render::submit::Submitter;
use crate::vk::barrier::{self, HOST_READ, TRANSFER_WRITE};
use crate::vk::buffer::{record_copy_range, Buffer};
use crate::vk::Context;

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
    /// Reads the per-cell level (the first entries of `ranges`, for `cells` cells) back.
    pub fn read(
        ctx: &Context,
        submitter: &mut Submitter,
        ranges: &Buffer,
        (cells, packed16): ([u32; 3], bool),
        (brick_dims, size): ([u32; 3], u32),
    ) -> Result<Self> {
        let per_entry = if packed16 { 1 } else { 2 };
        let count = cells.iter().map(|&c| c as usize).product::<usize>();
        let bytes = (count * per_entry * 4) as u64;
        let readback = Buffer::new(
            &ctx.device,
            "cell range readback",
            bytes,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        let cmd = submitter.begin()?;
        record_copy_range(&ctx.device, cmd, ranges, 0, &readback, bytes);
        barrier::buffer(&ctx.device, cmd, &readback, TRANSFER_WRITE, HOST_READ);
        submitter.submit_and_wait()?;
        let words: &[u32] = bytemuck::cast_slice(&readback.mapped()[..bytes as usize]);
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
        Ok(Self {
            words: out,
            size: s,
            packed16,
        })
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
