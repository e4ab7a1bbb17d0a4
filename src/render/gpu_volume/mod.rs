//! A volume on the GPU: its 3D image, the min/max ranges of its cells and macrocells, and
//! the distance maps of empty-space skipping, built from the image at upload and (the
//! maps) per iso value. What the next upload builds is set by `VolumeOptions`.

pub mod bricks;
pub(crate) mod host_ranges;
mod levels;
mod options;
pub mod part;
mod ranges;
#[cfg(test)]
mod ranges_tests;
mod swap;
pub(crate) mod upload;

use std::sync::Arc;
use std::time::{Duration, Instant};

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::error::Result;
use crate::render::gpu_volume::bricks::{BrickLayout, GpuBricks};
use crate::render::gpu_volume::host_ranges::{KeptLevels, PreparedSamples, RangeShape};
use crate::render::gpu_volume::part::VolumePart;
use crate::render::kernels::ids::ranges_binding;
use crate::render::kernels::Kernels;
use crate::render::skip::bricks::brick_words;
use crate::render::skip::cell_masks::near_distances;
use crate::render::skip::distance::{BuildShare, BuildWork, DistanceVariant};
use crate::render::skip::{DistanceMap, GpuIsos, LevelStaging, MapInputs, OCTANTS};
use crate::render::submit::Submitter;
use crate::vk::buffer::Buffer;
use crate::vk::device::Device;
use crate::vk::image::{Image3d, Sampler};
use crate::vk::pipeline::{DescriptorSet, Resource};
use crate::vk::Context;
use crate::volume::GpuEncoding;

pub use crate::render::gpu_volume::options::{
    brick_cells_for, macrocell_cells_for, VolumeOptions, MACROCELL_CELLS, OCTANT_MAP_BUDGET,
};
pub(crate) use levels::{level_range, range_entries, ActiveMacrocells, HostLevels, LevelGrid};

/// What an upload built on the GPU, for the record.
#[derive(Clone, Copy, Debug)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct VolumeStats {
    /// Bytes of the 3D image.
    pub image_bytes: u64,
    /// Bytes of the macrocell min/max buffer.
    pub macro_bytes: u64,
    /// Bytes of the per-cell min/max buffer.
    pub cell_range_bytes: u64,
    /// Macrocells along x, y and z.
    pub macro_dims: [u32; 3],
    /// Cells per macrocell edge.
    pub macrocell_cells: u32,
    /// Bytes of the skipping distance maps (per cell, its scratch copy, per macrocell, and
    /// the host-visible copy of small maps).
    pub distance_bytes: u64,
    /// Sections of the per-cell distance map: 8 (one per octant of ray directions), 1, or
    /// 0 without the per-cell map.
    pub distance_sections: u32,
    /// The brick layout of a bricked volume (`None`: one 3D image).
    pub bricks: Option<BrickLayout>,
    /// Smallest and largest sample in data units, from the GPU's macrocell level (no
    /// pass over the samples on the host).
    pub value_range: [f64; 2],
    /// GPU time of the two min/max kernels (cells and macrocells).
    #[cfg_attr(
        feature = "serde",
        serde(serialize_with = "crate::render::serialize_ms")
    )]
    pub minmax_gpu_time: Option<Duration>,
    /// Host time of the whole upload and build.
    #[cfg_attr(
        feature = "serde",
        serde(serialize_with = "crate::render::serialize_ms_plain")
    )]
    pub upload_wall_time: Duration,
}

/// The volume's samples: a 3D image uploaded by isocast, the host's own image, or bricks.
pub(crate) enum VolumeImage {
    Owned(Image3d),
    Host(vk::ImageView),
    /// A bricked volume (bricks.rs): the kernels read its bricks, and the image bindings
    /// take a 2x2x2 placeholder.
    Bricked {
        bricks: GpuBricks,
        placeholder: Image3d,
    },
}

impl VolumeImage {
    fn view(&self) -> vk::ImageView {
        match self {
            VolumeImage::Owned(image) => image.view(),
            VolumeImage::Host(view) => *view,
            VolumeImage::Bricked { placeholder, .. } => placeholder.view(),
        }
    }

    /// How the kernels find a bricked volume's bricks.
    fn brick_refs(&self) -> Option<BrickRefs> {
        match self {
            VolumeImage::Bricked { bricks, .. } => Some(BrickRefs {
                table: bricks.table_address(),
                shifts: bricks.layout.shifts_word(),
                layout: bricks.layout,
            }),
            _ => None,
        }
    }
}

/// A bricked volume as the kernels address it (glsl/bricks.glsl).
#[derive(Clone, Copy, Debug)]
pub(crate) struct BrickRefs {
    /// The brick table's device address, low word first.
    pub table: [u32; 2],
    /// The kernels' `brick_shifts` word ([`BrickLayout::shifts_word`]).
    pub shifts: u32,
    pub layout: BrickLayout,
}

/// The volume's grid as the kernels see it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct VolumeLayout {
    /// Samples along x, y and z.
    pub dims: [u32; 3],
    /// Voxel spacing along x, y and z (world units).
    pub spacing: [f32; 3],
    /// How the samples are stored on the GPU.
    pub encoding: GpuEncoding,
    /// Bricks along x, y and z (`brick_cells_for`).
    pub brick_dims: [u32; 3],
    /// Cells per brick edge.
    pub brick_size: u32,
    /// The storage bricks of a bricked volume (not the skipping level's bricks above).
    pub bricked: Option<BrickRefs>,
    /// The part of a split volume this is (parts.rs).
    pub part: Option<VolumePart>,
}

/// A volume and everything built from it on the GPU.
pub(crate) struct GpuVolume {
    /// Skipping's distance maps, rebuilt when the iso value changes. Declared first: its
    /// descriptor sets point at the image and the ranges.
    pub distance: DistanceMap,
    image: VolumeImage,
    /// The image a step change swapped out (swap.rs), written at the next.
    spare: Option<swap::SpareImage>,
    /// New samples for the current image, copied before the next frame's dispatch.
    pending: Option<swap::PendingFill>,
    /// The current image's staging buffer, once its copy is recorded.
    own_staging: Option<Buffer>,
    sampler: Sampler,
    /// Read only through descriptor sets (the distance build's), which do not borrow it.
    #[allow(dead_code)]
    ranges: Buffer,
    /// The ranges buffer holds the per-cell level.
    cell_level: bool,
    /// The host's copy of the coarse levels.
    pub levels: HostLevels,
    pub layout: VolumeLayout,
    pub stats: VolumeStats,
}

impl GpuVolume {
    /// Builds the min/max levels and allocates the distance maps for `image` (its
    /// contents in place). `image_bytes` is what isocast allocated for it (0: the host's).
    /// `prepared`: the same samples' levels computed on the host, copied in instead of
    /// running the ranges kernels (where its shape is this build's and the volume whole).
    #[allow(clippy::too_many_arguments)] // the image, its grid and where to build
    pub fn build(
        ctx: &Context,
        submitter: &mut Submitter,
        kernels: &mut Kernels,
        image: VolumeImage,
        (dims, spacing, encoding): ([u32; 3], [f32; 3], GpuEncoding),
        image_bytes: u64,
        options: &VolumeOptions,
        prepared: Option<PreparedSamples>,
        started: Instant,
    ) -> Result<Self> {
        let device = ctx.device.clone();
        let sampler = Sampler::linear_clamp(&device)?;
        let bricked = image.brick_refs();
        let max_range = u64::from(device.info.max_storage_buffer_range);
        // The size bricks.rs::storage_layout chose the bricks for: they hold whole macrocells.
        let shape = RangeShape::new(dims, &encoding, options, max_range)?;
        let prepared = prepared.filter(|p| p.shape == shape && options.part.is_none());
        let RangeShape {
            packed16,
            entry_bytes,
            macro_size,
            macro_dims,
            brick_size,
            brick_dims,
            cell_level,
            cells,
            ..
        } = shape;
        let (cell_count, macro_count) = (shape.cell_count(), shape.macro_count());
        let stored_cells = shape.stored_cells();
        let range_bytes = shape.range_bytes();
        if !cell_level {
            log::info!("per-cell ranges ({} bytes) exceed maxStorageBufferRange ({max_range}): cells test their corners", cell_count * entry_bytes);
        }
        log::debug!(
            "samples on the device {:.1} ms after the upload began",
            started.elapsed().as_secs_f64() * 1e3
        );
        let ranges = Buffer::new(
            &device,
            "cell and macrocell ranges",
            range_bytes,
            vk::BufferUsageFlags::STORAGE_BUFFER
                | vk::BufferUsageFlags::TRANSFER_SRC
                | vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuOnly,
        )?;
        let ranges_set: DescriptorSet = kernels.ranges_set()?;
        ranges_set.write(&[
            (
                ranges_binding::VOLUME,
                Resource::SampledImage(image.view(), sampler.raw),
            ),
            (ranges_binding::RANGES, Resource::Buffer(&ranges)),
        ]);
        // The host keeps the macrocell level to bound each frame's rays (a few KiB), the
        // brick level for the leaps before the per-cell map (Bonsai: 1 MiB) and, for the
        // bricks' candidate bits, the cell level before them (Bonsai: 67 MB).
        let KeptLevels {
            macro_words,
            brick_words,
            brick_cells,
            gpu_time: minmax_gpu_time,
        } = match prepared {
            Some(prepared) => ranges::copy_prepared(&device, submitter, &ranges, prepared)?,
            None => ranges::compute(
                &device,
                submitter,
                kernels,
                (&ranges, &ranges_set),
                &shape,
                bricked,
                options.part,
            )?,
        };
        log::debug!(
            "levels built {:.1} ms after the upload began",
            started.elapsed().as_secs_f64() * 1e3
        );
        let (distance_cell_bytes, _) = DistanceMap::sizes(cells, macro_count);
        // The per-cell map's build reads the image where the cell level is absent, so a
        // bricked volume without the cell level leaps by the brick level's bounds instead.
        // The map is built as a storage buffer and read through a texel view of its words.
        let map_range = max_range.min(4 * u64::from(device.info.max_texel_buffer_elements));
        let distance_cells = options.cell_ranges
            && options.distance_cells
            && distance_cell_bytes <= map_range
            && (cell_level || bricked.is_none());
        if !distance_cells && options.distance_cells {
            log::info!("per-cell distances ({distance_cell_bytes} bytes) exceed maxStorageBufferRange or 4 maxTexelBufferElements ({map_range}): cells take their brick's bound");
        }
        // Octant sections where all of them fit one binding and the memory budget.
        let octant_bytes = u64::from(OCTANTS) * distance_cell_bytes;
        let sections = if octant_bytes <= map_range.min(options.octant_map_budget) {
            OCTANTS
        } else {
            1
        };
        let mut distance = DistanceMap::new(
            &device,
            &kernels.distance,
            (image.view(), sampler.raw),
            &ranges,
            cells,
            (macro_dims, macro_size),
            brick_dims,
            distance_cells,
            sections,
        )?;
        distance.set_host_maps(options.host_distance_maps);
        log::debug!(
            "distance maps allocated {:.1} ms after the upload began",
            started.elapsed().as_secs_f64() * 1e3
        );
        let stats = VolumeStats {
            image_bytes,
            macro_bytes: macro_count * entry_bytes,
            cell_range_bytes: stored_cells * entry_bytes,
            macro_dims,
            macrocell_cells: macro_size,
            distance_bytes: distance.bytes(),
            distance_sections: distance.section_count(),
            bricks: bricked.map(|b| b.layout),
            // 16-bit unorm holds integer data: its range is whole numbers.
            value_range: level_range(&macro_words, packed16).map(|v| {
                let data = encoding.to_data(v);
                if packed16 {
                    data.round()
                } else {
                    data
                }
            }),
            minmax_gpu_time,
            upload_wall_time: started.elapsed(),
        };
        Ok(Self {
            distance,
            image,
            spare: None,
            pending: None,
            own_staging: None,
            sampler,
            ranges,
            cell_level,
            levels: HostLevels {
                packed16,
                macro_words,
                brick_words,
                brick_cells,
                grid: LevelGrid {
                    dims,
                    macro_dims,
                    macro_size,
                    part: options.part,
                },
            },
            layout: VolumeLayout {
                dims,
                spacing,
                encoding,
                brick_dims,
                brick_size,
                bricked,
                part: options.part,
            },
            stats,
        })
    }

    /// The ranges buffer (cells, macrocells, bricks), for tests that read it back.
    #[cfg(test)]
    pub(crate) fn ranges_buffer(&self) -> &Buffer {
        &self.ranges
    }

    /// The image view and sampler the kernels read the volume through.
    pub fn sampled(&self) -> (vk::ImageView, vk::Sampler) {
        (self.image.view(), self.sampler.raw)
    }

    /// Prepares the skipping distance maps for a frame at `iso` whose rays lie in
    /// `octants`: at a new iso value, the macrocell level (on the host, once no submission
    /// reads it), abandoning the per-cell build in progress; then the per-cell sections the
    /// frame reads are queued and the frame's share of the pending build taken, to be
    /// recorded before its dispatch (`record_distance_build`). Deferred, every frame takes
    /// the budget's share, so a small map is built whole before the first frame and a
    /// large one over several (the first frame at an iso value then builds nothing); else
    /// all of it.
    /// `standalone`: the renderer's own submission, read back after its fence.
    pub fn schedule_distance(
        &mut self,
        iso: &GpuIsos,
        octants: u8,
        deferred: bool,
        standalone: bool,
    ) -> Result<BuildWork> {
        let new_iso = !self.distance.holds_iso(iso);
        if new_iso {
            let started = Instant::now();
            let active = self.levels.macrocells_holding(iso);
            let bricks = self.levels.bricks_holding(iso);
            let dims = self.layout.brick_dims;
            let macrocells = self.distance.macro_distances(&active);
            // The bricks' distances and their cells' near distances are independent: one
            // each on two threads.
            let (words, masks_near) = std::thread::scope(|scope| {
                let near = scope.spawn(|| {
                    self.levels.brick_cells.as_ref().map(|c| {
                        let masks = c.masks(&bricks, iso);
                        let near = near_distances(&masks, dims, c.brick_size());
                        (masks, c.brick_size(), near)
                    })
                });
                let words = brick_words(&bricks, dims);
                (
                    words,
                    near.join().unwrap_or_else(|e| std::panic::resume_unwind(e)),
                )
            });
            let near = masks_near.as_ref().map(|(_, _, near)| &near[..]);
            self.distance
                .write_macro_level(macrocells.clone(), (&words, near), iso);
            // The per-cell map from the same candidate bits, on a thread of its own from
            // the next frame.
            if let Some((masks, size, _)) = masks_near {
                self.distance.queue_host_map(MapInputs {
                    masks,
                    brick_dims: dims,
                    brick_size: size,
                    macro_distance: macrocells,
                });
            }
            log::debug!(
                "macrocell and brick levels for a new iso value: {:.1} ms",
                started.elapsed().as_secs_f64() * 1e3
            );
        }
        // Without deferred builds the frame waits for the host's map as for the GPU's.
        self.distance.poll_host_map(!new_iso, !deferred);
        let share = if deferred {
            BuildShare::Budget
        } else {
            BuildShare::All
        };
        Ok(self.distance.take_build(octants, share, standalone))
    }

    /// Records into `cmd` the copy of new samples (a series step, swap.rs) if one is
    /// pending, the copy of a new iso value's skip levels (staged in `staging`,
    /// which the caller owns for this submission) if no frame has yet, then `work` (from
    /// `schedule_distance`).
    pub fn record_distance_build(
        &mut self,
        device: &Arc<Device>,
        kernels: &mut Kernels,
        cmd: vk::CommandBuffer,
        work: &BuildWork,
        staging: &mut LevelStaging,
    ) -> Result<()> {
        self.record_pending_fill(cmd);
        self.distance.record_levels(device, cmd, staging)?;
        let formats = DistanceVariant {
            packed16: self.levels.packed16,
            cell_ranges: self.cell_level,
        };
        self.distance
            .record_build(device, &mut kernels.distance, cmd, formats, work)
    }

    /// Builds the skipping distance maps for `iso` unless they hold it already: the
    /// macrocell level on the host, and on the GPU every per-cell section pending, those
    /// a frame with rays in `octants` reads included (its own submission, waited for).
    pub fn ensure_distance(
        &mut self,
        ctx: &Context,
        submitter: &mut Submitter,
        kernels: &mut Kernels,
        iso: &GpuIsos,
        octants: u8,
    ) -> Result<()> {
        let work = self.schedule_distance(iso, octants, false, true)?;
        self.run_distance_build(ctx, submitter, kernels, work)
    }

    /// Builds every per-cell section still pending for the current iso value (its own
    /// submission, waited for); nothing before a frame has set one.
    pub fn finish_distance(
        &mut self,
        ctx: &Context,
        submitter: &mut Submitter,
        kernels: &mut Kernels,
    ) -> Result<()> {
        if !self.distance.has_iso() {
            return Ok(());
        }
        self.distance.poll_host_map(true, true);
        let work = self.distance.take_build(0, BuildShare::All, true);
        self.run_distance_build(ctx, submitter, kernels, work)
    }

    /// Records `work` in a submission of its own, waits for it and marks it built.
    fn run_distance_build(
        &mut self,
        ctx: &Context,
        submitter: &mut Submitter,
        kernels: &mut Kernels,
        work: BuildWork,
    ) -> Result<()> {
        if !work.is_empty() || self.distance.has_pending_levels() {
            let cmd = submitter.begin()?;
            self.record_distance_build(&ctx.device, kernels, cmd, &work, submitter.staging())?;
            submitter.submit_and_wait()?;
        }
        self.distance.complete_build(&work, true)
    }
}
