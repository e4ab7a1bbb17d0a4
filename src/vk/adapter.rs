//! Physical devices: what isocast needs to know about one ([`DeviceInfo`]), listing them,
//! and picking one (by index, by name, or the most capable kind).
//!
//! It creates no logical device (that is device.rs).

use ash::vk;

use super::conv::{type_name, type_rank, version_string};
use super::instance::{Instance, API_VERSION};
use crate::error::{Error, Result, VkContext};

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
    /// Most texels one texel-buffer view may have (`maxTexelBufferElements`).
    pub max_texel_buffer_elements: u32,
    /// Size of the largest device-local memory heap, in bytes (0 if none).
    pub device_local_heap_bytes: u64,
    /// Largest single memory allocation, in bytes (`maxMemoryAllocationSize`).
    pub max_memory_allocation_size: u64,
    /// Whether the device can give shaders buffer device addresses (Vulkan 1.2's
    /// `bufferDeviceAddress`): bricked volumes are read through them.
    pub buffer_device_address: bool,
    /// Whether the largest device-local heap can be mapped by the host (a memory type
    /// device-local, host-visible and coherent on it: lavapipe, integrated GPUs, full
    /// resizable BAR); bricks are then written in place, without staging copies.
    pub host_visible_device_memory: bool,
    /// Bytes a volume may keep on the device (`memory_budget`).
    pub memory_budget_bytes: u64,
    /// Where `memory_budget_bytes` comes from, for messages.
    pub memory_budget_source: &'static str,
}

/// The device memory isocast may fill: the largest device-local heap's budget under
/// VK_EXT_memory_budget where the device has it (`budget`), else the heap's size. A CPU
/// device's memory is the host's (lavapipe 22.3 advertises a fixed 2 GiB heap, which it
/// does not enforce), so there the host's available memory counts when it is larger.
pub fn memory_budget(
    device_type: vk::PhysicalDeviceType,
    heap_bytes: u64,
    budget: Option<u64>,
    host_available: Option<u64>,
) -> (u64, &'static str) {
    if let Some(b) = budget.filter(|&b| b > 0) {
        return (b, "VK_EXT_memory_budget");
    }
    match host_available {
        Some(host) if device_type == vk::PhysicalDeviceType::CPU && host > heap_bytes => {
            (host, "the host's available memory (a CPU device)")
        }
        _ => (heap_bytes, "the device-local heap's size"),
    }
}

/// MemAvailable from /proc/meminfo, in bytes (Linux).
fn host_available_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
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

    /// An error unless the device supports the Vulkan version isocast needs.
    pub(crate) fn check_version(&self) -> Result<()> {
        if self.api_version >= API_VERSION {
            return Ok(());
        }
        Err(Error::NoDevice(format!(
            "{} supports only Vulkan {}; isocast needs {}",
            self.name,
            version_string(self.api_version),
            version_string(API_VERSION)
        )))
    }
}

/// Lists the Vulkan devices on this machine.
pub fn list_devices() -> Result<Vec<DeviceInfo>> {
    let instance = Instance::new(false)?;
    Ok(enumerate(&instance.raw)?.1)
}

/// The instance's physical devices and what isocast knows of each, in loader order.
pub(crate) fn enumerate(
    instance: &ash::Instance,
) -> Result<(Vec<vk::PhysicalDevice>, Vec<DeviceInfo>)> {
    // SAFETY: the instance is valid (the caller holds it).
    let physicals = unsafe { instance.enumerate_physical_devices() }
        .context(|| "enumerating physical devices".into())?;
    let infos = physicals
        .iter()
        .enumerate()
        .map(|(i, &pd)| describe(instance, pd, i))
        .collect();
    Ok((physicals, infos))
}

/// What isocast needs to know about `pd`, the `index`-th device of `instance`.
pub(crate) fn describe(
    instance: &ash::Instance,
    pd: vk::PhysicalDevice,
    index: usize,
) -> DeviceInfo {
    let mut driver = vk::PhysicalDeviceDriverProperties::default();
    let mut maintenance3 = vk::PhysicalDeviceMaintenance3Properties::default();
    let mut props2 = vk::PhysicalDeviceProperties2::default()
        .push_next(&mut driver)
        .push_next(&mut maintenance3);
    // SAFETY: `pd` came from this instance; the chain holds structs core in Vulkan 1.2.
    unsafe { instance.get_physical_device_properties2(pd, &mut props2) };
    let props = props2.properties;
    let max_memory_allocation_size = maintenance3.max_memory_allocation_size;
    let mut features12 = vk::PhysicalDeviceVulkan12Features::default();
    let mut features2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut features12);
    // SAFETY: as above.
    unsafe { instance.get_physical_device_features2(pd, &mut features2) };
    let buffer_device_address = features12.buffer_device_address == vk::TRUE;
    let text = |s: std::result::Result<&std::ffi::CStr, _>| {
        s.map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let driver_name = format!(
        "{} {}",
        text(driver.driver_name_as_c_str()),
        text(driver.driver_info_as_c_str())
    )
    .trim()
    .to_string();
    let timestamp_valid_bits =
        compute_family(instance, pd).map_or(0, |(_, f)| f.timestamp_valid_bits);
    // SAFETY: `pd` came from this instance.
    let memory = unsafe { instance.get_physical_device_memory_properties(pd) };
    let local_heaps = || {
        (0..memory.memory_heap_count as usize).filter(|&i| {
            memory.memory_heaps[i]
                .flags
                .contains(vk::MemoryHeapFlags::DEVICE_LOCAL)
        })
    };
    let largest_heap = local_heaps().max_by_key(|&i| memory.memory_heaps[i].size);
    let device_local_heap_bytes = largest_heap.map_or(0, |i| memory.memory_heaps[i].size);
    let mappable = vk::MemoryPropertyFlags::DEVICE_LOCAL
        | vk::MemoryPropertyFlags::HOST_VISIBLE
        | vk::MemoryPropertyFlags::HOST_COHERENT;
    let host_visible_device_memory = memory.memory_types[..memory.memory_type_count as usize]
        .iter()
        .any(|t| {
            Some(t.heap_index as usize) == largest_heap && t.property_flags.contains(mappable)
        });
    let budget = largest_heap
        .filter(|_| has_extension(instance, pd, ash::ext::memory_budget::NAME))
        .map(|heap| {
            let mut budget = vk::PhysicalDeviceMemoryBudgetPropertiesEXT::default();
            let mut memory2 = vk::PhysicalDeviceMemoryProperties2::default().push_next(&mut budget);
            // SAFETY: `pd` came from this instance and supports VK_EXT_memory_budget, whose
            // struct may then extend the (core 1.1) query.
            unsafe { instance.get_physical_device_memory_properties2(pd, &mut memory2) };
            budget.heap_budget[heap]
        });
    let (memory_budget_bytes, memory_budget_source) = memory_budget(
        props.device_type,
        device_local_heap_bytes,
        budget,
        host_available_bytes(),
    );
    let limits = props.limits;
    DeviceInfo {
        index,
        name: text(props.device_name_as_c_str()),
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
        max_texel_buffer_elements: limits.max_texel_buffer_elements,
        device_local_heap_bytes,
        max_memory_allocation_size,
        buffer_device_address,
        memory_budget_bytes,
        memory_budget_source,
        host_visible_device_memory,
    }
}

/// Whether `pd` offers the device extension `name`.
fn has_extension(instance: &ash::Instance, pd: vk::PhysicalDevice, name: &std::ffi::CStr) -> bool {
    // SAFETY: `pd` came from this instance.
    let extensions = unsafe { instance.enumerate_device_extension_properties(pd) };
    extensions.is_ok_and(|list| {
        list.iter()
            .any(|e| e.extension_name_as_c_str().is_ok_and(|n| n == name))
    })
}

/// The queue families of `pd`.
pub(crate) fn queue_families(
    instance: &ash::Instance,
    pd: vk::PhysicalDevice,
) -> Vec<vk::QueueFamilyProperties> {
    // SAFETY: `pd` came from this instance (the caller's contract).
    unsafe { instance.get_physical_device_queue_family_properties(pd) }
}

/// The first queue family of `pd` that supports compute, with its index.
pub(crate) fn compute_family(
    instance: &ash::Instance,
    pd: vk::PhysicalDevice,
) -> Option<(u32, vk::QueueFamilyProperties)> {
    queue_families(instance, pd)
        .into_iter()
        .enumerate()
        .find(|(_, f)| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
        .map(|(i, f)| (i as u32, f))
}

/// The index of the device to use: `wanted` (an index or a case-insensitive substring of
/// the name) or else the most capable kind that supports Vulkan 1.2.
pub(crate) fn pick(infos: &[DeviceInfo], wanted: Option<&str>) -> Result<usize> {
    if infos.is_empty() {
        return Err(Error::NoDevice(
            "the loader found no Vulkan device; for the CPU driver `apt-get install mesa-vulkan-drivers`".into(),
        ));
    }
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
        let found = found.ok_or_else(|| {
            let names: Vec<String> = infos
                .iter()
                .map(|d| format!("{}: {}", d.index, d.name))
                .collect();
            Error::NoDevice(format!(
                "ISOCAST_DEVICE={wanted} matches none of [{}]",
                names.join(", ")
            ))
        })?;
        found.check_version()?;
        return Ok(found.index);
    }
    infos
        .iter()
        .filter(|d| d.check_version().is_ok())
        .max_by_key(|d| (type_rank(d.device_type), std::cmp::Reverse(d.index)))
        .map(|d| d.index)
        .ok_or_else(|| Error::NoDevice("no device supports Vulkan 1.2".into()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_budget_is_the_extension_s_then_a_cpu_device_s_host_memory_then_the_heap() {
        let (cpu, gpu) = (
            vk::PhysicalDeviceType::CPU,
            vk::PhysicalDeviceType::DISCRETE_GPU,
        );
        assert_eq!(
            memory_budget(gpu, 8 << 30, Some(6 << 30), Some(20 << 30)).0,
            6 << 30
        );
        assert_eq!(memory_budget(gpu, 8 << 30, None, Some(20 << 30)).0, 8 << 30);
        assert_eq!(
            memory_budget(cpu, 2 << 30, None, Some(20 << 30)).0,
            20 << 30
        );
        assert_eq!(memory_budget(cpu, 2 << 30, None, Some(1 << 30)).0, 2 << 30);
        assert_eq!(memory_budget(cpu, 2 << 30, None, None).0, 2 << 30);
    }

    fn info(index: usize, name: &str, device_type: vk::PhysicalDeviceType) -> DeviceInfo {
        DeviceInfo {
            index,
            name: name.into(),
            device_type,
            driver: String::new(),
            api_version: vk::API_VERSION_1_3,
            timestamp_period_ns: 1.0,
            timestamp_valid_bits: 64,
            sub_texel_precision_bits: 8,
            max_image_dimension_2d: 4096,
            max_image_dimension_3d: 2048,
            max_compute_work_group_count: [65535; 3],
            max_storage_buffer_range: 1 << 27,
            max_texel_buffer_elements: 1 << 27,
            device_local_heap_bytes: 1 << 30,
            max_memory_allocation_size: 1 << 31,
            buffer_device_address: true,
            memory_budget_bytes: 1 << 30,
            host_visible_device_memory: false,
            memory_budget_source: "the device-local heap's size",
        }
    }

    #[test]
    fn picks_discrete_over_cpu_and_honours_names() {
        let infos = [
            info(0, "llvmpipe", vk::PhysicalDeviceType::CPU),
            info(1, "Big GPU", vk::PhysicalDeviceType::DISCRETE_GPU),
        ];
        assert_eq!(pick(&infos, None).unwrap(), 1);
        assert_eq!(pick(&infos, Some("LLVM")).unwrap(), 0);
        assert_eq!(pick(&infos, Some("0")).unwrap(), 0);
        assert!(pick(&infos, Some("nothing")).is_err());
        assert!(pick(&[], None).is_err());
    }

    #[test]
    fn old_devices_are_refused() {
        let mut old = info(0, "old", vk::PhysicalDeviceType::DISCRETE_GPU);
        old.api_version = vk::API_VERSION_1_1;
        assert!(pick(&[old.clone()], Some("old")).is_err());
        assert!(pick(&[old], None).is_err());
    }
}
