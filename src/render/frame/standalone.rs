//! The renderer's own path's per-frame resources: its descriptor set and uniform block,
//! the pick record, and its output targets (remade when the size changes), with the
//! descriptor set rewritten when the volume or the targets change.

use std::sync::Arc;
use std::time::{Duration, Instant};

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::error::Result;
use crate::render::frame::plan::Plan;
use crate::render::frame::targets::Targets;
use crate::render::gpu_volume::GpuVolume;
use crate::render::kernels::layout::{PickRecord, RaycastParams};
use crate::render::kernels::{Kernels, RaycastResources};
use crate::render::settings::RenderSettings;
use crate::render::submit::Submitter;
use crate::vk::barrier::{self, COMPUTE_WRITE, HOST_READ};
use crate::vk::buffer::Buffer;
use crate::vk::device::Device;
use crate::vk::pipeline::DescriptorSet;

/// What the renderer's own submissions read and write besides the volume. Only used while
/// none of them is pending (each is waited for).
pub(crate) struct Standalone {
    set: DescriptorSet,
    params: Buffer,
    /// Where a pick's dispatch writes its pixel's hit (host-visible).
    pub pick_record: Buffer,
    targets: Option<Targets>,
    descriptors_dirty: bool,
}

impl Standalone {
    pub fn new(device: &Arc<Device>, kernels: &Kernels) -> Result<Self> {
        Ok(Self {
            set: kernels.raycast_set()?,
            params: Buffer::new(
                device,
                "params",
                std::mem::size_of::<RaycastParams>() as u64,
                vk::BufferUsageFlags::UNIFORM_BUFFER,
                MemoryLocation::CpuToGpu,
            )?,
            pick_record: Buffer::new(
                device,
                "pick record",
                std::mem::size_of::<PickRecord>() as u64,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::GpuToCpu,
            )?,
            targets: None,
            descriptors_dirty: true,
        })
    }

    /// The volume changed: the descriptor set is rewritten before the next frame.
    pub fn invalidate(&mut self) {
        self.descriptors_dirty = true;
    }

    /// The descriptor set the standalone dispatch binds.
    pub fn set(&self) -> &DescriptorSet {
        &self.set
    }

    /// The targets `ensure_targets` made.
    pub fn targets(&self) -> &Targets {
        self.targets
            .as_ref()
            .expect("targets ensured before the frame")
    }

    /// Makes targets of `size` (with room for surface depths if asked) unless the current
    /// ones fit, once the renderer's last submission has completed.
    pub fn ensure_targets(
        &mut self,
        device: &Arc<Device>,
        submitter: &mut Submitter,
        [width, height]: [u32; 2],
        surface_depths: bool,
    ) -> Result<()> {
        if self
            .targets
            .as_ref()
            .is_some_and(|t| t.fits(width, height, surface_depths))
        {
            return Ok(());
        }
        submitter.wait_idle()?;
        self.targets = None;
        self.descriptors_dirty = true;
        self.targets = Some(Targets::new(device, width, height, surface_depths)?);
        Ok(())
    }

    /// Writes the plan's uniform block and block list, and the descriptor set when the
    /// volume or targets changed. No submission may be pending.
    pub fn write_inputs(
        &mut self,
        plan: &Plan,
        volume: &GpuVolume,
        unused_ray_limit: vk::ImageView,
    ) {
        let Some(targets) = &mut self.targets else {
            return;
        };
        self.params.write(bytemuck::bytes_of(&plan.params));
        if let Some(tiles) = &plan.tiles {
            targets.tiles.write(bytemuck::cast_slice(tiles));
        }
        if self.descriptors_dirty {
            RaycastResources {
                params: &self.params,
                volume: volume.sampled(),
                color: targets.color.view(),
                depth: targets.depth.view(),
                counters: &targets.counters,
                cell_distance: volume.distance.cell_buffer(),
                normal: targets.normal.view(),
                tiles: &targets.tiles,
                skip_blocks: &volume.distance.levels.blocks,
                surface_depths: &targets.surface_depths,
                // Never read: the standalone variants have no ray limit.
                ray_limit: unused_ray_limit,
                pick: &self.pick_record,
                premultiplied: targets.premultiplied.view(),
            }
            .write(&self.set);
            self.descriptors_dirty = false;
        }
    }

    /// Runs a planned frame in the renderer's own submission and waits for it: the plan's
    /// distance-map slices, the targets' clears, the ray cast, then `readback`'s copies.
    /// Returns the dispatch's GPU time (a frame's only: a pick is not timed) and the host
    /// time from submit to fence.
    pub fn submit(
        &mut self,
        device: &Arc<Device>,
        (submitter, kernels): (&mut Submitter, &mut Kernels),
        volume: &mut GpuVolume,
        unused_ray_limit: vk::ImageView,
        (plan, settings, readback): (&Plan, &RenderSettings, Readback),
    ) -> Result<(Option<Duration>, Duration)> {
        self.ensure_targets(
            device,
            submitter,
            [settings.width, settings.height],
            settings.output_surface_depths,
        )?;
        submitter.wait_idle()?;
        self.write_inputs(plan, volume, unused_ray_limit);
        let targets = self.targets();
        let cmd = submitter.begin()?;
        volume.record_distance_build(device, kernels, cmd, &plan.build, submitter.staging())?;
        let surface_depths = plan.variant.writes_surface_depths();
        targets.record_before_dispatch(cmd, settings, plan.clipped, surface_depths);
        let timed = readback == Readback::Frame;
        let timer = submitter.timer().filter(|_| timed);
        kernels.record_raycast(cmd, self.set(), timer, &plan.variant, plan.groups);
        match readback {
            Readback::Frame => targets.record_readback(cmd, settings),
            Readback::Pick => {
                barrier::buffer(device, cmd, &self.pick_record, COMPUTE_WRITE, HOST_READ)
            }
        }
        let submitted = Instant::now();
        submitter.submit_and_wait()?;
        let wall_time = submitted.elapsed();
        let gpu_time = if timed { submitter.gpu_time()? } else { None };
        let distance = &mut volume.distance;
        distance.complete_build(&plan.build, true)?;
        if timed {
            distance.frame_time = gpu_time;
        }
        Ok((gpu_time, wall_time))
    }
}

/// What a renderer's own submission reads back after the ray cast.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) enum Readback {
    /// The frame's images (and the outputs the settings ask for).
    Frame,
    /// The pick record.
    Pick,
}
