//! A small "host application" that owns its Vulkan instance, device, queue and images,
//! and embeds isocast: it clears its own image, records isocast's ray-cast dispatch
//! between its own commands, copies the result to a readback buffer, submits on its own
//! queue, and writes `embed.png`. Validation (with synchronization validation) is on and
//! every message is counted.
//!
//! Every host object has an owner that destroys it in `Drop`, so an error anywhere (a `?`)
//! still tears down what was made, in reverse order: isocast's renderer and context
//! first, then the host's images, buffers and command pool, then its device, messenger
//! and instance. Copy these owners, not just the calls.
//!
//! The owners live in `embed/host.rs`; this file is the frame the host records.
//!
//! Run: `cargo run --release --example embed [OUT.png]`

use anyhow::{bail, Context as _, Result};
use ash::vk;
use isocast::render::HostTarget;
use isocast::FrameTicket;
use isocast::{
    Builtin, Camera, Context, DepthCompositor, HostFeatures, HostHandles, RenderSettings, Renderer,
    VolumeOptions,
};

#[path = "embed/host.rs"]
mod host;

pub use host::last_validation_messages;
use host::{HostDevice, HostImage, HostInstance, IdleOnDrop, Owned, Readback, COLOR};

/// What the host got back.
pub struct HostResult {
    pub rgba: Vec<u8>,
    pub depth: Vec<f32>,
    pub gpu_ms: Option<f64>,
    /// Every validation error or warning the host's messenger saw.
    pub validation_messages: Vec<String>,
}

/// A barrier on a whole colour image.
fn image_barrier(
    image: vk::Image,
    layouts: (vk::ImageLayout, vk::ImageLayout),
    access: (vk::AccessFlags, vk::AccessFlags),
) -> vk::ImageMemoryBarrier<'static> {
    vk::ImageMemoryBarrier::default()
        .old_layout(layouts.0)
        .new_layout(layouts.1)
        .src_access_mask(access.0)
        .dst_access_mask(access.1)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image)
        .subresource_range(COLOR)
}

/// Records one pipeline barrier from `stages.0` to `stages.1`.
fn record_barrier(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    stages: (vk::PipelineStageFlags, vk::PipelineStageFlags),
    buffers: &[vk::BufferMemoryBarrier<'_>],
    images: &[vk::ImageMemoryBarrier<'_>],
) {
    let flags = vk::DependencyFlags::empty();
    // SAFETY: `cmd` is recording and every barrier names an object of this device.
    unsafe { device.cmd_pipeline_barrier(cmd, stages.0, stages.1, flags, &[], buffers, images) };
}

/// With transparent surfaces (`output_premultiplied`), isocast writes its own colour and
/// its premultiplied colour, which `DepthCompositor::record_over_host` composites over the
/// host's cleared image.
struct Over<'d> {
    iso_color: HostImage<'d>,
    premultiplied: HostImage<'d>,
}

/// What one frame's commands write.
struct FrameImages<'a, 'd> {
    color: &'a HostImage<'d>,
    depth: &'a HostImage<'d>,
    readback: &'a Readback<'d>,
    over: Option<(&'a Over<'d>, &'a mut DepthCompositor)>,
}

/// Everything the host records into `cmd`: clear, isocast, copy out.
fn record_frame(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    frame: &FrameTicket,
    images: FrameImages<'_, '_>,
    renderer: &mut Renderer,
    camera: &Camera,
    settings: &RenderSettings,
) -> Result<()> {
    let FrameImages {
        color,
        depth,
        readback,
        over,
    } = images;
    let (width, height) = (settings.width, settings.height);
    let (color_image, depth_image) = (color.image.handle, depth.image.handle);
    // The host's own command before isocast's: clear its image.
    record_barrier(
        device,
        cmd,
        (
            vk::PipelineStageFlags::TOP_OF_PIPE,
            vk::PipelineStageFlags::TRANSFER,
        ),
        &[],
        &[image_barrier(
            color_image,
            (
                vk::ImageLayout::UNDEFINED,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
            ),
            (vk::AccessFlags::empty(), vk::AccessFlags::TRANSFER_WRITE),
        )],
    );
    let magenta = vk::ClearColorValue {
        float32: [1.0, 0.0, 1.0, 1.0],
    };
    let layout = vk::ImageLayout::TRANSFER_DST_OPTIMAL;
    // SAFETY: `cmd` is recording; the image has TRANSFER_DST usage and is in `layout`.
    unsafe { device.cmd_clear_color_image(cmd, color_image, layout, &magenta, &[COLOR]) };
    // isocast's documented precondition: GENERAL layout, earlier access ordered before
    // COMPUTE_SHADER / SHADER_WRITE.
    record_barrier(
        device,
        cmd,
        (
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::COMPUTE_SHADER,
        ),
        &[],
        &[
            image_barrier(
                color_image,
                (
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    vk::ImageLayout::GENERAL,
                ),
                (
                    vk::AccessFlags::TRANSFER_WRITE,
                    vk::AccessFlags::SHADER_WRITE,
                ),
            ),
            image_barrier(
                depth_image,
                (vk::ImageLayout::UNDEFINED, vk::ImageLayout::GENERAL),
                (vk::AccessFlags::empty(), vk::AccessFlags::SHADER_WRITE),
            ),
        ],
    );
    if let Some((images, _)) = &over {
        let discard = |image| {
            image_barrier(
                image,
                (vk::ImageLayout::UNDEFINED, vk::ImageLayout::GENERAL),
                (vk::AccessFlags::empty(), vk::AccessFlags::SHADER_WRITE),
            )
        };
        record_barrier(
            device,
            cmd,
            (
                vk::PipelineStageFlags::TOP_OF_PIPE,
                vk::PipelineStageFlags::COMPUTE_SHADER,
            ),
            &[],
            &[
                discard(images.iso_color.image.handle),
                discard(images.premultiplied.image.handle),
            ],
        );
    }
    let target = HostTarget {
        color: over
            .as_ref()
            .map_or(color.view.handle, |(o, _)| o.iso_color.view.handle),
        depth: depth.view.handle,
        width,
        height,
        premultiplied: over.as_ref().map(|(o, _)| o.premultiplied.view.handle),
    };
    // SAFETY: `cmd` is recording, from a pool of the context's queue family; the views
    // match `HostTarget`'s formats and sizes and are GENERAL when the commands run; the
    // views outlive the submission (`run` waits before dropping them), which signals
    // `frame`.
    unsafe { renderer.record(cmd, frame, &target, camera, settings, true) }?;
    if let Some((images, compositor)) = over {
        // isocast's premultiplied colour over the host's image (cleared above).
        let premultiplied = images.premultiplied.image.handle;
        let written = image_barrier(
            premultiplied,
            (vk::ImageLayout::GENERAL, vk::ImageLayout::GENERAL),
            (vk::AccessFlags::SHADER_WRITE, vk::AccessFlags::SHADER_READ),
        );
        let host_color = image_barrier(
            color_image,
            (vk::ImageLayout::GENERAL, vk::ImageLayout::GENERAL),
            (
                vk::AccessFlags::SHADER_WRITE,
                vk::AccessFlags::SHADER_READ | vk::AccessFlags::SHADER_WRITE,
            ),
        );
        record_barrier(
            device,
            cmd,
            (
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::PipelineStageFlags::COMPUTE_SHADER,
            ),
            &[],
            &[written, host_color],
        );
        // SAFETY: as for `record`; the premultiplied image is R32G32B32A32_SFLOAT and the
        // host's R8G8B8A8_UNORM, both of the settings' size, GENERAL, alive until the
        // submission completed.
        unsafe {
            compositor.record_over_host(
                cmd,
                frame,
                images.premultiplied.view.handle,
                color.view.handle,
                width,
                height,
            )
        }?;
    }
    // isocast's documented postcondition: order its writes before our reads.
    let to_transfer_src = |image| {
        image_barrier(
            image,
            (
                vk::ImageLayout::GENERAL,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            ),
            (
                vk::AccessFlags::SHADER_WRITE,
                vk::AccessFlags::TRANSFER_READ,
            ),
        )
    };
    record_barrier(
        device,
        cmd,
        (
            vk::PipelineStageFlags::COMPUTE_SHADER,
            vk::PipelineStageFlags::TRANSFER,
        ),
        &[],
        &[to_transfer_src(color_image), to_transfer_src(depth_image)],
    );
    let layers = vk::ImageSubresourceLayers::default()
        .aspect_mask(vk::ImageAspectFlags::COLOR)
        .layer_count(1);
    let extent = vk::Extent3D {
        width,
        height,
        depth: 1,
    };
    let plane = u64::from(width) * u64::from(height) * 4;
    for (image, offset) in [(color_image, 0), (depth_image, plane)] {
        let region = vk::BufferImageCopy::default()
            .buffer_offset(offset)
            .image_subresource(layers)
            .image_extent(extent);
        let layout = vk::ImageLayout::TRANSFER_SRC_OPTIMAL;
        // SAFETY: `cmd` is recording; the image is in `layout` with TRANSFER_SRC usage and
        // the region lies inside the readback buffer, which has TRANSFER_DST usage.
        unsafe {
            device.cmd_copy_image_to_buffer(cmd, image, layout, readback.buffer.handle, &[region])
        };
    }
    let to_host = vk::BufferMemoryBarrier::default()
        .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
        .dst_access_mask(vk::AccessFlags::HOST_READ)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .buffer(readback.buffer.handle)
        .size(vk::WHOLE_SIZE);
    record_barrier(
        device,
        cmd,
        (
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::HOST,
        ),
        &[to_host],
        &[],
    );
    Ok(())
}

/// Runs the host application: `settings.width`×`settings.height` of `builtin` from `camera`.
pub fn run(builtin: Builtin, camera: &Camera, settings: &RenderSettings) -> Result<HostResult> {
    run_with(builtin, &VolumeOptions::default(), camera, settings)
}

/// `run` with the volume uploaded with `options` (for example forced into bricks).
pub fn run_with(
    builtin: Builtin,
    options: &VolumeOptions,
    camera: &Camera,
    settings: &RenderSettings,
) -> Result<HostResult> {
    let frames = [(*camera, *settings)];
    let mut results = run_in_flight(builtin, options, &frames, 1)?;
    Ok(results.pop().expect("one frame"))
}

/// Renders `frames` (all of one size) in order with up to `in_flight` submissions pending
/// at once, as an engine does: each frame slot has its own images, readback buffer,
/// command buffer and fence, and a slot is waited for only when it comes round again.
/// Each result carries the validation messages seen up to the end of the whole run.
pub fn run_in_flight(
    builtin: Builtin,
    options: &VolumeOptions,
    frames: &[(Camera, RenderSettings)],
    in_flight: usize,
) -> Result<Vec<HostResult>> {
    host::clear_validation_messages();
    let outputs = {
        let instance = HostInstance::new()?;
        let device = HostDevice::new(&instance)?;
        render_on_host(&instance, &device, builtin, options, frames, in_flight)?
        // Every owner drops here, in reverse order, on success and on error alike.
    };
    let messages = last_validation_messages();
    Ok(outputs
        .into_iter()
        .map(|(rgba, depth, gpu_ms)| HostResult {
            rgba,
            depth,
            gpu_ms,
            validation_messages: messages.clone(),
        })
        .collect())
}

/// One frame slot of the host: what a frame in flight owns until its fence signals.
struct FrameSlot<'d> {
    color: HostImage<'d>,
    depth: HostImage<'d>,
    readback: Readback<'d>,
    cmd: vk::CommandBuffer,
    fence: Owned<'d, vk::Fence>,
    /// With transparent surfaces: isocast's own colour and premultiplied colour.
    over: Option<Over<'d>>,
    /// The index of the frame submitted from this slot and not yet read back.
    pending: Option<usize>,
}

type FrameOutput = (Vec<u8>, Vec<f32>, Option<f64>);

/// The host's frames on its own device, with isocast recorded in between.
fn render_on_host(
    instance: &HostInstance,
    device: &HostDevice<'_>,
    builtin: Builtin,
    options: &VolumeOptions,
    frames: &[(Camera, RenderSettings)],
    in_flight: usize,
) -> Result<Vec<FrameOutput>> {
    let Some((_, first)) = frames.first() else {
        return Ok(Vec::new());
    };
    let (width, height) = (first.width, first.height);
    if frames
        .iter()
        .any(|(_, s)| (s.width, s.height) != (width, height))
    {
        bail!("every frame must be {width}x{height}");
    }
    if in_flight == 0 || in_flight > isocast::render::RECORD_SLOTS {
        bail!(
            "frames in flight must be 1..={}",
            isocast::render::RECORD_SLOTS
        );
    }
    let raw = &device.raw;
    // Each slot's command buffer is begun again once its frame completed.
    let pool_info = vk::CommandPoolCreateInfo::default()
        .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER)
        .queue_family_index(device.family);
    // SAFETY: valid create info; destroyed by the owner (with its command buffers).
    let pool = unsafe { raw.create_command_pool(&pool_info, None) }?;
    let pool = Owned::new(raw, pool, ash::Device::destroy_command_pool);
    let alloc = vk::CommandBufferAllocateInfo::default()
        .command_pool(pool.handle)
        .command_buffer_count(in_flight as u32);
    // SAFETY: the pool belongs to this device; the buffers are freed with the pool.
    let cmds = unsafe { raw.allocate_command_buffers(&alloc) }?;
    // Transparent frames composite over the host's image: every frame alike.
    let transparent = first.output_premultiplied;
    if frames
        .iter()
        .any(|(_, s)| s.output_premultiplied != transparent)
    {
        bail!("every frame must ask for output_premultiplied alike");
    }
    let mut slots = Vec::with_capacity(in_flight);
    for cmd in cmds {
        // SAFETY: valid create info; destroyed by the owner.
        let fence = unsafe { raw.create_fence(&vk::FenceCreateInfo::default(), None) }?;
        slots.push(FrameSlot {
            color: HostImage::new(device, vk::Format::R8G8B8A8_UNORM, width, height)?,
            depth: HostImage::new(device, vk::Format::R32_SFLOAT, width, height)?,
            readback: Readback::new(device, u64::from(width) * u64::from(height) * 8)?,
            cmd,
            fence: Owned::new(raw, fence, ash::Device::destroy_fence),
            over: transparent
                .then(|| -> Result<Over<'_>> {
                    Ok(Over {
                        iso_color: HostImage::new(
                            device,
                            vk::Format::R8G8B8A8_UNORM,
                            width,
                            height,
                        )?,
                        premultiplied: HostImage::new(
                            device,
                            vk::Format::R32G32B32A32_SFLOAT,
                            width,
                            height,
                        )?,
                    })
                })
                .transpose()?,
            pending: None,
        });
    }

    // SAFETY: the host's handles are valid, belong together and outlive `ctx` and the
    // renderer (both drop before the owners above); this host submits only from this
    // thread; bufferDeviceAddress is claimed only where HostDevice enabled it.
    let ctx = unsafe {
        Context::from_raw(
            HostHandles {
                entry: instance.entry.clone(),
                instance: instance.raw.clone(),
                physical: device.physical,
                device: raw.clone(),
                queue_family: device.family,
                queue_index: 0,
            },
            HostFeatures::default()
                .buffer_device_address(device.device_addresses)
                .timeline_semaphore(true),
        )
    }?;
    let mut renderer = Renderer::new(&ctx)?;
    renderer.set_volume_with(&builtin.volume(), options)?;
    let mut compositor = transparent
        .then(|| DepthCompositor::new(&ctx))
        .transpose()?;
    // Declared after the renderer and the host's objects, so it drops (waits) before them.
    let _idle = IdleOnDrop(raw);

    let mut outputs: Vec<Option<FrameOutput>> = vec![None; frames.len()];
    // Waits for a slot's frame and reads it back: the only wait on the host's side.
    let finish = |slot: &mut FrameSlot<'_>,
                  renderer: &Renderer,
                  outputs: &mut Vec<Option<FrameOutput>>,
                  back: usize|
     -> Result<()> {
        let Some(index) = slot.pending.take() else {
            return Ok(());
        };
        // SAFETY: the fence belongs to this device and was submitted with the frame.
        unsafe { raw.wait_for_fences(&[slot.fence.handle], true, 60_000_000_000) }
            .context("waiting for the host's submission")?;
        // SAFETY: the fence is signalled and no submission uses it.
        unsafe { raw.reset_fences(&[slot.fence.handle]) }?;
        let gpu_ms = renderer
            .recorded_gpu_time_back(back)?
            .map(|d| d.as_secs_f64() * 1e3);
        let pixels = (width * height) as usize;
        let bytes = slot.readback.read(raw)?;
        let rgba = bytes[..pixels * 4].to_vec();
        let distances = bytes[pixels * 4..]
            .chunks_exact(4)
            .map(|b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        outputs[index] = Some((rgba, distances, gpu_ms));
        Ok(())
    };
    for (index, (camera, settings)) in frames.iter().enumerate() {
        let slot = &mut slots[index % in_flight];
        // The slot's previous frame was recorded `in_flight` calls ago: `in_flight - 1`
        // back from the last call.
        finish(slot, &renderer, &mut outputs, in_flight - 1)?;
        let cmd = slot.cmd;
        // SAFETY: the command buffer's last submission completed (its fence was waited
        // for) and its pool allows resetting it, which beginning does.
        unsafe { raw.begin_command_buffer(cmd, &vk::CommandBufferBeginInfo::default()) }?;
        let images = FrameImages {
            color: &slot.color,
            depth: &slot.depth,
            readback: &slot.readback,
            over: slot.over.as_ref().zip(compositor.as_mut()),
        };
        // The frame's place on the renderer's timeline: its submission signals it.
        let ticket = renderer.begin_frame()?;
        record_frame(raw, cmd, &ticket, images, &mut renderer, camera, settings)?;
        // SAFETY: the command buffer is recording.
        unsafe { raw.end_command_buffer(cmd) }?;
        let cmds = [cmd];
        let signal = [ticket.semaphore()];
        let values = [ticket.value()];
        let mut timeline =
            vk::TimelineSemaphoreSubmitInfo::default().signal_semaphore_values(&values);
        let submit = [vk::SubmitInfo::default()
            .command_buffers(&cmds)
            .signal_semaphores(&signal)
            .push_next(&mut timeline)];
        // SAFETY: the host submits to its queue from this thread only; the fence is
        // unsignalled; the ticket's value is above every value signalled before.
        unsafe { raw.queue_submit(device.queue, &submit, slot.fence.handle) }?;
        slot.pending = Some(index);
    }
    // The frames still in flight, oldest first.
    let last = frames.len();
    for back in (0..in_flight.min(last)).rev() {
        let slot = &mut slots[(last - 1 - back) % in_flight];
        finish(slot, &renderer, &mut outputs, back)?;
    }
    Ok(outputs
        .into_iter()
        .map(|o| o.expect("every frame finished"))
        .collect())
}

#[allow(dead_code)] // the test includes this file for `run` only
fn main() -> Result<()> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "embed.png".into());
    let builtin = Builtin::Torus;
    let volume = builtin.volume();
    let settings = RenderSettings {
        width: 400,
        height: 300,
        iso: builtin.default_iso(),
        ..Default::default()
    };
    let result = run(builtin, &Camera::framing(volume.extent()), &settings)?;
    if !result.validation_messages.is_empty() {
        bail!(
            "validation reported {} message(s)",
            result.validation_messages.len()
        );
    }
    if std::path::Path::new(&out).exists() {
        bail!("{out} exists; remove it first");
    }
    image::save_buffer(
        &out,
        &result.rgba,
        settings.width,
        settings.height,
        image::ColorType::Rgba8,
    )?;
    println!(
        "wrote {out}: isocast recorded into the host's command buffer; GPU {}; validation silent",
        result
            .gpu_ms
            .map_or("untimed".into(), |ms| format!("{ms:.2} ms"))
    );
    Ok(())
}
