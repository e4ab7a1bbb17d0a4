//! The distance maps of the skipping traversal, rebuilt whenever the iso value changes:
//! each macrocell's chessboard distance (in macrocells) to the nearest macrocell whose range
//! holds the iso value, computed on the host, and each cell's chessboard distance (in
//! cells) to the nearest candidate cell, built on the GPU by `glsl/distance.comp` from it.
//! Where the device allows, the per-cell map has one section per octant of ray directions,
//! counting only the candidates a ray of that octant can reach (each at least the plain
//! distance, often far more just past a surface); sections are built when a frame first
//! has rays in their octant.

use std::collections::HashMap;
use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::oracle::chessboard_distances;
use super::range::GpuIsos;
use crate::error::Result;
use crate::render::gpu_layout::DistancePush;
use crate::render::kernel_ids::distance as spec;
use crate::shaders;
use crate::vk::barrier::{
    self, COMPUTE_READ_WRITE, COMPUTE_WRITE, HOST_READ, TRANSFER_READ, TRANSFER_WRITE,
};
use crate::vk::buffer::{record_copy_range, Buffer};
use crate::vk::context::Device;
use crate::vk::pipeline::{Binding, ComputePipeline, DescriptorSet, PipelineLayout, Resource};

const BINDINGS: [Binding; 5] = [
    Binding::SampledImage,
    Binding::Storage,
    Binding::Storage,
    Binding::Storage,
    Binding::Storage,
];
/// Octant maps: one section per octant of ray directions (bit a set: negative along a).
pub(crate) const OCTANTS: u32 = 8;
/// The cap R of the per-cell transforms, in cells: leaps reach at least this far from
/// candidates where the macrocell bound is smaller.
pub(crate) const CELL_CAP: u32 = 8;
/// Distances are stored in bytes; larger ones are clamped (still a lower bound).
pub(crate) const MAX_DISTANCE: u32 = 255;
/// Per-cell maps up to this size are read back after each build, for the host to cull
/// pixel blocks by the candidate cells themselves (Bucky's map is 76 KiB).
const READBACK_BYTES: u64 = 1 << 20;
/// More candidate boxes than this cost the host more per frame than finer culling saves:
/// it then culls by macrocells.
const MAX_CANDIDATE_BOXES: usize = 1 << 14;

/// The build kernel's layout and its variants (range format × where candidates come from).
pub(crate) struct DistanceKernels {
    layout: PipelineLayout,
    /// Per (packed 16-bit ranges, per-cell ranges): the four stages.
    pipelines: HashMap<(bool, bool), [ComputePipeline; 4]>,
}

impl DistanceKernels {
    pub fn new(device: &Arc<Device>) -> Result<Self> {
        Ok(Self {
            layout: PipelineLayout::new(
                device,
                &BINDINGS,
                std::mem::size_of::<DistancePush>() as u32,
            )?,
            pipelines: HashMap::new(),
        })
    }

    fn ensure(&mut self, device: &Arc<Device>, packed16: bool, cell_ranges: bool) -> Result<()> {
        if !self.pipelines.contains_key(&(packed16, cell_ranges)) {
            let stage = |stage: u32| {
                ComputePipeline::new(
                    device,
                    &self.layout,
                    "distance",
                    shaders::DISTANCE,
                    &[
                        (spec::PACKED16, u32::from(packed16)),
                        (spec::CELL_RANGES, u32::from(cell_ranges)),
                        (spec::STAGE, stage),
                    ],
                )
            };
            let stages = [stage(0)?, stage(1)?, stage(2)?, stage(3)?];
            self.pipelines.insert((packed16, cell_ranges), stages);
        }
        Ok(())
    }
}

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
    /// One `u32` per macrocell, x fastest.
    pub macro_distance: Buffer,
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
    /// GPU time of the per-cell builds for the current iso value, all sections together.
    pub build_time: Option<std::time::Duration>,
    /// The candidate cells of the built map as boxes (voxel-index corners), for small maps
    /// with few enough of them.
    candidates: Option<Vec<[[u32; 3]; 2]>>,
}

impl DistanceMap {
    /// Bytes the maps of a volume with `cell_dims` cells and `macro_count` macrocells take:
    /// (per-cell map, macrocell map).
    pub fn sizes(cell_dims: [u32; 3], macro_count: u64) -> (u64, u64) {
        let words =
            u64::from(cell_dims[0].div_ceil(4)) * u64::from(cell_dims[1]) * u64::from(cell_dims[2]);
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
        macro_dims: [u32; 3],
        macro_size: u32,
        with_cells: bool,
        sections: u32,
    ) -> Result<Self> {
        let macro_count = macro_dims.iter().map(|&d| u64::from(d)).product::<u64>();
        let (cell_bytes, macro_bytes) = Self::sizes(cell_dims, macro_count);
        let macro_distance = Buffer::new(
            device,
            "macrocell distances",
            macro_bytes,
            vk::BufferUsageFlags::STORAGE_BUFFER,
            MemoryLocation::CpuToGpu,
        )?;
        let cells = if with_cells {
            let map = |name: &str, bytes: u64| {
                Buffer::new(
                    device,
                    name,
                    bytes,
                    vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC,
                    MemoryLocation::GpuOnly,
                )
            };
            let result = map("cell distances", cell_bytes * u64::from(sections))?;
            let scratch = map("cell distance scratch", cell_bytes)?;
            let sets = [
                DescriptorSet::new(device, &kernels.layout)?,
                DescriptorSet::new(device, &kernels.layout)?,
            ];
            for (set, (src, dst)) in sets.iter().zip([(&result, &scratch), (&scratch, &result)]) {
                set.write(&[
                    (0, Resource::SampledImage(volume.0, volume.1)),
                    (1, Resource::Buffer(ranges)),
                    (2, Resource::Buffer(&macro_distance)),
                    (3, Resource::Buffer(src)),
                    (4, Resource::Buffer(dst)),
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
            macro_distance,
            cells,
            cell_dims,
            macro_dims,
            macro_size,
            sections: if with_cells { sections } else { 1 },
            built_for: None,
            built_sections: 0,
            build_time: None,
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
            .map_or(&self.macro_distance, |c| &c.result)
    }

    /// Bytes on the device (the host-visible readback included).
    pub fn bytes(&self) -> u64 {
        self.macro_distance.size()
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
            let [cx, cy, cz] = self.cell_dims;
            cx.div_ceil(4) * cy * cz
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

    /// Writes the macrocell map for `active` (one flag per macrocell, x fastest) for
    /// `iso`, dropping every per-cell section. No pending work may read them.
    pub fn write_macro_level(&mut self, active: &[bool], iso: &GpuIsos) {
        self.built_for = Some(*iso);
        self.built_sections = 0;
        self.build_time = None;
        self.candidates = None;
        let distances = chessboard_distances(active, self.macro_dims);
        let bytes: Vec<u8> = distances.iter().flat_map(|d| d.to_ne_bytes()).collect();
        self.macro_distance.write(&bytes);
    }

    /// Records the per-cell build of `sections` (bit k: section k) for `iso` (after
    /// `write_macro_level`), ending with a barrier that makes the map visible to later
    /// compute reads, and, with the iso value's first build of a small map, a copy of one
    /// section for the host. Nothing to record without the per-cell level.
    pub fn record_cell_build(
        &self,
        device: &Arc<Device>,
        kernels: &mut DistanceKernels,
        cmd: vk::CommandBuffer,
        (packed16, cell_ranges): (bool, bool),
        iso: &GpuIsos,
        sections: u8,
    ) -> Result<()> {
        let Some(cells) = &self.cells else {
            return Ok(());
        };
        kernels.ensure(device, packed16, cell_ranges)?;
        let stages = &kernels.pipelines[&(packed16, cell_ranges)];
        let [cx, cy, cz] = self.cell_dims;
        let words_per_row = cx.div_ceil(4);
        let section_words = words_per_row * cy * cz;
        let signed = |v: [u32; 3]| v.map(|c| c as i32);
        let (iso_count, iso_words) = iso.push_words(packed16 && cell_ranges);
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
        let mut first = None;
        for section in (0..self.sections).filter(|k| sections & (1 << k) != 0) {
            first.get_or_insert(section);
            // Octant k moves backwards along axis a when bit a of k is set.
            let side = |axis: u32| match (self.sections == OCTANTS, section & (1 << axis) != 0) {
                (false, _) => 0i32,
                (true, false) => 1,
                (true, true) => -1,
            };
            let base = section * section_words;
            // Even stages write `scratch`, odd ones this section of `result`, the last (z)
            // included.
            for stage in 0..4u32 {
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
                    ..shared
                };
                stages[stage as usize].record_dispatch(
                    cmd,
                    &kernels.layout,
                    set,
                    bytemuck::bytes_of(&push),
                    [words_per_row.div_ceil(4), cy.div_ceil(4), cz.div_ceil(4)],
                );
                barrier::buffer(device, cmd, dst, COMPUTE_WRITE, COMPUTE_READ_WRITE);
            }
        }
        // Candidates (distance 0) are the same in every section: copy the iso value's first.
        let first_build = self.built_sections == 0;
        if let (Some(readback), Some(section), true) = (&cells.readback, first, first_build) {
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
        Ok(())
    }

    /// Marks `sections` as built for the current iso value in `build_time` (their
    /// submission has completed: a readback recorded with them is read here).
    pub fn mark_built(&mut self, sections: u8, build_time: Option<std::time::Duration>) {
        if self.cells.is_none() {
            self.built_sections = u8::MAX;
            return;
        }
        let first_build = self.built_sections == 0;
        self.built_sections |= sections;
        if let Some(time) = build_time {
            self.build_time = Some(self.build_time.unwrap_or_default() + time);
        }
        if first_build {
            self.candidates = self
                .cells
                .as_ref()
                .and_then(|c| c.readback.as_ref())
                .and_then(|readback| candidate_boxes(readback.mapped(), self.cell_dims));
            if let Some(boxes) = &self.candidates {
                log::info!("culling by {} boxes of candidate cells", boxes.len());
            }
        }
    }
}

/// The cells at distance 0 of a per-cell map (`map`: bytes, rows of whole words), merged
/// into boxes (voxel-index corners): runs along x, then runs of equal runs along y.
/// `None` when there are more than `MAX_CANDIDATE_BOXES`.
fn candidate_boxes(map: &[u8], cell_dims: [u32; 3]) -> Option<Vec<[[u32; 3]; 2]>> {
    let [cx, cy, cz] = cell_dims;
    let row_bytes = 4 * cx.div_ceil(4) as usize;
    let mut boxes: Vec<[[u32; 3]; 2]> = Vec::new();
    // Runs (x0, x1) of the previous row, with the box each extends.
    let mut open: HashMap<(u32, u32), usize> = HashMap::new();
    let mut next_open = HashMap::new();
    for z in 0..cz {
        open.clear();
        for y in 0..cy {
            let row = &map[row_bytes * (y + cy * z) as usize..][..cx as usize];
            next_open.clear();
            let mut x = 0;
            while x < cx {
                if row[x as usize] != 0 {
                    x += 1;
                    continue;
                }
                let x0 = x;
                while x < cx && row[x as usize] == 0 {
                    x += 1;
                }
                let index = match open.get(&(x0, x)) {
                    Some(&index) => {
                        boxes[index][1][1] = y + 1;
                        index
                    }
                    None => {
                        if boxes.len() == MAX_CANDIDATE_BOXES {
                            return None;
                        }
                        boxes.push([[x0, y, z], [x, y + 1, z + 1]]);
                        boxes.len() - 1
                    }
                };
                next_open.insert((x0, x), index);
            }
            std::mem::swap(&mut open, &mut next_open);
        }
    }
    Some(boxes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candidate_boxes_cover_exactly_the_zero_cells() {
        let dims = [7u32, 5, 4];
        let row_bytes = 4 * dims[0].div_ceil(4) as usize;
        let mut map = vec![9u8; row_bytes * 5 * 4];
        let mut zero = vec![false; 7 * 5 * 4];
        let mut state = 12345u32;
        for z in 0..4 {
            for y in 0..5 {
                for x in 0..7 {
                    state = state.wrapping_mul(1664525).wrapping_add(1013904223);
                    // Rows that repeat along y (mergeable) and random ones.
                    let on = if z < 2 {
                        (2..5).contains(&x)
                    } else {
                        state >> 30 == 0
                    };
                    if on {
                        map[row_bytes * (y + 5 * z) + x] = 0;
                        zero[x + 7 * (y + 5 * z)] = true;
                    }
                }
            }
        }
        // Padding bytes past the row end are never candidates.
        map[row_bytes - 1] = 0;
        let boxes = candidate_boxes(&map, dims).unwrap();
        let mut covered = vec![0u32; zero.len()];
        for [lo, hi] in &boxes {
            for z in lo[2]..hi[2] {
                for y in lo[1]..hi[1] {
                    for x in lo[0]..hi[0] {
                        covered[(x + 7 * (y + 5 * z)) as usize] += 1;
                    }
                }
            }
        }
        for (i, (&c, &z)) in covered.iter().zip(&zero).enumerate() {
            assert_eq!(c, u32::from(z), "cell {i}");
        }
        // The two repeated slices merge into one box each.
        assert_eq!(boxes.iter().filter(|b| b[0][2] < 2).count(), 2);
    }
}
