//! Depth compositing with a host's own geometry, both ways: the host's depth buffer
//! becomes the ray cast's per-pixel ray length (rays stop where the host's geometry is
//! nearer, [`Renderer::record_with_ray_limit`](crate::render::Renderer::record_with_ray_limit)),
//! and isocast's hit depth becomes the host's NDC depth, which the host depth-tests its
//! later geometry against. Two small compute passes the host records around the ray cast;
//! they do not draw, blend or own any image.
//!
//! The host's conventions are its clip-from-world matrix ([`HostProjection`]): Vulkan NDC
//! (x right, y down, the pixel centre `(x + 0.5, y + 0.5)`), depth `z / w` in `[0, 1]` with
//! the viewport's depth range `[0, 1]`; reversed-Z, an infinite far plane or any other
//! projective depth is the matrix's business, the passes only invert and apply it.

use std::sync::Arc;

use ash::vk;
use glam::{Mat4, Vec4};

use crate::error::{invalid, Result};
use crate::render::camera::Camera;
use crate::render::host::ticket::{FrameTicket, SlotUse, RECORD_SLOTS};
use crate::render::kernels::layout::HostDepthPush;
use crate::shaders;
use crate::vk::device::Device;
use crate::vk::image::Sampler;
use crate::vk::pipeline::{Binding, ComputePipeline, DescriptorSet, PipelineLayout, Resource};
use crate::vk::Context;
use crate::vk::DEFAULT_TIMEOUT;

/// Workgroup edge of both passes (glsl/host_depth_*.comp).
const GROUP: u32 = 8;

/// How the host projects isocast's world (the volume's world units) to its NDC.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HostProjection {
    /// The host's clip-from-world matrix (projection · view, column vectors: `clip = M · p`)
    /// for the same eye, view direction, up and vertical field of view as the isocast
    /// [`Camera`], and the image's aspect ratio. Vulkan clip space: NDC y points down.
    pub clip_from_world: Mat4,
    /// The value the host clears its depth to: a host depth equal to it means "no geometry"
    /// (no ray limit), and isocast writes it where its rays miss. 1.0 for a standard
    /// `LESS` depth test, 0.0 for reversed-Z.
    pub cleared_depth: f32,
}

impl HostProjection {
    /// A standard (not reversed) perspective matching `camera` at `width`×`height`:
    /// right-handed view (`look_at_rh`), depth 0 at `near` and 1 at `far` (world units),
    /// y flipped to Vulkan's downward NDC y, cleared depth 1.0.
    pub fn perspective(camera: &Camera, width: u32, height: u32, near: f32, far: f32) -> Self {
        let aspect = width as f32 / height.max(1) as f32;
        let mut projection = Mat4::perspective_rh(camera.fov_y_deg.to_radians(), aspect, near, far);
        projection.y_axis.y = -projection.y_axis.y;
        let view = Mat4::look_at_rh(camera.eye, camera.look_at, camera.up);
        Self {
            clip_from_world: projection * view,
            cleared_depth: 1.0,
        }
    }

    fn push(&self, camera: &Camera, width: u32, height: u32) -> Result<HostDepthPush> {
        let world_from_clip = self.clip_from_world.inverse();
        if !world_from_clip.is_finite() {
            return Err(invalid(
                "host projection",
                "the clip-from-world matrix is not invertible",
            ));
        }
        if width == 0 || height == 0 {
            return Err(invalid(
                "host depth",
                format!("{width}x{height} has a zero side"),
            ));
        }
        let row = |i: usize| -> [f32; 4] { self.clip_from_world.row(i).to_array() };
        let column = |c: Vec4| c.to_array();
        Ok(HostDepthPush {
            world_from_clip0: column(world_from_clip.x_axis),
            world_from_clip1: column(world_from_clip.y_axis),
            world_from_clip2: column(world_from_clip.z_axis),
            world_from_clip3: column(world_from_clip.w_axis),
            clip_z_row: row(2),
            clip_w_row: row(3),
            eye: camera.eye.to_array(),
            cleared_depth: self.cleared_depth,
            size: [width, height],
        })
    }
}

/// One pass: its layout, pipeline and a descriptor set per frame in flight, each with the
/// frame (timeline and ticket value) that last recorded it.
struct Pass {
    sets: Vec<DescriptorSet>,
    used: SlotUse,
    pipeline: ComputePipeline,
    layout: PipelineLayout,
}

impl Pass {
    fn new(device: &Arc<Device>, name: &str, spirv: &[u8], bindings: &[Binding]) -> Result<Self> {
        let push = std::mem::size_of::<HostDepthPush>() as u32;
        let layout = PipelineLayout::named(device, name, bindings, push)?;
        Ok(Self {
            sets: (0..RECORD_SLOTS)
                .map(|_| DescriptorSet::new(device, &layout))
                .collect::<Result<_>>()?,
            used: SlotUse::default(),
            pipeline: ComputePipeline::new(device, &layout, name, spirv, &[])?,
            layout,
        })
    }

    /// Records the pass for `ticket`'s frame in the frame's own set, rewritten only once
    /// the frame that last used it has signalled; once per frame.
    fn record(
        &mut self,
        cmd: vk::CommandBuffer,
        ticket: &FrameTicket,
        resources: &[(u32, Resource<'_>)],
        push: &HostDepthPush,
    ) -> Result<()> {
        self.used
            .take(ticket, "depth compositor", DEFAULT_TIMEOUT)?;
        let slot = ticket.slot();
        let set = &self.sets[slot];
        set.write(resources);
        let groups = [
            push.size[0].div_ceil(GROUP),
            push.size[1].div_ceil(GROUP),
            1,
        ];
        self.pipeline
            .record_dispatch(cmd, &self.layout, set, bytemuck::bytes_of(push), groups);
        Ok(())
    }

    /// Waits for every frame that recorded this pass (before its sets are destroyed).
    fn wait_all(&self) {
        if let Err(e) = self.used.wait_all(DEFAULT_TIMEOUT) {
            log::error!("depth compositor: {e}");
        }
    }
}

/// The host-compositing passes (host depth → ray limit, isocast depth → host depth,
/// isocast's premultiplied colour over the host's), recorded into the host's command buffers like
/// [`Renderer::record`](crate::render::Renderer::record), once per frame each, with the
/// frame's [`FrameTicket`]: each of [`RECORD_SLOTS`] consecutive frames has its own
/// descriptor set per pass, rewritten only once the frame that used it has signalled, so
/// frames may be in flight. Dropping it waits for the frames it recorded into.
pub struct DepthCompositor {
    limit: Pass,
    to_host: Pass,
    over: Pass,
    sampler: Sampler,
    _ctx: Context,
}

impl Drop for DepthCompositor {
    fn drop(&mut self) {
        for pass in [&self.limit, &self.to_host, &self.over] {
            pass.wait_all();
        }
    }
}

impl DepthCompositor {
    /// Builds the passes on `ctx`'s device (submits nothing).
    pub fn new(ctx: &Context) -> Result<Self> {
        let device = &ctx.device;
        Ok(Self {
            limit: Pass::new(
                device,
                "host depth to ray limit",
                shaders::HOST_DEPTH_LIMIT,
                &[Binding::SampledImage, Binding::StorageImage],
            )?,
            to_host: Pass::new(
                device,
                "ray depth to host depth",
                shaders::HOST_DEPTH_OUT,
                &[Binding::StorageImage, Binding::StorageImage],
            )?,
            over: Pass::new(
                device,
                "premultiplied colour over the host's",
                shaders::HOST_OVER,
                &[Binding::StorageImage, Binding::StorageImage],
            )?,
            sampler: Sampler::nearest_clamp_named(device, "host depth sampler")?,
            _ctx: ctx.clone(),
        })
    }

    /// Records the pass that turns the host's depth into the ray length per pixel that
    /// [`Renderer::record_with_ray_limit`](crate::render::Renderer::record_with_ray_limit) reads:
    /// the world distance from `camera.eye` to the point the host's depth shows at each
    /// pixel centre, `+inf` where it equals `projection.cleared_depth`.
    ///
    /// Synchronization the caller provides: before, a barrier that makes `host_depth`
    /// `SHADER_READ_ONLY_OPTIMAL` with its depth writes (`LATE_FRAGMENT_TESTS` /
    /// `DEPTH_STENCIL_ATTACHMENT_WRITE`) made visible to `COMPUTE_SHADER` / `SHADER_READ`,
    /// and `ray_limit` `GENERAL` with earlier access ordered before `COMPUTE_SHADER` /
    /// `SHADER_WRITE`; after, a barrier from `COMPUTE_SHADER` / `SHADER_WRITE` to
    /// `COMPUTE_SHADER` / `SHADER_READ` on `ray_limit` before the ray cast reads it.
    ///
    /// # Safety
    /// - `cmd` is a primary command buffer in the recording state, from a pool of this
    ///   context's device for a queue family that supports compute.
    /// - `host_depth` is a depth-aspect view of a `width`×`height` depth image with
    ///   `SAMPLED` usage (e.g. `D32_SFLOAT`), `ray_limit` a view of an `R32_SFLOAT` image of
    ///   the same size with `STORAGE` usage, in the layouts above when the commands run.
    /// - Until that submission has completed, the views stay alive. `frame` is the
    ///   frame's ticket, signalled by that submission: the pass's set for the frame is
    ///   rewritten only once the frame that used it before has signalled, and the
    ///   compositor waits for its frames when it drops.
    #[allow(clippy::too_many_arguments)] // the frame, the host's images and conventions
    pub unsafe fn record_ray_limit(
        &mut self,
        cmd: vk::CommandBuffer,
        frame: &FrameTicket,
        host_depth: vk::ImageView,
        ray_limit: vk::ImageView,
        camera: &Camera,
        projection: &HostProjection,
        width: u32,
        height: u32,
    ) -> Result<()> {
        let push = projection.push(camera, width, height)?;
        let sampler = self.sampler.raw;
        self.limit.record(
            cmd,
            frame,
            &[
                (0, Resource::SampledImage(host_depth, sampler)),
                (1, Resource::StorageImage(ray_limit)),
            ],
            &push,
        )
    }

    /// Records the pass that turns isocast's depth (the `R32_SFLOAT` image `record` writes:
    /// world distance along the pixel's unit ray, `+inf` for a miss) into the host's NDC
    /// depth in `host_depth`, an `R32_SFLOAT` storage image: `z / w` of the hit under
    /// `projection.clip_from_world`, clamped to `[0, 1]`, and `projection.cleared_depth`
    /// where the ray missed. The host depth-tests against it or writes it as
    /// `gl_FragDepth` into its own depth attachment.
    ///
    /// Synchronization the caller provides: before, `ray_depth`'s writes by the ray cast
    /// (`COMPUTE_SHADER` / `SHADER_WRITE`) made visible to `COMPUTE_SHADER` / `SHADER_READ`,
    /// and `host_depth` `GENERAL` with earlier access ordered before `COMPUTE_SHADER` /
    /// `SHADER_WRITE`; after, a barrier from `COMPUTE_SHADER` / `SHADER_WRITE` to whatever
    /// reads `host_depth`.
    ///
    /// # Safety
    /// - `cmd` as for [`record_ray_limit`](Self::record_ray_limit).
    /// - Both views are of `width`×`height` `R32_SFLOAT` images with `STORAGE` usage, in
    ///   `GENERAL` layout when the commands run.
    /// - Until that submission has completed, the views stay alive. `frame` is the
    ///   frame's ticket, signalled by that submission: the pass's set for the frame is
    ///   rewritten only once the frame that used it before has signalled, and the
    ///   compositor waits for its frames when it drops.
    #[allow(clippy::too_many_arguments)] // the frame, the host's images and conventions
    pub unsafe fn record_depth_to_host(
        &mut self,
        cmd: vk::CommandBuffer,
        frame: &FrameTicket,
        ray_depth: vk::ImageView,
        host_depth: vk::ImageView,
        camera: &Camera,
        projection: &HostProjection,
        width: u32,
        height: u32,
    ) -> Result<()> {
        let push = projection.push(camera, width, height)?;
        self.to_host.record(
            cmd,
            frame,
            &[
                (0, Resource::StorageImage(ray_depth)),
                (1, Resource::StorageImage(host_depth)),
            ],
            &push,
        )
    }

    /// Records the pass that composites isocast's premultiplied colour (what
    /// [`HostTarget::premultiplied`](crate::render::HostTarget::premultiplied) receives
    /// with `output_premultiplied`: the crossings in front of the host's geometry when the
    /// rays stopped at it) over the host's colour, in place: `host = C + (1 − A) · host`
    /// where `A > 0`, in f32 with one rounding, so the host's geometry shows through
    /// transparent surfaces with their opacity. Where nothing is in front the host's pixel
    /// is left as it is.
    ///
    /// Synchronization the caller provides: before, the ray cast's writes of
    /// `premultiplied` (`COMPUTE_SHADER` / `SHADER_WRITE`) made visible to
    /// `COMPUTE_SHADER` / `SHADER_READ`, and `host_color`'s writes (e.g. its draws,
    /// `COLOR_ATTACHMENT_OUTPUT` / `COLOR_ATTACHMENT_WRITE`) made visible to
    /// `COMPUTE_SHADER` / `SHADER_READ | SHADER_WRITE` in `GENERAL` layout; after, a
    /// barrier from `COMPUTE_SHADER` / `SHADER_WRITE` to whatever reads `host_color`.
    ///
    /// # Safety
    /// - `cmd` as for [`record_ray_limit`](Self::record_ray_limit).
    /// - `premultiplied` is a view of a `width`×`height` `R32G32B32A32_SFLOAT` image and
    ///   `host_color` of an `R8G8B8A8_UNORM` one of the same size, both with `STORAGE`
    ///   usage and in `GENERAL` layout when the commands run.
    /// - Until that submission has completed, the views stay alive. `frame` is the
    ///   frame's ticket, signalled by that submission: the pass's set for the frame is
    ///   rewritten only once the frame that used it before has signalled, and the
    ///   compositor waits for its frames when it drops.
    pub unsafe fn record_over_host(
        &mut self,
        cmd: vk::CommandBuffer,
        frame: &FrameTicket,
        premultiplied: vk::ImageView,
        host_color: vk::ImageView,
        width: u32,
        height: u32,
    ) -> Result<()> {
        if width == 0 || height == 0 {
            return Err(invalid(
                "host colour",
                format!("{width}x{height} has a zero side"),
            ));
        }
        let push = HostDepthPush {
            size: [width, height],
            ..Default::default()
        };
        self.over.record(
            cmd,
            frame,
            &[
                (0, Resource::StorageImage(premultiplied)),
                (1, Resource::StorageImage(host_color)),
            ],
            &push,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// The standard projection puts the look-at point at the image centre, a point above
    /// it in the upper half (NDC y < 0, Vulkan's y down), and depths in (0, 1).
    #[test]
    fn perspective_follows_vulkan_conventions() {
        let camera = Camera::orbit([10.0, 20.0, 30.0], 30.0, 20.0, 40.0);
        let p = HostProjection::perspective(&camera, 640, 480, 1.0, 200.0);
        let ndc = |q: Vec3| {
            let c = p.clip_from_world * q.extend(1.0);
            c.truncate() / c.w
        };
        let centre = ndc(camera.look_at);
        assert!(centre.x.abs() < 1e-5 && centre.y.abs() < 1e-5, "{centre}");
        assert!(centre.z > 0.0 && centre.z < 1.0);
        assert!(ndc(camera.look_at + Vec3::Z * 2.0).y < 0.0);
        // The pixel the camera's basis projects a point to is where the NDC puts it.
        let basis = camera.basis(640, 480).unwrap();
        let q = Vec3::new(3.0, 4.0, 5.0);
        let pixel = basis.project(q.as_dvec3()).unwrap();
        let n = ndc(q);
        assert!((f64::from(n.x + 1.0) * 320.0 - 0.5 - pixel.x).abs() < 1e-3);
        assert!((f64::from(n.y + 1.0) * 240.0 - 0.5 - pixel.y).abs() < 1e-3);
    }
}
