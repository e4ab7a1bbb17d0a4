//! The renderer's own output images (colour, depth, normals), their host-visible
//! readbacks, the counters and the tile list of a culled dispatch; the barriers and clears
//! around a frame's dispatch, and reading the frame back.

use std::sync::Arc;
use std::time::Duration;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::error::Result;
use crate::render::frame::{Frame, FrameCounters};
use crate::render::kernels::ids::MAX_SURFACES;
use crate::render::settings::RenderSettings;
use crate::vk::barrier::{
    self, COMPUTE_WRITE, DISCARD_TO_GENERAL, GENERAL, GENERAL_TO_TRANSFER_SRC, HOST_READ,
    TRANSFER_EXECUTION, TRANSFER_READ, TRANSFER_WRITE,
};
use crate::vk::buffer::{record_fill, record_fill_zero, Buffer};
use crate::vk::device::Device;
use crate::vk::image::Image2d;

/// Words of the counters block (glsl/raycast_interface.glsl `Counters`).
const COUNTER_WORDS: u64 = 6;

/// Output images of one size and what reads them back.
pub(crate) struct Targets {
    pub color: Image2d,
    pub depth: Image2d,
    pub normal: Image2d,
    pub premultiplied: Image2d,
    color_readback: Buffer,
    depth_readback: Buffer,
    normal_readback: Buffer,
    premultiplied_readback: Buffer,
    /// Per-frame totals of counters mode.
    pub counters: Buffer,
    /// The block list of a culled dispatch (host-written each frame).
    pub tiles: Buffer,
    /// Per pixel, each surface's first crossing and how many crossings of it the composite
    /// used (`2 · MAX_SURFACES` floats, surfaces in the kernel's order) when the targets
    /// were made for it, else a placeholder.
    pub surface_depths: Buffer,
    device: Arc<Device>,
}

impl Targets {
    pub fn new(
        device: &Arc<Device>,
        width: u32,
        height: u32,
        surface_depths: bool,
    ) -> Result<Self> {
        let bytes = u64::from(width) * u64::from(height) * 4;
        let readback = |name: &str, bytes: u64| {
            Buffer::new(
                device,
                name,
                bytes,
                vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )
        };
        let storage = |name: &str, format: vk::Format| {
            Image2d::new_storage(device, name, width, height, format)
        };
        Ok(Self {
            color: storage("colour target", vk::Format::R8G8B8A8_UNORM)?,
            depth: storage("depth target", vk::Format::R32_SFLOAT)?,
            normal: storage("normal target", vk::Format::R32G32B32A32_SFLOAT)?,
            premultiplied: storage(
                "premultiplied colour target",
                vk::Format::R32G32B32A32_SFLOAT,
            )?,
            color_readback: readback("colour readback", bytes)?,
            depth_readback: readback("depth readback", bytes)?,
            normal_readback: readback("normal readback", bytes * 4)?,
            premultiplied_readback: readback("premultiplied colour readback", bytes * 4)?,
            counters: Buffer::new(
                device,
                "counters",
                COUNTER_WORDS * 4,
                vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )?,
            // Two words per 4×2 block (cull.rs `TileList`).
            tiles: Buffer::new(
                device,
                "tile list",
                8 * u64::from(width.div_ceil(4)) * u64::from(height.div_ceil(2)),
                vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::CpuToGpu,
            )?,
            surface_depths: Buffer::new(
                device,
                "surface depths",
                if surface_depths {
                    bytes * 2 * MAX_SURFACES as u64
                } else {
                    16
                },
                vk::BufferUsageFlags::STORAGE_BUFFER | vk::BufferUsageFlags::TRANSFER_DST,
                MemoryLocation::GpuToCpu,
            )?,
            device: device.clone(),
        })
    }

    /// Whether these targets have this size (and room for surface depths if asked).
    pub fn fits(&self, width: u32, height: u32, surface_depths: bool) -> bool {
        let room = u64::from(width) * u64::from(height) * 8 * MAX_SURFACES as u64;
        self.color.width == width
            && self.color.height == height
            && (!surface_depths || self.surface_depths.size() >= room)
    }

    fn images(&self) -> [&Image2d; 4] {
        [&self.color, &self.depth, &self.normal, &self.premultiplied]
    }

    /// Records what comes before the dispatch: the images made writable (the previous
    /// frame's copies ordered before), the counters zeroed, and with a `clipped` dispatch
    /// the pixels it does not cover cleared to the background.
    pub fn record_before_dispatch(
        &self,
        cmd: vk::CommandBuffer,
        settings: &RenderSettings,
        clipped: bool,
        surface_depths: bool,
    ) {
        let device = &self.device;
        for image in self.images() {
            barrier::image(
                device,
                cmd,
                image.raw(),
                DISCARD_TO_GENERAL,
                TRANSFER_EXECUTION,
                TRANSFER_WRITE.and(COMPUTE_WRITE),
            );
        }
        if settings.counters {
            record_fill_zero(device, cmd, &self.counters);
            barrier::buffer(
                device,
                cmd,
                &self.counters,
                TRANSFER_WRITE,
                barrier::COMPUTE_READ_WRITE,
            );
        }
        if surface_depths {
            // No crossing: +inf, also where no ray is dispatched.
            record_fill(device, cmd, &self.surface_depths, f32::INFINITY.to_bits());
            barrier::buffer(
                device,
                cmd,
                &self.surface_depths,
                TRANSFER_WRITE,
                COMPUTE_WRITE,
            );
        }
        if clipped {
            self.color.record_clear(cmd, settings.background);
            self.depth.record_clear(cmd, [f32::INFINITY; 4]);
            if settings.output_normals {
                self.normal.record_clear(cmd, [0.0; 4]);
            }
            if settings.output_premultiplied {
                self.premultiplied.record_clear(cmd, [0.0; 4]);
            }
            for image in self.images() {
                barrier::image(
                    device,
                    cmd,
                    image.raw(),
                    GENERAL,
                    TRANSFER_WRITE,
                    COMPUTE_WRITE,
                );
            }
        }
    }

    /// Records the copies of what the dispatch wrote into the host-visible buffers.
    pub fn record_readback(&self, cmd: vk::CommandBuffer, settings: &RenderSettings) {
        let device = &self.device;
        let mut written = vec![&self.color, &self.depth];
        if settings.output_normals {
            written.push(&self.normal);
        }
        if settings.output_premultiplied {
            written.push(&self.premultiplied);
        }
        for image in &written {
            barrier::image(
                device,
                cmd,
                image.raw(),
                GENERAL_TO_TRANSFER_SRC,
                COMPUTE_WRITE,
                TRANSFER_READ,
            );
        }
        self.color.record_copy_to(cmd, &self.color_readback);
        self.depth.record_copy_to(cmd, &self.depth_readback);
        if settings.output_normals {
            self.normal.record_copy_to(cmd, &self.normal_readback);
        }
        if settings.output_premultiplied {
            self.premultiplied
                .record_copy_to(cmd, &self.premultiplied_readback);
        }
        for buffer in [
            &self.color_readback,
            &self.depth_readback,
            &self.normal_readback,
            &self.premultiplied_readback,
        ] {
            barrier::buffer(device, cmd, buffer, TRANSFER_WRITE, HOST_READ);
        }
        if settings.counters {
            barrier::buffer(device, cmd, &self.counters, COMPUTE_WRITE, HOST_READ);
        }
        if settings.output_surface_depths {
            barrier::buffer(device, cmd, &self.surface_depths, COMPUTE_WRITE, HOST_READ);
        }
    }

    /// The frame the last completed submission wrote.
    pub fn read_frame(
        &self,
        settings: &RenderSettings,
        surface_order: &[usize],
        kernel_wrote_surface_depths: bool,
        gpu_time: Option<Duration>,
        wall_time: Duration,
    ) -> Frame {
        let pixels = (settings.width * settings.height) as usize;
        let rgba = self.color_readback.mapped()[..pixels * 4].to_vec();
        let depth: Vec<f32> =
            bytemuck::pod_collect_to_vec(&self.depth_readback.mapped()[..pixels * 4]);
        let counters = settings.counters.then(|| {
            let words: Vec<u32> = bytemuck::pod_collect_to_vec(
                &self.counters.mapped()[..(COUNTER_WORDS * 4) as usize],
            );
            let w = |i: usize| u64::from(words[i]);
            FrameCounters {
                rays: w(0),
                cells_visited: w(1),
                cells_tested: w(2),
                samples: w(3),
                leaps: w(4),
                hits: w(5),
            }
        });
        let float_values = |readback: &Buffer| -> Vec<f32> {
            bytemuck::pod_collect_to_vec(&readback.mapped()[..pixels * 16])
        };
        let normals = settings.output_normals.then(|| {
            float_values(&self.normal_readback)
                .chunks_exact(4)
                .map(|n| [n[0], n[1], n[2]])
                .collect()
        });
        let premultiplied = settings.output_premultiplied.then(|| {
            float_values(&self.premultiplied_readback)
                .chunks_exact(4)
                .map(|c| [c[0], c[1], c[2], c[3]])
                .collect()
        });
        // Per pixel, each listed surface's first crossing and crossing count, in the
        // settings' list order. Without the composite kernel the one traced surface's is
        // the depth (the others, above an opaque one, are never reached).
        let listed = settings.surface_list().len();
        let per_surface = settings.output_surface_depths.then(|| {
            let mut depths = vec![f32::INFINITY; pixels * listed];
            let mut crossings = vec![0u32; pixels * listed];
            if kernel_wrote_surface_depths {
                let words: Vec<f32> = bytemuck::pod_collect_to_vec(
                    &self.surface_depths.mapped()[..pixels * 8 * MAX_SURFACES],
                );
                for (p, row) in words.chunks_exact(2 * MAX_SURFACES).enumerate() {
                    for (k, &index) in surface_order.iter().enumerate() {
                        depths[p * listed + index] = row[k];
                        // Pixels no ray was dispatched for keep the fill, +inf.
                        let count = row[MAX_SURFACES + k];
                        crossings[p * listed + index] =
                            if count.is_finite() { count as u32 } else { 0 };
                    }
                }
            } else {
                for (p, &d) in depth.iter().enumerate() {
                    depths[p * listed + surface_order[0]] = d;
                    crossings[p * listed + surface_order[0]] = u32::from(d.is_finite());
                }
            }
            (depths, crossings)
        });
        let (surface_depths, surface_crossings) = per_surface.unzip();
        Frame {
            width: settings.width,
            height: settings.height,
            rgba,
            depth,
            gpu_time,
            wall_time,
            counters,
            normals,
            surface_depths,
            surface_crossings,
            premultiplied,
        }
    }
}
