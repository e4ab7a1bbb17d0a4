//! Renderers: a volume on the GPU, `render` with readback into the caller's buffers,
//! `pick`, and `record` into a host's command buffer with frames in flight.

use ash::vk::{self, Handle};

use super::context::IsocastContext;
use super::status::{check_size, deref, deref_mut, guard, Failure};
use super::types::{
    IsocastCamera, IsocastHostTarget, IsocastImage, IsocastPick, IsocastSettings, VkCommandBuffer,
    VkImageView, VkSemaphore,
};
use super::volume::IsocastVolume;
use crate::render::{FrameTicket, HostTarget, Renderer};

/// A ray caster on one context, with the volume set last, and the ticket of the frame
/// being recorded (`isocast_begin_frame`).
pub struct IsocastRenderer {
    pub(crate) renderer: Renderer,
    pub(crate) frame: Option<FrameTicket>,
}

/// Fills `settings` with isocast's defaults and sets its `struct_size`.
///
/// # Safety
/// `settings` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn isocast_settings_init(settings: *mut IsocastSettings) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        *unsafe { deref_mut(settings, "settings") }? = IsocastSettings::defaults();
        Ok(())
    })
}

/// The camera `isocast render` uses by default for `volume`: framing its world box with
/// a vertical field of view of `fov_y_deg` degrees.
///
/// # Safety
/// `volume` is NULL or live; `camera` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn isocast_camera_framing(
    volume: *const IsocastVolume,
    fov_y_deg: f32,
    camera: *mut IsocastCamera,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let volume = &unsafe { deref(volume, "volume") }?.0;
        // SAFETY: the caller's contract.
        let camera = unsafe { deref_mut(camera, "camera") }?;
        if !(fov_y_deg > 0.0 && fov_y_deg < 180.0) {
            return Err(Failure::invalid(format!(
                "fov_y_deg {fov_y_deg} must be in (0, 180)"
            )));
        }
        *camera =
            IsocastCamera::from_rust(&crate::render::Camera::framing_volume(volume, fov_y_deg));
        Ok(())
    })
}

/// Creates a renderer on `ctx` (submits to the context's queue and waits). A renderer is
/// used by one thread at a time.
///
/// # Safety
/// `ctx` is NULL or live; `out` is NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn isocast_renderer_create(
    ctx: *const IsocastContext,
    out: *mut *mut IsocastRenderer,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let out = unsafe { deref_mut(out, "out") }?;
        *out = std::ptr::null_mut();
        // SAFETY: the caller's contract.
        let ctx = &unsafe { deref(ctx, "ctx") }?.ctx;
        let renderer = Renderer::new(ctx)?;
        *out = Box::into_raw(Box::new(IsocastRenderer {
            renderer,
            frame: None,
        }));
        Ok(())
    })
}

/// Uploads `volume` and builds its skipping structures (submits and waits; waits first
/// for frames recorded into host command buffers). The volume may be destroyed after.
///
/// # Safety
/// `renderer` and `volume` are NULL or live.
#[no_mangle]
pub unsafe extern "C" fn isocast_renderer_set_volume(
    renderer: *mut IsocastRenderer,
    volume: *const IsocastVolume,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let r = unsafe { deref_mut(renderer, "renderer") }?;
        // SAFETY: the caller's contract.
        let volume = &unsafe { deref(volume, "volume") }?.0;
        r.renderer.set_volume(volume)?;
        Ok(())
    })
}

/// Renders one frame into isocast's own images and reads it back into `image`'s buffers
/// (submits and waits). `image.rgba` must hold width·height·4 bytes; `image.depth`, when
/// not NULL, width·height floats.
///
/// # Safety
/// Pointers are NULL or valid; `image`'s buffers writable for their stated sizes.
#[no_mangle]
pub unsafe extern "C" fn isocast_render(
    renderer: *mut IsocastRenderer,
    camera: *const IsocastCamera,
    settings: *const IsocastSettings,
    image: *mut IsocastImage,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let r = unsafe { deref_mut(renderer, "renderer") }?;
        // SAFETY: the caller's contract.
        let camera = unsafe { deref(camera, "camera") }?.to_rust()?;
        // SAFETY: the caller's contract.
        let settings = unsafe { deref(settings, "settings") }?.to_rust()?;
        // SAFETY: the caller's contract.
        let image = unsafe { deref_mut(image, "image") }?;
        check_size(
            "IsocastImage",
            image.struct_size,
            std::mem::size_of::<IsocastImage>(),
        )?;
        let pixels = u64::from(settings.width) * u64::from(settings.height);
        if image.rgba.is_null() {
            return Err(Failure::null("image.rgba"));
        }
        if image.rgba_bytes < pixels * 4 {
            return Err(Failure::invalid(format!(
                "image.rgba_bytes is {}, a {}x{} frame needs {}",
                image.rgba_bytes,
                settings.width,
                settings.height,
                pixels * 4
            )));
        }
        if !image.depth.is_null() && image.depth_count < pixels {
            return Err(Failure::invalid(format!(
                "image.depth_count is {}, a {}x{} frame needs {pixels}",
                image.depth_count, settings.width, settings.height
            )));
        }
        let frame = r.renderer.render(&camera, &settings)?;
        // SAFETY: writable for rgba_bytes ≥ the frame's bytes (checked above).
        let rgba = unsafe { std::slice::from_raw_parts_mut(image.rgba, frame.rgba.len()) };
        rgba.copy_from_slice(&frame.rgba);
        if !image.depth.is_null() {
            // SAFETY: writable for depth_count ≥ the frame's pixels (checked above).
            let depth = unsafe { std::slice::from_raw_parts_mut(image.depth, frame.depth.len()) };
            depth.copy_from_slice(&frame.depth);
        }
        image.gpu_ms = frame.gpu_time.map_or(-1.0, |t| t.as_secs_f64() * 1e3);
        Ok(())
    })
}

/// What the ray through pixel (x, y) of `isocast_render(camera, settings)` hits first
/// (submits and waits). `pick.hit` is 0 where it hits nothing.
///
/// # Safety
/// Pointers are NULL or valid; `pick` writable with `struct_size` set.
#[no_mangle]
pub unsafe extern "C" fn isocast_pick(
    renderer: *mut IsocastRenderer,
    camera: *const IsocastCamera,
    settings: *const IsocastSettings,
    x: u32,
    y: u32,
    pick: *mut IsocastPick,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let r = unsafe { deref_mut(renderer, "renderer") }?;
        // SAFETY: the caller's contract.
        let camera = unsafe { deref(camera, "camera") }?.to_rust()?;
        // SAFETY: the caller's contract.
        let settings = unsafe { deref(settings, "settings") }?.to_rust()?;
        // SAFETY: the caller's contract.
        let pick = unsafe { deref_mut(pick, "pick") }?;
        check_size(
            "IsocastPick",
            pick.struct_size,
            std::mem::size_of::<IsocastPick>(),
        )?;
        let hit = r.renderer.pick(&camera, &settings, [x, y])?;
        pick.set(hit);
        Ok(())
    })
}

/// Begins a frame the host records isocast into: its ticket's timeline semaphore and
/// value, which the frame's submission must signal (`VkTimelineSemaphoreSubmitInfo`).
/// The following `isocast_record*` and compositor calls belong to this frame. Waits only
/// when more frames than `ISOCAST_RECORD_SLOTS` are in flight.
///
/// # Safety
/// Pointers are NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn isocast_begin_frame(
    renderer: *mut IsocastRenderer,
    semaphore: *mut VkSemaphore,
    value: *mut u64,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let r = unsafe { deref_mut(renderer, "renderer") }?;
        // SAFETY: the caller's contract.
        let semaphore = unsafe { deref_mut(semaphore, "semaphore") }?;
        // SAFETY: the caller's contract.
        let value = unsafe { deref_mut(value, "value") }?;
        let ticket = r.renderer.begin_frame()?;
        *semaphore = ticket.semaphore().as_raw();
        *value = ticket.value();
        r.frame = Some(ticket);
        Ok(())
    })
}

/// Frames with recorded commands that may be pending at once without waiting.
pub const ISOCAST_RECORD_SLOTS: u32 = 3;
const _: () = assert!(ISOCAST_RECORD_SLOTS as usize == crate::render::RECORD_SLOTS);

/// Records the ray cast of the current frame (`isocast_begin_frame`) into the host's
/// command buffer, writing `target`'s images; rays end at `ray_limit` (an `R32_SFLOAT`
/// storage view, as the compositor writes it) unless it is 0. Submits nothing; the
/// contract (layouts, barriers, lifetimes) is the Rust `Renderer::record`'s.
///
/// # Safety
/// As for the Rust `Renderer::record_with_ray_limit`: `cmd` is recording, on this
/// context's device and a compute queue family; the views are valid with the formats,
/// sizes, usages and layouts stated; the frame's submission signals the ticket.
#[no_mangle]
pub unsafe extern "C" fn isocast_record(
    renderer: *mut IsocastRenderer,
    cmd: VkCommandBuffer,
    target: *const IsocastHostTarget,
    ray_limit: VkImageView,
    camera: *const IsocastCamera,
    settings: *const IsocastSettings,
    timed: u32,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let r = unsafe { deref_mut(renderer, "renderer") }?;
        // SAFETY: the caller's contract.
        let t = unsafe { deref(target, "target") }?;
        check_size(
            "IsocastHostTarget",
            t.struct_size,
            std::mem::size_of::<IsocastHostTarget>(),
        )?;
        // SAFETY: the caller's contract.
        let camera = unsafe { deref(camera, "camera") }?.to_rust()?;
        // SAFETY: the caller's contract.
        let settings = unsafe { deref(settings, "settings") }?.to_rust()?;
        if cmd.is_null() || t.color == 0 || t.depth == 0 {
            return Err(Failure::null("cmd, target.color or target.depth"));
        }
        let frame = r
            .frame
            .as_ref()
            .ok_or_else(|| Failure::invalid("no frame: call isocast_begin_frame first"))?;
        let target = HostTarget {
            color: vk::ImageView::from_raw(t.color),
            depth: vk::ImageView::from_raw(t.depth),
            width: t.width,
            height: t.height,
            premultiplied: (t.premultiplied != 0).then(|| vk::ImageView::from_raw(t.premultiplied)),
        };
        let cmd = vk::CommandBuffer::from_raw(cmd as u64);
        let timed = timed == 1;
        if ray_limit == 0 {
            // SAFETY: the caller's contract is record's.
            unsafe {
                r.renderer
                    .record(cmd, frame, &target, &camera, &settings, timed)
            }?;
        } else {
            let limit = vk::ImageView::from_raw(ray_limit);
            // SAFETY: the caller's contract is record_with_ray_limit's.
            unsafe {
                r.renderer
                    .record_with_ray_limit(cmd, frame, &target, limit, &camera, &settings, timed)
            }?;
        }
        Ok(())
    })
}

/// GPU time in ms of the dispatch recorded `back` frames before the last one (0: the
/// last), waiting for that frame's ticket; -1 if it was untimed or its slot reused.
///
/// # Safety
/// Pointers are NULL or valid.
#[no_mangle]
pub unsafe extern "C" fn isocast_recorded_gpu_time(
    renderer: *const IsocastRenderer,
    back: u32,
    ms: *mut f64,
) -> i32 {
    guard(|| {
        // SAFETY: the caller's contract.
        let r = unsafe { deref(renderer, "renderer") }?;
        // SAFETY: the caller's contract.
        let ms = unsafe { deref_mut(ms, "ms") }?;
        *ms = r
            .renderer
            .recorded_gpu_time_back(back as usize)?
            .map_or(-1.0, |t| t.as_secs_f64() * 1e3);
        Ok(())
    })
}

/// Destroys a renderer (NULL: nothing), waiting for its own work and for the frames
/// recorded into host command buffers.
///
/// # Safety
/// `renderer` is NULL or a renderer from this library, not used again.
#[no_mangle]
pub unsafe extern "C" fn isocast_renderer_destroy(renderer: *mut IsocastRenderer) {
    if !renderer.is_null() {
        let _ = guard(|| {
            // SAFETY: made by Box::into_raw here, destroyed once (the caller's contract).
            drop(unsafe { Box::from_raw(renderer) });
            Ok(())
        });
    }
}
