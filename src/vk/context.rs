//! The Vulkan context: instance, optional validation messenger, physical device, logical
//! device, one compute queue and the memory allocator.
//!
//! `Context` is a cheap handle (`Arc`) shared by every resource made from it, so a
//! resource can never outlive the device. It does not pick a present queue or any
//! extension beyond debug-utils: isocast only computes.

use std::ffi::{c_void, CStr, CString};
use std::mem::ManuallyDrop;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

use ash::vk;
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};

use crate::error::{Error, Result, VkContext};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// How to create a [`Context`].
#[derive(Clone, Debug, Default)]
pub struct ContextOptions {
    /// Enable the Khronos validation layer (with synchronization validation) and count
    /// its messages; an error if the layer is not installed.
    pub validation: bool,
    /// Device index or a substring of its name; `None` picks discrete > integrated >
    /// virtual > CPU.
    pub device: Option<String>,
}

impl ContextOptions {
    /// Options from the environment: `ISOCAST_VALIDATION=1` and `ISOCAST_DEVICE=<index|name>`.
    pub fn from_env() -> Self {
        let validation =
            std::env::var("ISOCAST_VALIDATION").is_ok_and(|v| v != "0" && !v.is_empty());
        let device = std::env::var("ISOCAST_DEVICE")
            .ok()
            .filter(|v| !v.is_empty());
        Self { validation, device }
    }
}

/// Errors and warnings reported by the validation layer since the context was made.
#[derive(Debug, Default)]
pub struct ValidationReport {
    errors: AtomicU32,
    warnings: AtomicU32,
    messages: Mutex<Vec<String>>,
}

impl ValidationReport {
    /// Number of validation errors so far.
    pub fn errors(&self) -> u32 {
        self.errors.load(Ordering::SeqCst)
    }
    /// Number of validation warnings so far.
    pub fn warnings(&self) -> u32 {
        self.warnings.load(Ordering::SeqCst)
    }
    /// The text of every error and warning, in order.
    pub fn messages(&self) -> Vec<String> {
        self.messages.lock().map(|m| m.clone()).unwrap_or_default()
    }
}

/// What isocast needs to know about the chosen device.
#[derive(Clone, Debug)]
pub struct DeviceInfo {
    /// Index of the device in the loader's enumeration.
    pub index: usize,
    /// Device name as the driver reports it.
    pub name: String,
    /// Kind of device: discrete, integrated or virtual GPU, or CPU.
    pub device_type: vk::PhysicalDeviceType,
    /// Driver name and driver info, space-separated.
    pub driver: String,
    /// Highest Vulkan version the device supports, packed as by `vk::make_api_version`.
    pub api_version: u32,
    /// Nanoseconds per timestamp tick.
    pub timestamp_period_ns: f32,
    /// Valid bits in a timestamp of the compute queue family; 0 means no timestamps.
    pub timestamp_valid_bits: u32,
    /// Bits of sub-texel precision the sampler uses when filtering.
    pub sub_texel_precision_bits: u32,
    /// Largest side of a 2D image, in texels.
    pub max_image_dimension_2d: u32,
    /// Largest side of a 3D image, in texels.
    pub max_image_dimension_3d: u32,
    /// Most work groups one dispatch may have along x, y and z.
    pub max_compute_work_group_count: [u32; 3],
    /// Largest storage-buffer binding, in bytes.
    pub max_storage_buffer_range: u32,
    /// Size of the largest device-local memory heap, in bytes (0 if none).
    pub device_local_heap_bytes: u64,
}

impl DeviceInfo {
    /// `"NAME (TYPE, DRIVER)"`: the tag printed beside every timing figure.
    pub fn describe(&self) -> String {
        format!(
            "{} ({}, {})",
            self.name,
            type_name(self.device_type),
            self.driver
        )
    }
}

/// Human-readable name of a physical device type, e.g. "discrete GPU".
pub fn type_name(t: vk::PhysicalDeviceType) -> &'static str {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => "discrete GPU",
        vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated GPU",
        vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual GPU",
        vk::PhysicalDeviceType::CPU => "CPU",
        _ => "other",
    }
}

fn type_rank(t: vk::PhysicalDeviceType) -> u32 {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => 4,
        vk::PhysicalDeviceType::INTEGRATED_GPU => 3,
        vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
        vk::PhysicalDeviceType::CPU => 1,
        _ => 0,
    }
}

/// The shared device. Fields drop in the order `Drop` spells out.
pub(crate) struct Device {
    /// The logical device.
    pub raw: ash::Device,
    /// The instance the device was made from.
    pub instance: ash::Instance,
    /// The physical device.
    pub physical: vk::PhysicalDevice,
    /// The compute queue family isocast submits to.
    pub queue_family: u32,
    queue: Mutex<vk::Queue>,
    /// What isocast knows about the device.
    pub info: DeviceInfo,
    allocator: ManuallyDrop<Mutex<Allocator>>,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    report: Option<Arc<ValidationReport>>,
    /// False for a device the host application made: isocast then destroys only its own objects.
    owned: bool,
    _entry: ash::Entry,
}

impl Device {
    /// Locks the memory allocator.
    pub fn allocator(&self) -> MutexGuard<'_, Allocator> {
        // A panic while holding the allocator leaves it consistent (it only appends or
        // removes whole blocks), so a poisoned lock is still usable.
        self.allocator.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Allocates memory for a buffer (`linear`) or an optimal-tiling image named `what`.
    pub fn allocate(
        &self,
        what: &str,
        requirements: vk::MemoryRequirements,
        location: gpu_allocator::MemoryLocation,
        linear: bool,
    ) -> Result<gpu_allocator::vulkan::Allocation> {
        self.allocator()
            .allocate(&gpu_allocator::vulkan::AllocationCreateDesc {
                name: what,
                requirements,
                location,
                linear,
                allocation_scheme: gpu_allocator::vulkan::AllocationScheme::GpuAllocatorManaged,
            })
            .map_err(|source| Error::Allocation {
                context: format!("allocating {} bytes for {what}", requirements.size),
                source,
            })
    }

    /// Locks the compute queue for a submission.
    pub fn queue(&self) -> MutexGuard<'_, vk::Queue> {
        self.queue.lock().unwrap_or_else(|p| p.into_inner())
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        if !self.owned {
            // The host owns device and instance (and synchronizes its queue): free only the
            // allocator's memory. Every isocast resource already waited for its own work.
            // SAFETY: the allocator is dropped exactly once; the device outlives it.
            unsafe { ManuallyDrop::drop(&mut self.allocator) };
            return;
        }
        // SAFETY: every resource holds an Arc<Device>, so none is alive now; waiting idle
        // makes sure no submitted work still uses memory we are about to free.
        unsafe {
            let _ = self.raw.device_wait_idle();
        }
        // SAFETY: the allocator is dropped exactly once, before the device it allocates from.
        unsafe { ManuallyDrop::drop(&mut self.allocator) };
        // SAFETY: all children of the device were destroyed by their owners' Drop.
        unsafe { self.raw.destroy_device(None) };
        if let Some((loader, messenger)) = self.debug.take() {
            // SAFETY: the messenger belongs to this instance and is destroyed once.
            unsafe { loader.destroy_debug_utils_messenger(messenger, None) };
        }
        // SAFETY: the device and the messenger, the instance's only children, are gone.
        unsafe { self.instance.destroy_instance(None) };
    }
}

/// A Vulkan device with a compute queue, ready to make renderers.
#[derive(Clone)]
pub struct Context {
    pub(crate) device: Arc<Device>,
}

impl std::fmt::Debug for Context {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Context")
            .field("device", &self.device.info.describe())
            .finish()
    }
}

unsafe extern "system" fn on_validation_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the layer passes valid callback data whose message is a NUL-terminated string.
    let message = unsafe {
        data.as_ref()
            .filter(|d| !d.p_message.is_null())
            .map(|d| CStr::from_ptr(d.p_message).to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    // SAFETY: `user` is the address of the ValidationReport that the Device keeps alive
    // for longer than the messenger.
    let report = unsafe { &*(user as *const ValidationReport) };
    let counted = if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        report.errors.fetch_add(1, Ordering::SeqCst);
        log::error!("validation: {message}");
        true
    } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
        report.warnings.fetch_add(1, Ordering::SeqCst);
        log::warn!("validation: {message}");
        true
    } else {
        false
    };
    if counted {
        if let Ok(mut messages) = report.messages.lock() {
            messages.push(message);
        }
    }
    vk::FALSE
}

/// Lists the Vulkan devices on this machine: `(index, name, type)`.
pub fn list_devices() -> Result<Vec<DeviceInfo>> {
    // SAFETY: loading the system loader library has no preconditions beyond it being a
    // genuine Vulkan loader.
    let entry = unsafe { ash::Entry::load() }.map_err(|e| Error::NoLoader(e.to_string()))?;
    let app = vk::ApplicationInfo::default().api_version(vk::API_VERSION_1_2);
    let create = vk::InstanceCreateInfo::default().application_info(&app);
    // SAFETY: the create info is fully initialised and outlives the call.
    let instance = unsafe { entry.create_instance(&create, None) }
        .context(|| "creating a Vulkan instance".into())?;
    let result = (|| {
        // SAFETY: the instance is valid for the duration of this closure.
        let physicals = unsafe { instance.enumerate_physical_devices() }
            .context(|| "enumerating physical devices".into())?;
        Ok(physicals
            .iter()
            .enumerate()
            .map(|(i, &pd)| describe_physical(&instance, pd, i))
            .collect())
    })();
    // SAFETY: no child object of this instance was created.
    unsafe { instance.destroy_instance(None) };
    result
}

fn describe_physical(instance: &ash::Instance, pd: vk::PhysicalDevice, index: usize) -> DeviceInfo {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver);
    // SAFETY: `pd` came from this instance; the chain holds a struct core in Vulkan 1.2.
    unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
    let props = props2.properties;
    let driver_name = format!(
        "{} {}",
        driver
            .driver_name_as_c_str()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        driver
            .driver_info_as_c_str()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    )
    .trim()
    .to_string();
    // SAFETY: `pd` came from this instance.
    let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
    let timestamp_valid_bits = families
        .iter()
        .find(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
        .map_or(0, |f| f.timestamp_valid_bits);
    // SAFETY: `pd` came from this instance.
    let memory = unsafe { instance.get_physical_device_memory_properties(pd) };
    let device_local_heap_bytes = memory.memory_heaps[..memory.memory_heap_count as usize]
        .iter()
        .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
        .map(|h| h.size)
        .max()
        .unwrap_or(0);
    let limits = props.limits;
    DeviceInfo {
        index,
        name: props
            .device_name_as_c_str()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        device_type: props.device_type,
        driver: driver_name,
        api_version: props.api_version,
        timestamp_period_ns: limits.timestamp_period,
        timestamp_valid_bits,
        sub_texel_precision_bits: limits.sub_texel_precision_bits,
        max_image_dimension_2d: limits.max_image_dimension2_d,
        max_image_dimension_3d: limits.max_image_dimension3_d,
        max_compute_work_group_count: limits.max_compute_work_group_count,
        max_storage_buffer_range: limits.max_storage_buffer_range,
        device_local_heap_bytes,
    }
}

fn pick_device(infos: &[DeviceInfo], wanted: Option<&str>) -> Result<usize> {
    if infos.is_empty() {
        return Err(Error::NoDevice(
            "the loader found no Vulkan device; for the CPU driver `apt-get install mesa-vulkan-drivers`".into(),
        ));
    }
    let usable = |d: &DeviceInfo| d.api_version >= vk::API_VERSION_1_2;
    if let Some(wanted) = wanted {
        let found = match wanted.parse::<usize>() {
            Ok(i) => infos.get(i),
            Err(_) => {
                let needle = wanted.to_lowercase();
                infos
                    .iter()
                    .find(|d| d.name.to_lowercase().contains(&needle))
            }
        };
        let names: Vec<String> = infos
            .iter()
            .map(|d| format!("{}: {}", d.index, d.name))
            .collect();
        let found = found.ok_or_else(|| {
            Error::NoDevice(format!(
                "ISOCAST_DEVICE={wanted} matches none of [{}]",
                names.join(", ")
            ))
        })?;
        if !usable(found) {
            return Err(Error::NoDevice(format!(
                "{} supports only Vulkan {}; isocast needs 1.2",
                found.name,
                version(found.api_version)
            )));
        }
        return Ok(found.index);
    }
    infos
        .iter()
        .filter(|d| usable(d))
        .max_by_key(|d| (type_rank(d.device_type), std::cmp::Reverse(d.index)))
        .map(|d| d.index)
        .ok_or_else(|| Error::NoDevice("no device supports Vulkan 1.2".into()))
}

fn version(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

impl Context {
    /// Creates a context from the environment's options (see [`ContextOptions::from_env`]).
    pub fn from_env() -> Result<Self> {
        Self::new(&ContextOptions::from_env())
    }

    /// Creates an instance, picks a device and makes a logical device on its first
    /// compute queue family, with a memory allocator.
    pub fn new(options: &ContextOptions) -> Result<Self> {
        // SAFETY: loading the system Vulkan loader; it is a genuine loader or fails to load.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| Error::NoLoader(e.to_string()))?;
        let report = options
            .validation
            .then(|| Arc::new(ValidationReport::default()));
        let mut layers: Vec<*const std::ffi::c_char> = Vec::new();
        let mut extensions: Vec<*const std::ffi::c_char> = Vec::new();
        if report.is_some() {
            // SAFETY: enumerating layers has no preconditions.
            let available = unsafe { entry.enumerate_instance_layer_properties() }
                .context(|| "listing Vulkan layers".into())?;
            if !available
                .iter()
                .any(|l| l.layer_name_as_c_str() == Ok(VALIDATION_LAYER))
            {
                return Err(Error::NoValidationLayer);
            }
            layers.push(VALIDATION_LAYER.as_ptr());
            extensions.push(ash::ext::debug_utils::NAME.as_ptr());
        }
        let app_name = CString::new("isocast").unwrap_or_default();
        let app = vk::ApplicationInfo::default()
            .application_name(&app_name)
            .engine_name(&app_name)
            .api_version(vk::API_VERSION_1_2);
        let severity = vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
            | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING;
        let kinds = vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
            | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
            | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE;
        let user_data = report
            .as_ref()
            .map_or(std::ptr::null_mut(), |r| Arc::as_ptr(r) as *mut c_void);
        let mut messenger_info = vk::DebugUtilsMessengerCreateInfoEXT::default()
            .message_severity(severity)
            .message_type(kinds)
            .pfn_user_callback(Some(on_validation_message))
            .user_data(user_data);
        let enabled_features = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut validation_features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enabled_features);
        let mut create = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&extensions);
        if report.is_some() {
            create = create
                .push_next(&mut messenger_info)
                .push_next(&mut validation_features);
        }
        // SAFETY: every pointer in the create info points at data alive for this call.
        let instance = unsafe { entry.create_instance(&create, None) }
            .context(|| "creating a Vulkan instance".into())?;
        // From here on, a failure must destroy what was made: build a partial Device-like guard.
        let guard = InstanceGuard {
            instance: Some(instance.clone()),
            debug: None,
        };
        let mut guard = guard;
        if report.is_some() {
            let loader = ash::ext::debug_utils::Instance::new(&entry, &instance);
            // SAFETY: the create info is valid and its user data outlives the messenger.
            let messenger = unsafe { loader.create_debug_utils_messenger(&messenger_info, None) }
                .context(|| "creating the debug messenger".into())?;
            guard.debug = Some((loader, messenger));
        }

        // SAFETY: the instance is valid.
        let physicals = unsafe { instance.enumerate_physical_devices() }
            .context(|| "enumerating physical devices".into())?;
        let infos: Vec<DeviceInfo> = physicals
            .iter()
            .enumerate()
            .map(|(i, &pd)| describe_physical(&instance, pd, i))
            .collect();
        let index = pick_device(&infos, options.device.as_deref())?;
        let physical = physicals[index];
        let info = infos[index].clone();

        // SAFETY: `physical` came from this instance.
        let families = unsafe { instance.get_physical_device_queue_family_properties(physical) };
        let queue_family = families
            .iter()
            .position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
            .ok_or_else(|| Error::MissingFeature {
                device: info.name.clone(),
                what: "a compute queue".into(),
            })? as u32;
        let info = DeviceInfo {
            timestamp_valid_bits: families[queue_family as usize].timestamp_valid_bits,
            ..info
        };
        let priorities = [1.0f32];
        let queue_infos = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        let device_create = vk::DeviceCreateInfo::default().queue_create_infos(&queue_infos);
        // SAFETY: the create info is valid and `physical` belongs to this instance.
        let raw = unsafe { instance.create_device(physical, &device_create, None) }
            .context(|| format!("creating a logical device on {}", info.name))?;
        // SAFETY: queue 0 of this family was requested above.
        let queue = unsafe { raw.get_device_queue(queue_family, 0) };
        let allocator = match make_allocator(&instance, &raw, physical) {
            Ok(a) => a,
            Err(e) => {
                // SAFETY: the device has no children yet.
                unsafe { raw.destroy_device(None) };
                return Err(e);
            }
        };
        let (instance, debug) = guard.release();
        log::info!("using {}", info.describe());
        Ok(Self {
            device: Arc::new(Device {
                raw,
                instance,
                physical,
                queue_family,
                queue: Mutex::new(queue),
                info,
                allocator: ManuallyDrop::new(Mutex::new(allocator)),
                debug,
                report,
                owned: true,
                _entry: entry,
            }),
        })
    }

    /// A context on the host application's own instance, device and queue. isocast
    /// never destroys them; it creates (and destroys) only its own objects on them.
    ///
    /// Requirements: the physical device supports Vulkan 1.2 and the device was created
    /// with API version ≥ 1.2 from `instance`; `queue_family` supports compute and
    /// `queue_index` was requested in it. No extension or feature beyond core is needed.
    /// Timestamps are used when the family has `timestampValidBits > 0`.
    ///
    /// # Safety
    /// - `entry`, `instance`, `physical` and `device` are valid and belong together, and
    ///   outlive the returned context and everything made from it.
    /// - While isocast submits (standalone `Renderer::render`, `set_volume`), no other
    ///   thread submits to the same queue: Vulkan requires queue access to be externally
    ///   synchronized. Work the host records with `Renderer::record` is submitted by the host.
    pub unsafe fn from_raw(
        entry: ash::Entry,
        instance: ash::Instance,
        physical: vk::PhysicalDevice,
        device: ash::Device,
        queue_family: u32,
        queue_index: u32,
    ) -> Result<Self> {
        // SAFETY: the caller guarantees the instance is valid.
        let physicals = unsafe { instance.enumerate_physical_devices() }
            .context(|| "enumerating physical devices".into())?;
        let index = physicals.iter().position(|&p| p == physical).unwrap_or(0);
        let info = describe_physical(&instance, physical, index);
        if info.api_version < vk::API_VERSION_1_2 {
            return Err(Error::NoDevice(format!(
                "{} supports only Vulkan {}; isocast needs 1.2",
                info.name,
                version(info.api_version)
            )));
        }
        // SAFETY: `physical` belongs to `instance` (caller's contract).
        let families = unsafe { instance.get_physical_device_queue_family_properties(physical) };
        let family = families
            .get(queue_family as usize)
            .ok_or_else(|| Error::MissingFeature {
                device: info.name.clone(),
                what: format!("queue family {queue_family} (it has {})", families.len()),
            })?;
        if !family.queue_flags.contains(vk::QueueFlags::COMPUTE) {
            return Err(Error::MissingFeature {
                device: info.name.clone(),
                what: format!("compute support in queue family {queue_family}"),
            });
        }
        if queue_index >= family.queue_count {
            return Err(Error::MissingFeature {
                device: info.name.clone(),
                what: format!("queue {queue_index} in family {queue_family}"),
            });
        }
        let info = DeviceInfo {
            timestamp_valid_bits: family.timestamp_valid_bits,
            ..info
        };
        // SAFETY: the queue was requested at device creation (caller's contract).
        let queue = unsafe { device.get_device_queue(queue_family, queue_index) };
        let allocator = make_allocator(&instance, &device, physical)?;
        Ok(Self {
            device: Arc::new(Device {
                raw: device,
                instance,
                physical,
                queue_family,
                queue: Mutex::new(queue),
                info,
                allocator: ManuallyDrop::new(Mutex::new(allocator)),
                debug: None,
                report: None,
                owned: false,
                _entry: entry,
            }),
        })
    }

    /// The queue family isocast records and submits for.
    pub fn queue_family(&self) -> u32 {
        self.device.queue_family
    }

    /// The chosen device.
    pub fn info(&self) -> &DeviceInfo {
        &self.device.info
    }

    /// The validation layer's counts, when validation is on.
    pub fn validation(&self) -> Option<Arc<ValidationReport>> {
        self.device.report.clone()
    }
}

/// Destroys a half-made instance (and its messenger) when `Context::new` fails midway.
struct InstanceGuard {
    instance: Option<ash::Instance>,
    debug: Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
}

impl InstanceGuard {
    fn release(
        mut self,
    ) -> (
        ash::Instance,
        Option<(ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    ) {
        let instance = self.instance.take().expect("instance released once");
        (instance, self.debug.take())
    }
}

impl Drop for InstanceGuard {
    fn drop(&mut self) {
        if let Some((loader, messenger)) = self.debug.take() {
            // SAFETY: the messenger belongs to this instance.
            unsafe { loader.destroy_debug_utils_messenger(messenger, None) };
        }
        if let Some(instance) = self.instance.take() {
            // SAFETY: no device was created from it (or it was destroyed already).
            unsafe { instance.destroy_instance(None) };
        }
    }
}

/// The gpu-allocator for a device (isocast's own memory, also on a host's device).
fn make_allocator(
    instance: &ash::Instance,
    device: &ash::Device,
    physical: vk::PhysicalDevice,
) -> Result<Allocator> {
    Allocator::new(&AllocatorCreateDesc {
        instance: instance.clone(),
        device: device.clone(),
        physical_device: physical,
        debug_settings: Default::default(),
        buffer_device_address: false,
        allocation_sizes: Default::default(),
    })
    .map_err(|source| Error::Allocation {
        context: "creating the memory allocator".into(),
        source,
    })
}
