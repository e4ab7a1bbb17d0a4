//! The embedding path: the ray cast recorded into a host's command buffer, writing the
//! host's images, with its own descriptor set, uniform buffer and timer so that the
//! renderer's standalone path can run in between.

use std::sync::Arc;
use std::time::Duration;

use ash::vk;
use gpu_allocator::MemoryLocation;

use super::gpu_layout::RaycastParams;
use super::gpu_volume::GpuVolume;
use super::kernels::{Kernels, RaycastResources};
use super::plan::Plan;
use super::submit::Submitter;
use crate::error::{invalid, Result};
use crate::render::settings::RenderSettings;
use crate::vk::barrier::{self, COMPUTE_WRITE, DISCARD_TO_GENERAL, NOTHING};
use crate::vk::buffer::Buffer;
use crate::vk::context::Device;
use crate::vk::image::Image2d;
use crate::vk::pipeline::DescriptorSet;
use crate::vk::timer::GpuTimer;

/// Host-owned storage images that [`Renderer::record`](super::Renderer::record) writes.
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

/// What the renderer keeps for recording into host command buffers.
pub(crate) struct HostRecording {
    set: DescriptorSet,
    params: Buffer,
    timer: Option<GpuTimer>,
    /// Bound where the recorded variant writes nothing: normals, counters, tiles.
    placeholder_image: Image2d,
    placeholder_buffer: Buffer,
    timed: bool,
}

impl HostRecording {
    pub fn new(device: &Arc<Device>, kernels: &Kernels, submitter: &mut Submitter) -> Result<Self> {
        let placeholder_image = Image2d::new_storage(
            device,
            "unused normals",
            1,
            1,
            vk::Format::R32G32B32A32_SFLOAT,
        )?;
        let cmd = submitter.begin()?;
        barrier::image(
            device,
            cmd,
            placeholder_image.raw(),
            DISCARD_TO_GENERAL,
            NOTHING,
            COMPUTE_WRITE,
        );
        submitter.submit_and_wait()?;
        Ok(Self {
            set: kernels.raycast_set()?,
            params: Buffer::new(
                device,
                "host params",
                std::mem::size_of::<RaycastParams>() as u64,
                vk::BufferUsageFlags::UNIFORM_BUFFER,
                MemoryLocation::CpuToGpu,
            )?,
            timer: GpuTimer::new(device).ok(),
            placeholder_image,
            placeholder_buffer: Buffer::new(
                device,
                "unused counters and tiles",
                64,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::GpuOnly,
            )?,
            timed: false,
        })
    }

    /// Checks what only the host path requires of the settings and target.
    pub fn check(target: &HostTarget, settings: &RenderSettings) -> Result<()> {
        if settings.counters || settings.output_normals || settings.output_surface_depths {
            return Err(invalid("settings", "counters, output_normals and output_surface_depths are not available when recording into a host command buffer"));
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
        Ok(())
    }

    /// Records `plan`'s dispatch into `cmd`, writing `target`.
    pub fn record(
        &mut self,
        cmd: vk::CommandBuffer,
        target: &HostTarget,
        plan: &Plan,
        volume: &GpuVolume,
        kernels: &Kernels,
        timed: bool,
    ) {
        self.params.write(bytemuck::bytes_of(&plan.params));
        RaycastResources {
            params: &self.params,
            volume: volume.sampled(),
            color: target.color,
            depth: target.depth,
            counters: &self.placeholder_buffer,
            cell_distance: volume.distance.cell_buffer(),
            normal: self.placeholder_image.view(),
            tiles: &self.placeholder_buffer,
            macro_distance: &volume.distance.macro_distance,
            surface_depths: &self.placeholder_buffer,
        }
        .write(&self.set);
        self.timed = timed && self.timer.is_some();
        let timer = self.timer.as_ref().filter(|_| self.timed);
        kernels.record_raycast(cmd, &self.set, timer, &plan.variant, plan.groups);
    }

    /// GPU time of the last recorded dispatch, once the host's fence has signalled.
    pub fn gpu_time(&self) -> Result<Option<Duration>> {
        if !self.timed {
            return Ok(None);
        }
        self.timer.as_ref().map(GpuTimer::read).transpose()
    }
}
