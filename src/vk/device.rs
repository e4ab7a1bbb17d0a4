//! The logical device every isocast resource is made on (`Device`: one compute queue,
//! the limits isocast reads, the memory allocator, object names) and the public handle to
//! it ([`Context`]), on isocast's own instance or on a host application's handles.
//!
//! Teardown: the device waits idle, drops the allocator, destroys the logical device, and
//! then releases the instance (which destroys its messenger, then itself). Handles a host
//! lent through [`Context::from_raw`] are never destroyed: the parts isocast owns are
//! `Option`s that are `None` then.

use std::mem::ManuallyDrop;
use std::sync::{Arc, Mutex, MutexGuard};

use ash::vk;
use gpu_allocator::vulkan::{
    Allocation, AllocationCreateDesc, AllocationScheme, Allocator, AllocatorCreateDesc,
};
use gpu_allocator::MemoryLocation;

use super::adapter::{self, DeviceInfo};
use super::debug::{ObjectNames, ValidationReport};
use super::instance::Instance;
use crate::error::{Error, Result, VkContext};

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

/// A logical device isocast created, destroyed when dropped, and the instance it was
/// made from, released after it. The owner waits for the device's work first.
struct OwnedDevice {
    raw: ash::Device,
    /// Dropped after `raw` is destroyed (`Drop` runs before the fields drop).
    _instance: Arc<Instance>,
}

impl Drop for OwnedDevice {
    fn drop(&mut self) {
        // SAFETY: no work is pending (`Device::drop` waited idle, or nothing was submitted)
        // and every child of the device was destroyed by its owner (each holds an
        // `Arc<Device>`, and the `Device` that holds this drops its allocator first).
        unsafe { self.raw.destroy_device(None) };
    }
}

/// The shared device.
pub(crate) struct Device {
    /// The logical device.
    pub raw: ash::Device,
    /// Instance-level functions of the instance the device was made from.
    pub instance: ash::Instance,
    /// The physical device.
    pub physical: vk::PhysicalDevice,
    /// The compute queue family isocast submits to.
    pub queue_family: u32,
    queue: Mutex<vk::Queue>,
    /// What isocast knows about the device.
    pub info: DeviceInfo,
    /// Dropped first in `Drop`, before the logical device it allocates from.
    allocator: ManuallyDrop<Mutex<Allocator>>,
    /// Object naming, when `VK_EXT_debug_utils` is enabled on isocast's own instance.
    names: Option<ObjectNames>,
    /// The validation report, when validation is on.
    report: Option<Arc<ValidationReport>>,
    /// The device (and instance) isocast created; `None` for a host's (`from_raw`).
    owned: Option<OwnedDevice>,
    /// `bufferDeviceAddress` is enabled (isocast's own device, where supported): bricked
    /// volumes need it.
    pub device_addresses: bool,
    /// Keeps the loader library (whose functions `raw` and `instance` call) loaded.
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
        location: MemoryLocation,
        linear: bool,
    ) -> Result<Allocation> {
        self.allocator()
            .allocate(&AllocationCreateDesc {
                name: what,
                requirements,
                location,
                linear,
                allocation_scheme: AllocationScheme::GpuAllocatorManaged,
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

    /// Names `handle`, an object just created on this device, for validation messages and
    /// capture tools; nothing happens without `VK_EXT_debug_utils`.
    pub fn set_name<H: vk::Handle>(&self, handle: H, name: &str) {
        if let Some(names) = &self.names {
            names.set(handle, name);
        }
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        // Every resource holds an `Arc<Device>`, so none is alive now. On a host's device
        // the host synchronizes its queue, and every isocast resource waited for its work.
        if self.owned.is_some() {
            // SAFETY: the device is valid; no submitted work may use memory freed below.
            if let Err(e) = unsafe { self.raw.device_wait_idle() } {
                log::error!("waiting for the device: {e}");
            }
        }
        // SAFETY: dropped exactly once, here, before the device it allocates from.
        unsafe { ManuallyDrop::drop(&mut self.allocator) };
        // Destroys isocast's own device, then releases its instance.
        drop(self.owned.take());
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

impl Context {
    /// Creates a context from the environment's options (see [`ContextOptions::from_env`]).
    pub fn from_env() -> Result<Self> {
        Self::new(&ContextOptions::from_env())
    }

    /// Creates an instance, picks a device and makes a logical device on its first
    /// compute queue family, with a memory allocator.
    pub fn new(options: &ContextOptions) -> Result<Self> {
        let instance = Arc::new(Instance::new(options.validation)?);
        let (physicals, infos) = adapter::enumerate(&instance.raw)?;
        let index = adapter::pick(&infos, options.device.as_deref())?;
        let physical = physicals[index];
        let info = infos[index].clone();
        let (queue_family, family) =
            adapter::compute_family(&instance.raw, physical).ok_or_else(|| {
                Error::MissingFeature {
                    device: info.name.clone(),
                    what: "a compute queue".into(),
                }
            })?;
        let info = DeviceInfo {
            timestamp_valid_bits: family.timestamp_valid_bits,
            ..info
        };
        let priorities = [1.0f32];
        let queue_infos = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        // Bricked volumes read their bricks through buffer device addresses.
        let device_addresses = info.buffer_device_address;
        // Timeline semaphores (required of every Vulkan 1.2 device) guard recorded frames.
        let mut features12 = vk::PhysicalDeviceVulkan12Features::default()
            .buffer_device_address(device_addresses)
            .timeline_semaphore(true);
        let device_create = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_infos)
            .push_next(&mut features12);
        // SAFETY: the create info is valid and `physical` belongs to this instance.
        let raw = unsafe { instance.raw.create_device(physical, &device_create, None) }
            .context(|| format!("creating a logical device on {}", info.name))?;
        // From here on a failure drops `owned`, which destroys the device.
        let owned = OwnedDevice {
            raw: raw.clone(),
            _instance: instance.clone(),
        };
        // SAFETY: queue 0 of this family was requested above.
        let queue = unsafe { raw.get_device_queue(queue_family, 0) };
        let allocator = make_allocator(&instance.raw, &raw, physical, device_addresses)?;
        let names = instance
            .debug_utils
            .then(|| ObjectNames::new(&instance.raw, &raw));
        log::info!("using {}", info.describe());
        let device = Device {
            raw,
            instance: instance.raw.clone(),
            physical,
            queue_family,
            queue: Mutex::new(queue),
            info,
            allocator: ManuallyDrop::new(Mutex::new(allocator)),
            names,
            report: instance.report().cloned(),
            owned: Some(owned),
            device_addresses,
            _entry: instance.entry.clone(),
        };
        device.set_name(queue, "isocast compute queue");
        Ok(Self {
            device: Arc::new(device),
        })
    }

    /// A context on the host application's own instance, device and queue. isocast
    /// never destroys them; it creates (and destroys) only its own objects on them.
    ///
    /// Requirements: the physical device supports Vulkan 1.2 and the device was created
    /// with API version ≥ 1.2 from `instance`; `queue_family` supports compute and
    /// `queue_index` was requested in it. No extension or feature beyond core is needed;
    /// `features` says which optional ones the host enabled, which isocast may then use
    /// (`bufferDeviceAddress`: bricked volumes). Timestamps are used when the family has
    /// `timestampValidBits > 0`. isocast names no objects on a host's device and counts no
    /// validation messages: the host's own messenger hears them. Fails with
    /// [`Error::MissingFeature`] when `physical` is not one of `instance`'s physical
    /// devices, or the queue does not exist or lacks compute.
    ///
    /// # Safety
    /// - The handles are valid and belong together, and outlive the returned context and
    ///   everything made from it.
    /// - Every feature claimed in `features` was enabled when `device` was created.
    /// - While isocast submits to the queue, no other thread does: Vulkan requires queue
    ///   access to be externally synchronized. The calls that submit to it (and block until
    ///   that submission completes) are `Renderer::new`, `set_volume*`, `render`, `pick`,
    ///   `finish_distance_builds`, and `record*` when deferred distance builds are off;
    ///   `DepthCompositor::new` submits nothing. Work the host records with
    ///   `Renderer::record` is submitted by the host.
    pub unsafe fn from_raw(handles: HostHandles, features: HostFeatures) -> Result<Self> {
        let HostHandles {
            entry,
            instance,
            physical,
            device,
            queue_family,
            queue_index,
        } = handles;
        let (physicals, _) = adapter::enumerate(&instance)?;
        let index = physicals
            .iter()
            .position(|&p| p == physical)
            .ok_or_else(|| Error::MissingFeature {
                device: format!("{physical:?}"),
                what: format!(
                    "membership of the instance's {} physical device(s): the host's physical device is not one of them",
                    physicals.len()
                ),
            })?;
        let info = adapter::describe(&instance, physical, index);
        info.check_version()?;
        let families = adapter::queue_families(&instance, physical);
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
        if !features.timeline_semaphore {
            return Err(Error::MissingFeature {
                device: info.name.clone(),
                what: "timelineSemaphore enabled (VkPhysicalDeviceVulkan12Features, required of every Vulkan 1.2 device; say so with HostFeatures::timeline_semaphore): the frames isocast records are guarded by one".into(),
            });
        }
        let info = DeviceInfo {
            timestamp_valid_bits: family.timestamp_valid_bits,
            ..info
        };
        // SAFETY: the queue was requested at device creation (caller's contract).
        let queue = unsafe { device.get_device_queue(queue_family, queue_index) };
        let device_addresses = features.buffer_device_address;
        let allocator = make_allocator(&instance, &device, physical, device_addresses)?;
        Ok(Self {
            device: Arc::new(Device {
                raw: device,
                instance,
                physical,
                queue_family,
                queue: Mutex::new(queue),
                info,
                allocator: ManuallyDrop::new(Mutex::new(allocator)),
                names: None,
                report: None,
                owned: None,
                device_addresses,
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

/// The host application's Vulkan handles a [`Context::from_raw`] runs on.
#[derive(Clone)]
pub struct HostHandles {
    /// The loader the host's instance came from.
    pub entry: ash::Entry,
    /// The host's instance.
    pub instance: ash::Instance,
    /// The physical device `device` was created on (one of `instance`'s).
    pub physical: vk::PhysicalDevice,
    /// The host's device.
    pub device: ash::Device,
    /// The queue family isocast records and submits for (with compute).
    pub queue_family: u32,
    /// The queue in that family isocast submits its own work to.
    pub queue_index: u32,
}

/// Optional device features a host enabled on its own device (`Context::from_raw`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub struct HostFeatures {
    /// `VkPhysicalDeviceVulkan12Features::bufferDeviceAddress` is enabled: bricked
    /// volumes can be rendered.
    pub buffer_device_address: bool,
    /// `VkPhysicalDeviceVulkan12Features::timelineSemaphore` is enabled. Required: the
    /// frames [`Renderer::record`](crate::render::Renderer::record) records signal a
    /// timeline semaphore ([`FrameTicket`](crate::render::FrameTicket)).
    pub timeline_semaphore: bool,
}

impl HostFeatures {
    /// These features with `bufferDeviceAddress` set as given.
    pub fn buffer_device_address(self, enabled: bool) -> Self {
        Self {
            buffer_device_address: enabled,
            ..self
        }
    }

    /// These features with `timelineSemaphore` set as given.
    pub fn timeline_semaphore(self, enabled: bool) -> Self {
        Self {
            timeline_semaphore: enabled,
            ..self
        }
    }
}

/// The gpu-allocator for a device (isocast's own memory, also on a host's device).
fn make_allocator(
    instance: &ash::Instance,
    device: &ash::Device,
    physical: vk::PhysicalDevice,
    buffer_device_address: bool,
) -> Result<Allocator> {
    Allocator::new(&AllocatorCreateDesc {
        instance: instance.clone(),
        device: device.clone(),
        physical_device: physical,
        debug_settings: Default::default(),
        buffer_device_address,
        allocation_sizes: Default::default(),
    })
    .map_err(|source| Error::Allocation {
        context: "creating the memory allocator".into(),
        source,
    })
}
