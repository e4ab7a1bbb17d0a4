//! Depth compositing with the host's geometry (the Rust `DepthCompositor`): the host's
//! depth as the rays' limit, isocast's depth as the host's NDC depth, and transparent
//! surfaces over the host's colour. Each pass belongs to the renderer's current frame.

use ash::vk::{self, Handle};

use super::context::IsocastContext;
use super::renderer::IsocastRenderer;
use super::status::{deref, deref_mut, guard, Failure};
use super::types::{IsocastCamera, IsocastHostProjection, VkCommandBuffer, VkImageView};
use crate::render::{Camera, DepthCompositor, FrameTicket, HostProjection};

/// The compositing passes, on one context; used by one thread at a time.
pub struct IsocastCompositor(DepthCompositor);

/// Creates the compositor's passes (submits nothing).
///
/// # Safety
/// `ctx` is NULL or live; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn isocast_compositor_create(
    ctx: *const IsocastContext,
    out: *mut *mut IsocastCompositor,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let out = unsafe { deref_mut(out, "out") }?;
        *out = std::ptr::null_mut();
        // SAFETY: the caller's contract.
        let ctx = &unsafe { deref(ctx, "ctx") }?.ctx;
        *out = Box::into_raw(Box::new(IsocastCompositor(DepthCompositor::new(ctx)?)));
        Ok(())
    })
}

/// The compositor, the renderer's current frame ticket and the command buffer, checked.
///
/// # Safety
/// Pointers are NULL or live.
unsafe fn parts<'a>(
    compositor: *mut IsocastCompositor,
    renderer: *const IsocastRenderer,
    cmd: VkCommandBuffer,
) -> Result<(&'a mut DepthCompositor, &'a FrameTicket, vk::CommandBuffer), Failure> {
    // SAFETY: the caller's contract.
    let compositor = &mut unsafe { deref_mut(compositor, "compositor") }?.0;
    // SAFETY: the caller's contract.
    let renderer = unsafe { deref(renderer, "renderer") }?;
    let frame = renderer
        .frame
        .as_ref()
        .ok_or_else(|| Failure::invalid("no frame: call isocast_begin_frame first"))?;
    if cmd.is_null() {
        return Err(Failure::null("cmd"));
    }
    Ok((compositor, frame, vk::CommandBuffer::from_raw(cmd as u64)))
}

fn view(handle: VkImageView, what: &str) -> Result<vk::ImageView, Failure> {
    if handle == 0 {
        return Err(Failure::null(what));
    }
    Ok(vk::ImageView::from_raw(handle))
}

/// Records the pass that turns the host's depth (a sampled depth view, read-only
/// optimal) into the ray limit `isocast_record` reads (an `R32_SFLOAT` storage view,
/// `GENERAL`), for `renderer`'s current frame. Contract: the Rust
/// `DepthCompositor::record_ray_limit`'s.
///
/// # Safety
/// As for the Rust method; pointers are NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn isocast_compositor_record_ray_limit(
    compositor: *mut IsocastCompositor,
    renderer: *const IsocastRenderer,
    cmd: VkCommandBuffer,
    host_depth: VkImageView,
    ray_limit: VkImageView,
    camera: *const IsocastCamera,
    projection: *const IsocastHostProjection,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let (compositor, frame, cmd) = unsafe { parts(compositor, renderer, cmd) }?;
        // SAFETY: the caller's contract.
        let (camera, projection, width, height) = unsafe { view_inputs(camera, projection) }?;
        let (depth, limit) = (
            view(host_depth, "host_depth")?,
            view(ray_limit, "ray_limit")?,
        );
        // SAFETY: the caller's contract is the method's.
        unsafe {
            compositor.record_ray_limit(
                cmd,
                frame,
                depth,
                limit,
                &camera,
                &projection,
                width,
                height,
            )
        }?;
        Ok(())
    })
}

/// Records the pass that turns isocast's depth (`IsocastHostTarget.depth`) into the
/// host's NDC depth in `host_depth` (an `R32_SFLOAT` storage view, `GENERAL`), for
/// `renderer`'s current frame. Contract: the Rust `DepthCompositor::record_depth_to_host`'s.
///
/// # Safety
/// As for the Rust method; pointers are NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn isocast_compositor_record_depth_to_host(
    compositor: *mut IsocastCompositor,
    renderer: *const IsocastRenderer,
    cmd: VkCommandBuffer,
    ray_depth: VkImageView,
    host_depth: VkImageView,
    camera: *const IsocastCamera,
    projection: *const IsocastHostProjection,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let (compositor, frame, cmd) = unsafe { parts(compositor, renderer, cmd) }?;
        // SAFETY: the caller's contract.
        let (camera, projection, width, height) = unsafe { view_inputs(camera, projection) }?;
        let (ray, host) = (
            view(ray_depth, "ray_depth")?,
            view(host_depth, "host_depth")?,
        );
        // SAFETY: the caller's contract is the method's.
        unsafe {
            compositor.record_depth_to_host(
                cmd,
                frame,
                ray,
                host,
                &camera,
                &projection,
                width,
                height,
            )
        }?;
        Ok(())
    })
}

/// Records the pass that composites isocast's premultiplied colour over the host's
/// `R8G8B8A8_UNORM` storage image in place (`C + (1 − A)·host`), for `renderer`'s current
/// frame. Contract: the Rust `DepthCompositor::record_over_host`'s.
///
/// # Safety
/// As for the Rust method; pointers are NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn isocast_compositor_record_over_host(
    compositor: *mut IsocastCompositor,
    renderer: *const IsocastRenderer,
    cmd: VkCommandBuffer,
    premultiplied: VkImageView,
    host_color: VkImageView,
    width: u32,
    height: u32,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let (compositor, frame, cmd) = unsafe { parts(compositor, renderer, cmd) }?;
        let (c, host) = (
            view(premultiplied, "premultiplied")?,
            view(host_color, "host_color")?,
        );
        // SAFETY: the caller's contract is the method's.
        unsafe { compositor.record_over_host(cmd, frame, c, host, width, height) }?;
        Ok(())
    })
}

/// The camera, the projection and the image size it covers, checked: what the two depth
/// passes take besides their images.
///
/// # Safety
/// Pointers are NULL or valid.
unsafe fn view_inputs(
    camera: *const IsocastCamera,
    projection: *const IsocastHostProjection,
) -> Result<(Camera, HostProjection, u32, u32), Failure> {
    // SAFETY: the caller's contract.
    let camera = unsafe { deref(camera, "camera") }?.to_rust()?;
    // SAFETY: the caller's contract.
    let projection = unsafe { deref(projection, "projection") }?;
    let (width, height) = (projection.width, projection.height);
    if width == 0 || height == 0 {
        return Err(Failure::invalid(format!(
            "projection size {width}x{height} has a zero side"
        )));
    }
    Ok((camera, projection.to_rust()?, width, height))
}

/// Destroys a compositor (NULL: nothing), waiting for the frames it recorded into.
///
/// # Safety
/// `compositor` is NULL or a compositor from this library, not used again.
#[no_mangle]
pub unsafe extern "C" fn isocast_compositor_destroy(compositor: *mut IsocastCompositor) {
    if !compositor.is_null() {
        let _ = guard(|| {
            // SAFETY: made by Box::into_raw here, destroyed once (the caller's contract).
            drop(unsafe { Box::from_raw(compositor) });
            Ok(())
        });
    }
}

/// The host projection a host that draws with a standard perspective (depth 0 at `near`,
/// 1 at `far`, `LESS` test, cleared to 1) uses for `camera` at `width`×`height`: what the
/// compositor passes need, as the Rust `HostProjection::perspective` computes it.
///
/// # Safety
/// `camera` is NULL or valid; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn isocast_host_projection_perspective(
    camera: *const IsocastCamera,
    width: u32,
    height: u32,
    near: f32,
    far: f32,
    out: *mut IsocastHostProjection,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let camera = unsafe { deref(camera, "camera") }?.to_rust()?;
        // SAFETY: the caller's contract.
        let out = unsafe { deref_mut(out, "out") }?;
        if width == 0 || height == 0 || !(near > 0.0 && far > near && far.is_finite()) {
            return Err(Failure::invalid(format!(
                "{width}x{height}, near {near}, far {far}: need a non-empty image and 0 < near < far"
            )));
        }
        let projection = HostProjection::perspective(&camera, width, height, near, far);
        *out = IsocastHostProjection {
            struct_size: std::mem::size_of::<IsocastHostProjection>() as u32,
            clip_from_world: projection.clip_from_world.to_cols_array(),
            cleared_depth: projection.cleared_depth,
            width,
            height,
        };
        Ok(())
    })
}
