//! The viewer's own Vulkan objects, as a host application owns them: instance (with the
//! window system's surface extensions and, under `ISOCAST_VALIDATION=1`, the validation
//! layer with synchronization validation and a counting messenger), device with a
//! graphics + compute + present queue, and small owners for images, buffers and memory.
//! isocast gets these handles through `Context::from_raw`; it never destroys them.

use std::ffi::{c_void, CStr};
use std::sync::Mutex;

use anyhow::{bail, Context as _, Result};
use ash::vk;
use raw_window_handle::RawDisplayHandle;

/// Every validation error or warning the viewer's messenger heard, in order.
static MESSAGES: Mutex<Vec<String>> = Mutex::new(Vec::new());

/// The validation messages heard so far.
pub fn validation_messages() -> Vec<String> {
    MESSAGES.lock().map(|m| m.clone()).unwrap_or_default()
}

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    _user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the layer passes valid callback data whose message is a C string or null.
    let text = unsafe { data.as_ref() }
        .filter(|d| !d.p_message.is_null())
        // SAFETY: checked non-null above; the layer keeps it alive for the call.
        .map(|d| {
            unsafe { CStr::from_ptr(d.p_message) }
                .to_string_lossy()
                .into_owned()
        })
        .unwrap_or_default();
    let line = format!("{severity:?}: {text}");
    eprintln!("validation {line}");
    if let Ok(mut m) = MESSAGES.lock() {
        m.push(line);
    }
    vk::FALSE
}

/// The viewer's instance, with its messenger and surface loader.
pub struct HostInstance {
    pub entry: ash::Entry,
    pub raw: ash::Instance,
    pub surface_fn: ash::khr::surface::Instance,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
}

impl HostInstance {
    /// An instance for Vulkan 1.2 with the surface extensions `display` needs; validation
    /// (with synchronization validation) when `validation`.
    pub fn new(display: RawDisplayHandle, validation: bool) -> Result<Self> {
        // SAFETY: loading the system's Vulkan loader; it stays loaded while `entry` lives.
        let entry = unsafe { ash::Entry::load() }.context("loading the Vulkan loader")?;
        let mut extensions = ash_window::enumerate_required_extensions(display)
            .context("this window system has no Vulkan surface support")?
            .to_vec();
        let layers = [c"VK_LAYER_KHRONOS_validation".as_ptr()];
        if validation {
            extensions.push(ash::ext::debug_utils::NAME.as_ptr());
        }
        let app = vk::ApplicationInfo::default()
            .application_name(c"isocast view")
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
        let mut create = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_extension_names(&extensions);
        if validation {
            create = create
                .enabled_layer_names(&layers)
                .push_next(&mut messenger_info)
                .push_next(&mut features);
        }
        // SAFETY: the create info and its chain are valid for the call.
        let raw = unsafe { entry.create_instance(&create, None) }.context(if validation {
            "creating the viewer's instance with validation (is vulkan-validationlayers installed?)"
        } else {
            "creating the viewer's instance"
        })?;
        let surface_fn = ash::khr::surface::Instance::new(&entry, &raw);
        let mut instance = Self {
            entry,
            raw,
            surface_fn,
            debug: None,
        };
        if validation {
            let debug = ash::ext::debug_utils::Instance::new(&instance.entry, &instance.raw);
            // SAFETY: valid create info; the callback needs no user data. Destroyed in Drop.
            let messenger = unsafe { debug.create_debug_utils_messenger(&messenger_info, None) }
                .context("creating the viewer's messenger")?;
            instance.debug = Some((debug, messenger));
        }
        Ok(instance)
    }
}

impl Drop for HostInstance {
    fn drop(&mut self) {
        if let Some((debug, messenger)) = &self.debug {
            // SAFETY: the messenger belongs to this instance and is destroyed once.
            unsafe { debug.destroy_debug_utils_messenger(*messenger, None) };
        }
        // SAFETY: every child (device, surface: owners dropped before this) is gone.
        unsafe { self.raw.destroy_instance(None) };
    }
}

/// The window's surface; dropped before the instance.
pub struct Surface {
    pub raw: vk::SurfaceKHR,
    surface_fn: ash::khr::surface::Instance,
}

impl Surface {
    pub fn new(
        instance: &HostInstance,
        display: RawDisplayHandle,
        window: raw_window_handle::RawWindowHandle,
    ) -> Result<Self> {
        // SAFETY: the handles come from a live winit window that outlives the surface (the
        // viewer drops the surface before the window).
        let raw = unsafe {
            ash_window::create_surface(&instance.entry, &instance.raw, display, window, None)
        }
        .context("creating the window's Vulkan surface")?;
        Ok(Self {
            raw,
            surface_fn: instance.surface_fn.clone(),
        })
    }
}

impl Drop for Surface {
    fn drop(&mut self) {
        // SAFETY: the swapchain made on it is gone (dropped first).
        unsafe { self.surface_fn.destroy_surface(self.raw, None) };
    }
}

/// The viewer's device: one queue that draws, computes and presents.
pub struct HostDevice {
    pub raw: ash::Device,
    pub physical: vk::PhysicalDevice,
    pub family: u32,
    pub queue: vk::Queue,
    pub swapchain_fn: ash::khr::swapchain::Device,
    memory: vk::PhysicalDeviceMemoryProperties,
    /// The device's name, for the window title and reports.
    pub name: String,
}

impl HostDevice {
    /// The device `ISOCAST_DEVICE` names by index (else the first) with a queue family that
    /// supports graphics, compute and presenting to `surface`.
    pub fn new(instance: &HostInstance, surface: &Surface) -> Result<Self> {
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
        let properties = unsafe { instance.raw.get_physical_device_properties(physical) };
        let name = properties
            .device_name_as_c_str()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if properties.api_version < vk::API_VERSION_1_2 {
            bail!(
                "{name} supports Vulkan {}.{}, isocast needs 1.2",
                vk::api_version_major(properties.api_version),
                vk::api_version_minor(properties.api_version)
            );
        }
        // SAFETY: as above.
        let families = unsafe {
            instance
                .raw
                .get_physical_device_queue_family_properties(physical)
        };
        let wanted_flags = vk::QueueFlags::GRAPHICS | vk::QueueFlags::COMPUTE;
        let family = (0..families.len() as u32)
            .find(|&i| {
                // SAFETY: `i` is a family of `physical`; the surface belongs to this instance.
                let present = unsafe {
                    instance.surface_fn.get_physical_device_surface_support(
                        physical,
                        i,
                        surface.raw,
                    )
                };
                families[i as usize].queue_flags.contains(wanted_flags) && present == Ok(true)
            })
            .with_context(|| format!("{name} has no queue that draws, computes and presents"))?;
        let priorities = [1.0];
        let queues = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(family)
            .queue_priorities(&priorities)];
        let extensions = [ash::khr::swapchain::NAME.as_ptr()];
        // isocast's frame tickets are a timeline semaphore (core in Vulkan 1.2).
        let mut features12 = vk::PhysicalDeviceVulkan12Features::default().timeline_semaphore(true);
        let info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queues)
            .enabled_extension_names(&extensions)
            .push_next(&mut features12);
        // SAFETY: valid create info for a physical device of this instance.
        let raw = unsafe { instance.raw.create_device(physical, &info, None) }
            .context("creating the viewer's device")?;
        // SAFETY: queue 0 of `family` was requested.
        let queue = unsafe { raw.get_device_queue(family, 0) };
        // SAFETY: `physical` came from the instance.
        let memory = unsafe { instance.raw.get_physical_device_memory_properties(physical) };
        Ok(Self {
            swapchain_fn: ash::khr::swapchain::Device::new(&instance.raw, &raw),
            raw,
            physical,
            family,
            queue,
            memory,
            name,
        })
    }

    /// Memory for `requirements` in a type with `flags`.
    pub fn allocate(
        &self,
        requirements: vk::MemoryRequirements,
        flags: vk::MemoryPropertyFlags,
    ) -> Result<vk::DeviceMemory> {
        let index = (0..self.memory.memory_type_count)
            .find(|&i| {
                requirements.memory_type_bits & (1 << i) != 0
                    && self.memory.memory_types[i as usize]
                        .property_flags
                        .contains(flags)
            })
            .context("no suitable memory type")?;
        let info = vk::MemoryAllocateInfo::default()
            .allocation_size(requirements.size)
            .memory_type_index(index);
        // SAFETY: valid allocate info; the caller's owner frees it.
        unsafe { self.raw.allocate_memory(&info, None) }.context("allocating memory")
    }

    /// Waits until the device has finished everything submitted.
    pub fn wait_idle(&self) {
        // SAFETY: the device is valid.
        if let Err(e) = unsafe { self.raw.device_wait_idle() } {
            log::error!("waiting for the device: {e}");
        }
    }
}

impl Drop for HostDevice {
    fn drop(&mut self) {
        self.wait_idle();
        // SAFETY: every child (each owner below holds a clone of the device and is dropped
        // before this) is gone.
        unsafe { self.raw.destroy_device(None) };
    }
}

pub const COLOR_RANGE: vk::ImageSubresourceRange = vk::ImageSubresourceRange {
    aspect_mask: vk::ImageAspectFlags::COLOR,
    base_mip_level: 0,
    level_count: 1,
    base_array_layer: 0,
    layer_count: 1,
};

pub const DEPTH_RANGE: vk::ImageSubresourceRange = vk::ImageSubresourceRange {
    aspect_mask: vk::ImageAspectFlags::DEPTH,
    ..COLOR_RANGE
};

/// A 2D image with its memory and view, destroyed on drop (view, image, memory).
pub struct HostImage {
    device: ash::Device,
    pub image: vk::Image,
    pub view: vk::ImageView,
    memory: vk::DeviceMemory,
}

impl HostImage {
    pub fn new(
        device: &HostDevice,
        format: vk::Format,
        extent: vk::Extent2D,
        usage: vk::ImageUsageFlags,
        range: vk::ImageSubresourceRange,
    ) -> Result<Self> {
        let raw = &device.raw;
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(format)
            .extent(extent.into())
            .mip_levels(1)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(usage);
        // SAFETY: valid create info; destroyed in Drop.
        let image = unsafe { raw.create_image(&info, None) }
            .with_context(|| format!("creating a {format:?} image"))?;
        let mut owned = Self {
            device: raw.clone(),
            image,
            view: vk::ImageView::null(),
            memory: vk::DeviceMemory::null(),
        };
        // SAFETY: the image belongs to this device.
        let requirements = unsafe { raw.get_image_memory_requirements(image) };
        owned.memory = device.allocate(requirements, vk::MemoryPropertyFlags::DEVICE_LOCAL)?;
        // SAFETY: the memory meets the image's requirements; the image is unbound.
        unsafe { raw.bind_image_memory(image, owned.memory, 0) }?;
        let view_info = vk::ImageViewCreateInfo::default()
            .image(image)
            .view_type(vk::ImageViewType::TYPE_2D)
            .format(format)
            .subresource_range(range);
        // SAFETY: the image is bound; the view matches its type and format.
        owned.view = unsafe { raw.create_image_view(&view_info, None) }?;
        Ok(owned)
    }
}

impl Drop for HostImage {
    fn drop(&mut self) {
        // SAFETY: no pending work uses the image (the viewer waits before dropping); null
        // handles (a failed creation) are ignored by Vulkan.
        unsafe {
            self.device.destroy_image_view(self.view, None);
            self.device.destroy_image(self.image, None);
            self.device.free_memory(self.memory, None);
        }
    }
}

/// A host-visible, coherent buffer (vertices, the screenshot's readback), mapped for life.
pub struct HostBuffer {
    device: ash::Device,
    pub buffer: vk::Buffer,
    memory: vk::DeviceMemory,
    mapped: *mut u8,
    pub bytes: u64,
}

impl HostBuffer {
    pub fn new(device: &HostDevice, bytes: u64, usage: vk::BufferUsageFlags) -> Result<Self> {
        let raw = &device.raw;
        let info = vk::BufferCreateInfo::default()
            .size(bytes.max(4))
            .usage(usage);
        // SAFETY: valid create info; destroyed in Drop.
        let buffer = unsafe { raw.create_buffer(&info, None) }.context("creating a buffer")?;
        let mut owned = Self {
            device: raw.clone(),
            buffer,
            memory: vk::DeviceMemory::null(),
            mapped: std::ptr::null_mut(),
            bytes,
        };
        // SAFETY: the buffer belongs to this device.
        let requirements = unsafe { raw.get_buffer_memory_requirements(buffer) };
        owned.memory = device.allocate(
            requirements,
            vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT,
        )?;
        // SAFETY: the memory meets the buffer's requirements; the buffer is unbound.
        unsafe { raw.bind_buffer_memory(buffer, owned.memory, 0) }?;
        let flags = vk::MemoryMapFlags::empty();
        // SAFETY: host-visible memory, not mapped yet; unmapped by freeing it in Drop.
        owned.mapped =
            unsafe { raw.map_memory(owned.memory, 0, vk::WHOLE_SIZE, flags) }?.cast::<u8>();
        Ok(owned)
    }

    /// Writes `data` at the start; no pending work may read the buffer.
    pub fn write(&mut self, data: &[u8]) {
        assert!(data.len() as u64 <= self.bytes, "buffer overflow");
        // SAFETY: the mapping covers `bytes` bytes and no GPU work uses them now.
        unsafe { std::ptr::copy_nonoverlapping(data.as_ptr(), self.mapped, data.len()) };
    }

    /// A copy of the contents; call once the writing submission's fence has signalled.
    pub fn read(&self) -> Vec<u8> {
        // SAFETY: the mapping covers `bytes` bytes, is coherent, and no GPU work writes it now.
        unsafe { std::slice::from_raw_parts(self.mapped, self.bytes as usize) }.to_vec()
    }
}

impl Drop for HostBuffer {
    fn drop(&mut self) {
        // SAFETY: no pending work uses the buffer; freeing mapped memory unmaps it.
        unsafe {
            self.device.destroy_buffer(self.buffer, None);
            self.device.free_memory(self.memory, None);
        }
    }
}

/// One device object of type `H`, destroyed on drop by the function given.
pub struct Owned<H: Copy> {
    device: ash::Device,
    pub handle: H,
    destroy: unsafe fn(&ash::Device, H, Option<&vk::AllocationCallbacks<'_>>),
}

impl<H: Copy> Owned<H> {
    pub fn new(
        device: &ash::Device,
        handle: H,
        destroy: unsafe fn(&ash::Device, H, Option<&vk::AllocationCallbacks<'_>>),
    ) -> Self {
        Self {
            device: device.clone(),
            handle,
            destroy,
        }
    }
}

impl<H: Copy> Drop for Owned<H> {
    fn drop(&mut self) {
        // SAFETY: `handle` was made on `device` with the matching `destroy`, is destroyed
        // once, and no pending work uses it (the viewer waits before dropping).
        unsafe { (self.destroy)(&self.device, self.handle, None) };
    }
}

/// Records one pipeline barrier of image barriers from `src` stages to `dst` stages.
pub fn record_barrier(
    device: &ash::Device,
    cmd: vk::CommandBuffer,
    (src, dst): (vk::PipelineStageFlags, vk::PipelineStageFlags),
    images: &[vk::ImageMemoryBarrier<'_>],
    buffers: &[vk::BufferMemoryBarrier<'_>],
) {
    let flags = vk::DependencyFlags::empty();
    // SAFETY: `cmd` is recording and every barrier names an object of this device.
    unsafe { device.cmd_pipeline_barrier(cmd, src, dst, flags, &[], buffers, images) };
}

/// An image barrier over `range` with a layout change and access masks.
pub fn image_barrier(
    image: vk::Image,
    range: vk::ImageSubresourceRange,
    (old, new): (vk::ImageLayout, vk::ImageLayout),
    (src, dst): (vk::AccessFlags, vk::AccessFlags),
) -> vk::ImageMemoryBarrier<'static> {
    vk::ImageMemoryBarrier::default()
        .old_layout(old)
        .new_layout(new)
        .src_access_mask(src)
        .dst_access_mask(dst)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image)
        .subresource_range(range)
}

/// Begins `pass` on `framebuffer` over the whole `extent`, with the viewport and scissor
/// the viewer's pipelines take as dynamic state.
pub fn record_begin_pass(
    d: &ash::Device,
    cmd: vk::CommandBuffer,
    pass: vk::RenderPass,
    framebuffer: vk::Framebuffer,
    extent: vk::Extent2D,
    clears: &[vk::ClearValue],
) {
    let area = vk::Rect2D {
        offset: vk::Offset2D::default(),
        extent,
    };
    let info = vk::RenderPassBeginInfo::default()
        .render_pass(pass)
        .framebuffer(framebuffer)
        .render_area(area)
        .clear_values(clears);
    let viewport = vk::Viewport {
        x: 0.0,
        y: 0.0,
        width: extent.width as f32,
        height: extent.height as f32,
        min_depth: 0.0,
        max_depth: 1.0,
    };
    // SAFETY: `cmd` is recording outside a render pass; the framebuffer matches the pass
    // and its images are in the layouts the pass expects (the frame's barriers).
    unsafe {
        d.cmd_begin_render_pass(cmd, &info, vk::SubpassContents::INLINE);
        d.cmd_set_viewport(cmd, 0, &[viewport]);
        d.cmd_set_scissor(cmd, 0, &[area]);
    }
}
