//! The distance maps of the skipping traversal, rebuilt whenever the iso value changes:
//! each macrocell's chessboard distance (in macrocells) to the nearest macrocell whose range
//! holds the iso value, computed on the host, and each cell's chessboard distance (in
//! cells) to the nearest candidate cell, built on the GPU by `glsl/distance.comp` from it.

use std::collections::{HashMap, VecDeque};
use std::sync::Arc;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::error::Result;
use crate::shaders;
use crate::vk::buffer::{record_barrier, Buffer};
use crate::vk::context::Device;
use crate::vk::pipeline::{Binding, ComputePipeline, DescriptorSet, PipelineLayout, Resource};

const BINDINGS: [Binding; 5] = [
    Binding::SampledImage,
    Binding::Storage,
    Binding::Storage,
    Binding::Storage,
    Binding::Storage,
];
const PUSH_BYTES: u32 = 64;
/// The cap R of the per-cell transforms, in cells: leaps reach at least this far from
/// candidates where the macrocell bound is smaller.
pub(crate) const CELL_CAP: u32 = 8;
/// Distances are stored in bytes; larger ones are clamped (still a lower bound).
const MAX_DISTANCE: u32 = 255;

/// The build kernel's layout and its variants (range format × where candidates come from).
pub(crate) struct DistanceKernels {
    layout: PipelineLayout,
    /// Per (packed 16-bit ranges, per-cell ranges): the four stages.
    pipelines: HashMap<(bool, bool), [ComputePipeline; 4]>,
}

impl DistanceKernels {
    pub fn new(device: &Arc<Device>) -> Result<Self> {
        Ok(Self {
            layout: PipelineLayout::new(device, &BINDINGS, PUSH_BYTES)?,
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
                        (0, u32::from(packed16)),
                        (1, u32::from(cell_ranges)),
                        (2, stage),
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
}

/// One volume's distance maps.
pub(crate) struct DistanceMap {
    /// One `u32` per macrocell, x fastest.
    pub macro_distance: Buffer,
    cells: Option<CellMaps>,
    cell_dims: [u32; 3],
    macro_dims: [u32; 3],
    macro_size: u32,
    /// The iso value (GPU units, as bits) the maps hold, if built.
    built_for: Option<u32>,
    /// GPU time of the last build of the per-cell map.
    pub build_time: Option<std::time::Duration>,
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
    /// storage-buffer range). `ranges` and `volume` are what the build reads.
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
            let map = |name: &str| {
                Buffer::new(
                    device,
                    name,
                    cell_bytes,
                    // Copied out only by the tests.
                    vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC,
                    MemoryLocation::GpuOnly,
                )
            };
            let (result, scratch) = (map("cell distances")?, map("cell distance scratch")?);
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
            Some(CellMaps {
                result,
                scratch,
                sets,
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
            built_for: None,
            build_time: None,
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

    /// Bytes on the device.
    pub fn bytes(&self) -> u64 {
        self.macro_distance.size()
            + self
                .cells
                .as_ref()
                .map_or(0, |c| c.result.size() + c.scratch.size())
    }

    /// Whether the maps hold `iso_gpu`.
    pub fn is_built_for(&self, iso_gpu: f32) -> bool {
        self.built_for == Some(iso_gpu.to_bits())
    }

    /// Writes the macrocell map for `active` (one flag per macrocell, x fastest). No
    /// pending work may read it. The maps hold no iso value until `mark_built`.
    pub fn write_macro_level(&mut self, active: &[bool]) {
        self.built_for = None;
        let distances = chessboard_distances(active, self.macro_dims);
        let bytes: Vec<u8> = distances.iter().flat_map(|d| d.to_ne_bytes()).collect();
        self.macro_distance.write(&bytes);
    }

    /// Records the per-cell build for `iso_gpu` (after `write_macro_level`; `bounds16` as
    /// `params::iso_16bit_bounds` gives them for packed ranges), ending with
    /// a barrier that makes the map visible to later compute reads. Nothing to record
    /// without the per-cell level.
    pub fn record_cell_build(
        &self,
        device: &Arc<Device>,
        kernels: &mut DistanceKernels,
        cmd: vk::CommandBuffer,
        (packed16, cell_ranges): (bool, bool),
        iso_gpu: f32,
        bounds16: [f32; 2],
    ) -> Result<()> {
        let Some(cells) = &self.cells else {
            return Ok(());
        };
        kernels.ensure(device, packed16, cell_ranges)?;
        let stages = &kernels.pipelines[&(packed16, cell_ranges)];
        let [cx, cy, cz] = self.cell_dims;
        let words_per_row = cx.div_ceil(4);
        let [mx, my, mz] = self.macro_dims;
        // Even stages write `scratch`, odd ones `result`: the last (z) leaves it in `result`.
        for stage in 0..4u32 {
            let set = &cells.sets[usize::from(stage % 2 == 1)];
            let dst = if stage % 2 == 0 {
                &cells.scratch
            } else {
                &cells.result
            };
            let mut push = Vec::with_capacity(PUSH_BYTES as usize);
            for word in [cx, cy, cz, words_per_row, mx, my, mz, self.macro_size] {
                push.extend_from_slice(&word.to_ne_bytes());
            }
            for value in [iso_gpu, bounds16[0], bounds16[1], 0.0] {
                push.extend_from_slice(&value.to_ne_bytes());
            }
            for word in [CELL_CAP.max(self.macro_size), 0, 0, 0] {
                push.extend_from_slice(&word.to_ne_bytes());
            }
            stages[stage as usize].record_dispatch(
                cmd,
                &kernels.layout,
                set,
                &push,
                [words_per_row.div_ceil(4), cy.div_ceil(4), cz.div_ceil(4)],
            );
            record_barrier(
                device,
                cmd,
                dst,
                (
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::SHADER_WRITE,
                ),
                (
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
                ),
            );
        }
        Ok(())
    }

    /// Marks the maps as holding `iso_gpu`, built in `build_time`.
    pub fn mark_built(&mut self, iso_gpu: f32, build_time: Option<std::time::Duration>) {
        self.built_for = Some(iso_gpu.to_bits());
        self.build_time = build_time;
    }
}

/// Exact chessboard distance from each cell of a `dims` grid to the nearest `active` one
/// (breadth-first over the 26 neighbours: each step changes the distance by at most one,
/// and a diagonal path reaches any cell at exactly its distance), clamped to
/// `MAX_DISTANCE`; all `MAX_DISTANCE` when nothing is active.
pub(crate) fn chessboard_distances(active: &[bool], dims: [u32; 3]) -> Vec<u32> {
    let [nx, ny, nz] = dims.map(|d| d as usize);
    let mut distance = vec![MAX_DISTANCE; active.len()];
    let mut queue = VecDeque::new();
    for (i, _) in active.iter().enumerate().filter(|(_, &a)| a) {
        distance[i] = 0;
        queue.push_back(i);
    }
    while let Some(i) = queue.pop_front() {
        let next = distance[i] + 1;
        if next >= MAX_DISTANCE {
            continue;
        }
        let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
        for dz in z.saturating_sub(1)..=(z + 1).min(nz - 1) {
            for dy in y.saturating_sub(1)..=(y + 1).min(ny - 1) {
                for dx in x.saturating_sub(1)..=(x + 1).min(nx - 1) {
                    let j = dx + nx * (dy + ny * dz);
                    if distance[j] > next {
                        distance[j] = next;
                        queue.push_back(j);
                    }
                }
            }
        }
    }
    distance
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: the smallest max-norm offset to an active cell.
    fn brute(active: &[bool], dims: [u32; 3]) -> Vec<u32> {
        let [nx, ny, nz] = dims.map(|d| d as i64);
        let cells: Vec<[i64; 3]> = (0..nx * ny * nz)
            .map(|i| [i % nx, (i / nx) % ny, i / (nx * ny)])
            .collect();
        cells
            .iter()
            .map(|c| {
                cells
                    .iter()
                    .zip(active)
                    .filter(|(_, &a)| a)
                    .map(|(a, _)| (0..3).map(|k| (a[k] - c[k]).abs()).max().unwrap() as u32)
                    .min()
                    .unwrap_or(MAX_DISTANCE)
                    .min(MAX_DISTANCE)
            })
            .collect()
    }

    #[test]
    fn breadth_first_matches_brute_force() {
        let dims = [7, 5, 6];
        let n = 7 * 5 * 6;
        // A few scattered active cells, deterministic.
        for seed in 0..5u64 {
            let mut state = seed * 2654435761 + 1;
            let active: Vec<bool> = (0..n)
                .map(|_| {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    (state >> 33) % 23 == 0
                })
                .collect();
            assert_eq!(chessboard_distances(&active, dims), brute(&active, dims));
        }
        assert!(chessboard_distances(&vec![false; n], dims)
            .iter()
            .all(|&d| d == MAX_DISTANCE));
    }
}
