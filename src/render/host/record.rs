//! The embedding path: the ray cast recorded into a host's command buffer, writing the
//! host's images, with its own descriptor set, uniform buffer and timer so that the
//! renderer's standalone path can run in between.

use std::sync::Arc;
use std::time::Duration;

use ash::vk;
use gpu_allocator::MemoryLocation;

use crate::error::{invalid, Result};
use crate::render::frame::plan::Plan;
use crate::render::gpu_volume::GpuVolume;
use crate::render::host::ticket::{FrameClock, FrameTicket, SlotUse, RECORD_SLOTS};
use crate::render::kernels::layout::RaycastParams;
use crate::render::kernels::{Kernels, RaycastResources, Variant};
use crate::render::settings::RenderSettings;
use crate::render::skip::LevelStaging;
use crate::render::submit::Submitter;
use crate::vk::barrier::{self, COMPUTE_WRITE, DISCARD_TO_GENERAL, NOTHING};
use crate::vk::buffer::Buffer;
use crate::vk::device::Device;
use crate::vk::image::Image2d;
use crate::vk::pipeline::DescriptorSet;
use crate::vk::timer::GpuTimer;

/// Host-owned storage images that [`Renderer::record`](crate::render::Renderer::record) writes.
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
    /// With `RenderSettings::output_premultiplied` (and only then): the view of an
    /// `R32G32B32A32_SFLOAT` storage image of the same size that receives each pixel's
    /// colour premultiplied by its opacity, before the background (zero where the ray
    /// meets nothing before the ray limit). Composite it over the host's colour,
    /// `C + (1 − A) · host`, to see the host's geometry through transparent surfaces.
    pub premultiplied: Option<vk::ImageView>,
}

/// One recording's own descriptor set, uniform block, skip-level staging and timer: what
/// the host writes for a frame is the slot's, rewritten only when the slot comes round
/// again, `RECORD_SLOTS` tickets later, once the frame that read it has signalled its
/// ticket (`FrameClock::begin` waits for it).
struct HostSlot {
    set: DescriptorSet,
    params: Buffer,
    staging: LevelStaging,
    timer: Option<GpuTimer>,
    timed: bool,
}

/// What the renderer keeps for recording into host command buffers.
pub(crate) struct HostRecording {
    /// One per frame in flight: a ticket's frame records into `slots[ticket.slot()]`.
    slots: Vec<HostSlot>,
    /// Which frame last recorded into each slot, and the timeline their submissions signal.
    used: SlotUse,
    clock: FrameClock,
    /// Bound where the recorded variant writes nothing: normals (and premultiplied colour
    /// without the host's image), counters, tiles.
    placeholder_image: Image2d,
    placeholder_buffer: Buffer,
    /// Bound as the ray limit when the host gives none (an r32f view is required).
    placeholder_limit: Image2d,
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
        let placeholder_limit =
            Image2d::new_storage(device, "unused ray limit", 1, 1, vk::Format::R32_SFLOAT)?;
        let cmd = submitter.begin()?;
        for image in [&placeholder_image, &placeholder_limit] {
            barrier::image(
                device,
                cmd,
                image.raw(),
                DISCARD_TO_GENERAL,
                NOTHING,
                COMPUTE_WRITE,
            );
        }
        submitter.submit_and_wait()?;
        let slot = |_| -> Result<HostSlot> {
            Ok(HostSlot {
                set: kernels.raycast_set()?,
                params: Buffer::new(
                    device,
                    "host params",
                    std::mem::size_of::<RaycastParams>() as u64,
                    vk::BufferUsageFlags::UNIFORM_BUFFER,
                    MemoryLocation::CpuToGpu,
                )?,
                staging: LevelStaging::default(),
                timer: GpuTimer::new(device).ok(),
                timed: false,
            })
        };
        Ok(Self {
            slots: (0..RECORD_SLOTS).map(slot).collect::<Result<_>>()?,
            used: SlotUse::default(),
            clock: FrameClock::new(device)?,
            placeholder_limit,
            placeholder_image,
            placeholder_buffer: Buffer::new(
                device,
                "unused counters, tiles and pick record",
                64,
                vk::BufferUsageFlags::STORAGE_BUFFER,
                MemoryLocation::GpuOnly,
            )?,
        })
    }

    /// The next frame's ticket, once the frame that last used its slot has signalled.
    pub fn begin_frame(&mut self) -> Result<FrameTicket> {
        self.clock.begin(&self.used)
    }

    /// The newest ticket value recorded into (0: none).
    pub fn newest_recorded(&self) -> u64 {
        self.used.newest()
    }

    /// Waits until the frame of ticket `value` has signalled (at once for 0).
    pub fn wait_for(&self, value: u64) -> Result<()> {
        self.clock.wait_for(value)
    }

    /// Waits until every frame recorded so far has signalled.
    pub fn wait_recorded(&self) -> Result<()> {
        self.used.wait_all(self.clock.timeout())
    }

    pub fn set_timeout(&mut self, timeout: Duration) {
        self.clock.set_timeout(timeout);
    }

    /// Refuses a ticket that is not this renderer's newest, or whose frame has recorded.
    pub fn check_ticket(&self, ticket: &FrameTicket) -> Result<()> {
        self.clock.check(ticket)?;
        self.used.check(ticket, "frame ticket")
    }

    /// The skip-level staging of `ticket`'s slot (its previous frame has signalled).
    pub fn staging(&mut self, ticket: &FrameTicket) -> &mut LevelStaging {
        &mut self.slots[ticket.slot()].staging
    }

    /// An r32f view nothing writes, for a ray-limit binding no variant reads (the
    /// validation layer counts a bound image as read when the kernel could read it).
    pub fn unused_ray_limit(&self) -> vk::ImageView {
        self.placeholder_limit.view()
    }

    /// Checks what only the host path requires of the settings and target.
    pub fn check(target: &HostTarget, settings: &RenderSettings) -> Result<()> {
        if settings.counters || settings.output_normals || settings.output_surface_depths {
            return Err(invalid("settings", "counters, output_normals and output_surface_depths are not available when recording into a host command buffer"));
        }
        if settings.output_premultiplied != target.premultiplied.is_some() {
            return Err(invalid(
                "host target",
                "output_premultiplied needs the target's premultiplied image, and that image needs output_premultiplied",
            ));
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

    /// Records `plan`'s dispatch (as `variant`, which must be ensured) into `cmd` in
    /// `ticket`'s slot (checked with `check_ticket`), writing `target`; rays end at
    /// `ray_limit` when given.
    #[allow(clippy::too_many_arguments)] // the frame's parts, one by one
    pub fn record(
        &mut self,
        cmd: vk::CommandBuffer,
        ticket: &FrameTicket,
        target: &HostTarget,
        ray_limit: Option<vk::ImageView>,
        (plan, variant): (&Plan, &Variant),
        volume: &GpuVolume,
        kernels: &Kernels,
        timed: bool,
    ) -> Result<()> {
        self.used
            .take(ticket, "frame ticket", self.clock.timeout())?;
        let slot = &mut self.slots[ticket.slot()];
        slot.params.write(bytemuck::bytes_of(&plan.params));
        RaycastResources {
            params: &slot.params,
            volume: volume.sampled(),
            color: target.color,
            depth: target.depth,
            counters: &self.placeholder_buffer,
            cell_distance: volume.distance.cell_buffer(),
            normal: self.placeholder_image.view(),
            tiles: &self.placeholder_buffer,
            skip_blocks: &volume.distance.levels.blocks,
            surface_depths: &self.placeholder_buffer,
            ray_limit: ray_limit.unwrap_or(self.placeholder_limit.view()),
            pick: &self.placeholder_buffer,
            premultiplied: target
                .premultiplied
                .unwrap_or(self.placeholder_image.view()),
        }
        .write(&slot.set);
        slot.timed = timed && slot.timer.is_some();
        let timer = slot.timer.as_ref().filter(|_| slot.timed);
        kernels.record_raycast(cmd, &slot.set, timer, variant, plan.groups);
        Ok(())
    }

    /// GPU time of the dispatch recorded `back` frame tickets before the newest recorded
    /// one (0: that one), once its frame has signalled; `None` if untimed, not recorded or
    /// its slot was reused.
    pub fn gpu_time(&self, back: usize) -> Result<Option<Duration>> {
        let newest = self.used.newest();
        if back as u64 >= newest {
            return Ok(None);
        }
        let value = newest - back as u64;
        let index = ((value - 1) % RECORD_SLOTS as u64) as usize;
        if self.used.value(index) != value {
            return Ok(None);
        }
        self.used.wait(index, self.clock.timeout())?;
        let slot = &self.slots[index];
        if !slot.timed {
            return Ok(None);
        }
        slot.timer.as_ref().map(GpuTimer::read).transpose()
    }
}
