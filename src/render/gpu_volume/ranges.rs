//! Filling a volume's ranges buffer (cells, macrocells, bricks) and the host's copy of the
//! levels it keeps: by the ranges kernels over the volume's texels, read back; or, for
//! samples prepared on the host (`host_ranges.rs`), by copying their words in.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::error::Result;
use crate::render::gpu_volume::host_ranges::{
    keeps_cells, KeptLevels, PreparedSamples, RangeShape,
};
use crate::render::gpu_volume::part::VolumePart;
use crate::render::gpu_volume::BrickRefs;
use crate::render::kernels::layout::RangesPush;
use crate::render::kernels::{Kernels, RangesVariant};
use crate::render::submit::Submitter;
use crate::vk::barrier::{
    self, COMPUTE_READ_WRITE, COMPUTE_WRITE, HOST_READ, TRANSFER_READ, TRANSFER_WRITE,
};
use crate::vk::buffer::{record_copy, record_copy_range, Buffer};
use crate::vk::device::Device;
use crate::vk::pipeline::DescriptorSet;

/// Runs the ranges kernels over the volume `ranges_set` reads into `ranges` (a part keeps
/// only its own cells' ranges: `part`), and reads back the levels the host keeps.
#[allow(clippy::too_many_arguments)] // the buffer, its shape and the volume's storage
pub(crate) fn compute(
    device: &Arc<Device>,
    submitter: &mut Submitter,
    kernels: &mut Kernels,
    (ranges, ranges_set): (&Buffer, &DescriptorSet),
    shape: &RangeShape,
    bricked: Option<BrickRefs>,
    part: Option<VolumePart>,
) -> Result<KeptLevels> {
    let keeps_cells = keeps_cells(shape);
    let macro_offset = shape.stored_cells() * shape.entry_bytes;
    let readback_from = if keeps_cells { 0 } else { macro_offset };
    let readback_bytes = shape.range_bytes() - readback_from;
    let macro_readback = Buffer::new(
        device,
        "cell, macrocell and brick readback",
        readback_bytes,
        vk::BufferUsageFlags::TRANSFER_DST,
        MemoryLocation::GpuToCpu,
    )?;
    kernels.ensure_ranges(shape.packed16, bricked.is_some())?;
    // The cells whose ranges are kept: a part's own (the rest read as empty, so no
    // structure built from them finds a candidate there), else all.
    let owned = VolumePart::owned_cells(part, shape.dims);
    let cmd = submitter.begin()?;
    if let Some(timer) = submitter.timer() {
        timer.record_start(cmd);
    }
    let stored_cells = shape.stored_cells();
    let levels = [
        (shape.cells, 1, 0),
        (shape.macro_dims, shape.macro_size, stored_cells as u32),
        (
            shape.brick_dims,
            shape.brick_size,
            (stored_cells + shape.macro_count()) as u32,
        ),
    ];
    for (grid, size, first) in levels.into_iter().skip(usize::from(!shape.cell_level)) {
        let push = RangesPush {
            dims: shape.dims.map(|d| d as i32),
            first: first as i32,
            grid: grid.map(|g| g as i32),
            cells_per_entry: size as i32,
            brick_table: bricked.map_or([0; 2], |b| b.table),
            brick_shifts: bricked.map_or(0, |b| b.shifts),
            part_cell_lo: owned[0].map(|c| c as i32),
            part_cell_hi: owned[1].map(|c| c as i32),
            ..Default::default()
        };
        // The cell level takes 4 cells along x per invocation.
        let is_cells = size == 1;
        let invocations = [
            grid[0].div_ceil(if is_cells { 4 } else { 1 }),
            grid[1],
            grid[2],
        ];
        kernels.record_ranges(
            cmd,
            ranges_set,
            RangesVariant {
                packed16: shape.packed16,
                cell_level: is_cells,
                bricked: bricked.is_some(),
            },
            &push,
            invocations.map(|d| d.div_ceil(4)),
        );
        // The levels write disjoint entries; the barrier also orders them before the reads.
        barrier::buffer(
            device,
            cmd,
            ranges,
            COMPUTE_WRITE,
            COMPUTE_READ_WRITE.and(TRANSFER_READ),
        );
    }
    if let Some(timer) = submitter.timer() {
        timer.record_end(cmd);
    }
    record_copy_range(
        device,
        cmd,
        ranges,
        readback_from,
        &macro_readback,
        readback_bytes,
    );
    barrier::buffer(device, cmd, &macro_readback, TRANSFER_WRITE, HOST_READ);
    submitter.submit_and_wait()?;
    let gpu_time = submitter.gpu_time()?;
    let read: &[u32] = bytemuck::cast_slice(&macro_readback.mapped()[..readback_bytes as usize]);
    let (cell_words, coarse_words) = read.split_at(((macro_offset - readback_from) / 4) as usize);
    Ok(KeptLevels::from_words(
        shape,
        cell_words,
        coarse_words,
        gpu_time,
    ))
}

/// Copies the words `prepared` computed on the host into `ranges` (its own submission,
/// waited for); the host keeps the levels prepared with them.
pub(crate) fn copy_prepared(
    device: &Arc<Device>,
    submitter: &mut Submitter,
    ranges: &Buffer,
    prepared: PreparedSamples,
) -> Result<KeptLevels> {
    let bytes: &[u8] = bytemuck::cast_slice(&prepared.words);
    let mut staging = Buffer::new(
        device,
        "prepared ranges staging",
        bytes.len() as u64,
        vk::BufferUsageFlags::TRANSFER_SRC,
        MemoryLocation::CpuToGpu,
    )?;
    staging.mapped_mut()[..bytes.len()].copy_from_slice(bytes);
    let cmd = submitter.begin()?;
    record_copy(device, cmd, &staging, ranges, bytes.len() as u64);
    barrier::buffer(
        device,
        cmd,
        ranges,
        TRANSFER_WRITE,
        COMPUTE_READ_WRITE.and(TRANSFER_READ),
    );
    submitter.submit_and_wait()?;
    Ok(prepared.kept)
}
