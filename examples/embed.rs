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

/// The validation messages of the last [`run`], also when it failed (its teardown's
/// messages, such as objects left alive, included).
pub fn last_validation_messages() -> Vec<String> {
    MESSAGES.lock().map(|m| m.clone()).unwrap_or_default()
}

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    _user: *mut c_void,
) -> vk::Bool32 {
    let counted = vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
        | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING;
    if !severity.intersects(counted) {
        return vk::FALSE;
    }
    // SAFETY: the layer passes null or valid callback data for the duration of the call.
    let data = unsafe { data.as_ref() };
    let text = data
        .filter(|d| !d.p_message.is_null())
        // SAFETY: a non-null `pMessage` is a NUL-terminated string.
        .map(|d| {
            unsafe { CStr::from_ptr(d.p_message) }
                .to_string_lossy()
                .into_owned()
        })
        .unwrap_or_else(|| "(no message)".into());
    eprintln!("validation: {text}");
    if let Ok(mut messages) = MESSAGES.lock() {
        messages.push(text);
    }
    vk::FALSE
}

/// The host's instance with the validation layer and a messenger; on drop the messenger
/// is destroyed, then the instance.
struct HostInstance {
    entry: ash::Entry,
    raw: ash::Instance,
    debug: ash::ext::debug_utils::Instance,
    messenger: vk::DebugUtilsMessengerEXT,
}

impl HostInstance {
    fn new() -> Result<Self> {
        // SAFETY: loading the system Vulkan loader, a genuine loader or a failed load.
        let entry = unsafe { ash::Entry::load() }.context("loading Vulkan")?;
        let layers = [c"VK_LAYER_KHRONOS_validation".as_ptr()];
        let extensions = [
            ash::ext::debug_utils::NAME.as_ptr(),
            ash::ext::validation_features::NAME.as_ptr(),
        ];
        let app = vk::ApplicationInfo::default()
            .application_name(c"embed-host")
            .api_version(vk::API_VERSION_1_2);
        let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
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
        let raw = unsafe { entry.create_instance(&create, None) }
            .context("creating the host instance (is vulkan-validationlayers installed?)")?;
        let debug = ash::ext::debug_utils::Instance::new(&entry, &raw);
        // Owned from here: an error below destroys the instance.
        let mut instance = Self {
            entry,
            raw,
            debug,
            messenger: vk::DebugUtilsMessengerEXT::null(),
        };
        // SAFETY: valid create info; the callback needs no user data. Destroyed in Drop.
        instance.messenger = unsafe {
            instance
                .debug
                .create_debug_utils_messenger(&messenger_info, None)
        }
        .context("creating the host's messenger")?;
        Ok(instance)
    }
}

impl Drop for HostInstance {
    fn drop(&mut self) {
        if self.messenger != vk::DebugUtilsMessengerEXT::null() {
            // SAFETY: the messenger belongs to this instance and is destroyed once.
            unsafe {
                self.debug
                    .destroy_debug_utils_messenger(self.messenger, None)
            };
        }
        // SAFETY: the device (a `HostDevice` borrows this) and the messenger are gone.
        unsafe { self.raw.destroy_instance(None) };
    }
}

/// The host's logical device on one physical device, with a compute queue; destroyed on
/// drop. Borrowing the instance makes it go first.
struct HostDevice<'i> {
    instance: &'i HostInstance,
    physical: vk::PhysicalDevice,
    family: u32,
    raw: ash::Device,
    queue: vk::Queue,
}

impl<'i> HostDevice<'i> {
    /// The device `ISOCAST_DEVICE` names by index (else the first), on its first compute family.
    fn new(instance: &'i HostInstance) -> Result<Self> {
        // SAFETY: the instance is valid.
        let physicals = unsafe { instance.raw.enumerate_physical_devices() }?;
        let wanted = std::env::var("ISOCAST_DEVICE")
            .ok()
            .and_then(|v| v.parse::<usize>().ok())
            .unwrap_or(0);
        let physical = *physicals
            .get(wanted)
            .or(physicals.first())
            .context("no Vulkan device")?;
        // SAFETY: `physical` came from this instance.
        let families = unsafe {
            instance
                .raw
                .get_physical_device_queue_family_properties(physical)
        };
        let family = families
            .iter()
            .position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
            .context("no compute queue")? as u32;
        let priorities = [1.0];
        let queues = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(family)
            .queue_priorities(&priorities)];
        let info = vk::DeviceCreateInfo::default().queue_create_infos(&queues);
        // SAFETY: valid create info for a physical device of this instance.
        let raw = unsafe { instance.raw.create_device(physical, &info, None) }
            .context("creating the host's device")?;
        // SAFETY: queue 0 of `family` was requested.
        let queue = unsafe { raw.get_device_queue(family, 0) };
        Ok(Self {
            instance,
            physical,
            family,
            raw,
            queue,
        })
    }

    /// A memory type allowed by `bits` with `flags`.
    fn memory_type(&self, bits: u32, flags: vk::MemoryPropertyFlags) -> Result<u32> {
        // SAFETY: `physical` came from the instance.
        let props = unsafe {
            self.instance
                .raw
                .get_physical_device_memory_properties(self.physical)
        };
        (0..props.memory_type_count)
            .find(|&i| {
                bits & (1 << i) != 0
                    && props.memory_types[i as usize]
                        .property_flags
                        .contains(flags)
            })
            .context("no suitable memory type")
    }

    /// `memory` for `requirements` in a type with `flags`.
    fn allocate(
        &self,
        requirements: vk::MemoryRequirements,
        flags: vk::MemoryPropertyFlags,
    ) -> Result<Owned<'_, vk::DeviceMemory>> {
        let info = vk::MemoryAllocateInfo::default()
            .allocation_size(requirements.size)
            .memory_type_index(self.memory_type(requirements.memory_type_bits, flags)?);
        // SAFETY: valid allocate info; freed by the owner.
        let memory = unsafe { self.raw.allocate_memory(&info, None) }?;
        Ok(Owned::new(&self.raw, memory, ash::Device::free_memory))
    }
}

impl Drop for HostDevice<'_> {
    fn drop(&mut self) {
        // SAFETY: the device is valid; nothing may be pending when it is destroyed.
        let _ = unsafe { self.raw.device_wait_idle() };
        // SAFETY: every child (each an `Owned` borrowing the device) is gone.
        unsafe { self.raw.destroy_device(None) };
    }
}

/// How an object of type `H` is destroyed: `ash::Device::destroy_image` and the like.
type Destroy<H> = unsafe fn(&ash::Device, H, Option<&vk::AllocationCallbacks<'_>>);

/// One object of the host's device, destroyed (or freed) on drop.
struct Owned<'d, H: Copy> {
    device: &'d ash::Device,
    handle: H,
    destroy: Destroy<H>,
}

impl<'d, H: Copy> Owned<'d, H> {
    fn new(device: &'d ash::Device, handle: H, destroy: Destroy<H>) -> Self {
        Self {
            device,
            handle,
            destroy,
        }
    }
}

impl<H: Copy> Drop for Owned<'_, H> {
    fn drop(&mut self) {
        // SAFETY: `handle` was made on `device` with the matching `destroy` and is
        // destroyed once; no submitted work still uses it (`IdleOnDrop` waits first).
        unsafe { (self.destroy)(self.device, self.handle, None) };
    }
}

/// Waits for the device to finish when dropped. Made right before a submission, it drops
/// before everything the submission uses, also when a later step fails.
struct IdleOnDrop<'d>(&'d ash::Device);

impl Drop for IdleOnDrop<'_> {
    fn drop(&mut self) {
        // SAFETY: the device is valid.
        let _ = unsafe { self.0.device_wait_idle() };
    }
}

/// A host-owned 2D storage image with its memory and view (dropped view first).
struct HostImage<'d> {
    view: Owned<'d, vk::ImageView>,
    image: Owned<'d, vk::Image>,
    _memory: Owned<'d, vk::DeviceMemory>,
}

impl<'d> HostImage<'d> {
    fn new(
        device: &'d HostDevice<'_>,
        format: vk::Format,
        width: u32,
        height: u32,
    ) -> Result<Self> {
        let raw = &device.raw;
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
        // SAFETY: valid create info; destroyed by the owner.
        let image = unsafe { raw.create_image(&info, None) }.context("creating an image")?;
        let image = Owned::new(raw, image, ash::Device::destroy_image);
        // SAFETY: the image belongs to this device.
        let requirements = unsafe { raw.get_image_memory_requirements(image.handle) };
        let memory = device.allocate(requirements, vk::MemoryPropertyFlags::DEVICE_LOCAL)?;
        // SAFETY: the memory meets the image's requirements; the image is unbound.
        unsafe { raw.bind_image_memory(image.handle, memory.handle, 0) }?;
        let view_info = vk::ImageViewCreateInfo::default()
            .image(image.handle)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(format)
            .subresource_range(COLOR);
        // SAFETY: the image is bound; the view matches its type and format.
        let view = unsafe { raw.create_image_view(&view_info, None) }?;
        Ok(Self {
            view: Owned::new(raw, view, ash::Device::destroy_image_view),
            image,
            _memory: memory,
        })
    }
}

/// A host-visible, coherent buffer the results are copied into.
struct Readback<'d> {
    buffer: Owned<'d, vk::Buffer>,
    memory: Owned<'d, vk::DeviceMemory>,
    bytes: u64,
}

impl<'d> Readback<'d> {
    fn new(device: &'d HostDevice<'_>, bytes: u64) -> Result<Self> {
        let raw = &device.raw;
        let info = vk::BufferCreateInfo::default()
            .size(bytes)
            .usage(vk::BufferUsageFlags::TRANSFER_DST);
        // SAFETY: valid create info; destroyed by the owner.
        let buffer = unsafe { raw.create_buffer(&info, None) }.context("creating a buffer")?;
        let buffer = Owned::new(raw, buffer, ash::Device::destroy_buffer);
        // SAFETY: the buffer belongs to this device.
        let requirements = unsafe { raw.get_buffer_memory_requirements(buffer.handle) };
        let memory = device.allocate(
            requirements,
            vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT,
        )?;
        // SAFETY: the memory meets the buffer's requirements; the buffer is unbound.
        unsafe { raw.bind_buffer_memory(buffer.handle, memory.handle, 0) }?;
        Ok(Self {
            buffer,
            memory,
            bytes,
        })
    }

    /// A copy of the buffer's bytes; call after the copies' fence has signalled.
    fn read(&self, device: &ash::Device) -> Result<Vec<u8>> {
        let flags = vk::MemoryMapFlags::empty();
        // SAFETY: the memory is host-visible and not mapped.
        let ptr = unsafe { device.map_memory(self.memory.handle, 0, self.bytes, flags) }?;
        // SAFETY: the mapping covers `bytes` bytes, coherent, and no GPU work writes them now.
        let bytes =
            unsafe { std::slice::from_raw_parts(ptr as *const u8, self.bytes as usize) }.to_vec();
        // SAFETY: the memory is mapped, and the slice above was copied out.
        unsafe { device.unmap_memory(self.memory.handle) };
        Ok(bytes)
    }
}

const COLOR: vk::ImageSubresourceRange = vk::ImageSubresourceRange {
    aspect_mask: vk::ImageAspectFlags::COLOR,
    base_mip_level: 0,
    level_count: 1,
    base_array_layer: 0,
    layer_count: 1,
};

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

/// Everything the host records into `cmd`: clear, isocast, copy out.
#[allow(clippy::too_many_arguments)] // the host's objects, one by one
fn record_frame(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    color: &HostImage<'_>,
    depth: &HostImage<'_>,
    readback: &Readback<'_>,
    renderer: &mut Renderer,
    camera: &Camera,
    settings: &RenderSettings,
) -> Result<()> {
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
    let target = HostTarget {
        color: color.view.handle,
        depth: depth.view.handle,
        width,
        height,
    };
    // SAFETY: `cmd` is recording, from a pool of the context's queue family; both views
    // match `HostTarget`'s formats and sizes and are GENERAL when the commands run; the
    // renderer and views outlive the submission (`run` waits before dropping them).
    unsafe { renderer.record(cmd, &target, camera, settings, true) }?;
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
    MESSAGES.lock().map(|mut m| m.clear()).ok();
    let (rgba, depth, gpu_ms) = {
        let instance = HostInstance::new()?;
        let device = HostDevice::new(&instance)?;
        render_on_host(&instance, &device, builtin, camera, settings)?
        // Every owner drops here, in reverse order, on success and on error alike.
    };
    Ok(HostResult {
        rgba,
        depth,
        gpu_ms,
        validation_messages: last_validation_messages(),
    })
}

/// The host's frame on its own device: images, readback buffer, command buffer and fence,
/// with isocast recorded in between.
fn render_on_host(
    instance: &HostInstance,
    device: &HostDevice<'_>,
    builtin: Builtin,
    camera: &Camera,
    settings: &RenderSettings,
) -> Result<(Vec<u8>, Vec<f32>, Option<f64>)> {
    let (width, height) = (settings.width, settings.height);
    let raw = &device.raw;
    let color = HostImage::new(device, vk::Format::R8G8B8A8_UNORM, width, height)?;
    let depth = HostImage::new(device, vk::Format::R32_SFLOAT, width, height)?;
    let readback = Readback::new(device, u64::from(width) * u64::from(height) * 8)?;
    let pool_info = vk::CommandPoolCreateInfo::default().queue_family_index(device.family);
    // SAFETY: valid create info; destroyed by the owner (with its command buffer).
    let pool = unsafe { raw.create_command_pool(&pool_info, None) }?;
    let pool = Owned::new(raw, pool, ash::Device::destroy_command_pool);
    let alloc = vk::CommandBufferAllocateInfo::default()
        .command_pool(pool.handle)
        .command_buffer_count(1);
    // SAFETY: the pool belongs to this device; the buffer is freed with the pool.
    let cmd = unsafe { raw.allocate_command_buffers(&alloc) }?[0];
    // SAFETY: valid create info; destroyed by the owner.
    let fence = unsafe { raw.create_fence(&vk::FenceCreateInfo::default(), None) }?;
    let fence = Owned::new(raw, fence, ash::Device::destroy_fence);

    // SAFETY: the host's handles are valid, belong together and outlive `ctx` and the
    // renderer (both drop before the owners above); this host submits only from this thread.
    let ctx = unsafe {
        Context::from_raw(
            instance.entry.clone(),
            instance.raw.clone(),
            device.physical,
            raw.clone(),
            device.family,
            0,
        )
    }?;
    let mut renderer = Renderer::new(&ctx)?;
    renderer.set_volume(&builtin.volume())?;

    // SAFETY: the command buffer is in the initial state.
    unsafe { raw.begin_command_buffer(cmd, &vk::CommandBufferBeginInfo::default()) }?;
    record_frame(
        raw,
        cmd,
        &color,
        &depth,
        &readback,
        &mut renderer,
        camera,
        settings,
    )?;
    // SAFETY: the command buffer is recording.
    unsafe { raw.end_command_buffer(cmd) }?;
    let cmds = [cmd];
    let submit = [vk::SubmitInfo::default().command_buffers(&cmds)];
    // Declared after the renderer and the host's objects, so it drops (waits) before them.
    let _idle = IdleOnDrop(raw);
    // SAFETY: the host submits to its queue from this thread only; the fence is unsignalled.
    unsafe { raw.queue_submit(device.queue, &submit, fence.handle) }?;
    // SAFETY: the fence belongs to this device.
    unsafe { raw.wait_for_fences(&[fence.handle], true, 60_000_000_000) }
        .context("waiting for the host's submission")?;

    let gpu_ms = renderer.recorded_gpu_time()?.map(|d| d.as_secs_f64() * 1e3);
    let pixels = (width * height) as usize;
    let bytes = readback.read(raw)?;
    let rgba = bytes[..pixels * 4].to_vec();
    let distances = bytes[pixels * 4..]
        .chunks_exact(4)
        .map(|b| f32::from_ne_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    Ok((rgba, distances, gpu_ms))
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
