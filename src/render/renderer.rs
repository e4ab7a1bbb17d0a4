//! The `Renderer`: owns a volume on the GPU, its min/max macrocells, the kernel variants
//! and the output images; renders a `Frame` per call.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::camera::Camera;
use super::cull::{BlockMask, BLOCK};
use super::distance::{DistanceKernels, DistanceMap, OCTANTS};
use super::frame::{Frame, FrameCounters};
use super::params::{self, VolumeLayout, PARAMS_BYTES};
use super::settings::{RangeTest, RenderSettings};
use crate::error::{invalid, Error, Result};
use crate::shaders;
use crate::vk::buffer::Buffer;
use crate::vk::commands::{Commands, DEFAULT_TIMEOUT};
use crate::vk::image::{image_barrier, Image2d, Image3d, Sampler};
use crate::vk::pipeline::{Binding, ComputePipeline, DescriptorSet, PipelineLayout, Resource};
use crate::vk::timer::GpuTimer;
use crate::vk::Context;
use crate::volume::{GpuEncoding, Volume};

/// Cells per macrocell edge of the empty-space-skipping grid for large volumes.
pub const MACROCELL_CELLS: u32 = 8;

/// The macrocell edge (in cells) used for a volume of `dims` samples: 2 for small volumes
/// (at most 64 samples per axis), whose frames are mostly per-ray cost, so that the
/// per-tile culling that projects macrocells is finer.
pub fn macrocell_cells_for(dims: [u32; 3]) -> u32 {
    if dims.iter().all(|&d| d <= 64) {
        MACROCELL_CELLS / 4
    } else {
        MACROCELL_CELLS
    }
}
const COUNTER_WORDS: u64 = 6;
const RAYCAST_BINDINGS: [Binding; 9] = [
    Binding::Uniform,
    Binding::SampledImage,
    Binding::StorageImage,
    Binding::StorageImage,
    Binding::Storage,
    Binding::Storage,
    Binding::StorageImage,
    Binding::Storage,
    Binding::Storage,
];
/// Default for the most device memory the octant sections of a per-cell distance map may
/// take (8 bytes per cell: up to about 128³ cells). Larger maps cost more to build per iso
/// value than they save per frame on lavapipe (README: Bonsai's 133 MB took 2.3 s for the
/// bench's octants against 0.48 s for one map, for 10 % shorter frames).
pub const OCTANT_MAP_BUDGET: u64 = 16 << 20;
/// Workgroups per row of a tiled dispatch (under every device's maxComputeWorkGroupCount.x).
const TILES_PER_ROW: u32 = 4096;
const RANGES_BINDINGS: [Binding; 2] = [Binding::SampledImage, Binding::Storage];

/// What set_volume built on the GPU, for the record.
#[derive(Clone, Copy, Debug, serde::Serialize)]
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
    /// GPU time of the two min/max kernels (cells and macrocells).
    #[serde(serialize_with = "crate::render::serialize_ms")]
    pub minmax_gpu_time: Option<Duration>,
    /// Host time of the whole upload and build.
    #[serde(serialize_with = "crate::render::serialize_ms_plain")]
    pub upload_wall_time: Duration,
}

/// The volume's 3D image: uploaded by isocast, or the host's own.
enum VolumeImage {
    Owned(Image3d),
    Host(vk::ImageView),
}

impl VolumeImage {
    fn view(&self) -> vk::ImageView {
        match self {
            VolumeImage::Owned(image) => image.view(),
            VolumeImage::Host(view) => *view,
        }
    }
}

struct GpuVolume {
    image: VolumeImage,
    /// Read only through descriptor sets (the distance build's), which do not borrow it.
    #[allow(dead_code)]
    ranges: Buffer,
    packed16: bool,
    /// The ranges buffer holds the per-cell level.
    cell_level: bool,
    /// The macrocell level as the kernel stores it (one word per entry when packed, else two).
    macro_words: Vec<u32>,
    /// Skipping's distance maps, rebuilt when the iso value changes.
    distance: DistanceMap,
    layout: VolumeLayout,
    stats: VolumeStats,
}

/// One frame's dispatch, worked out by `plan`.
struct Plan {
    params: Vec<u8>,
    variant: Variant,
    groups: [u32; 3],
    /// Only the box's rectangle (or the listed tiles) is dispatched.
    clipped: bool,
    /// Tiles to dispatch, one workgroup each, when culling per tile pays.
    tiles: Option<Vec<u32>>,
}

/// Host-owned storage images that [`Renderer::record`] writes.
#[derive(Clone, Copy, Debug)]
pub struct HostTarget {
    /// View of an `R8G8B8A8_UNORM` storage image: the shaded colour.
    pub color: vk::ImageView,
    /// View of an `R32_SFLOAT` storage image: distance to the hit, `+inf` for a miss.
    pub depth: vk::ImageView,
    /// Width of both images in pixels.
    pub width: u32,
    /// Height of both images in pixels.
    pub height: u32,
}

/// What the renderer keeps for recording into host command buffers: its own descriptor
/// set, parameters and timer, so the standalone path can run in between.
struct HostRecording {
    set: DescriptorSet,
    params: Buffer,
    timer: Option<GpuTimer>,
    placeholder_normals: Image2d,
    timed: bool,
}

struct Targets {
    color: Image2d,
    depth: Image2d,
    normal: Image2d,
    color_readback: Buffer,
    depth_readback: Buffer,
    normal_readback: Buffer,
    /// The tile list of a tiled dispatch (host-written each frame).
    tiles: Buffer,
}

#[derive(Clone, Copy, PartialEq, Eq, Hash)]
struct Variant {
    method: u32,
    normals: u32,
    range_test: u32,
    skipping: bool,
    counters: bool,
    secant: bool,
    normals_out: bool,
    distance_cells: bool,
    tiled: bool,
    workgroup: [u32; 2],
}

/// A ray caster bound to one [`Context`]. One renderer is used by one thread at a time;
/// several renderers may share a context across threads.
pub struct Renderer {
    // Declared first so it drops first: waiting for in-flight work before anything it uses.
    commands: Commands,
    timer: Option<GpuTimer>,
    host: HostRecording,
    set: DescriptorSet,
    ranges_set: DescriptorSet,
    pipelines: HashMap<Variant, ComputePipeline>,
    /// ranges.comp by [packed 16-bit][cell level].
    ranges: [[ComputePipeline; 2]; 2],
    ranges_layout: PipelineLayout,
    distance_kernels: DistanceKernels,
    layout: PipelineLayout,
    params: Buffer,
    counters: Buffer,
    volume: Option<GpuVolume>,
    targets: Option<Targets>,
    sampler: Sampler,
    descriptors_dirty: bool,
    timeout: Duration,
    macrocell_cells: Option<u32>,
    cell_ranges_wanted: bool,
    octant_map_budget: u64,
    ctx: Context,
}

impl Renderer {
    /// Creates the pipelines, buffers and GPU timer on `ctx`; without timestamps, frames
    /// carry no GPU time.
    pub fn new(ctx: &Context) -> Result<Self> {
        let device = &ctx.device;
        let layout = PipelineLayout::new(device, &RAYCAST_BINDINGS, 0)?;
        let ranges_layout = PipelineLayout::new(device, &RANGES_BINDINGS, 36)?;
        let ranges_kernel = |packed16: bool, cells: bool| {
            ComputePipeline::new(
                device,
                &ranges_layout,
                "ranges",
                shaders::RANGES,
                &[(0, u32::from(packed16)), (1, u32::from(cells))],
            )
        };
        let ranges = [
            [ranges_kernel(false, false)?, ranges_kernel(false, true)?],
            [ranges_kernel(true, false)?, ranges_kernel(true, true)?],
        ];
        let timer = match GpuTimer::new(device) {
            Ok(t) => Some(t),
            Err(e) => {
                log::warn!("{e}; frames will carry no GPU time");
                None
            }
        };
        let host = HostRecording {
            set: DescriptorSet::new(device, &layout)?,
            params: Buffer::new(
                device,
                "host params",
                PARAMS_BYTES,
                vk::BufferUsageFlags::UNIFORM_BUFFER,
                MemoryLocation::CpuToGpu,
            )?,
            timer: GpuTimer::new(device).ok(),
            placeholder_normals: Image2d::new_storage(
                device,
                "unused normals",
                1,
                1,
                vk::Format::R32G32B32A32_SFLOAT,
            )?,
            timed: false,
        };
        let mut commands = Commands::new(device)?;
        let cmd = commands.begin()?;
        image_barrier(
            device,
            cmd,
            host.placeholder_normals.raw(),
            vk::ImageLayout::UNDEFINED,
            vk::ImageLayout::GENERAL,
            (
                vk::PipelineStageFlags::TOP_OF_PIPE,
                vk::AccessFlags::empty(),
            ),
            (
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::AccessFlags::SHADER_WRITE,
            ),
        );
        commands.submit_and_wait(DEFAULT_TIMEOUT)?;
        Ok(Self {
            commands,
            timer,
            host,
            set: DescriptorSet::new(device, &layout)?,
            ranges_set: DescriptorSet::new(device, &ranges_layout)?,
            pipelines: HashMap::new(),
            ranges,
            ranges_layout,
            distance_kernels: DistanceKernels::new(device)?,
            layout,
            params: Buffer::new(
                device,
                "params",
                PARAMS_BYTES,
                vk::BufferUsageFlags::UNIFORM_BUFFER,
                MemoryLocation::CpuToGpu,
            )?,
            counters: Buffer::new(
                device,
                "counters",
                COUNTER_WORDS * 4,
                vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )?,
            volume: None,
            targets: None,
            sampler: Sampler::linear_clamp(device)?,
            descriptors_dirty: true,
            timeout: DEFAULT_TIMEOUT,
            macrocell_cells: None,
            cell_ranges_wanted: true,
            octant_map_budget: OCTANT_MAP_BUDGET,
            ctx: ctx.clone(),
        })
    }

    /// The context this renderer was made on.
    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// How long a submission may take before it becomes [`Error::Timeout`].
    pub fn set_timeout(&mut self, timeout: Duration) {
        self.timeout = timeout;
    }

    /// The statistics of the current volume's upload, if one is set.
    pub fn volume_stats(&self) -> Option<VolumeStats> {
        self.volume.as_ref().map(|v| v.stats)
    }

    /// Uploads a volume (streamed through a bounded staging buffer) and builds its
    /// macrocell min/max grid on the GPU.
    pub fn set_volume(&mut self, volume: &Volume) -> Result<VolumeStats> {
        let started = Instant::now();
        if volume.dims.iter().any(|&d| d < 2) {
            return Err(Error::BadVolume(format!(
                "{:?} needs at least 2 samples along every axis",
                volume.dims
            )));
        }
        let device = self.ctx.device.clone();
        let encoding = volume.encoding();
        let image_bytes = volume.sample_count() as u64 * encoding.texel_bytes;
        let heap = device.info.device_local_heap_bytes;
        if heap > 0 && image_bytes > heap {
            return Err(Error::OverLimit {
                what: "volume image size in bytes".into(),
                value: image_bytes,
                limit: heap,
            });
        }
        // The old volume's descriptors point at resources we are about to replace.
        self.commands.wait(self.timeout)?;
        self.volume = None;
        self.descriptors_dirty = true;
        let name = format!(
            "volume {} {}x{}x{}",
            volume.name, volume.dims[0], volume.dims[1], volume.dims[2]
        );
        let image = Image3d::new(&device, &name, volume.dims, encoding.format)?;
        let slice = volume.dims[0] as usize * volume.dims[1] as usize;
        image.upload(
            &mut self.commands,
            encoding.texel_bytes,
            self.timeout,
            |z0, _z1, out| volume.encode_into(z0 as usize * slice, out),
        )?;
        self.build_structure(
            VolumeImage::Owned(image),
            volume.dims,
            volume.spacing,
            encoding,
            image_bytes,
            started,
        )
    }

    /// Uses the host's own 3D image as the volume instead of uploading one, and builds
    /// the min/max structure from it. `encoding` says how its texels map to data units
    /// (`gpu = scale · value + offset`, as [`GpuEncoding`] for isocast's own uploads).
    ///
    /// # Safety
    /// - `view` is a 3D view of an image of this context's device with `dims` texels,
    ///   `SAMPLED` usage and a format that supports linear filtering, equal to
    ///   `encoding.format`; the image is in `SHADER_READ_ONLY_OPTIMAL` layout, with its
    ///   writes made visible to compute-shader reads, whenever isocast's work runs.
    /// - The view outlives the renderer's use of it (until the next `set_volume*` or drop).
    pub unsafe fn set_volume_image(
        &mut self,
        view: vk::ImageView,
        dims: [u32; 3],
        spacing: [f32; 3],
        encoding: GpuEncoding,
    ) -> Result<VolumeStats> {
        let started = Instant::now();
        if dims.iter().any(|&d| d < 2) {
            return Err(Error::BadVolume(format!(
                "{dims:?} needs at least 2 samples along every axis"
            )));
        }
        if spacing.iter().any(|&s| !(s.is_finite() && s > 0.0)) {
            return Err(Error::BadVolume(format!(
                "spacing {spacing:?} must be positive and finite"
            )));
        }
        self.commands.wait(self.timeout)?;
        self.volume = None;
        self.descriptors_dirty = true;
        self.build_structure(VolumeImage::Host(view), dims, spacing, encoding, 0, started)
    }

    fn build_structure(
        &mut self,
        image: VolumeImage,
        dims: [u32; 3],
        spacing: [f32; 3],
        encoding: GpuEncoding,
        image_bytes: u64,
        started: Instant,
    ) -> Result<VolumeStats> {
        let device = self.ctx.device.clone();
        let macro_size = self
            .macrocell_cells
            .unwrap_or_else(|| macrocell_cells_for(dims));
        let macro_dims = dims.map(|d| (d - 1).div_ceil(macro_size));
        let cells = dims.map(|d| d - 1);
        let count = |g: [u32; 3]| g.iter().map(|&c| u64::from(c)).product::<u64>();
        let (cell_count, macro_count) = (count(cells), count(macro_dims));
        // 16-bit data packs min | max into one word per entry; f32 data takes two.
        let packed16 = encoding.format == vk::Format::R16_UNORM;
        let entry_bytes = if packed16 { 4 } else { 8 };
        let max_range = u64::from(device.info.max_storage_buffer_range);
        // The cell level is left out when the buffer would exceed the device's limit.
        let cell_level =
            self.cell_ranges_wanted && (cell_count + macro_count) * entry_bytes <= max_range;
        let stored_cells = if cell_level { cell_count } else { 0 };
        let range_bytes = (stored_cells + macro_count) * entry_bytes;
        if range_bytes > max_range {
            return Err(Error::OverLimit {
                what: "macrocell min/max buffer in bytes".into(),
                value: range_bytes,
                limit: max_range,
            });
        }
        if !cell_level {
            log::info!("per-cell ranges ({} bytes) exceed maxStorageBufferRange ({max_range}): cells test their corners", cell_count * entry_bytes);
        }
        let ranges = Buffer::new(
            &device,
            "cell and macrocell ranges",
            range_bytes,
            vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::GpuOnly,
        )?;
        self.ranges_set.write(&[
            (0, Resource::SampledImage(image.view(), self.sampler.raw)),
            (1, Resource::Buffer(&ranges)),
        ]);
        let cmd = self.commands.begin()?;
        if let Some(timer) = &self.timer {
            timer.record_start(cmd);
        }
        let levels = [(cells, 1, 0), (macro_dims, macro_size, stored_cells as u32)];
        for (grid, size, first) in levels.into_iter().skip(usize::from(!cell_level)) {
            let words = [
                dims[0], dims[1], dims[2], 0, grid[0], grid[1], grid[2], size, first,
            ];
            let push: Vec<u8> = words.iter().flat_map(|w| w.to_ne_bytes()).collect();
            // The cell level takes 4 cells along x per invocation.
            let is_cells = size == 1;
            let invocations = [
                grid[0].div_ceil(if is_cells { 4 } else { 1 }),
                grid[1],
                grid[2],
            ];
            self.ranges[usize::from(packed16)][usize::from(is_cells)].record_dispatch(
                cmd,
                &self.ranges_layout,
                &self.ranges_set,
                &push,
                invocations.map(|d| d.div_ceil(4)),
            );
            // The two levels write disjoint entries; the barrier also orders them before the reads.
            buffer_barrier(
                &self.ctx,
                cmd,
                &ranges,
                (
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::SHADER_WRITE,
                ),
                (
                    vk::PipelineStageFlags::COMPUTE_SHADER | vk::PipelineStageFlags::TRANSFER,
                    vk::AccessFlags::SHADER_READ
                        | vk::AccessFlags::SHADER_WRITE
                        | vk::AccessFlags::TRANSFER_READ,
                ),
            );
        }
        if let Some(timer) = &self.timer {
            timer.record_end(cmd);
        }
        // The host keeps the macrocell level to bound each frame's rays (a few KiB).
        let macro_offset = stored_cells * entry_bytes;
        let macro_readback = Buffer::new(
            &device,
            "macrocell readback",
            macro_count * entry_bytes,
            vk::BufferUsageFlags::TRANSFER_DST,
            MemoryLocation::GpuToCpu,
        )?;
        crate::vk::buffer::record_copy_range(
            &device,
            cmd,
            &ranges,
            macro_offset,
            &macro_readback,
            macro_count * entry_bytes,
        );
        buffer_barrier(
            &self.ctx,
            cmd,
            &macro_readback,
            (
                vk::PipelineStageFlags::TRANSFER,
                vk::AccessFlags::TRANSFER_WRITE,
            ),
            (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ),
        );
        self.commands.submit_and_wait(self.timeout)?;
        let minmax_gpu_time = self.timer.as_ref().map(|t| t.read()).transpose()?;
        let macro_words =
            read_u32s(&macro_readback.mapped()[..(macro_count * entry_bytes) as usize]);
        let (distance_cell_bytes, _) = DistanceMap::sizes(cells, macro_count);
        let distance_cells = self.cell_ranges_wanted && distance_cell_bytes <= max_range;
        if !distance_cells {
            log::info!("per-cell distances ({distance_cell_bytes} bytes) exceed maxStorageBufferRange ({max_range}): cells take their macrocell's bound");
        }
        // Octant sections where all of them fit one binding and the memory budget.
        let octant_bytes = u64::from(OCTANTS) * distance_cell_bytes;
        let sections = if octant_bytes <= max_range.min(self.octant_map_budget) {
            OCTANTS
        } else {
            1
        };
        let distance = DistanceMap::new(
            &device,
            &self.distance_kernels,
            (image.view(), self.sampler.raw),
            &ranges,
            cells,
            macro_dims,
            macro_size,
            distance_cells,
            sections,
        )?;
        let stats = VolumeStats {
            image_bytes,
            macro_bytes: macro_count * entry_bytes,
            cell_range_bytes: stored_cells * entry_bytes,
            macro_dims,
            macrocell_cells: macro_size,
            distance_bytes: distance.bytes(),
            distance_sections: distance.section_count(),
            minmax_gpu_time,
            upload_wall_time: started.elapsed(),
        };
        let layout = VolumeLayout {
            dims,
            spacing,
            encoding,
            macro_dims,
            macro_size,
            distance_section_words: distance.section_words(),
        };
        self.volume = Some(GpuVolume {
            image,
            ranges,
            packed16,
            cell_level,
            macro_words,
            distance,
            layout,
            stats,
        });
        Ok(stats)
    }

    /// Whether the next `set_volume` stores the per-cell levels, min/max and skipping
    /// distance (default true; each is left out anyway when it would exceed
    /// `maxStorageBufferRange`). Without the min/max level the distance build tests each
    /// cell's 8 corners; without the distance level skipping takes each cell's macrocell
    /// bound and tests cells of active macrocells by their corners.
    pub fn set_cell_ranges(&mut self, wanted: bool) {
        self.cell_ranges_wanted = wanted;
    }

    /// The most device memory the next `set_volume` may give the per-cell distance map's
    /// octant sections (default [`OCTANT_MAP_BUDGET`]; 0: never). With them the map has one
    /// section per octant of ray directions, counting only the candidate cells a ray of that
    /// octant can reach, so rays leap further; a section is built the first time a frame
    /// has rays in its octant. Beyond the budget, or past `maxStorageBufferRange`, the map
    /// has one section for all directions.
    pub fn set_octant_map_budget(&mut self, bytes: u64) {
        self.octant_map_budget = bytes;
    }

    /// Cells per macrocell edge for the next `set_volume`; `None` lets the renderer choose
    /// from the volume's size ([`macrocell_cells_for`]).
    pub fn set_macrocell_cells(&mut self, cells: Option<u32>) -> Result<()> {
        if let Some(cells) = cells {
            if !(2..=64).contains(&cells) {
                return Err(invalid(
                    "macrocell size",
                    format!("{cells} must be in 2..=64"),
                ));
            }
        }
        self.macrocell_cells = cells;
        Ok(())
    }

    fn ensure_targets(&mut self, width: u32, height: u32) -> Result<()> {
        if self
            .targets
            .as_ref()
            .is_some_and(|t| t.color.width == width && t.color.height == height)
        {
            return Ok(());
        }
        let device = self.ctx.device.clone();
        self.commands.wait(self.timeout)?;
        self.targets = None;
        self.descriptors_dirty = true;
        let bytes = u64::from(width) * u64::from(height) * 4;
        let readback = |name: &str, bytes: u64| {
            Buffer::new(
                &device,
                name,
                bytes,
                vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )
        };
        self.targets = Some(Targets {
            color: Image2d::new_storage(
                &device,
                "colour target",
                width,
                height,
                vk::Format::R8G8B8A8_UNORM,
            )?,
            depth: Image2d::new_storage(
                &device,
                "depth target",
                width,
                height,
                vk::Format::R32_SFLOAT,
            )?,
            normal: Image2d::new_storage(
                &device,
                "normal target",
                width,
                height,
                vk::Format::R32G32B32A32_SFLOAT,
            )?,
            color_readback: readback("colour readback", bytes)?,
            depth_readback: readback("depth readback", bytes)?,
            normal_readback: readback("normal readback", bytes * 4)?,
            // One word per tile; `bytes` covers even 1×1 workgroups.
            tiles: Buffer::new(
                &device,
                "tile list",
                bytes,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::CpuToGpu,
            )?,
        });
        Ok(())
    }

    fn ensure_pipeline(&mut self, s: &RenderSettings, tiled: bool) -> Result<Variant> {
        let variant = Variant {
            method: s.method.constant(),
            normals: s.normals as u32,
            range_test: match s.range_test {
                RangeTest::Corners => 0,
                RangeTest::EntryExit => 1,
            },
            skipping: s.skipping,
            counters: s.counters,
            secant: s.secant_finish,
            normals_out: s.output_normals,
            distance_cells: self.volume.as_ref().is_none_or(|v| v.distance.has_cells()),
            tiled,
            workgroup: s.workgroup,
        };
        if !self.pipelines.contains_key(&variant) {
            let constants = [
                (0, variant.method),
                (1, variant.normals),
                (2, variant.range_test),
                (3, u32::from(variant.skipping)),
                (4, u32::from(variant.counters)),
                (5, u32::from(variant.secant)),
                (6, u32::from(variant.normals_out)),
                (8, u32::from(variant.distance_cells)),
                (9, u32::from(variant.tiled)),
                (10, variant.workgroup[0]),
                (11, variant.workgroup[1]),
            ];
            let pipeline = ComputePipeline::new(
                &self.ctx.device,
                &self.layout,
                "raycast",
                shaders::RAYCAST,
                &constants,
            )?;
            self.pipelines.insert(variant, pipeline);
        }
        Ok(variant)
    }

    /// Checks the inputs and works out one frame's dispatch. `clip` allows dispatching
    /// only the box's rectangle (the caller then clears the rest).
    fn plan(&mut self, camera: &Camera, settings: &RenderSettings, clip: bool) -> Result<Plan> {
        settings.validate()?;
        let basis = camera.basis(settings.width, settings.height)?;
        if settings.skipping {
            // Before the culling, which may use the map's candidate cells.
            self.ensure_distance(settings.iso, basis.ray_octants())?;
        }
        let layout = self
            .volume
            .as_ref()
            .map(|v| v.layout)
            .ok_or_else(|| invalid("renderer", "no volume: call set_volume first"))?;
        // The boxes of the active macrocells, found once for the clip box and the culling.
        let active: Vec<[[u32; 3]; 2]> = self
            .volume
            .as_ref()
            .filter(|_| settings.skipping && settings.range_test != RangeTest::EntryExit)
            .map(|v| active_macrocells(v, settings.iso).collect())
            .unwrap_or_default();
        let traced = self.traced_box(settings, &active);
        let full = [0, 0, settings.width, settings.height];
        let rect = match (clip, traced) {
            (false, _) => full,
            (true, Some([lo, hi])) => {
                let spacing = glam::DVec3::from(layout.spacing.map(f64::from));
                let corner = |c: [u32; 3]| glam::DVec3::from(c.map(f64::from)) * spacing;
                basis.box_rectangle(corner(lo), corner(hi))
            }
            (true, None) => [0, 0, 0, 0],
        };
        // An empty box (no macrocell holds the iso value) is traced as a degenerate one.
        let traced = traced.unwrap_or([[0; 3]; 2]);
        // Per-tile culling only where there is a rectangle to cull within.
        let tiles = if clip && rect[2] > rect[0] {
            self.active_tiles(&basis, settings, &active)
        } else {
            None
        };
        let mut groups = [
            (rect[2] - rect[0]).div_ceil(settings.workgroup[0]),
            (rect[3] - rect[1]).div_ceil(settings.workgroup[1]),
            1,
        ];
        if let Some(tiles) = &tiles {
            // Each workgroup traces as many listed blocks as it has SIMD groups of 8.
            let per_group = settings.workgroup[0] * settings.workgroup[1] / 8;
            let n = (tiles.len() as u32).div_ceil(per_group);
            groups = [n.min(TILES_PER_ROW), n.div_ceil(TILES_PER_ROW), 1];
        }
        let max_groups = self.ctx.info().max_compute_work_group_count;
        if groups[0] > max_groups[0] || groups[1] > max_groups[1] {
            return Err(Error::OverLimit {
                what: "workgroups per dispatch".into(),
                value: groups[0].max(groups[1]).into(),
                limit: max_groups[0].min(max_groups[1]).into(),
            });
        }
        let variant = self.ensure_pipeline(settings, tiles.is_some())?;
        let tile_count = tiles.as_ref().map_or(0, |t| t.len() as u32);
        Ok(Plan {
            params: params::encode(&basis, settings, &layout, rect, traced, tile_count),
            variant,
            groups,
            clipped: rect != full || tiles.is_some(),
            tiles,
        })
    }

    /// Records the ray-cast dispatch between its timestamps: the one implementation
    /// behind [`render`](Self::render) and [`record`](Self::record).
    fn record_raycast(
        &self,
        cmd: vk::CommandBuffer,
        set: &DescriptorSet,
        timer: Option<&GpuTimer>,
        plan: &Plan,
        before_dispatch: impl FnOnce(),
    ) {
        if let Some(timer) = timer {
            timer.record_start(cmd);
        }
        before_dispatch();
        if plan.groups[0] > 0 && plan.groups[1] > 0 {
            self.pipelines[&plan.variant].record_dispatch(cmd, &self.layout, set, &[], plan.groups);
        }
        if let Some(timer) = timer {
            timer.record_end(cmd);
        }
    }

    /// Renders one frame and reads it back.
    pub fn render(&mut self, camera: &Camera, settings: &RenderSettings) -> Result<Frame> {
        let plan = self.plan(camera, settings, true)?;
        self.ensure_targets(settings.width, settings.height)?;
        self.commands.wait(self.timeout)?;
        if self.descriptors_dirty {
            self.write_descriptors();
        }
        self.params.write(&plan.params);
        if let Some(tiles) = &plan.tiles {
            let words: Vec<u8> = tiles.iter().flat_map(|t| t.to_ne_bytes()).collect();
            self.targets
                .as_mut()
                .expect("targets ensured above")
                .tiles
                .write(&words);
        }

        let device = self.ctx.device.clone();
        let targets = self.targets.as_ref().expect("targets ensured above");
        let cmd = self.commands.begin()?;
        for image in [&targets.color, &targets.depth, &targets.normal] {
            // The previous frame's copy read these images: order it before the new writes.
            image_barrier(
                &device,
                cmd,
                image.raw(),
                vk::ImageLayout::UNDEFINED,
                vk::ImageLayout::GENERAL,
                (vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::empty()),
                (
                    vk::PipelineStageFlags::TRANSFER | vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::TRANSFER_WRITE | vk::AccessFlags::SHADER_WRITE,
                ),
            );
        }
        if settings.counters {
            crate::vk::buffer::record_fill_zero(&device, cmd, &self.counters);
            buffer_barrier(
                &self.ctx,
                cmd,
                &self.counters,
                (
                    vk::PipelineStageFlags::TRANSFER,
                    vk::AccessFlags::TRANSFER_WRITE,
                ),
                (
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
                ),
            );
        }
        self.record_raycast(cmd, &self.set, self.timer.as_ref(), &plan, || {
            if plan.clipped {
                // Pixels outside the box's rectangle are background: clear, then dispatch the rest.
                targets.color.record_clear(cmd, settings.background);
                targets.depth.record_clear(cmd, [f32::INFINITY; 4]);
                if settings.output_normals {
                    targets.normal.record_clear(cmd, [0.0; 4]);
                }
                for image in [&targets.color, &targets.depth, &targets.normal] {
                    image_barrier(
                        &device,
                        cmd,
                        image.raw(),
                        vk::ImageLayout::GENERAL,
                        vk::ImageLayout::GENERAL,
                        (
                            vk::PipelineStageFlags::TRANSFER,
                            vk::AccessFlags::TRANSFER_WRITE,
                        ),
                        (
                            vk::PipelineStageFlags::COMPUTE_SHADER,
                            vk::AccessFlags::SHADER_WRITE,
                        ),
                    );
                }
            }
        });
        let written: &[&Image2d] = if settings.output_normals {
            &[&targets.color, &targets.depth, &targets.normal]
        } else {
            &[&targets.color, &targets.depth]
        };
        for image in written {
            image_barrier(
                &device,
                cmd,
                image.raw(),
                vk::ImageLayout::GENERAL,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                (
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::SHADER_WRITE,
                ),
                (
                    vk::PipelineStageFlags::TRANSFER,
                    vk::AccessFlags::TRANSFER_READ,
                ),
            );
        }
        targets.color.record_copy_to(cmd, &targets.color_readback);
        targets.depth.record_copy_to(cmd, &targets.depth_readback);
        if settings.output_normals {
            targets.normal.record_copy_to(cmd, &targets.normal_readback);
        }
        for buffer in [
            &targets.color_readback,
            &targets.depth_readback,
            &targets.normal_readback,
        ] {
            buffer_barrier(
                &self.ctx,
                cmd,
                buffer,
                (
                    vk::PipelineStageFlags::TRANSFER,
                    vk::AccessFlags::TRANSFER_WRITE,
                ),
                (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ),
            );
        }
        if settings.counters {
            buffer_barrier(
                &self.ctx,
                cmd,
                &self.counters,
                (
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::SHADER_WRITE,
                ),
                (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ),
            );
        }
        let submitted = Instant::now();
        self.commands.submit_and_wait(self.timeout)?;
        let wall_time = submitted.elapsed();
        let gpu_time = self.timer.as_ref().map(|t| t.read()).transpose()?;
        let pixels = (settings.width * settings.height) as usize;
        let rgba = targets.color_readback.mapped()[..pixels * 4].to_vec();
        let depth = read_f32s(&targets.depth_readback.mapped()[..pixels * 4]);
        let counters = settings.counters.then(|| {
            let words: Vec<u64> =
                read_u32s(&self.counters.mapped()[..(COUNTER_WORDS * 4) as usize])
                    .into_iter()
                    .map(u64::from)
                    .collect();
            FrameCounters {
                rays: words[0],
                cells_visited: words[1],
                cells_tested: words[2],
                samples: words[3],
                leaps: words[4],
                hits: words[5],
            }
        });
        let normals = settings.output_normals.then(|| {
            read_f32s(&targets.normal_readback.mapped()[..pixels * 16])
                .chunks_exact(4)
                .map(|n| [n[0], n[1], n[2]])
                .collect()
        });
        Ok(Frame {
            width: settings.width,
            height: settings.height,
            rgba,
            depth,
            gpu_time,
            wall_time,
            counters,
            normals,
        })
    }

    /// Records the ray-cast dispatch into the host's command buffer, writing the host's
    /// images; the host submits it. Shares its implementation with [`render`](Self::render).
    ///
    /// With skipping on, the first call for a volume and iso value first builds the
    /// skipping distance map with the renderer's own submission on the queue, and waits
    /// for it; the host's command buffer only ever receives the ray cast.
    ///
    /// Every pixel of the target is written (background where no ray hits). `timed`
    /// records timestamps around the dispatch; read them with
    /// [`recorded_gpu_time`](Self::recorded_gpu_time) once the host's fence has signalled.
    /// `settings.counters` and `settings.output_normals` must be off.
    ///
    /// Synchronization the caller provides: before these commands, a barrier that makes
    /// both images `GENERAL` and orders earlier access before
    /// `COMPUTE_SHADER` / `SHADER_WRITE`; after them, a barrier from
    /// `COMPUTE_SHADER` / `SHADER_WRITE` to the stage and access that read the images.
    /// Timestamps, when asked for, are reset and written inside these commands.
    ///
    /// # Safety
    /// - `cmd` is a primary command buffer in the recording state, from a pool of this
    ///   context's device for a queue family that supports compute.
    /// - `target.color` is a view of an `R8G8B8A8_UNORM` image and `target.depth` of an
    ///   `R32_SFLOAT` image, both `width`×`height` with `STORAGE` usage, and both in
    ///   `GENERAL` layout when the commands execute.
    /// - Until that submission has completed, the renderer and the views stay alive and the
    ///   renderer's `record`, `render`, `set_volume` and `set_volume_image` are not called
    ///   again (`render` and `record` may rebuild the distance maps the submission reads).
    pub unsafe fn record(
        &mut self,
        cmd: vk::CommandBuffer,
        target: &HostTarget,
        camera: &Camera,
        settings: &RenderSettings,
        timed: bool,
    ) -> Result<()> {
        if settings.counters || settings.output_normals {
            return Err(invalid("settings", "counters and output_normals are not available when recording into a host command buffer"));
        }
        if (target.width, target.height) != (settings.width, settings.height) {
            return Err(invalid(
                "host target",
                format!(
                    "{}x{} does not match the settings' {}x{}",
                    target.width, target.height, settings.width, settings.height
                ),
            ));
        }
        let plan = self.plan(camera, settings, false)?;
        let Some(volume) = &self.volume else {
            return Err(invalid("renderer", "no volume: call set_volume first"));
        };
        let host = &mut self.host;
        host.params.write(&plan.params);
        host.set.write(&[
            (0, Resource::Buffer(&host.params)),
            (
                1,
                Resource::SampledImage(volume.image.view(), self.sampler.raw),
            ),
            (2, Resource::StorageImage(target.color)),
            (3, Resource::StorageImage(target.depth)),
            (4, Resource::Buffer(&self.counters)),
            (5, Resource::Buffer(volume.distance.cell_buffer())),
            (6, Resource::StorageImage(host.placeholder_normals.view())),
            (7, Resource::Buffer(&self.counters)),
            (8, Resource::Buffer(&volume.distance.macro_distance)),
        ]);
        host.timed = timed && host.timer.is_some();
        let host = &self.host;
        let timer = if host.timed {
            host.timer.as_ref()
        } else {
            None
        };
        self.record_raycast(cmd, &host.set, timer, &plan, || {});
        Ok(())
    }

    /// GPU time of the last [`record`](Self::record)ed dispatch, after the host's fence
    /// for that submission has signalled (`None` if it was not timed).
    pub fn recorded_gpu_time(&self) -> Result<Option<Duration>> {
        if !self.host.timed {
            return Ok(None);
        }
        self.host.timer.as_ref().map(|t| t.read()).transpose()
    }

    /// GPU time spent building the skipping distance map for the current volume and iso
    /// value: all its sections built so far together (octant sections are built as frames
    /// first need them); `None` before the first skipping frame or without timestamps.
    pub fn distance_build_time(&self) -> Option<Duration> {
        self.volume.as_ref().and_then(|v| v.distance.build_time)
    }

    /// Builds the skipping distance maps for `iso` unless they hold it already: the
    /// macrocell level on the host, and on the GPU the per-cell sections a frame with rays
    /// in `octants` reads (its own submission, waited for).
    fn ensure_distance(&mut self, iso: f32, octants: u8) -> Result<()> {
        let Some(volume) = self.volume.as_mut() else {
            return Ok(());
        };
        let iso_gpu = volume.layout.encoding.to_gpu(f64::from(iso));
        let same_iso = volume.distance.holds_iso(iso_gpu);
        if same_iso && volume.distance.missing_sections(octants) == 0 {
            return Ok(());
        }
        // An earlier frame may still read the maps.
        self.commands.wait(self.timeout)?;
        if !same_iso {
            let active = macrocells_holding(volume, iso);
            volume.distance.write_macro_level(&active, iso_gpu);
        }
        let missing = volume.distance.missing_sections(octants);
        if !volume.distance.has_cells() {
            volume.distance.mark_built(missing, None);
            return Ok(());
        }
        let device = self.ctx.device.clone();
        let cmd = self.commands.begin()?;
        if let Some(timer) = &self.timer {
            timer.record_start(cmd);
        }
        volume.distance.record_cell_build(
            &device,
            &mut self.distance_kernels,
            cmd,
            (volume.packed16, volume.cell_level),
            iso_gpu,
            params::iso_16bit_bounds(iso_gpu),
            missing,
        )?;
        if let Some(timer) = &self.timer {
            timer.record_end(cmd);
        }
        self.commands.submit_and_wait(self.timeout)?;
        let build_time = self.timer.as_ref().map(|t| t.read()).transpose()?;
        volume.distance.mark_built(missing, build_time);
        Ok(())
    }

    /// The box the rays are clipped to (voxel-index units): the whole volume, or with
    /// skipping the bounds of the macrocells whose range holds the iso value (`None` when
    /// none does: no ray can hit). Rays meet the surface only inside such macrocells, so
    /// the clip changes no hit, and its planes are cell planes, so no segment changes.
    fn traced_box(
        &self,
        settings: &RenderSettings,
        active: &[[[u32; 3]; 2]],
    ) -> Option<[[u32; 3]; 2]> {
        let volume = self.volume.as_ref()?;
        let dims = volume.layout.dims;
        if !settings.skipping || settings.range_test == RangeTest::EntryExit {
            return Some([[0; 3], dims.map(|d| d - 1)]);
        }
        active.iter().copied().reduce(|[alo, ahi], [lo, hi]| {
            [
                [0, 1, 2].map(|a| alo[a].min(lo[a])),
                [0, 1, 2].map(|a| ahi[a].max(hi[a])),
            ]
        })
    }

    /// The 4×2 pixel blocks of the image that can see a candidate cell (or, for volumes
    /// whose candidates the host does not keep, an active macrocell), as packed
    /// `x | y << 16` block coordinates; `None` when culling would not pay (a box is
    /// beside or behind the eye, nothing is culled, or the workgroup is not a whole number
    /// of SIMD groups of 8 that the kernel maps to blocks).
    fn active_tiles(
        &self,
        basis: &super::camera::CameraBasis,
        settings: &RenderSettings,
        active: &[[[u32; 3]; 2]],
    ) -> Option<Vec<u32>> {
        let volume = self.volume.as_ref()?;
        let [wx, wy] = settings.workgroup;
        if !settings.skipping
            || settings.range_test == RangeTest::EntryExit
            || (wx * wy) % 8 != 0
            || wx % BLOCK[0] != 0
            || wy % BLOCK[1] != 0
            || std::env::var_os("ISOCAST_NO_TILES").is_some()
        {
            return None;
        }
        let mut mask = BlockMask::new(settings.width, settings.height)?;
        let spacing = glam::DVec3::from(volume.layout.spacing.map(f64::from));
        let world = |c: [u32; 3]| glam::DVec3::from(c.map(f64::from)) * spacing;
        // The candidate cells themselves where the map kept them (small volumes), else
        // the active macrocells.
        let iso_gpu = volume.layout.encoding.to_gpu(f64::from(settings.iso));
        let boxes = match volume.distance.candidate_boxes(iso_gpu) {
            // (#19) With the boundary macrocells that can show a cap (see active_macrocells).
            Some(boxes) => {
                let caps = cap_macrocells(volume, settings.iso);
                let cap_boxes = (0..caps.len())
                    .filter(|&i| caps[i])
                    .map(|i| macrocell_box(volume, i as u32));
                boxes.iter().copied().chain(cap_boxes).collect::<Vec<_>>()
            }
            None => active.to_vec(),
        };
        for &[lo, hi] in &boxes {
            if !mask.mark_box(basis, world(lo), world(hi)) {
                return None;
            }
        }
        mask.into_tiles()
    }

    fn write_descriptors(&mut self) {
        let (Some(volume), Some(targets)) = (&self.volume, &self.targets) else {
            return;
        };
        self.set.write(&[
            (0, Resource::Buffer(&self.params)),
            (
                1,
                Resource::SampledImage(volume.image.view(), self.sampler.raw),
            ),
            (2, Resource::StorageImage(targets.color.view())),
            (3, Resource::StorageImage(targets.depth.view())),
            (4, Resource::Buffer(&self.counters)),
            (5, Resource::Buffer(volume.distance.cell_buffer())),
            (6, Resource::StorageImage(targets.normal.view())),
            (7, Resource::Buffer(&targets.tiles)),
            (8, Resource::Buffer(&volume.distance.macro_distance)),
        ]);
        self.descriptors_dirty = false;
    }
}

fn buffer_barrier(
    ctx: &Context,
    cmd: vk::CommandBuffer,
    buffer: &Buffer,
    src: (vk::PipelineStageFlags, vk::AccessFlags),
    dst: (vk::PipelineStageFlags, vk::AccessFlags),
) {
    crate::vk::buffer::record_barrier(&ctx.device, cmd, buffer, src, dst);
}

fn read_f32s(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(4)
        .map(|b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

fn read_u32s(bytes: &[u8]) -> Vec<u32> {
    bytes
        .chunks_exact(4)
        .map(|b| u32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

/// The boxes (voxel-index corners) of the macrocells whose range holds `iso`, tested
/// exactly as the kernel tests them.
fn active_macrocells(volume: &GpuVolume, iso: f32) -> impl Iterator<Item = [[u32; 3]; 2]> + '_ {
    let mut active = macrocells_holding(volume, iso);
    // (#19) Caps: a ray entering the volume at or above the iso value hits its box face
    // there (glsl/ray.glsl), so the clip box and the culling keep the boundary macrocells
    // that can hold such a face.
    for (a, cap) in active.iter_mut().zip(cap_macrocells(volume, iso)) {
        *a |= cap;
    }
    (0..active.len() as u32)
        .filter(move |&index| active[index as usize])
        .map(move |index| macrocell_box(volume, index))
}

/// Macrocell `index`'s box in voxel-index corners.
fn macrocell_box(volume: &GpuVolume, index: u32) -> [[u32; 3]; 2] {
    let dims = volume.layout.dims;
    let [mx, my, _] = volume.layout.macro_dims;
    let size = volume.layout.macro_size;
    let m = [index % mx, (index / mx) % my, index / (mx * my)];
    let lo = m.map(|c| c * size);
    [lo, [0, 1, 2].map(|a| (lo[a] + size).min(dims[a] - 1))]
}

/// (#19) Whether each macrocell is on the volume's boundary with a sample at or above
/// `iso` (within the kernel's slack): where a ray may enter the object through the box.
fn cap_macrocells(volume: &GpuVolume, iso: f32) -> Vec<bool> {
    let iso = volume.layout.encoding.to_gpu(f64::from(iso));
    let above16 = params::iso_16bit_bounds(iso)[1];
    let m = volume.layout.macro_dims;
    let count = m.iter().product::<u32>() as usize;
    (0..count)
        .map(|i| {
            let c = [
                i as u32 % m[0],
                (i as u32 / m[0]) % m[1],
                i as u32 / (m[0] * m[1]),
            ];
            let boundary = (0..3).any(|a| c[a] == 0 || c[a] + 1 == m[a]);
            let max_reaches = if volume.packed16 {
                (volume.macro_words[i] >> 16) as f32 >= above16
            } else {
                let hi = f64::from(f32::from_bits(volume.macro_words[2 * i + 1]));
                hi >= f64::from(iso) - 2e-7 * f64::from(iso).abs()
            };
            boundary && max_reaches
        })
        .collect()
}

/// Whether each macrocell's range holds `iso` (x fastest), tested as the GPU tests ranges.
fn macrocells_holding(volume: &GpuVolume, iso: f32) -> Vec<bool> {
    let iso = volume.layout.encoding.to_gpu(f64::from(iso));
    let bounds16 = params::iso_16bit_bounds(iso);
    let count = volume.layout.macro_dims.iter().product::<u32>() as usize;
    (0..count)
        .map(|i| {
            if volume.packed16 {
                params::packed_range_holds(volume.macro_words[i], bounds16)
            } else {
                let (lo, hi) = (
                    f32::from_bits(volume.macro_words[2 * i]),
                    f32::from_bits(volume.macro_words[2 * i + 1]),
                );
                lo <= iso && iso <= hi
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::distance::{chessboard_distances, octant_distances, CELL_CAP};
    use crate::{Builtin, ContextOptions};

    impl Renderer {
        /// The per-cell distance map as the GPU built it: per section, one byte per cell,
        /// x fastest.
        fn cell_distances(&mut self) -> Vec<Vec<u8>> {
            let volume = self.volume.as_ref().expect("a volume");
            let source = volume.distance.cell_buffer();
            let readback = Buffer::new(
                &self.ctx.device,
                "distance readback",
                source.size(),
                vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )
            .unwrap();
            let cmd = self.commands.begin().unwrap();
            // The build's last barrier covers compute reads only.
            buffer_barrier(
                &self.ctx,
                cmd,
                source,
                (
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::AccessFlags::SHADER_WRITE,
                ),
                (
                    vk::PipelineStageFlags::TRANSFER,
                    vk::AccessFlags::TRANSFER_READ,
                ),
            );
            crate::vk::buffer::record_copy(&self.ctx.device, cmd, source, &readback, source.size());
            buffer_barrier(
                &self.ctx,
                cmd,
                &readback,
                (
                    vk::PipelineStageFlags::TRANSFER,
                    vk::AccessFlags::TRANSFER_WRITE,
                ),
                (vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ),
            );
            self.commands.submit_and_wait(self.timeout).unwrap();
            let [cx, cy, cz] = volume.layout.dims.map(|d| (d - 1) as usize);
            let row = cx.div_ceil(4) * 4;
            let section_bytes = row * cy * cz;
            readback.mapped()[..source.size() as usize]
                .chunks_exact(section_bytes)
                .map(|bytes| {
                    let mut cells = Vec::with_capacity(cx * cy * cz);
                    for z in 0..cz {
                        for y in 0..cy {
                            cells.extend_from_slice(&bytes[row * (y + cy * z)..][..cx]);
                        }
                    }
                    cells
                })
                .collect()
        }
    }

    /// The candidates exactly as the kernels test them: the corners' range holds the iso
    /// value (16-bit data in 16-bit units with the kernels' slack, float data exactly).
    fn candidates(volume: &Volume, iso: f32) -> Vec<bool> {
        let encoding = volume.encoding();
        let n = volume.sample_count();
        let mut bytes = vec![0u8; n * encoding.texel_bytes as usize];
        volume.encode_into(0, &mut bytes);
        let iso_gpu = encoding.to_gpu(f64::from(iso));
        let packed16 = encoding.format == vk::Format::R16_UNORM;
        let texel: Vec<f32> = if packed16 {
            bytes
                .chunks_exact(2)
                .map(|b| f32::from(u16::from_ne_bytes([b[0], b[1]])))
                .collect()
        } else {
            read_f32s(&bytes)
        };
        let [below, above] = if packed16 {
            params::iso_16bit_bounds(iso_gpu)
        } else {
            [iso_gpu, iso_gpu]
        };
        let [nx, ny, nz] = volume.dims.map(|d| d as usize);
        let mut out = Vec::with_capacity((nx - 1) * (ny - 1) * (nz - 1));
        for z in 0..nz - 1 {
            for y in 0..ny - 1 {
                for x in 0..nx - 1 {
                    let corners = (0..8).map(|k| {
                        let (i, j, l) = (x + (k & 1), y + ((k >> 1) & 1), z + ((k >> 2) & 1));
                        texel[i + nx * (j + ny * l)]
                    });
                    let (lo, hi) = corners.fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), v| {
                        (a.min(v), b.max(v))
                    });
                    out.push(lo <= below && above <= hi);
                }
            }
        }
        out
    }

    /// The GPU's per-cell map against the exact chessboard distance to the candidates (in
    /// an octant map's sections, to those in the section's octant): zero exactly at
    /// candidates, never above the truth (a leap never skips one), and exact up to the cap
    /// (no leap shorter than it needs to be).
    #[test]
    fn gpu_cell_distances_are_exact_up_to_the_cap_and_never_over() {
        let options = ContextOptions {
            validation: true,
            device: std::env::var("ISOCAST_DEVICE").ok(),
        };
        let ctx = Context::new(&options).expect("a Vulkan device with the validation layer");
        let report = ctx.validation().expect("validation is on");
        let mut renderer = Renderer::new(&ctx).unwrap();
        for builtin in Builtin::ALL {
            let volume = builtin.volume();
            let iso = builtin.default_iso();
            let expected = candidates(&volume, iso);
            let cells = volume.dims.map(|d| d - 1);
            let everywhere = chessboard_distances(&expected, cells);
            let per_octant: Vec<Vec<u32>> = (0..OCTANTS)
                .map(|octant| octant_distances(&expected, cells, octant))
                .collect();
            for (macrocell, octants) in [(None, true), (Some(8), true), (None, false)] {
                renderer.set_macrocell_cells(macrocell).unwrap();
                renderer.set_octant_map_budget(if octants { u64::MAX } else { 0 });
                renderer.set_volume(&volume).unwrap();
                // Two octants first, the rest on demand, as frames would ask for them.
                renderer.ensure_distance(iso, 0b1000_0001).unwrap();
                renderer.ensure_distance(iso, u8::MAX).unwrap();
                let size = renderer.volume.as_ref().unwrap().layout.macro_size;
                let cap = CELL_CAP.max(size);
                let gpu = renderer.cell_distances();
                assert_eq!(gpu.len(), if octants { OCTANTS as usize } else { 1 });
                for (section, gpu) in gpu.iter().enumerate() {
                    let truth = if octants {
                        &per_octant[section]
                    } else {
                        &everywhere
                    };
                    let what = format!("{builtin:?} {macrocell:?} section {section}");
                    for (i, (&g, &t)) in gpu.iter().zip(truth).enumerate() {
                        let g = u32::from(g);
                        assert_eq!(g == 0, expected[i], "{what} cell {i}: {g}");
                        assert!(g <= t, "{what} cell {i}: {g} over the true {t}");
                        assert!(
                            g >= t.min(cap),
                            "{what} cell {i}: {g} under min({t}, {cap})"
                        );
                    }
                }
            }
        }
        drop(renderer);
        drop(ctx);
        let messages = report.messages();
        assert!(messages.is_empty(), "validation: {}", messages.join("\n"));
    }
}
