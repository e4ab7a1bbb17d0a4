//! Pure mappings between Vulkan's enums and what isocast shows or asks for: names of
//! device types, versions as text, descriptor types of bindings, the ranking used to
//! pick a device. No Vulkan call is made here.

use ash::vk;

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

/// Preference among device types when none is asked for: discrete > integrated >
/// virtual > CPU > other.
pub(crate) fn type_rank(t: vk::PhysicalDeviceType) -> u32 {
    match t {
        vk::PhysicalDeviceType::DISCRETE_GPU => 4,
        vk::PhysicalDeviceType::INTEGRATED_GPU => 3,
        vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
        vk::PhysicalDeviceType::CPU => 1,
        _ => 0,
    }
}

/// A packed Vulkan version as `MAJOR.MINOR.PATCH`.
pub fn version_string(v: u32) -> String {
    format!(
        "{}.{}.{}",
        vk::api_version_major(v),
        vk::api_version_minor(v),
        vk::api_version_patch(v)
    )
}

/// The descriptor type of a buffer from its usage: uniform if it can be one, else storage.
pub(crate) fn buffer_descriptor_type(usage: vk::BufferUsageFlags) -> vk::DescriptorType {
    if usage.contains(vk::BufferUsageFlags::UNIFORM_BUFFER) {
        vk::DescriptorType::UNIFORM_BUFFER
    } else {
        vk::DescriptorType::STORAGE_BUFFER
    }
}

/// Whether a validation message of this severity counts (errors and warnings do;
/// info and verbose are only logged by the layer's own settings).
pub(crate) fn is_counted(severity: vk::DebugUtilsMessageSeverityFlagsEXT) -> bool {
    severity.intersects(
        vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
            | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn versions_read_as_major_minor_patch() {
        assert_eq!(
            version_string(vk::make_api_version(0, 1, 2, 197)),
            "1.2.197"
        );
    }

    #[test]
    fn discrete_ranks_above_cpu() {
        assert!(
            type_rank(vk::PhysicalDeviceType::DISCRETE_GPU)
                > type_rank(vk::PhysicalDeviceType::CPU)
        );
        assert_eq!(type_name(vk::PhysicalDeviceType::CPU), "CPU");
    }

    #[test]
    fn uniform_usage_binds_as_uniform() {
        let both = vk::BufferUsageFlags::UNIFORM_BUFFER | vk::BufferUsageFlags::TRANSFER_DST;
        assert_eq!(
            buffer_descriptor_type(both),
            vk::DescriptorType::UNIFORM_BUFFER
        );
        assert_eq!(
            buffer_descriptor_type(vk::BufferUsageFlags::STORAGE_BUFFER),
            vk::DescriptorType::STORAGE_BUFFER
        );
    }
}
