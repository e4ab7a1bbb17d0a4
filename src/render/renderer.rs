//! The `Renderer`: a volume on the GPU (`GpuVolume`), the kernels (`Kernels`), its own
//! output images (`Targets`) and the host-recording path (`HostRecording`), composed;
//! `render` is the sequence of named steps that turns a camera and settings into a `Frame`.

use std::time::{Duration, Instant};

use ash::vk;

use crate::error::{invalid, Result};
use crate::render::camera::Camera;
use crate::render::frame::plan::{Plan, Planner};
use crate::render::frame::standalone::{Readback, Standalone};
use crate::render::frame::Frame;
use crate::render::gpu_volume::host_ranges::{PreparedSamples, RangeShape, Texels};
use crate::render::gpu_volume::upload::{check_grid, Upload};
use crate::render::gpu_volume::{GpuVolume, VolumeImage, VolumeOptions, VolumeStats};
use crate::render::host::record::{HostRecording, HostTarget};
use crate::render::host::ticket::FrameTicket;
use crate::render::kernels::layout::PickRecord;
use crate::render::kernels::Kernels;
use crate::render::pick::{Pick, PickContext};
use crate::render::settings::RenderSettings;
use crate::render::submit::Submitter;
use crate::render::world::VolumeFrame;
use crate::vk::Context;
use crate::volume::{GpuEncoding, Volume};

/// A ray caster bound to one [`Context`]. One renderer is used by one thread at a time;
/// several renderers may share a context across threads.
///
/// GPU time: both [`render`](Self::render) and [`record`](Self::record) time exactly the
/// ray-cast dispatch (not the clears, copies or distance-map builds around it).
///
/// A new iso value never waits for a whole build: with skipping, the per-cell distance
/// map for the iso value is built in slices that frames, the first included, record
/// before their dispatch, each a bounded share of a frame's time (small maps fit in the
/// first frame's); until it is complete for a frame, the frame leaps by the macrocell
/// level alone (computed on the host). Every frame gives the same image either way.
/// [`set_deferred_distance_builds(false)`](Self::set_deferred_distance_builds) builds
/// the whole map before the frame instead, and
/// [`finish_distance_builds`](Self::finish_distance_builds) completes a pending one.
pub struct Renderer {
    submitter: Submitter,
    kernels: Kernels,
    host: HostRecording,
    /// The standalone path's own descriptor set, uniform block, pick record and targets.
    standalone: Standalone,
    volume: Option<GpuVolume>,
    tile_culling: bool,
    deferred_builds: bool,
    /// How world cameras map into the kernel's frame for the current volume.
    frame: VolumeFrame,
    /// Counts the volumes set, so a series player knows whether the volume is still its own.
    volume_serial: u64,
    ctx: Context,
}

impl Drop for Renderer {
    /// Waits for the renderer's own submissions and for the frames recorded into the
    /// host's command buffers (their tickets) before its resources are destroyed (the
    /// fields then drop in any order: nothing pending uses them).
    fn drop(&mut self) {
        if let Err(e) = self.submitter.wait_idle() {
            log::error!("waiting for the renderer's last submission: {e}");
        }
        if let Err(e) = self.host.wait_recorded() {
            log::error!("waiting for the last recorded frame: {e}");
        }
    }
}

impl Renderer {
    /// Creates the kernels, buffers and GPU timer on `ctx`; without timestamps, frames
    /// carry no GPU time.
    pub fn new(ctx: &Context) -> Result<Self> {
        let device = &ctx.device;
        let mut submitter = Submitter::new(device)?;
        let kernels = Kernels::new(device)?;
        let host = HostRecording::new(device, &kernels, &mut submitter)?;
        Ok(Self {
            standalone: Standalone::new(device, &kernels)?,
            submitter,
            kernels,
            host,
            volume: None,
            tile_culling: true,
            deferred_builds: true,
            frame: VolumeFrame::IDENTITY,
            volume_serial: 0,
            ctx: ctx.clone(),
        })
    }

    /// The context this renderer was made on.
    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// How long a submission may take before it becomes [`Error::Timeout`](crate::Error::Timeout).
    /// The same timeout bounds the waits for recorded frames' tickets
    /// ([`Error::FrameNotSignalled`](crate::Error::FrameNotSignalled)).
    pub fn set_timeout(&mut self, timeout: Duration) {
        self.submitter.timeout = timeout;
        self.host.set_timeout(timeout);
    }

    /// Whether skipping frames dispatch only the 4×2 pixel blocks that can see a candidate
    /// cell (default true); off, they dispatch the traced box's whole rectangle. Images
    /// are the same either way.
    pub fn set_tile_culling(&mut self, enabled: bool) {
        self.tile_culling = enabled;
    }

    /// Whether the per-cell skipping distance map of a new iso value is built in slices
    /// over the frames after its first (default true), or all of it in a submission of
    /// its own before the frame that needs it. Images are the same either way.
    pub fn set_deferred_distance_builds(&mut self, deferred: bool) {
        self.deferred_builds = deferred;
    }

    /// Builds what is left of the current iso value's per-cell distance map (the
    /// sections frames since it was set have needed) in a submission of its own and
    /// waits for it, so that the next frame at that iso value and view is a steady one.
    /// Nothing to do without a volume or before a skipping frame.
    pub fn finish_distance_builds(&mut self) -> Result<()> {
        self.host.wait_recorded()?;
        match &mut self.volume {
            Some(volume) => {
                volume.finish_distance(&self.ctx, &mut self.submitter, &mut self.kernels)
            }
            None => Ok(()),
        }
    }

    /// The statistics of the current volume's upload, if one is set.
    pub fn volume_stats(&self) -> Option<VolumeStats> {
        self.volume.as_ref().map(|v| v.stats)
    }

    /// Uploads a volume with the default [`VolumeOptions`].
    pub fn set_volume(&mut self, volume: &Volume) -> Result<VolumeStats> {
        self.set_volume_with(volume, &VolumeOptions::default())
    }

    /// Uploads a volume (streamed through a bounded staging buffer) and builds its
    /// min/max levels and skipping structures on the GPU, as `options` say. Cameras are
    /// then in the volume's world (`volume.world`, see `render::world`).
    pub fn set_volume_with(
        &mut self,
        volume: &Volume,
        options: &VolumeOptions,
    ) -> Result<VolumeStats> {
        self.set_volume_prepared(volume, options, None)
    }

    /// [`set_volume_with`](Self::set_volume_with), with the texels and levels of `volume`
    /// already computed on the host (`prepared`, for this device and `options`): copied
    /// instead of encoded and computed here.
    pub(crate) fn set_volume_prepared(
        &mut self,
        volume: &Volume,
        options: &VolumeOptions,
        prepared: Option<PreparedSamples>,
    ) -> Result<VolumeStats> {
        let started = Instant::now();
        options.validate()?;
        check_grid(volume.dims, volume.spacing)?;
        let frame = VolumeFrame::new(volume)?;
        let upload = Upload::plan(volume, options, &self.ctx.device.info)?;
        self.drop_volume()?;
        let timeout = self.submitter.timeout;
        let (image, image_bytes) = upload.run(
            &self.ctx.device,
            self.submitter.commands(),
            timeout,
            volume,
            frame.mirrored_x(),
            prepared.as_ref(),
        )?;
        let encoding = volume.encoding();
        self.frame = frame;
        let gpu = GpuVolume::build(
            &self.ctx,
            &mut self.submitter,
            &mut self.kernels,
            image,
            (volume.dims, volume.spacing, encoding),
            image_bytes,
            options,
            prepared,
            started,
        )?;
        Ok(self.volume.insert(gpu).stats)
    }

    /// Which volume the renderer holds: changes with every `set_volume*`.
    pub(crate) fn volume_serial(&self) -> u64 {
        self.volume_serial
    }

    /// Replaces the current volume's samples by `texels` (its grid, encoding and frame),
    /// keeping every level and skipping structure built so far: only for samples those
    /// bound as well (a series' union levels). The texels are staged for a second image,
    /// copied into it by the next frame's own commands before its dispatch (`render`'s, or
    /// the host's command buffer at `record`); frames recorded before keep the image they
    /// read, which is rewritten only once they have signalled. Returns the host time taken.
    pub(crate) fn replace_samples(&mut self, texels: &Texels) -> Result<Duration> {
        let started = Instant::now();
        self.submitter.wait_idle()?;
        let volume = self
            .volume
            .as_mut()
            .ok_or_else(|| invalid("renderer", "no volume: call set_volume first"))?;
        let host = &self.host;
        volume.replace_samples(&self.ctx.device, texels, host.newest_recorded(), |frame| {
            host.wait_for(frame)
        })?;
        self.standalone.invalidate();
        Ok(started.elapsed())
    }

    /// How a volume of `dims` samples in `encoding`, uploaded with `options`, stores its
    /// min/max levels on this renderer's device (what a worker prepares them for).
    pub(crate) fn range_shape(
        &self,
        dims: [u32; 3],
        encoding: &GpuEncoding,
        options: &VolumeOptions,
    ) -> Result<RangeShape> {
        let max_range = u64::from(self.ctx.device.info.max_storage_buffer_range);
        RangeShape::new(dims, encoding, options, max_range)
    }

    /// Uses the host's own 3D image as the volume instead of uploading one, and builds
    /// the min/max structure from it. No world affine comes with it: cameras are in its
    /// index space scaled by `spacing`. `encoding` says how its texels map to data units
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
        options: &VolumeOptions,
    ) -> Result<VolumeStats> {
        let started = Instant::now();
        options.validate()?;
        check_grid(dims, spacing)?;
        if options.part.is_some() {
            return Err(crate::error::invalid(
                "volume part",
                "a part of a split volume is stored as bricks, not the host's image",
            ));
        }
        self.drop_volume()?;
        self.frame = VolumeFrame::IDENTITY;
        let gpu = GpuVolume::build(
            &self.ctx,
            &mut self.submitter,
            &mut self.kernels,
            VolumeImage::Host(view),
            (dims, spacing, encoding),
            0,
            options,
            None,
            started,
        )?;
        Ok(self.volume.insert(gpu).stats)
    }

    /// Time spent building the skipping distance map for the current volume and iso value:
    /// the host's wall time where the host computed it (`VolumeOptions::host_distance_maps`,
    /// the default where it holds the cells' ranges), else the GPU time of all its sections
    /// and slices built so far together (octant sections are built as frames first need
    /// them); `None` before the first build or without timestamps. Slices recorded into a
    /// host's command buffer are not timed.
    pub fn distance_build_time(&self) -> Option<Duration> {
        self.volume.as_ref().and_then(|v| v.distance.build_time)
    }

    /// Renders one frame and reads it back.
    ///
    /// Waits first for the frames recorded into host command buffers (their tickets), as
    /// `pick`, `finish_distance_builds` and `set_volume*` do: the standalone path
    /// rewrites what they read.
    pub fn render(&mut self, camera: &Camera, settings: &RenderSettings) -> Result<Frame> {
        self.host.wait_recorded()?;
        let (camera, settings) = (&self.frame.camera(camera), &self.frame.settings(settings));
        let plan = self.plan(camera, settings, true)?;
        let (gpu_time, wall_time) = self.submit_plan(&plan, settings, Readback::Frame)?;
        let targets = self.standalone.targets();
        let surface_depths = plan.variant.writes_surface_depths();
        let mut frame = targets.read_frame(
            settings,
            &plan.surface_order,
            surface_depths,
            gpu_time,
            wall_time,
        );
        if let Some(normals) = &mut frame.normals {
            self.frame.normals_to_world(normals);
        }
        Ok(frame)
    }

    /// What the ray through `pixel` of the frame `render(camera, settings)` would show
    /// hits first: the same kernel (method, skipping, surfaces, cut) dispatched for that
    /// one pixel; `None` where the ray hits nothing. The outputs the settings ask for
    /// (counters, normals, surface depths) are not produced.
    pub fn pick(
        &mut self,
        camera: &Camera,
        settings: &RenderSettings,
        pixel: [u32; 2],
    ) -> Result<Option<Pick>> {
        if pixel[0] >= settings.width || pixel[1] >= settings.height {
            return Err(invalid(
                "pick",
                format!(
                    "pixel {pixel:?} is outside the {}x{} image",
                    settings.width, settings.height
                ),
            ));
        }
        self.host.wait_recorded()?;
        let camera = self.frame.camera(camera);
        let quiet = RenderSettings {
            counters: false,
            output_normals: false,
            output_surface_depths: false,
            ..self.frame.settings(settings)
        };
        let plan = self.plan(&camera, &quiet, true)?.for_pick(pixel);
        self.kernels.ensure_raycast(plan.variant)?;
        self.submit_plan(&plan, &quiet, Readback::Pick)?;
        let record: PickRecord = bytemuck::pod_read_unaligned(
            &self.standalone.pick_record.mapped()[..std::mem::size_of::<PickRecord>()],
        );
        let volume = self.volume.as_ref().expect("planned with a volume");
        Ok(PickContext {
            pixel,
            basis: &camera.basis(quiet.width, quiet.height)?,
            size: [quiet.width, quiet.height],
            frame: &self.frame,
            encoding: &volume.layout.encoding,
            surface_order: &plan.surface_order,
            clip: &settings.clip,
        }
        .decode(&record))
    }

    /// The next frame's ticket on this renderer's timeline: pass it to the frame's
    /// `record*` calls (and the [`DepthCompositor`](crate::render::DepthCompositor)'s) and
    /// signal it from the frame's submission. Waits only when the frame that used the
    /// ticket's slot `RECORD_SLOTS` tickets earlier has not signalled yet (more frames in
    /// flight than slots), and fails with
    /// [`Error::FrameNotSignalled`](crate::Error::FrameNotSignalled) when it does not
    /// within the timeout. Submits nothing.
    pub fn begin_frame(&mut self) -> Result<FrameTicket> {
        self.host.begin_frame()
    }

    /// Records the ray-cast dispatch into the host's command buffer, writing the host's
    /// images; the host submits it. Plans the frame exactly as [`render`](Self::render)
    /// does, except that every pixel is dispatched (no clear: misses write the background).
    ///
    /// With skipping on, the skipping distance maps are scheduled as for `render`: at a
    /// new iso value the macrocell and skip-block levels are computed on the host and
    /// their copy recorded into `cmd`, and the per-cell map's slices are recorded into the
    /// host's command buffer before the ray cast of later calls (untimed). Submits nothing
    /// and never blocks, except: with deferred builds off
    /// ([`set_deferred_distance_builds`](Self::set_deferred_distance_builds)), the first
    /// call for a volume and iso value builds the whole map in the renderer's own
    /// submission to the context's queue and waits for that submission (not the host's);
    /// and the first call with a new kernel variant compiles its pipeline.
    ///
    /// `timed` records timestamps around the dispatch (the same scope `render` times);
    /// read them with [`recorded_gpu_time`](Self::recorded_gpu_time) (which waits for the
    /// frame's ticket). `settings.counters` and `settings.output_normals` must be off.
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
    /// - Until that submission has completed, the views stay alive.
    /// - `frame` is this renderer's newest ticket ([`begin_frame`](Self::begin_frame)), one
    ///   ray cast per ticket, and the submission of `cmd` signals it
    ///   ([`FrameTicket::signal_info`]). The renderer keeps what a pending frame reads
    ///   itself: a ticket's slot (uniform block, skip-level staging, descriptor set) is
    ///   rewritten only once the frame that used it `RECORD_SLOTS` tickets earlier has
    ///   signalled, and `render`, `pick`, `finish_distance_builds`, `set_volume*` and
    ///   dropping the renderer wait for every recorded frame first. So `record` may be
    ///   called every frame with up to [`RECORD_SLOTS`] − 1 earlier frames pending, with
    ///   any camera, iso value, skipping setting or surface list, and nothing waits: what
    ///   the host writes for a frame is staged in its slot and copied into device memory by
    ///   the recorded commands, ordered after the earlier frames' reads by barriers
    ///   recorded with them.
    /// - The recorded command buffers are submitted in the order of their tickets, to one
    ///   queue: a call's distance-map slices are ordered after earlier calls' reads, and
    ///   later calls' reads after them, by the barriers recorded with them.
    ///
    /// [`RECORD_SLOTS`]: crate::render::host::ticket::RECORD_SLOTS
    pub unsafe fn record(
        &mut self,
        cmd: vk::CommandBuffer,
        frame: &FrameTicket,
        target: &HostTarget,
        camera: &Camera,
        settings: &RenderSettings,
        timed: bool,
    ) -> Result<()> {
        // SAFETY: the caller's contract is `record`'s.
        unsafe { self.record_limited(cmd, frame, target, None, camera, settings, timed) }
    }

    /// As [`record`](Self::record), with each ray ending at the host's geometry:
    /// `ray_limit` is a view of an `R32_SFLOAT` image of the target's size with `STORAGE`
    /// usage, holding per pixel the world distance along the pixel's unit ray to the host's
    /// nearest geometry (`+inf` where there is none), as
    /// [`DepthCompositor::record_ray_limit`](crate::render::host::depth::DepthCompositor::record_ray_limit)
    /// writes it from the host's depth buffer. A hit farther than the limit is a miss
    /// (background colour, depth `+inf`).
    ///
    /// # Safety
    /// As for [`record`](Self::record); in addition `ray_limit` is in `GENERAL` layout when
    /// the commands execute, its writes ordered before `COMPUTE_SHADER` / `SHADER_READ`,
    /// and it stays alive until the submission has completed.
    #[allow(clippy::too_many_arguments)] // the frame, the host's images, camera and settings
    pub unsafe fn record_with_ray_limit(
        &mut self,
        cmd: vk::CommandBuffer,
        frame: &FrameTicket,
        target: &HostTarget,
        ray_limit: vk::ImageView,
        camera: &Camera,
        settings: &RenderSettings,
        timed: bool,
    ) -> Result<()> {
        // SAFETY: the caller's contract.
        unsafe { self.record_limited(cmd, frame, target, Some(ray_limit), camera, settings, timed) }
    }

    /// `record` and `record_with_ray_limit`: one plan, then the host path's dispatch.
    #[allow(clippy::too_many_arguments)] // record's and record_with_ray_limit's arguments
    unsafe fn record_limited(
        &mut self,
        cmd: vk::CommandBuffer,
        frame: &FrameTicket,
        target: &HostTarget,
        ray_limit: Option<vk::ImageView>,
        camera: &Camera,
        settings: &RenderSettings,
        timed: bool,
    ) -> Result<()> {
        HostRecording::check(target, settings)?;
        self.host.check_ticket(frame)?;
        let (camera, settings) = (&self.frame.camera(camera), &self.frame.settings(settings));
        let plan = self.plan(camera, settings, false)?;
        let variant = plan.variant.with_ray_limit(ray_limit.is_some());
        self.kernels.ensure_raycast(variant)?;
        let volume = self.volume.as_mut().expect("planned with a volume");
        volume.record_distance_build(
            &self.ctx.device,
            &mut self.kernels,
            cmd,
            &plan.build,
            self.host.staging(frame),
        )?;
        self.host.record(
            cmd,
            frame,
            target,
            ray_limit,
            (&plan, &variant),
            volume,
            &self.kernels,
            timed,
        )?;
        let volume = self.volume.as_mut().expect("planned with a volume");
        volume.distance.complete_build(&plan.build, false)?;
        Ok(())
    }

    /// GPU time of the last [`record`](Self::record)ed dispatch (`None` if it was not
    /// timed); waits for its frame's ticket to signal.
    pub fn recorded_gpu_time(&self) -> Result<Option<Duration>> {
        self.host.gpu_time(0)
    }

    /// GPU time of the dispatch recorded with the ticket `back` before the last recorded
    /// one (0: that one), waiting for its frame to signal; `None` if it was not timed, that
    /// ticket recorded nothing, or its slot has been reused (`back` ≥
    /// [`RECORD_SLOTS`](crate::render::host::ticket::RECORD_SLOTS)).
    pub fn recorded_gpu_time_back(&self, back: usize) -> Result<Option<Duration>> {
        self.host.gpu_time(back)
    }

    /// The planned frame in the renderer's own submission (`Standalone::submit`).
    fn submit_plan(
        &mut self,
        plan: &Plan,
        settings: &RenderSettings,
        readback: Readback,
    ) -> Result<(Option<Duration>, Duration)> {
        let volume = self.volume.as_mut().expect("planned with a volume");
        self.standalone.submit(
            &self.ctx.device,
            (&mut self.submitter, &mut self.kernels),
            volume,
            self.host.unused_ray_limit(),
            (plan, settings, readback),
        )
    }

    fn plan(&mut self, camera: &Camera, settings: &RenderSettings, clip: bool) -> Result<Plan> {
        let volume = self
            .volume
            .as_mut()
            .ok_or_else(|| invalid("renderer", "no volume: call set_volume first"))?;
        Planner {
            ctx: &self.ctx,
            submitter: &mut self.submitter,
            kernels: &mut self.kernels,
            volume,
            tile_culling: self.tile_culling,
            deferred: self.deferred_builds,
        }
        .plan(camera, settings, clip)
    }

    /// Releases the current volume once no submission reads it.
    fn drop_volume(&mut self) -> Result<()> {
        self.volume_serial += 1;
        self.submitter.wait_idle()?;
        self.host.wait_recorded()?;
        self.volume = None;
        self.standalone.invalidate();
        Ok(())
    }

    /// The parts of a renderer the in-crate GPU tests drive directly.
    #[cfg(test)]
    pub(crate) fn parts(
        &mut self,
    ) -> (
        &Context,
        &mut Submitter,
        &mut Kernels,
        Option<&mut GpuVolume>,
    ) {
        (
            &self.ctx,
            &mut self.submitter,
            &mut self.kernels,
            self.volume.as_mut(),
        )
    }
}
