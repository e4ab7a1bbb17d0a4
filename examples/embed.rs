//! A small "host application" that owns its Vulkan instance, device, queue and images,
//! and embeds isocast: it clears its own image, records isocast's ray-cast dispatch
//! between its own commands, copies the result to a readback buffer, submits on its own
//! queue, and writes `embed.png`. Validation (with synchronization validation) is on and
//! every message is counted.
//!
//! Run: `cargo run --release --example embed [OUT.png]`

use std::ffi::{c_void, CStr};
use std::sync::Mutex;

use anyhow::{bail, Context as _, Result};
use ash::vk;
use isocast::render::HostTarget;
use isocast::{Builtin, Camera, Context, RenderSettings, Renderer};

/// What the host got back.
pub struct HostResult {
    pub rgba: Vec<u8>,
    pub depth: Vec<f32>,
    pub gpu_ms: Option<f64>,
    /// Every validation error or warning the host's messenger saw.
    pub validation_messages: Vec<String>,
}

static MESSAGES: Mutex<Vec<String>> = Mutex::new(Vec::new());

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    _user: *mut c_void,
) -> vk::Bool32 {
    if severity.intersects(
        vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
            | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING,
    ) {
        // SAFETY: the layer passes a valid message string.
        let text = unsafe {
            data.as_ref()
                .filter(|d| !d.p_message.is_null())
                .map(|d| CStr::from_ptr(d.p_message).to_string_lossy().into_owned())
        };
        if let (Some(text), Ok(mut m)) = (text, MESSAGES.lock()) {
            eprintln!("validation: {text}");
            m.push(text);
        }
    }
    vk::FALSE
}

/// A host-owned image with its memory and view.
struct HostImage {
    image: vk::Image,
    memory: vk::DeviceMemory,
    view: vk::ImageView,
}

fn memory_type(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    bits: u32,
    flags: vk::MemoryPropertyFlags,
) -> Result<u32> {
    // SAFETY: `physical` came from `instance`.
    let props = unsafe { instance.get_physical_device_memory_properties(physical) };
    (0..props.memory_type_count)
        .find(|&i| {
            bits & (1 << i) != 0
                && props.memory_types[i as usize]
                    .property_flags
                    .contains(flags)
        })
        .context("no suitable memory type")
}

unsafe fn make_image(
    instance: &ash::Instance,
    physical: vk::PhysicalDevice,
    device: &ash::Device,
    format: vk::Format,
    width: u32,
    height: u32,
) -> Result<HostImage> {
    let info = vk::ImageCreateInfo::default()
        .image_type(vk::ImageType::TYPE_2D)
        .format(format)
        .extent(vk::Extent3D {
            width,
            height,
            depth: 1,
        })
        .mip_levels(1)
        .array_layers(1)
        .samples(vk::SampleCountFlags::TYPE_1)
        .tiling(vk::ImageTiling::OPTIMAL)
        .usage(
            vk::ImageUsageFlags::STORAGE
                | vk::ImageUsageFlags::TRANSFER_SRC
                | vk::ImageUsageFlags::TRANSFER_DST,
        );
    // SAFETY (whole function): valid create infos on a live device; the caller destroys the results.
    unsafe {
        let image = device.create_image(&info, None)?;
        let req = device.get_image_memory_requirements(image);
        let alloc = vk::MemoryAllocateInfo::default()
            .allocation_size(req.size)
            .memory_type_index(memory_type(
                instance,
                physical,
                req.memory_type_bits,
                vk::MemoryPropertyFlags::DEVICE_LOCAL,
            )?);
        let memory = device.allocate_memory(&alloc, None)?;
        device.bind_image_memory(image, memory, 0)?;
        let range = vk::ImageSubresourceRange::default()
            .aspect_mask(vk::ImageAspectFlags::COLOR)
            .level_count(1)
            .layer_count(1);
        let view = device.create_image_view(
            &vk::ImageViewCreateInfo::default()
                .image(image)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(format)
                .subresource_range(range),
            None,
        )?;
        Ok(HostImage {
            image,
            memory,
            view,
        })
    }
}

fn barrier(
    image: vk::Image,
    old: vk::ImageLayout,
    new: vk::ImageLayout,
    src: vk::AccessFlags,
    dst: vk::AccessFlags,
) -> vk::ImageMemoryBarrier<'static> {
    vk::ImageMemoryBarrier::default()
        .old_layout(old)
        .new_layout(new)
        .src_access_mask(src)
        .dst_access_mask(dst)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image)
        .subresource_range(
            vk::ImageSubresourceRange::default()
                .aspect_mask(vk::ImageAspectFlags::COLOR)
                .level_count(1)
                .layer_count(1),
        )
}

/// Runs the host application: `settings.width`×`settings.height` of `builtin` from `camera`.
pub fn run(builtin: Builtin, camera: &Camera, settings: &RenderSettings) -> Result<HostResult> {
    MESSAGES.lock().map(|mut m| m.clear()).ok();
    let (width, height) = (settings.width, settings.height);
    // SAFETY: loading the system Vulkan loader.
    let entry = unsafe { ash::Entry::load() }.context("loading Vulkan")?;
    let layer = c"VK_LAYER_KHRONOS_validation";
    let layers = [layer.as_ptr()];
    let extensions = [ash::ext::debug_utils::NAME.as_ptr()];
    let app = vk::ApplicationInfo::default()
        .application_name(c"embed-host")
        .api_version(vk::API_VERSION_1_2);
    let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
    let mut features = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
    let mut messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(
            vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING,
        )
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(on_message));
    let create = vk::InstanceCreateInfo::default()
        .application_info(&app)
        .enabled_layer_names(&layers)
        .enabled_extension_names(&extensions)
        .push_next(&mut messenger_info)
        .push_next(&mut features);
    // SAFETY: the create info and its chain are valid for the call.
    let instance = unsafe { entry.create_instance(&create, None) }
        .context("creating the host instance (is vulkan-validationlayers installed?)")?;
    let debug = ash::ext::debug_utils::Instance::new(&entry, &instance);
    // SAFETY: valid create info; destroyed below.
    let messenger = unsafe { debug.create_debug_utils_messenger(&messenger_info, None) }?;

    // SAFETY: the instance is valid.
    let physicals = unsafe { instance.enumerate_physical_devices() }?;
    let wanted = std::env::var("ISOCAST_DEVICE")
        .ok()
        .and_then(|v| v.parse::<usize>().ok())
        .unwrap_or(0);
    let physical = *physicals
        .get(wanted)
        .or(physicals.first())
        .context("no Vulkan device")?;
    // SAFETY: `physical` came from this instance.
    let family = unsafe { instance.get_physical_device_queue_family_properties(physical) }
        .iter()
        .position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
        .context("no compute queue")? as u32;
    let priorities = [1.0];
    let queues = [vk::DeviceQueueCreateInfo::default()
        .queue_family_index(family)
        .queue_priorities(&priorities)];
    // SAFETY: valid create info for this physical device.
    let device = unsafe {
        instance.create_device(
            physical,
            &vk::DeviceCreateInfo::default().queue_create_infos(&queues),
            None,
        )
    }?;
    // SAFETY: queue 0 of `family` was requested.
    let queue = unsafe { device.get_device_queue(family, 0) };

    // SAFETY (block): host objects on the host's own device, destroyed at the end.
    let (color, depth, readback, readback_memory, pool, cmd, fence) = unsafe {
        let color = make_image(
            &instance,
            physical,
            &device,
            vk::Format::R8G8B8A8_UNORM,
            width,
            height,
        )?;
        let depth = make_image(
            &instance,
            physical,
            &device,
            vk::Format::R32_SFLOAT,
            width,
            height,
        )?;
        let bytes = u64::from(width) * u64::from(height) * 8;
        let readback = device.create_buffer(
            &vk::BufferCreateInfo::default()
                .size(bytes)
                .usage(vk::BufferUsageFlags::TRANSFER_DST),
            None,
        )?;
        let req = device.get_buffer_memory_requirements(readback);
        let kind = memory_type(
            &instance,
            physical,
            req.memory_type_bits,
            vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT,
        )?;
        let readback_memory = device.allocate_memory(
            &vk::MemoryAllocateInfo::default()
                .allocation_size(req.size)
                .memory_type_index(kind),
            None,
        )?;
        device.bind_buffer_memory(readback, readback_memory, 0)?;
        let pool = device.create_command_pool(
            &vk::CommandPoolCreateInfo::default().queue_family_index(family),
            None,
        )?;
        let cmd = device.allocate_command_buffers(
            &vk::CommandBufferAllocateInfo::default()
                .command_pool(pool)
                .command_buffer_count(1),
        )?[0];
        let fence = device.create_fence(&vk::FenceCreateInfo::default(), None)?;
        (color, depth, readback, readback_memory, pool, cmd, fence)
    };

    let outcome = (|| -> Result<(Vec<u8>, Vec<f32>, Option<f64>)> {
        // SAFETY: the host's handles are valid, belong together and outlive `ctx`; this
        // host submits only from this thread.
        let ctx = unsafe {
            Context::from_raw(
                entry.clone(),
                instance.clone(),
                physical,
                device.clone(),
                family,
                0,
            )
        }?;
        let mut renderer = Renderer::new(&ctx)?;
        renderer.set_volume(&builtin.volume())?;
        let target = HostTarget {
            color: color.view,
            depth: depth.view,
            width,
            height,
        };
        // SAFETY (block): recording into the host's command buffer, with the barriers
        // isocast documents around its dispatch.
        unsafe {
            device.begin_command_buffer(cmd, &vk::CommandBufferBeginInfo::default())?;
            // The host's own command before isocast's: clear its image.
            device.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::TOP_OF_PIPE,
                vk::PipelineStageFlags::TRANSFER,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &[barrier(
                    color.image,
                    vk::ImageLayout::UNDEFINED,
                    vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                    vk::AccessFlags::empty(),
                    vk::AccessFlags::TRANSFER_WRITE,
                )],
            );
            let magenta = vk::ClearColorValue {
                float32: [1.0, 0.0, 1.0, 1.0],
            };
            let range = vk::ImageSubresourceRange::default()
                .aspect_mask(vk::ImageAspectFlags::COLOR)
                .level_count(1)
                .layer_count(1);
            device.cmd_clear_color_image(
                cmd,
                color.image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &magenta,
                &[range],
            );
            // isocast's documented precondition: GENERAL layout, earlier access ordered
            // before COMPUTE_SHADER / SHADER_WRITE.
            device.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &[
                    barrier(
                        color.image,
                        vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                        vk::ImageLayout::GENERAL,
                        vk::AccessFlags::TRANSFER_WRITE,
                        vk::AccessFlags::SHADER_WRITE,
                    ),
                    barrier(
                        depth.image,
                        vk::ImageLayout::UNDEFINED,
                        vk::ImageLayout::GENERAL,
                        vk::AccessFlags::empty(),
                        vk::AccessFlags::SHADER_WRITE,
                    ),
                ],
            );
            renderer.record(cmd, &target, camera, settings, true)?;
            // isocast's documented postcondition: order its writes before our reads.
            device.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::PipelineStageFlags::TRANSFER,
                vk::DependencyFlags::empty(),
                &[],
                &[],
                &[
                    barrier(
                        color.image,
                        vk::ImageLayout::GENERAL,
                        vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                        vk::AccessFlags::SHADER_WRITE,
                        vk::AccessFlags::TRANSFER_READ,
                    ),
                    barrier(
                        depth.image,
                        vk::ImageLayout::GENERAL,
                        vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                        vk::AccessFlags::SHADER_WRITE,
                        vk::AccessFlags::TRANSFER_READ,
                    ),
                ],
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
            device.cmd_copy_image_to_buffer(
                cmd,
                color.image,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                readback,
                &[vk::BufferImageCopy::default()
                    .image_subresource(layers)
                    .image_extent(extent)],
            );
            device.cmd_copy_image_to_buffer(
                cmd,
                depth.image,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                readback,
                &[vk::BufferImageCopy::default()
                    .buffer_offset(plane)
                    .image_subresource(layers)
                    .image_extent(extent)],
            );
            let to_host = vk::BufferMemoryBarrier::default()
                .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
                .dst_access_mask(vk::AccessFlags::HOST_READ)
                .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
                .buffer(readback)
                .size(vk::WHOLE_SIZE);
            device.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::TRANSFER,
                vk::PipelineStageFlags::HOST,
                vk::DependencyFlags::empty(),
                &[],
                &[to_host],
                &[],
            );
            device.end_command_buffer(cmd)?;
            let cmds = [cmd];
            device.queue_submit(
                queue,
                &[vk::SubmitInfo::default().command_buffers(&cmds)],
                fence,
            )?;
            device.wait_for_fences(&[fence], true, 60_000_000_000)?;
        }
        let gpu_ms = renderer.recorded_gpu_time()?.map(|d| d.as_secs_f64() * 1e3);
        let pixels = (width * height) as usize;
        // SAFETY: the buffer's memory is host-visible and coherent, and the fence has signalled.
        let bytes = unsafe {
            let ptr = device.map_memory(
                readback_memory,
                0,
                vk::WHOLE_SIZE,
                vk::MemoryMapFlags::empty(),
            )? as *const u8;
            let bytes = std::slice::from_raw_parts(ptr, pixels * 8).to_vec();
            device.unmap_memory(readback_memory);
            bytes
        };
        let rgba = bytes[..pixels * 4].to_vec();
        let depth = bytes[pixels * 4..]
            .chunks_exact(4)
            .map(|b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        drop(renderer);
        drop(ctx);
        Ok((rgba, depth, gpu_ms))
    })();

    // SAFETY: the fence was waited on (or nothing was submitted), isocast's objects are
    // gone; destroy the host's objects in reverse order of creation.
    unsafe {
        let _ = device.device_wait_idle();
        device.destroy_fence(fence, None);
        device.destroy_command_pool(pool, None);
        device.destroy_buffer(readback, None);
        device.free_memory(readback_memory, None);
        for image in [&color, &depth] {
            device.destroy_image_view(image.view, None);
            device.destroy_image(image.image, None);
            device.free_memory(image.memory, None);
        }
        device.destroy_device(None);
        debug.destroy_debug_utils_messenger(messenger, None);
        instance.destroy_instance(None);
    }
    let (rgba, depth, gpu_ms) = outcome?;
    let validation_messages = MESSAGES.lock().map(|m| m.clone()).unwrap_or_default();
    Ok(HostResult {
        rgba,
        depth,
        gpu_ms,
        validation_messages,
    })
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
