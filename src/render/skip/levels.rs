//! The skip levels the host computes for an iso value (each macrocell's distance, each
//! skip block's word with its cells' near distances) reach the device by copies recorded
//! in the frame that first reads them, from a staging buffer owned by whoever records that
//! frame (one per record slot, one for the renderer's own submissions). The device-local
//! levels are only ever written by those copies, ordered after every earlier frame's reads
//! by a barrier, so a new iso value never waits for frames in flight.
//!
//! Not here: computing the words (distance.rs, bricks.rs, cell_masks.rs).

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::error::Result;
use crate::vk::barrier::{self, COMPUTE_READ, COMPUTE_READ_WRITE, TRANSFER_WRITE};
use crate::vk::buffer::{record_copy_to, Buffer};
use crate::vk::device::Device;

/// The host's words for one iso value's levels, waiting for a frame to carry them.
#[derive(Debug, Default)]
pub(crate) struct LevelWords {
    /// One `u32` per macrocell (x fastest): its chessboard distance to a candidate.
    pub macrocells: Vec<u32>,
    /// Eight `u32` per skip block (x fastest): its word, its cells' near distances, spare.
    pub blocks: Vec<u32>,
    /// The per-cell map when the host computed it (host_map.rs; empty: the GPU builds it).
    pub cells: Vec<u8>,
}

impl LevelWords {
    fn level_bytes(&self) -> u64 {
        4 * (self.macrocells.len() + self.blocks.len()) as u64
    }
}

/// The device-local levels the kernels read.
pub(crate) struct DeviceLevels {
    /// Read by the per-cell build (`distance.comp`).
    pub macrocells: Buffer,
    /// Read by the ray cast (binding `SKIP_BLOCKS`).
    pub blocks: Buffer,
}

impl DeviceLevels {
    pub fn new(device: &Arc<Device>, macro_bytes: u64, block_bytes: u64) -> Result<Self> {
        let level = |name: &str, bytes: u64| {
            Buffer::new(
                device,
                name,
                bytes,
                // The ray-cast kernel reads them through their word views.
                vk::BufferUsageFlags::STORAGE_BUFFER
                    | vk::BufferUsageFlags::TRANSFER_DST
                    | vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER,
                MemoryLocation::GpuOnly,
            )
        };
        Ok(Self {
            macrocells: level("macrocell distances", macro_bytes)?,
            blocks: level("skip block distances", block_bytes)?,
        })
    }

    pub fn bytes(&self) -> u64 {
        self.macrocells.size() + self.blocks.size()
    }
}

/// A host-visible buffer the levels are staged in, grown to the largest levels it carried.
/// Its owner rewrites it only once the submission that last copied from it has completed:
/// a record slot is reused `RECORD_SLOTS` calls later, when at most `RECORD_SLOTS − 1`
/// submissions may be pending; the renderer's own submissions are waited for.
#[derive(Default)]
pub(crate) struct LevelStaging {
    buffer: Option<Buffer>,
}

impl LevelStaging {
    /// Stages `words` and records their copies into `levels` (and a host-computed per-cell
    /// map into `cell_map`): after every earlier command's reads of the levels (compute
    /// shaders) and writes of the map (the GPU build), before every later one's.
    pub fn record(
        &mut self,
        device: &Arc<Device>,
        cmd: vk::CommandBuffer,
        words: &LevelWords,
        (levels, cell_map): (&DeviceLevels, Option<&Buffer>),
    ) -> Result<()> {
        let level_bytes = words.level_bytes();
        let cells = if cell_map.is_some() {
            &words.cells[..]
        } else {
            &[]
        };
        let bytes = level_bytes + cells.len() as u64;
        if self.buffer.as_ref().is_none_or(|b| b.size() < bytes) {
            self.buffer = Some(Buffer::new(
                device,
                "skip level staging",
                bytes,
                vk::BufferUsageFlags::TRANSFER_SRC,
                MemoryLocation::CpuToGpu,
            )?);
        }
        let staging = self.buffer.as_mut().expect("allocated above");
        let macro_bytes = 4 * words.macrocells.len() as u64;
        let mapped = staging.mapped_mut();
        mapped[..macro_bytes as usize].copy_from_slice(bytemuck::cast_slice(&words.macrocells));
        mapped[macro_bytes as usize..level_bytes as usize]
            .copy_from_slice(bytemuck::cast_slice(&words.blocks));
        mapped[level_bytes as usize..bytes as usize].copy_from_slice(cells);
        let staging = &*staging;
        let targets = [
            (&levels.macrocells, 0, macro_bytes),
            (&levels.blocks, macro_bytes, level_bytes - macro_bytes),
        ];
        // (A map the host finished after its iso value's levels were copied comes alone.)
        for (target, offset, size) in targets.into_iter().filter(|t| t.2 > 0) {
            barrier::buffer(device, cmd, target, COMPUTE_READ, TRANSFER_WRITE);
            record_copy_to(device, cmd, staging, offset, target, 0, size);
            barrier::buffer(device, cmd, target, TRANSFER_WRITE, COMPUTE_READ);
        }
        if let (Some(map), false) = (cell_map, cells.is_empty()) {
            barrier::buffer(device, cmd, map, COMPUTE_READ_WRITE, TRANSFER_WRITE);
            record_copy_to(
                device,
                cmd,
                staging,
                level_bytes,
                map,
                0,
                cells.len() as u64,
            );
            barrier::buffer(device, cmd, map, TRANSFER_WRITE, COMPUTE_READ_WRITE);
        }
        Ok(())
    }
}
