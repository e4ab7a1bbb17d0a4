//! The host application's own Vulkan objects, each with an owner that destroys it in
//! `Drop`: the instance (with the validation layer and a messenger counting into
//! [`last_validation_messages`]), the device and queue, images, a readback buffer, and
//! [`Owned`] for any other child of the device. A `?` anywhere tears down what was made,
//! in reverse order; lifetimes make every child go before its device and instance.

use std::ffi::{c_void, CStr};
use std::sync::Mutex;

use anyhow::{Context as _, Result};
use ash::vk;

static MESSAGES: Mutex<Vec<String>> = Mutex::new(Vec::new());

/// The validation messages of the last `run`, also when it failed (its teardown's
/// messages, such as objects left alive, included).
pub fn last_validation_messages() -> Vec<String> {
    MESSAGES.lock().map(|m| m.clone()).unwrap_or_default()
}

/// Forgets the messages so far: a new run starts.
pub fn clear_validation_messages() {
    if let Ok(mut messages) = MESSAGES.lock() {
        messages.clear();
    }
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
pub struct HostInstance {
    pub entry: ash::Entry,
    pub raw: ash::Instance,
    debug: ash::ext::debug_utils::Instance,
    messenger: vk::DebugUtilsMessengerEXT,
}

impl HostInstance {
    pub fn new() -> Result<Self> {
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
pub struct HostDevice<'i> {
    instance: &'i HostInstance,
    pub physical: vk::PhysicalDevice,
    pub family: u32,
    pub raw: ash::Device,
    pub queue: vk::Queue,
    /// `bufferDeviceAddress` was enabled.
    pub device_addresses: bool,
}

impl<'i> HostDevice<'i> {
    /// The device `ISOCAST_DEVICE` names by index (else the first), on its first compute family.
    pub fn new(instance: &'i HostInstance) -> Result<Self> {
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
        // Buffer device addresses where the device has them: isocast's bricked volumes use
        // them (and the host tells isocast so, `HostFeatures`). Timeline semaphores (every
        // Vulkan 1.2 device has them): isocast's frame tickets are one.
        let mut supported12 = vk::PhysicalDeviceVulkan12Features::default();
        let mut supported = vk::PhysicalDeviceFeatures2::default().push_next(&mut supported12);
        // SAFETY: `physical` came from this instance; the chain is valid.
        unsafe {
            instance
                .raw
                .get_physical_device_features2(physical, &mut supported)
        };
        let device_addresses = supported12.buffer_device_address == vk::TRUE;
        let mut features12 = vk::PhysicalDeviceVulkan12Features::default()
            .buffer_device_address(device_addresses)
            .timeline_semaphore(true);
        let info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queues)
            .push_next(&mut features12);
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
            device_addresses,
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
pub type Destroy<H> = unsafe fn(&ash::Device, H, Option<&vk::AllocationCallbacks<'_>>);

/// One object of the host's device, destroyed (or freed) on drop.
pub struct Owned<'d, H: Copy> {
    device: &'d ash::Device,
    pub handle: H,
    destroy: Destroy<H>,
}

impl<'d, H: Copy> Owned<'d, H> {
    pub fn new(device: &'d ash::Device, handle: H, destroy: Destroy<H>) -> Self {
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
pub struct IdleOnDrop<'d>(pub &'d ash::Device);

impl Drop for IdleOnDrop<'_> {
    fn drop(&mut self) {
        // SAFETY: the device is valid.
        let _ = unsafe { self.0.device_wait_idle() };
    }
}

/// A host-owned 2D storage image with its memory and view (dropped view first).
pub struct HostImage<'d> {
    pub view: Owned<'d, vk::ImageView>,
    pub image: Owned<'d, vk::Image>,
    _memory: Owned<'d, vk::DeviceMemory>,
}

impl<'d> HostImage<'d> {
    pub fn new(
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
pub struct Readback<'d> {
    pub buffer: Owned<'d, vk::Buffer>,
    memory: Owned<'d, vk::DeviceMemory>,
    bytes: u64,
}

impl<'d> Readback<'d> {
    pub fn new(device: &'d HostDevice<'_>, bytes: u64) -> Result<Self> {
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
    pub fn read(&self, device: &ash::Device) -> Result<Vec<u8>> {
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

pub const COLOR: vk::ImageSubresourceRange = vk::ImageSubresourceRange {
    aspect_mask: vk::ImageAspectFlags::COLOR,
    base_mip_level: 0,
    level_count: 1,
    base_array_layer: 0,
    layer_count: 1,
};
