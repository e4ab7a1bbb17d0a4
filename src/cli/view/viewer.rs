//! The viewer's Vulkan side: everything it owns in drop order, and one frame as a host
//! application records it around isocast's public embedding API:
//!
//! 1. render pass `before`: clear, draw the guides and the first quad (depth attachment);
//! 2. `DepthCompositor::record_ray_limit`: the depth attachment → ray length per pixel;
//! 3. `Renderer::record_with_ray_limit`: the ray cast, stopping at the host's geometry;
//! 4. `DepthCompositor::record_depth_to_host`: isocast's depth → the host's NDC depth;
//! 5. render pass `after`: composite isocast's hits with that depth, draw the second quad;
//! 6. (screenshot frames) copy the swapchain image to a buffer; present.

use std::time::Duration;

use anyhow::{bail, Context as _, Result};
use ash::vk;
use glam::Mat4;

use super::frames::{FrameInput, FrameOutput, FrameSync, SizedFrames, FRAMES_IN_FLIGHT};
use super::gpu::{
    image_barrier, record_barrier, record_begin_pass, HostBuffer, HostDevice, HostInstance, Owned,
    Surface, COLOR_RANGE, DEPTH_RANGE,
};
use super::scene::Scene;
use super::screenshot::{record_present, Screenshot};
use super::swapchain::{pick_format, Swapchain};
use crate::render::{
    Camera, DepthCompositor, HostProjection, HostTarget, Pick, RenderSettings, Renderer,
    SeriesPlayer, StepChange,
};
use crate::volume::Volume;
use crate::{Context, FrameTicket, HostFeatures, HostHandles};

/// How long a frame's fence may take before the viewer gives up.
const FENCE_TIMEOUT: Duration = Duration::from_secs(120);

/// The viewer's Vulkan objects. Fields drop in order after `Drop::drop` waited for the
/// device: frame resources, scene, isocast's objects (before the context, which frees its
/// memory), then the surface, device and instance.
pub struct Viewer {
    readback: Option<HostBuffer>,
    sized: Option<SizedFrames>,
    swapchain: Option<Swapchain>,
    sync: Vec<FrameSync>,
    _pool: Owned<vk::CommandPool>,
    scene: Scene,
    compositor: DepthCompositor,
    renderer: Renderer,
    _ctx: Context,
    surface: Surface,
    pub device: HostDevice,
    instance: HostInstance,
    format: vk::SurfaceFormatKHR,
    vsync: bool,
    frame: u64,
    records: u64,
    screenshot_ready: Option<u64>,
}

impl Drop for Viewer {
    fn drop(&mut self) {
        self.device.wait_idle();
    }
}

impl Viewer {
    /// The viewer's instance, device and isocast on them, for `window`.
    pub fn new(
        window: &winit::window::Window,
        volume: &Volume,
        quads: bool,
        vsync: bool,
        upload: bool,
    ) -> Result<Self> {
        use raw_window_handle::{HasDisplayHandle, HasWindowHandle};
        let display = window
            .display_handle()
            .context("the window's display")?
            .as_raw();
        let handle = window
            .window_handle()
            .context("the window's handle")?
            .as_raw();
        let validation = std::env::var("ISOCAST_VALIDATION").is_ok_and(|v| v == "1");
        let instance = HostInstance::new(display, validation)?;
        let surface = Surface::new(&instance, display, handle)?;
        let device = HostDevice::new(&instance, &surface)?;
        let format = pick_format(&instance, &device, &surface)?;
        // SAFETY: the viewer's handles are valid, belong together and outlive the context
        // and everything made from it (fields drop in order); one thread submits.
        let ctx = unsafe {
            Context::from_raw(
                HostHandles {
                    entry: instance.entry.clone(),
                    instance: instance.raw.clone(),
                    physical: device.physical,
                    device: device.raw.clone(),
                    queue_family: device.family,
                    queue_index: 0,
                },
                HostFeatures::default().timeline_semaphore(true),
            )
        }?;
        let mut renderer = Renderer::new(&ctx)?;
        // A series' steps are uploaded by its player (set_time).
        if upload {
            renderer
                .set_volume(volume)
                .with_context(|| format!("uploading {}", volume.name))?;
        }
        let compositor = DepthCompositor::new(&ctx)?;
        let scene = Scene::new(&device, format.format, volume.extent(), quads)?;
        let info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(device.family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        // SAFETY: valid create info; destroyed by the owner.
        let pool = unsafe { device.raw.create_command_pool(&info, None) }?;
        let pool = Owned::new(&device.raw, pool, ash::Device::destroy_command_pool);
        Ok(Self {
            readback: None,
            sized: None,
            swapchain: None,
            sync: FrameSync::new(&device, pool.handle)?,
            _pool: pool,
            scene,
            compositor,
            renderer,
            _ctx: ctx,
            surface,
            device,
            instance,
            format,
            vsync,
            frame: 0,
            records: 0,
            screenshot_ready: None,
        })
    }

    /// Makes step `t` of the player's series the volume drawn.
    pub fn set_time(&mut self, player: &mut SeriesPlayer, t: usize) -> Result<StepChange> {
        player
            .set_time(&mut self.renderer, t)
            .with_context(|| format!("uploading step {t} of {}", player.series().name()))
    }

    /// What the window's pixel (`x`, `y`) shows first, as `Renderer::pick` finds it for
    /// the frame `input` describes at the swapchain's size (`None`: a miss, or minimised).
    pub fn pick(&mut self, input: &FrameInput, pixel: [u32; 2]) -> Result<Option<Pick>> {
        let Some(extent) = self.extent() else {
            return Ok(None);
        };
        if pixel[0] >= extent.width || pixel[1] >= extent.height {
            return Ok(None);
        }
        let settings = RenderSettings {
            width: extent.width,
            height: extent.height,
            ..input.settings
        };
        Ok(self.renderer.pick(&input.camera, &settings, pixel)?)
    }

    /// The device's name.
    pub fn device_name(&self) -> &str {
        &self.device.name
    }

    /// The swapchain's extent, `None` while minimised.
    pub fn extent(&self) -> Option<vk::Extent2D> {
        self.swapchain.as_ref().map(|s| s.extent)
    }

    /// Replaces the swapchain and the frames' images for the window's current size
    /// (`wanted` where the surface leaves it to the application).
    pub fn recreate(&mut self, wanted: vk::Extent2D) -> Result<()> {
        self.device.wait_idle();
        self.sized = None;
        self.readback = None;
        let old = self.swapchain.take();
        self.swapchain = Swapchain::new(
            &self.instance,
            &self.device,
            &self.surface,
            self.format,
            wanted,
            self.vsync,
            old.as_ref(),
        )?;
        drop(old);
        if let Some(chain) = &self.swapchain {
            self.sized = Some(SizedFrames::new(&self.device, &self.scene, chain)?);
            let bytes = u64::from(chain.extent.width) * u64::from(chain.extent.height) * 4;
            self.readback = Some(HostBuffer::new(
                &self.device,
                bytes,
                vk::BufferUsageFlags::TRANSFER_DST,
            )?);
        }
        Ok(())
    }

    fn wait_slot(&self, slot: usize) -> Result<()> {
        let fences = [self.sync[slot].fence.handle];
        // SAFETY: the fence belongs to this device.
        unsafe {
            self.device
                .raw
                .wait_for_fences(&fences, true, FENCE_TIMEOUT.as_nanos() as u64)
        }
        .context("waiting for a frame")
    }

    /// Draws and presents one frame. `Ok(None)`: nothing drawn (minimised, or the swapchain
    /// was out of date and has been recreated).
    pub fn draw(
        &mut self,
        input: &FrameInput,
        wanted: vk::Extent2D,
    ) -> Result<Option<FrameOutput>> {
        if self.swapchain.is_none() {
            self.recreate(wanted)?;
        }
        let Some(extent) = self.extent() else {
            return Ok(None);
        };
        let slot = (self.frame % FRAMES_IN_FLIGHT as u64) as usize;
        self.wait_slot(slot)?;
        let gpu_time = match self.sync[slot].record {
            Some(index) => self
                .renderer
                .recorded_gpu_time_back((self.records - 1 - index) as usize)?
                .map(|t| (t, index)),
            None => None,
        };
        let chain = self.swapchain.as_ref().expect("checked above");
        let acquired = self.sync[slot].acquired.handle;
        // SAFETY: the swapchain and semaphore belong to this device; the semaphore has no
        // pending signal (its last wait completed with the slot's fence).
        let next = unsafe {
            self.device.swapchain_fn.acquire_next_image(
                chain.raw,
                FENCE_TIMEOUT.as_nanos() as u64,
                acquired,
                vk::Fence::null(),
            )
        };
        let image_index = match next {
            Ok((index, _suboptimal)) => index,
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => {
                self.recreate(wanted)?;
                return Ok(None);
            }
            Err(e) => return Err(e).context("acquiring a swapchain image"),
        };
        let mut settings = input.settings;
        settings.width = extent.width;
        settings.height = extent.height;
        // Transparent surfaces are composited over the host's pixel (view_composite.frag):
        // host geometry shows through them.
        settings.output_premultiplied = settings.surface_list().iter().any(|s| !s.is_opaque());
        let cmds = self.sync[slot].cmds;
        let raw = self.device.raw.clone();
        let begin = vk::CommandBufferBeginInfo::default()
            .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        for &cmd in &cmds {
            // SAFETY: the slot's fence has signalled, so its command buffers are not pending.
            unsafe { raw.reset_command_buffer(cmd, vk::CommandBufferResetFlags::empty()) }?;
            // SAFETY: the command buffer is in the initial state.
            unsafe { raw.begin_command_buffer(cmd, &begin) }?;
        }
        // The frame's place on the renderer's timeline; the submission below signals it.
        let ticket = self.renderer.begin_frame()?;
        self.record_frame(cmds, &ticket, slot, image_index as usize, input, &settings)?;
        for &cmd in &cmds {
            // SAFETY: recording.
            unsafe { raw.end_command_buffer(cmd) }?;
        }
        self.sync[slot].record = Some(self.records);
        self.records += 1;

        let chain = self.swapchain.as_ref().expect("checked above");
        let waits = [acquired];
        let wait_stages = [vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT];
        let signals = [
            chain.rendered[image_index as usize].handle,
            ticket.semaphore(),
        ];
        // The binary semaphore's value is ignored.
        let signal_values = [0, ticket.value()];
        let mut timeline =
            vk::TimelineSemaphoreSubmitInfo::default().signal_semaphore_values(&signal_values);
        let submit = [vk::SubmitInfo::default()
            .wait_semaphores(&waits)
            .wait_dst_stage_mask(&wait_stages)
            .command_buffers(&cmds)
            .signal_semaphores(&signals)
            .push_next(&mut timeline)];
        let fence = self.sync[slot].fence.handle;
        // SAFETY: the fence is signalled and not in use by a pending submission.
        unsafe { raw.reset_fences(&[fence]) }?;
        // SAFETY: everything the command buffer uses lives until its fence signals (the
        // viewer waits for it before reusing or dropping any of it); one thread submits.
        unsafe { raw.queue_submit(self.device.queue, &submit, fence) }
            .context("submitting a frame")?;
        if input.screenshot {
            self.screenshot_ready = Some(self.frame);
        }
        self.frame += 1;
        let swapchains = [chain.raw];
        let indices = [image_index];
        let present = vk::PresentInfoKHR::default()
            .wait_semaphores(&signals[..1])
            .swapchains(&swapchains)
            .image_indices(&indices);
        // SAFETY: the image was acquired and its rendering submitted, signalling `signals`.
        let presented = unsafe {
            self.device
                .swapchain_fn
                .queue_present(self.device.queue, &present)
        };
        match presented {
            Ok(false) => {}
            Ok(true) | Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => self.recreate(wanted)?,
            Err(e) => return Err(e).context("presenting"),
        }
        Ok(Some(FrameOutput { gpu_time }))
    }

    /// The last screenshot frame's image, once it has completed.
    pub fn take_screenshot(&mut self) -> Result<Option<Screenshot>> {
        if self.screenshot_ready.take().is_none() {
            return Ok(None);
        }
        self.device.wait_idle();
        let (Some(buffer), Some(chain)) = (&self.readback, &self.swapchain) else {
            bail!("the window was resized or minimised right after the screenshot frame");
        };
        Ok(Some(Screenshot::read(buffer, chain.format, chain.extent)))
    }

    /// The host's projection for `camera` at `extent`: standard depth (0 near, 1 far,
    /// cleared to 1, `LESS`), near and far around the volume.
    fn projection(&self, camera: &Camera, extent: vk::Extent2D, radius: f32) -> HostProjection {
        let distance = (camera.eye - camera.look_at).length();
        let near = (distance - 2.0 * radius).max(0.01 * distance);
        let far = distance + 2.0 * radius;
        HostProjection::perspective(camera, extent.width, extent.height, near, far)
    }

    /// Records the frame into `cmds` (submitted in order in one batch, so the barriers
    /// order work across them as within one buffer).
    fn record_frame(
        &mut self,
        [cmd, cast, post]: [vk::CommandBuffer; 3],
        ticket: &FrameTicket,
        slot: usize,
        image_index: usize,
        input: &FrameInput,
        settings: &RenderSettings,
    ) -> Result<()> {
        let d = self.device.raw.clone();
        let chain = self.swapchain.as_ref().expect("drawing with a swapchain");
        let sized = self.sized.as_ref().expect("frames made with the swapchain");
        let frame = &sized.frames[slot];
        let extent = chain.extent;
        let swap_image = chain.images[image_index];
        let camera = &input.camera;
        let radius = self.scene.radius;
        let projection = self.projection(camera, extent, radius);
        let clip_from_world: Mat4 = projection.clip_from_world;
        use vk::AccessFlags as A;
        use vk::ImageLayout as L;
        use vk::PipelineStageFlags as S;
        let fragment_tests = S::EARLY_FRAGMENT_TESTS | S::LATE_FRAGMENT_TESTS;
        let depth_rw = A::DEPTH_STENCIL_ATTACHMENT_READ | A::DEPTH_STENCIL_ATTACHMENT_WRITE;
        let color_rw = A::COLOR_ATTACHMENT_READ | A::COLOR_ATTACHMENT_WRITE;

        // 0. Discard last use: the swapchain image (after the acquire semaphore's wait at
        // COLOR_ATTACHMENT_OUTPUT), the depth attachment, isocast's images.
        let mut first = vec![
            image_barrier(
                swap_image,
                COLOR_RANGE,
                (L::UNDEFINED, L::COLOR_ATTACHMENT_OPTIMAL),
                (A::empty(), color_rw),
            ),
            image_barrier(
                frame.depth.image,
                DEPTH_RANGE,
                (L::UNDEFINED, L::DEPTH_STENCIL_ATTACHMENT_OPTIMAL),
                (A::empty(), depth_rw),
            ),
        ];
        for image in frame.storage_images() {
            first.push(image_barrier(
                image,
                COLOR_RANGE,
                (L::UNDEFINED, L::GENERAL),
                (A::empty(), A::SHADER_READ | A::SHADER_WRITE),
            ));
        }
        record_barrier(
            &d,
            cmd,
            (
                S::COLOR_ATTACHMENT_OUTPUT
                    | fragment_tests
                    | S::COMPUTE_SHADER
                    | S::FRAGMENT_SHADER,
                S::COLOR_ATTACHMENT_OUTPUT | fragment_tests | S::COMPUTE_SHADER,
            ),
            &first,
            &[],
        );

        // 1. The host's geometry that stops rays.
        let bg = settings.background;
        let clears = [
            vk::ClearValue {
                color: vk::ClearColorValue { float32: bg },
            },
            vk::ClearValue {
                depth_stencil: vk::ClearDepthStencilValue {
                    depth: projection.cleared_depth,
                    stencil: 0,
                },
            },
        ];
        let framebuffer = frame.framebuffers[image_index].handle;
        record_begin_pass(
            &d,
            cmd,
            self.scene.before.handle,
            framebuffer,
            extent,
            &clears,
        );
        self.scene
            .record_before(cmd, &clip_from_world, input.guides);
        // SAFETY: inside the render pass begun above.
        unsafe { d.cmd_end_render_pass(cmd) };

        // 1b. With transparent surfaces, a copy of the host's colour so far: what isocast's
        // premultiplied colour composites over.
        frame.record_host_color(&d, cmd, swap_image, extent, settings.output_premultiplied);

        // 2. Depth attachment → ray limit.
        record_barrier(
            &d,
            cmd,
            (fragment_tests, S::COMPUTE_SHADER),
            &[image_barrier(
                frame.depth.image,
                DEPTH_RANGE,
                (
                    L::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
                    L::SHADER_READ_ONLY_OPTIMAL,
                ),
                (A::DEPTH_STENCIL_ATTACHMENT_WRITE, A::SHADER_READ),
            )],
            &[],
        );
        let (w, h) = (extent.width, extent.height);
        // SAFETY: `cmd` records on this context's queue family; the views have the formats,
        // sizes, usages and layouts the method asks for (barriers above); the frame's fence
        // keeps them and the compositor alive until the submission completes, and at most
        // FRAMES_IN_FLIGHT < RECORD_SLOTS frames are pending.
        unsafe {
            self.compositor.record_ray_limit(
                cmd,
                ticket,
                frame.depth.view,
                frame.ray_limit.view,
                camera,
                &projection,
                w,
                h,
            )
        }?;
        let compute_to = |image, dst: A| {
            image_barrier(
                image,
                COLOR_RANGE,
                (L::GENERAL, L::GENERAL),
                (A::SHADER_WRITE, dst),
            )
        };
        record_barrier(
            &d,
            cmd,
            (S::COMPUTE_SHADER, S::COMPUTE_SHADER),
            &[compute_to(frame.ray_limit.image, A::SHADER_READ)],
            &[],
        );

        // 3. The ray cast, stopping at the host's geometry.
        let target = HostTarget {
            color: frame.iso_color.view,
            depth: frame.iso_depth.view,
            width: w,
            height: h,
            premultiplied: settings
                .output_premultiplied
                .then_some(frame.iso_premultiplied.view),
        };
        // SAFETY: as for the compositor above; at most FRAMES_IN_FLIGHT - 1 (< RECORD_SLOTS)
        // earlier frames are pending (`wait_slot`), submitted in order to one queue.
        unsafe {
            self.renderer.record_with_ray_limit(
                cast,
                ticket,
                &target,
                frame.ray_limit.view,
                camera,
                settings,
                true,
            )
        }?;
        let cmd = post;
        record_barrier(
            &d,
            cmd,
            (S::COMPUTE_SHADER, S::COMPUTE_SHADER),
            &[compute_to(frame.iso_depth.image, A::SHADER_READ)],
            &[],
        );

        // 4. isocast's depth → host NDC depth.
        // SAFETY: as for `record_ray_limit`.
        unsafe {
            self.compositor.record_depth_to_host(
                cmd,
                ticket,
                frame.iso_depth.view,
                frame.iso_host_depth.view,
                camera,
                &projection,
                w,
                h,
            )
        }?;
        record_barrier(
            &d,
            cmd,
            (
                S::COMPUTE_SHADER | S::COLOR_ATTACHMENT_OUTPUT,
                S::FRAGMENT_SHADER | fragment_tests | S::COLOR_ATTACHMENT_OUTPUT,
            ),
            &[
                compute_to(frame.iso_premultiplied.image, A::SHADER_READ),
                compute_to(frame.iso_color.image, A::SHADER_READ),
                compute_to(frame.iso_host_depth.image, A::SHADER_READ),
                image_barrier(
                    frame.depth.image,
                    DEPTH_RANGE,
                    (
                        L::SHADER_READ_ONLY_OPTIMAL,
                        L::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
                    ),
                    (A::empty(), depth_rw),
                ),
                image_barrier(
                    swap_image,
                    COLOR_RANGE,
                    (L::COLOR_ATTACHMENT_OPTIMAL, L::COLOR_ATTACHMENT_OPTIMAL),
                    (A::COLOR_ATTACHMENT_WRITE, color_rw),
                ),
            ],
            &[],
        );

        // 5. Composite, then the geometry that depth-tests against isocast.
        record_begin_pass(&d, cmd, self.scene.after.handle, framebuffer, extent, &[]);
        self.scene.record_after(
            cmd,
            &clip_from_world,
            frame.composite_set,
            projection.cleared_depth,
            (
                self.format.format == vk::Format::B8G8R8A8_UNORM,
                settings.output_premultiplied,
            ),
        );
        // SAFETY: inside the render pass begun above.
        unsafe { d.cmd_end_render_pass(cmd) };

        // 6. Screenshot and present.
        let readback = self.readback.as_ref().expect("made with the swapchain");
        record_present(
            &d,
            cmd,
            swap_image,
            extent,
            input.screenshot.then_some(readback),
        );
        Ok(())
    }
}
