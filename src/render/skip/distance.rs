//! The distance maps of the skipping traversal, rebuilt whenever the iso value changes:
//! each macrocell's chessboard distance (in macrocells) to the nearest macrocell whose range
//! holds the iso value, computed on the host, and each cell's chessboard distance (in
//! cells) to the nearest candidate cell, built on the GPU by `glsl/distance.comp` from it.
//! Where the device allows, the per-cell map has one section per octant of ray directions,
//! counting only the candidates a ray of that octant can reach (each at least the plain
//! distance, often far more just past a surface); sections are built when a frame first
//! has rays in their octant.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::candidates::candidate_boxes;
use super::distance_kernels::DistanceKernels;
pub(crate) use super::distance_kernels::DistanceVariant;
use super::host_job::{HostMaps, MapGrid, MapInputs};
use super::levels::{DeviceLevels, LevelStaging, LevelWords};
use super::map_layout::MapLayout;
use super::oracle::chessboard_distances;
use super::range::GpuIsos;
use super::schedule::{BuildCursor, Slice, SliceBudget};
use super::{CELL_CAP, OCTANTS};
use crate::error::Result;
use crate::render::kernels::ids::distance_binding as binding;
use crate::render::kernels::layout::DistancePush;
use crate::vk::barrier::{
    self, COMPUTE_READ_WRITE, COMPUTE_WRITE, HOST_READ, TRANSFER_READ, TRANSFER_WRITE,
};
use crate::vk::buffer::{record_copy_range, Buffer};
use crate::vk::device::Device;
use crate::vk::pipeline::{DescriptorSet, Resource};
use crate::vk::timer::GpuTimer;

/// Per-cell maps up to this size are read back after each build, for the host to cull
/// pixel blocks by the candidate cells themselves (Bucky's map is 76 KiB).
const READBACK_BYTES: u64 = 1 << 20;
/// The per-cell map and the scratch map the separable passes alternate with.
struct CellMaps {
    result: Buffer,
    scratch: Buffer,
    /// Stage inputs and outputs: [0] reads result, writes scratch; [1] the reverse.
    sets: [DescriptorSet; 2],
    /// Host-visible copy of `result`, for small maps.
    readback: Option<Buffer>,
}

/// One volume's distance maps.
pub(crate) struct DistanceMap {
    /// The macrocell level (one `u32` per macrocell, x fastest) and the skip-block level
    /// (one word per block, x fastest, with its face flags (`FACE_SHIFT`): what the
    /// traversal leaps by without the per-cell map), written only by recorded copies.
    pub levels: DeviceLevels,
    /// The host's words for the current iso value's levels until a frame records them.
    pending_levels: Option<LevelWords>,
    cells: Option<CellMaps>,
    cell_dims: [u32; 3],
    macro_dims: [u32; 3],
    macro_size: u32,
    /// Sections of the per-cell map: 1 (all directions) or `OCTANTS`.
    sections: u32,
    /// The iso values the macrocell level holds, if written.
    built_for: Option<GpuIsos>,
    /// The per-cell sections built for it (bit k: section k).
    built_sections: u8,
    /// New iso values' maps computed on the host (`set_host_maps`).
    host_maps: bool,
    /// The host's computation of the current iso value's map, until installed.
    host_jobs: HostMaps,
    /// The per-cell build in progress for it: sections queued, how far it got.
    cursor: BuildCursor,
    /// How many slab cells a frame's share of the build may take.
    budget: SliceBudget,
    /// Times the slices a frame of the standalone path records.
    timer: Option<GpuTimer>,
    /// A section of this iso value's map was copied to the readback buffer.
    copied: bool,
    /// No frame has taken its share of this iso value's build yet.
    first_frame: bool,
    /// GPU time of the per-cell builds for the current iso value, all sections together
    /// (the standalone path's slices only: the host's are not timed).
    pub build_time: Option<std::time::Duration>,
    /// GPU time of the last ray cast of the standalone path: the budget's reference.
    pub frame_time: Option<std::time::Duration>,
    /// The candidate cells of the built map as boxes (voxel-index corners), for small maps
    /// with few enough of them.
    candidates: Option<Vec<[[u32; 3]; 2]>>,
}

/// The per-cell build work one frame records before its dispatch (`DistanceMap::take_build`).
#[derive(Debug, Default)]
pub(crate) struct BuildWork {
    /// The dispatches, in order.
    slices: Vec<Slice>,
    /// The sections they finish (bit k: section k).
    pub finished: u8,
    /// After them, copy this finished section for the host (its candidate cells).
    copy: Option<u32>,
    /// Time the slices (the standalone path, which reads the timer after its fence).
    timed: bool,
}

impl BuildWork {
    /// Whether there is nothing to record.
    pub fn is_empty(&self) -> bool {
        self.slices.is_empty()
    }

    /// Slab cells the slices cover (the budget's unit).
    fn cells(&self) -> u64 {
        self.slices
            .iter()
            .map(|s| u64::from(s.z_end - s.z_first))
            .sum()
    }
}

/// How much of the pending per-cell build a frame takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum BuildShare {
    /// The budget's share of the last frame's time.
    Budget,
    /// All of it (the map is complete for the frame).
    All,
}

impl DistanceMap {
    /// Bytes the maps of a volume with `cell_dims` cells and `macro_count` macrocells take:
    /// (per-cell map, macrocell map).
    pub fn sizes(cell_dims: [u32; 3], macro_count: u64) -> (u64, u64) {
        let words = u64::from(MapLayout::new(cell_dims).section_words());
        (words * 4, macro_count * 4)
    }

    /// Allocates the maps; the per-cell level only when `with_cells` (it fits the device's
    /// storage-buffer range), with `sections` sections (1, or `OCTANTS` for octant maps).
    /// `ranges` and `volume` are what the build reads.
    #[allow(clippy::too_many_arguments)] // the volume's resources and its grid
    pub fn new(
        device: &Arc<Device>,
        kernels: &DistanceKernels,
        volume: (vk::ImageView, vk::Sampler),
        ranges: &Buffer,
        cell_dims: [u32; 3],
        (macro_dims, macro_size): ([u32; 3], u32),
        brick_dims: [u32; 3],
        with_cells: bool,
        sections: u32,
    ) -> Result<Self> {
        let count = |g: [u32; 3]| g.iter().map(|&d| u64::from(d)).product::<u64>();
        let macro_count = count(macro_dims);
        let (cell_bytes, macro_bytes) = Self::sizes(cell_dims, macro_count);
        // Per skip block its distance word, its cells' near distances (four words), spare words.
        let levels = DeviceLevels::new(device, macro_bytes, count(brick_dims) * 32)?;
        let cells = if with_cells {
            let map = |name: &str, bytes: u64, usage: vk::BufferUsageFlags| {
                Buffer::new(
                    device,
                    name,
                    bytes,
                    vk::BufferUsageFlags::STORAGE_BUFFER
                        | vk::BufferUsageFlags::TRANSFER_SRC
                        | usage,
                    MemoryLocation::GpuOnly,
                )
            };
            // The ray-cast kernel reads the result through its word view; a map the host
            // computed is copied in.
            let result = map(
                "cell distances",
                cell_bytes * u64::from(sections),
                vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
            )?;
            let scratch = map(
                "cell distance scratch",
                cell_bytes,
                vk::BufferUsageFlags::empty(),
            )?;
            let sets = [
                DescriptorSet::new(device, &kernels.layout)?,
                DescriptorSet::new(device, &kernels.layout)?,
            ];
            for (set, (src, dst)) in sets.iter().zip([(&result, &scratch), (&scratch, &result)]) {
                set.write(&[
                    (binding::VOLUME, Resource::SampledImage(volume.0, volume.1)),
                    (binding::RANGES, Resource::Buffer(ranges)),
                    (
                        binding::MACRO_DISTANCE,
                        Resource::Buffer(&levels.macrocells),
                    ),
                    (binding::SOURCE, Resource::Buffer(src)),
                    (binding::DESTINATION, Resource::Buffer(dst)),
                ]);
            }
            let readback = (cell_bytes <= READBACK_BYTES)
                .then(|| {
                    Buffer::new(
                        device,
                        "cell distance readback",
                        cell_bytes,
                        vk::BufferUsageFlags::TRANSFER_DST,
                        MemoryLocation::GpuToCpu,
                    )
                })
                .transpose()?;
            Some(CellMaps {
                result,
                scratch,
                sets,
                readback,
            })
        } else {
            None
        };
        Ok(Self {
            levels,
            pending_levels: None,
            cells,
            cell_dims,
            macro_dims,
            macro_size,
            sections: if with_cells { sections } else { 1 },
            built_for: None,
            built_sections: 0,
            host_maps: true,
            host_jobs: HostMaps::default(),
            cursor: BuildCursor::new(cell_dims[2]),
            budget: SliceBudget::new(),
            timer: GpuTimer::new(device).ok(),
            copied: false,
            first_frame: false,
            build_time: None,
            frame_time: None,
            candidates: None,
        })
    }

    /// Whether the per-cell map exists (else the kernel uses the macrocell bound).
    pub fn has_cells(&self) -> bool {
        self.cells.is_some()
    }

    /// The buffer the ray-cast kernel reads per-cell distances from (a placeholder
    /// without the per-cell level: the kernel then never reads it).
    pub fn cell_buffer(&self) -> &Buffer {
        self.cells
            .as_ref()
            .map_or(&self.levels.macrocells, |c| &c.result)
    }

    /// Bytes on the device (the host-visible readback included).
    pub fn bytes(&self) -> u64 {
        self.levels.bytes()
            + self.cells.as_ref().map_or(0, |c| {
                c.result.size() + c.scratch.size() + c.readback.as_ref().map_or(0, Buffer::size)
            })
    }

    /// The candidate cells (distance 0) of the map built for `iso`, merged into boxes
    /// of voxel-index corners, when the host keeps them (small maps).
    pub fn candidate_boxes(&self, iso: &GpuIsos) -> Option<&[[[u32; 3]; 2]]> {
        self.candidates.as_deref().filter(|_| self.holds_iso(iso))
    }

    /// Words of one section of the per-cell map when it has octant sections (the kernel's
    /// stride between them), else 0.
    pub fn section_words(&self) -> u32 {
        if self.sections == OCTANTS {
            MapLayout::new(self.cell_dims).section_words()
        } else {
            0
        }
    }

    /// Sections of the per-cell map (0 without it).
    pub fn section_count(&self) -> u32 {
        if self.cells.is_some() {
            self.sections
        } else {
            0
        }
    }

    /// Whether a macrocell level was written (a frame has set an iso value).
    pub fn has_iso(&self) -> bool {
        self.built_for.is_some()
    }

    /// Whether the macrocell level holds `iso` (the per-cell sections may not yet).
    pub fn holds_iso(&self, iso: &GpuIsos) -> bool {
        self.built_for.as_ref() == Some(iso)
    }

    /// The per-cell sections (bit k: section k) that a frame whose rays lie in `octants`
    /// (bit k: octant k) reads and that are not yet built for the current iso value.
    pub fn missing_sections(&self, octants: u8) -> u8 {
        let wanted = if self.sections == OCTANTS { octants } else { 1 };
        wanted & !self.built_sections
    }

    /// Whether a frame whose rays lie in `octants` may read the per-cell map once `work`
    /// has run before it: the map exists and every section it reads is complete.
    pub fn cells_ready(&self, octants: u8, work: &BuildWork) -> bool {
        self.has_cells() && self.missing_sections(octants) & !work.finished == 0
    }

    /// Writes the macrocell map for `active` (one flag per macrocell whose range holds
    /// `iso`, x fastest) and the brick map from `bricks` (each brick's word, bricks.rs),
    /// each brick with its cells' near distances (`near`, cell_masks.rs) where given,
    /// dropping every per-cell section and abandoning the build in progress. The words
    /// wait for the next frame to record their copy (`record_levels`): pending frames go
    /// on reading the previous iso value's levels.
    pub fn write_macro_level(
        &mut self,
        macrocells: Vec<u32>,
        (bricks, near): (&[u32], Option<&[[u32; 4]]>),
        iso: &GpuIsos,
    ) {
        self.built_for = Some(*iso);
        self.built_sections = 0;
        self.cursor = BuildCursor::new(self.cell_dims[2]);
        self.copied = false;
        self.first_frame = true;
        self.build_time = None;
        self.candidates = None;
        self.host_jobs.clear();
        // Eight words per brick: its word, then 2 bits per cell (16 cells a word, cell k at
        // bits 2 (k % 16) of word 1 + k / 16): its distance to a candidate, 0, 1, 2 or
        // (at least) 3; then spare words.
        let blocks = bricks
            .iter()
            .enumerate()
            .flat_map(|(i, &word)| {
                let near = near.map_or([0; 4], |n| n[i]);
                [word, near[0], near[1], near[2], near[3], 0, 0, 0]
            })
            .collect();
        self.pending_levels = Some(LevelWords {
            macrocells,
            blocks,
            cells: Vec::new(),
        });
    }

    /// The macrocell level's distances for `active` (one flag per macrocell whose range
    /// holds the iso value, x fastest).
    pub fn macro_distances(&self, active: &[bool]) -> Vec<u32> {
        chessboard_distances(active, self.macro_dims)
    }

    /// Whether new iso values' per-cell maps are computed on the host (where the host
    /// holds the cells' candidate bits) rather than built on the GPU over frames.
    pub fn set_host_maps(&mut self, enabled: bool) {
        self.host_maps = enabled;
    }

    /// Queues the current iso value's per-cell map for the host, from `inputs` (the
    /// brick level's candidate bits and the macrocell distances), unless there is no
    /// per-cell map or host maps are off. `poll_host_map` starts it on a thread of its own
    /// and installs it; until then the GPU builds nothing and frames leap by the brick
    /// level.
    pub fn queue_host_map(&mut self, inputs: MapInputs) {
        if let (Some(iso), true, true) = (self.built_for, self.cells.is_some(), self.host_maps) {
            let grid = MapGrid {
                cell_dims: self.cell_dims,
                macro_dims: self.macro_dims,
                macro_size: self.macro_size,
                cap: CELL_CAP.max(self.macro_size),
                sections: self.sections,
            };
            self.host_jobs.queue(iso, grid, inputs);
        }
    }

    /// Starts the queued host map where `start` (a frame after the first at its iso value,
    /// which so runs with every core to itself) or `wait`; installs it once its thread has
    /// finished (with `wait`, once it does): the next frame copies it in before its
    /// dispatch and reads it.
    pub fn poll_host_map(&mut self, start: bool, wait: bool) {
        let Some((iso, cells, time)) = self.host_jobs.poll(start, wait) else {
            return;
        };
        if self.built_for != Some(iso) {
            return;
        }
        log::debug!(
            "per-cell map on the host: {:.1} ms",
            time.as_secs_f64() * 1e3
        );
        self.built_sections = u8::MAX;
        self.build_time = Some(time);
        self.copied = true;
        let has_readback = self.cells.as_ref().is_some_and(|c| c.readback.is_some());
        let section = 4 * MapLayout::new(self.cell_dims).section_words() as usize;
        self.candidates = has_readback
            .then(|| candidate_boxes(&cells[..section], self.cell_dims))
            .flatten();
        match &mut self.pending_levels {
            Some(levels) => levels.cells = cells,
            None => {
                self.pending_levels = Some(LevelWords {
                    cells,
                    ..Default::default()
                })
            }
        }
    }

    /// Whether the current iso value's levels still wait for a frame to record them.
    pub fn has_pending_levels(&self) -> bool {
        self.pending_levels.is_some()
    }

    /// Records the copy of the current iso value's levels into `cmd` if no frame has yet
    /// (before the frame's build slices and ray cast, which read them), staged in
    /// `staging`, which the caller owns for this submission.
    pub fn record_levels(
        &mut self,
        device: &Arc<Device>,
        cmd: vk::CommandBuffer,
        staging: &mut LevelStaging,
    ) -> Result<()> {
        if let Some(words) = &self.pending_levels {
            let map = self.cells.as_ref().map(|c| &c.result);
            staging.record(device, cmd, words, (&self.levels, map))?;
            self.pending_levels = None;
        }
        Ok(())
    }

    /// Queues the per-cell sections a frame with rays in `octants` reads and that are
    /// neither built nor queued, then takes `share` of the pending build for one frame.
    /// `standalone`: the slices are timed and a finished section may be copied for the
    /// host (the standalone path, which reads both after its fence).
    pub fn take_build(&mut self, octants: u8, share: BuildShare, standalone: bool) -> BuildWork {
        // (The host is computing the map: `poll_host_map` installs it.)
        if self.cells.is_none() || self.host_jobs.busy() {
            return BuildWork::default();
        }
        self.cursor.queue(self.missing_sections(octants));
        let budget = match share {
            BuildShare::Budget => Some(self.budget.cells_for(self.frame_time)),
            BuildShare::All => None,
        };
        // The first frame at an iso value takes its share only where that completes every
        // section it reads (a small map): else it leaps by the brick level and builds
        // nothing, its wall time the host's levels and the frame alone.
        let first = std::mem::take(&mut self.first_frame);
        let mut cursor = self.cursor.clone();
        let (slices, finished) = cursor.take(budget);
        let wanted = self.missing_sections(octants);
        if first && share == BuildShare::Budget && wanted & !finished != 0 {
            return BuildWork::default();
        }
        self.cursor = cursor;
        let has_readback = self.cells.as_ref().is_some_and(|c| c.readback.is_some());
        let copy = (standalone && has_readback && !self.copied && finished != 0)
            .then(|| finished.trailing_zeros());
        BuildWork {
            slices,
            finished,
            copy,
            timed: standalone && self.timer.is_some(),
        }
    }

    /// Records `work` (from `take_build`, for the iso value it was taken at): a barrier after earlier reads of the
    /// maps, the slices, each followed by a barrier that makes its writes visible to later
    /// compute reads, and the section copy for the host.
    pub fn record_build(
        &self,
        device: &Arc<Device>,
        kernels: &mut DistanceKernels,
        cmd: vk::CommandBuffer,
        variant: DistanceVariant,
        work: &BuildWork,
    ) -> Result<()> {
        let (Some(cells), Some(iso), false) = (&self.cells, &self.built_for, work.is_empty())
        else {
            return Ok(());
        };
        kernels.ensure(device, variant)?;
        let stages = &kernels.pipelines[&variant];
        let timer = self.timer.as_ref().filter(|_| work.timed);
        if let Some(timer) = timer {
            timer.record_start(cmd);
        }
        // Earlier frames' ray casts read `result`, earlier slices wrote both maps.
        for map in [&cells.result, &cells.scratch] {
            barrier::buffer(device, cmd, map, COMPUTE_READ_WRITE, COMPUTE_READ_WRITE);
        }
        let [_, cy, _] = self.cell_dims;
        let layout = MapLayout::new(self.cell_dims);
        let words_per_row = layout.words_x();
        let section_words = layout.section_words();
        let signed = |v: [u32; 3]| v.map(|c| c as i32);
        let (iso_count, iso_words) = iso.push_words(variant.packed16 && variant.cell_ranges);
        // What every stage of every section shares: grid, iso values, cap.
        let shared = DistancePush {
            cells: signed(self.cell_dims),
            words_per_row: words_per_row as i32,
            macro_dims: signed(self.macro_dims),
            macro_cells: self.macro_size as i32,
            iso_count,
            iso_words,
            cap: CELL_CAP.max(self.macro_size) as i32,
            ..Default::default()
        };
        for slice in &work.slices {
            let (section, stage) = (slice.section, slice.stage);
            // Octant k moves backwards along axis a when bit a of k is set.
            let side = |axis: u32| match (self.sections == OCTANTS, section & (1 << axis) != 0) {
                (false, _) => 0i32,
                (true, false) => 1,
                (true, true) => -1,
            };
            let base = section * section_words;
            // Even stages write `scratch`, odd ones this section of `result`, the last (z)
            // included.
            let set = &cells.sets[usize::from(stage % 2 == 1)];
            let (dst, source_base, destination_base) = if stage % 2 == 0 {
                (&cells.scratch, base, 0)
            } else {
                (&cells.result, 0, base)
            };
            let push = DistancePush {
                side: [side(0), side(1), side(2)],
                source_base: source_base as i32,
                destination_base: destination_base as i32,
                z_first: slice.z_first as i32,
                ..shared
            };
            stages[stage as usize].record_dispatch(
                cmd,
                &kernels.layout,
                set,
                bytemuck::bytes_of(&push),
                [
                    words_per_row.div_ceil(4),
                    cy.div_ceil(4),
                    (slice.z_end - slice.z_first).div_ceil(4),
                ],
            );
            barrier::buffer(device, cmd, dst, COMPUTE_WRITE, COMPUTE_READ_WRITE);
        }
        // Candidates (distance 0) are the same in every section: copy the iso value's first.
        if let (Some(readback), Some(section)) = (&cells.readback, work.copy) {
            barrier::buffer(device, cmd, &cells.result, COMPUTE_WRITE, TRANSFER_READ);
            let offset = u64::from(section * section_words) * 4;
            record_copy_range(
                device,
                cmd,
                &cells.result,
                offset,
                readback,
                readback.size(),
            );
            barrier::buffer(device, cmd, readback, TRANSFER_WRITE, HOST_READ);
        }
        if let Some(timer) = timer {
            timer.record_end(cmd);
        }
        Ok(())
    }

    /// Marks `work`'s sections as built once it is recorded for a frame that will run
    /// (later frames on the queue see them through its barriers). `fenced`: its
    /// submission has completed, so its timer and section copy are read here (the
    /// standalone path; the host's submissions are not waited for).
    pub fn complete_build(&mut self, work: &BuildWork, fenced: bool) -> Result<()> {
        if self.cells.is_none() {
            self.built_sections = u8::MAX;
            return Ok(());
        }
        self.built_sections |= work.finished;
        if !fenced || work.is_empty() {
            return Ok(());
        }
        if let (true, Some(timer)) = (work.timed, &self.timer) {
            let time = timer.read()?;
            self.build_time = Some(self.build_time.unwrap_or_default() + time);
            self.budget.observe(work.cells(), time);
        }
        if work.copy.is_some() {
            self.copied = true;
            self.candidates = self
                .cells
                .as_ref()
                .and_then(|c| c.readback.as_ref())
                .and_then(|readback| candidate_boxes(readback.mapped(), self.cell_dims));
            if let Some(boxes) = &self.candidates {
                log::info!("culling by {} boxes of candidate cells", boxes.len());
            }
        }
        Ok(())
    }
}
