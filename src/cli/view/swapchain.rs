//! The window's swapchain: a UNORM colour format (so that isocast's 8-bit colours reach the
//! screen and the screenshot unchanged), the surface's current extent, one "rendering
//! finished" semaphore per image (a present may still wait on an image's semaphore when
//! the next frame in flight starts), recreated on resize or when out of date.

use anyhow::{bail, Context as _, Result};
use ash::vk;

use super::gpu::{HostDevice, HostInstance, Owned, Surface};

/// The swapchain, its images' views and per-image semaphores.
pub struct Swapchain {
    pub raw: vk::SwapchainKHR,
    pub format: vk::Format,
    pub extent: vk::Extent2D,
    pub images: Vec<vk::Image>,
    pub views: Vec<Owned<vk::ImageView>>,
    /// Signalled by the frame that drew image i, waited on by its present.
    pub rendered: Vec<Owned<vk::Semaphore>>,
    swapchain_fn: ash::khr::swapchain::Device,
}

/// The colour format every swapchain of this viewer uses on `surface`.
pub fn pick_format(
    instance: &HostInstance,
    device: &HostDevice,
    surface: &Surface,
) -> Result<vk::SurfaceFormatKHR> {
    // SAFETY: the surface and physical device belong to this instance.
    let formats = unsafe {
        instance
            .surface_fn
            .get_physical_device_surface_formats(device.physical, surface.raw)
    }?;
    formats
        .iter()
        .copied()
        .find(|f| {
            matches!(
                f.format,
                vk::Format::B8G8R8A8_UNORM | vk::Format::R8G8B8A8_UNORM
            )
        })
        .with_context(|| format!("the surface offers no 8-bit UNORM format ({formats:?})"))
}

impl Swapchain {
    /// A swapchain for `surface` at its current extent (`wanted` where the surface lets the
    /// application choose), replacing `old` if given. `None` while the window is minimised.
    pub fn new(
        instance: &HostInstance,
        device: &HostDevice,
        surface: &Surface,
        format: vk::SurfaceFormatKHR,
        wanted: vk::Extent2D,
        vsync: bool,
        old: Option<&Swapchain>,
    ) -> Result<Option<Self>> {
        let (physical, sfn) = (device.physical, &instance.surface_fn);
        // SAFETY: the surface and physical device belong to this instance.
        let caps = unsafe { sfn.get_physical_device_surface_capabilities(physical, surface.raw) }?;
        let extent = if caps.current_extent.width != u32::MAX {
            caps.current_extent
        } else {
            vk::Extent2D {
                width: wanted
                    .width
                    .clamp(caps.min_image_extent.width, caps.max_image_extent.width),
                height: wanted
                    .height
                    .clamp(caps.min_image_extent.height, caps.max_image_extent.height),
            }
        };
        if extent.width == 0 || extent.height == 0 {
            return Ok(None);
        }
        let usage = vk::ImageUsageFlags::COLOR_ATTACHMENT | vk::ImageUsageFlags::TRANSFER_SRC;
        if !caps.supported_usage_flags.contains(usage) {
            bail!("the surface's images cannot be both drawn to and copied from");
        }
        // SAFETY: as above.
        let modes =
            unsafe { sfn.get_physical_device_surface_present_modes(physical, surface.raw) }?;
        // Scripted runs do not wait for vertical blanks (FIFO is always there).
        let mode = [vk::PresentModeKHR::MAILBOX, vk::PresentModeKHR::IMMEDIATE]
            .into_iter()
            .find(|m| !vsync && modes.contains(m))
            .unwrap_or(vk::PresentModeKHR::FIFO);
        let mut count = caps.min_image_count + 1;
        if caps.max_image_count > 0 {
            count = count.min(caps.max_image_count);
        }
        let info = vk::SwapchainCreateInfoKHR::default()
            .surface(surface.raw)
            .min_image_count(count)
            .image_format(format.format)
            .image_color_space(format.color_space)
            .image_extent(extent)
            .image_array_layers(1)
            .image_usage(usage)
            .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
            .pre_transform(caps.current_transform)
            .composite_alpha(vk::CompositeAlphaFlagsKHR::OPAQUE)
            .present_mode(mode)
            .clipped(true)
            .old_swapchain(old.map_or(vk::SwapchainKHR::null(), |s| s.raw));
        let swapchain_fn = device.swapchain_fn.clone();
        // SAFETY: valid create info; `old` is retired by this call and destroyed by its owner.
        let raw = unsafe { swapchain_fn.create_swapchain(&info, None) }
            .context("creating the swapchain")?;
        let mut chain = Self {
            raw,
            format: format.format,
            extent,
            images: Vec::new(),
            views: Vec::new(),
            rendered: Vec::new(),
            swapchain_fn,
        };
        // SAFETY: the swapchain is valid.
        chain.images = unsafe { chain.swapchain_fn.get_swapchain_images(raw) }?;
        for &image in &chain.images {
            let view_info = vk::ImageViewCreateInfo::default()
                .image(image)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(format.format)
                .subresource_range(super::gpu::COLOR_RANGE);
            // SAFETY: the image belongs to the swapchain; destroyed by the owner.
            let view = unsafe { device.raw.create_image_view(&view_info, None) }?;
            chain.views.push(Owned::new(
                &device.raw,
                view,
                ash::Device::destroy_image_view,
            ));
            // SAFETY: valid create info; destroyed by the owner.
            let semaphore = unsafe {
                device
                    .raw
                    .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
            }?;
            chain.rendered.push(Owned::new(
                &device.raw,
                semaphore,
                ash::Device::destroy_semaphore,
            ));
        }
        Ok(Some(chain))
    }
}

impl Drop for Swapchain {
    fn drop(&mut self) {
        self.views.clear();
        // SAFETY: the device is idle when a swapchain is replaced or the viewer closes, so no
        // present or frame uses its images.
        unsafe { self.swapchain_fn.destroy_swapchain(self.raw, None) };
    }
}
