//! 3D volume images (sampled, hardware trilinear), 2D storage images for the output,
//! the linear clamp-to-edge sampler, and the layout transitions between them.

use std::sync::Arc;
use std::time::Duration;

use ash::vk;
use gpu_allocator::vulkan::Allocation;
use gpu_allocator::MemoryLocation;

use super::barrier;
use super::buffer::Buffer;
use super::commands::Commands;
use super::device::Device;
use crate::error::{Error, Result, VkContext};

/// Upper bound of the staging buffer used to stream a volume to the GPU.
pub const STAGING_BYTES: u64 = 64 << 20;

fn color_range() -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange::default()
        .aspect_mask(vk::ImageAspectFlags::COLOR)
        .level_count(1)
        .layer_count(1)
}

/// The colour layer of mip 0, as buffer copies name it.
fn color_layers() -> vk::ImageSubresourceLayers {
    vk::ImageSubresourceLayers::default()
        .aspect_mask(vk::ImageAspectFlags::COLOR)
        .layer_count(1)
}

/// An image, its memory and its view.
struct ImageCore {
    device: Arc<Device>,
    raw: vk::Image,
    view: vk::ImageView,
    allocation: Option<Allocation>,
}

impl ImageCore {
    fn new(
        device: &Arc<Device>,
        name: &str,
        info: &vk::ImageCreateInfo,
        view_type: vk::ImageViewType,
    ) -> Result<Self> {
        // SAFETY: valid create info; destroyed in Drop.
        let raw = unsafe { device.raw.create_image(info, None) }
            .context(|| format!("creating image {name}"))?;
        device.set_name(raw, name);
        let mut core = Self {
            device: device.clone(),
            raw,
            view: vk::ImageView::null(),
            allocation: None,
        };
        // SAFETY: `raw` is an image of this device.
        let requirements = unsafe { device.raw.get_image_memory_requirements(raw) };
        let allocation = device.allocate(
            &format!("image {name}"),
            requirements,
            MemoryLocation::GpuOnly,
            false,
        )?;
        // SAFETY: the allocation meets the image's requirements and the image is unbound.
        unsafe {
            device
                .raw
                .bind_image_memory(raw, allocation.memory(), allocation.offset())
        }
        .context(|| format!("binding memory of image {name}"))?;
        core.allocation = Some(allocation);
        let view_info = vk::ImageViewCreateInfo::default()
            .image(raw)
            .view_type(view_type)
            .format(info.format)
            .subresource_range(color_range());
        // SAFETY: the image is bound to memory and the view matches its type and format.
        core.view = unsafe { device.raw.create_image_view(&view_info, None) }
            .context(|| format!("creating a view of image {name}"))?;
        device.set_name(core.view, &format!("{name} view"));
        Ok(core)
    }
}

impl Drop for ImageCore {
    fn drop(&mut self) {
        // SAFETY: owners wait for GPU work before dropping; view before image, memory last.
        unsafe {
            if self.view != vk::ImageView::null() {
                self.device.raw.destroy_image_view(self.view, None);
            }
        }
        // SAFETY: as above.
        unsafe { self.device.raw.destroy_image(self.raw, None) };
        if let Some(allocation) = self.allocation.take() {
            if let Err(e) = self.device.allocator().free(allocation) {
                log::error!("freeing image memory: {e}");
            }
        }
    }
}

fn check_format(
    device: &Device,
    format: vk::Format,
    needed: vk::FormatFeatureFlags,
    what: &str,
) -> Result<()> {
    // SAFETY: `physical` belongs to this instance.
    let props = unsafe {
        device
            .instance
            .get_physical_device_format_properties(device.physical, format)
    };
    if !props.optimal_tiling_features.contains(needed) {
        return Err(Error::MissingFeature {
            device: device.info.name.clone(),
            what: format!("{what} for {format:?} ({needed:?})"),
        });
    }
    Ok(())
}

/// A sampled 3D image holding a volume.
pub struct Image3d {
    core: ImageCore,
    pub(crate) extent: [u32; 3],
}

impl Image3d {
    pub(crate) fn new(
        device: &Arc<Device>,
        name: &str,
        extent: [u32; 3],
        format: vk::Format,
    ) -> Result<Self> {
        let limit = device.info.max_image_dimension_3d;
        for (axis, &n) in ["x", "y", "z"].iter().zip(&extent) {
            if n > limit {
                return Err(Error::OverLimit {
                    what: format!("volume size along {axis}"),
                    value: n.into(),
                    limit: limit.into(),
                });
            }
        }
        check_format(
            device,
            format,
            vk::FormatFeatureFlags::SAMPLED_IMAGE
                | vk::FormatFeatureFlags::SAMPLED_IMAGE_FILTER_LINEAR
                | vk::FormatFeatureFlags::TRANSFER_DST,
            "linear filtering",
        )?;
        let info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_3D)
            .format(format)
            .extent(vk::Extent3D {
                width: extent[0],
                height: extent[1],
                depth: extent[2],
            })
            .mip_levels(1)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .tiling(vk::ImageTiling::OPTIMAL)
            .usage(vk::ImageUsageFlags::SAMPLED | vk::ImageUsageFlags::TRANSFER_DST)
            .initial_layout(vk::ImageLayout::UNDEFINED);
        Ok(Self {
            core: ImageCore::new(device, name, &info, vk::ImageViewType::TYPE_3D)?,
            extent,
        })
    }

    pub(crate) fn view(&self) -> vk::ImageView {
        self.core.view
    }

    /// Streams the volume through a staging buffer of at most [`STAGING_BYTES`]
    /// (or one z-slice, if larger): `fill(z0, z1, bytes)` writes slices z0..z1 in the
    /// image's texel format. Leaves the image in `SHADER_READ_ONLY_OPTIMAL`.
    pub(crate) fn upload(
        &self,
        commands: &mut Commands,
        texel_bytes: u64,
        timeout: Duration,
        mut fill: impl FnMut(u32, u32, &mut [u8]) -> Result<()>,
    ) -> Result<()> {
        let device = &self.core.device;
        let [nx, ny, nz] = self.extent;
        let slice_bytes = u64::from(nx) * u64::from(ny) * texel_bytes;
        let slices_per_chunk = (STAGING_BYTES / slice_bytes).clamp(1, u64::from(nz)) as u32;
        let mut staging = Buffer::new(
            device,
            "volume staging",
            slice_bytes * u64::from(slices_per_chunk),
            vk::BufferUsageFlags::TRANSFER_SRC,
            MemoryLocation::CpuToGpu,
        )?;
        let mut z0 = 0;
        while z0 < nz {
            let z1 = (z0 + slices_per_chunk).min(nz);
            let bytes = (slice_bytes * u64::from(z1 - z0)) as usize;
            fill(z0, z1, &mut staging.mapped_mut()[..bytes])?;
            let cmd = commands.begin()?;
            // The first chunk discards the old contents; later ones keep the layout.
            let layouts = if z0 == 0 {
                barrier::DISCARD_TO_TRANSFER_DST
            } else {
                barrier::TRANSFER_DST
            };
            barrier::image(
                device,
                cmd,
                self.core.raw,
                layouts,
                barrier::TRANSFER_WRITE,
                barrier::TRANSFER_WRITE,
            );
            self.record_slices(cmd, &staging, z0..z1);
            if z1 == nz {
                self.record_ready_for_compute(cmd);
            }
            // The staging memory is rewritten next round, so each chunk completes first.
            commands.submit_and_wait(timeout)?;
            z0 = z1;
        }
        Ok(())
    }

    /// Records the copy of all of `staging` (the whole image's texels, tightly packed) into
    /// the image, its old contents discarded, ordered after earlier compute-shader reads of
    /// it and before later ones; leaves it in `SHADER_READ_ONLY_OPTIMAL`.
    pub(crate) fn record_fill(&self, cmd: vk::CommandBuffer, staging: &Buffer) {
        barrier::image(
            &self.core.device,
            cmd,
            self.core.raw,
            barrier::DISCARD_TO_TRANSFER_DST,
            barrier::COMPUTE_READ,
            barrier::TRANSFER_WRITE,
        );
        self.record_slices(cmd, staging, 0..self.extent[2]);
        self.record_ready_for_compute(cmd);
    }

    /// Records the copy of z-slices `slices` from the start of `staging` (tightly packed)
    /// into the image, which is in `TRANSFER_DST_OPTIMAL` when it executes.
    fn record_slices(
        &self,
        cmd: vk::CommandBuffer,
        staging: &Buffer,
        slices: std::ops::Range<u32>,
    ) {
        let [nx, ny, _] = self.extent;
        let region = vk::BufferImageCopy::default()
            .image_subresource(color_layers())
            .image_offset(vk::Offset3D {
                x: 0,
                y: 0,
                z: slices.start as i32,
            })
            .image_extent(vk::Extent3D {
                width: nx,
                height: ny,
                depth: slices.end - slices.start,
            });
        // SAFETY: the caller's staging buffer holds the slices' texels tightly packed and
        // the image is in TRANSFER_DST_OPTIMAL (both by this function's contract).
        unsafe {
            self.core.device.raw.cmd_copy_buffer_to_image(
                cmd,
                staging.raw,
                self.core.raw,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &[region],
            )
        };
    }

    /// Records the transition of a filled image to `SHADER_READ_ONLY_OPTIMAL`, its writes
    /// made visible to compute-shader reads.
    fn record_ready_for_compute(&self, cmd: vk::CommandBuffer) {
        barrier::image(
            &self.core.device,
            cmd,
            self.core.raw,
            barrier::TRANSFER_DST_TO_SHADER_READ,
            barrier::TRANSFER_WRITE,
            barrier::COMPUTE_READ,
        );
    }
}

/// A 2D storage image the kernel writes (colour or depth), kept in `GENERAL` layout.
pub struct Image2d {
    core: ImageCore,
    pub(crate) width: u32,
    pub(crate) height: u32,
}

impl Image2d {
    pub(crate) fn new_storage(
        device: &Arc<Device>,
        name: &str,
        width: u32,
        height: u32,
        format: vk::Format,
    ) -> Result<Self> {
        let limit = device.info.max_image_dimension_2d;
        for (what, n) in [("image width", width), ("image height", height)] {
            if n > limit {
                return Err(Error::OverLimit {
                    what: what.into(),
                    value: n.into(),
                    limit: limit.into(),
                });
            }
        }
        check_format(
            device,
            format,
            vk::FormatFeatureFlags::STORAGE_IMAGE | vk::FormatFeatureFlags::TRANSFER_SRC,
            "storage image writes",
        )?;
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
            )
            .initial_layout(vk::ImageLayout::UNDEFINED);
        Ok(Self {
            core: ImageCore::new(device, name, &info, vk::ImageViewType::TYPE_2D)?,
            width,
            height,
        })
    }

    pub(crate) fn raw(&self) -> vk::Image {
        self.core.raw
    }

    pub(crate) fn view(&self) -> vk::ImageView {
        self.core.view
    }

    /// Records a clear of the whole image (in `GENERAL` layout) to `value`.
    pub(crate) fn record_clear(&self, cmd: vk::CommandBuffer, value: [f32; 4]) {
        let clear = vk::ClearColorValue { float32: value };
        // SAFETY: `cmd` is recording, the image has TRANSFER_DST usage and is in GENERAL layout.
        unsafe {
            self.core.device.raw.cmd_clear_color_image(
                cmd,
                self.core.raw,
                vk::ImageLayout::GENERAL,
                &clear,
                &[color_range()],
            )
        };
    }

    /// Records a copy of the whole image (in `TRANSFER_SRC_OPTIMAL` layout) into `buffer`.
    pub(crate) fn record_copy_to(&self, cmd: vk::CommandBuffer, buffer: &Buffer) {
        let region = vk::BufferImageCopy::default()
            .image_subresource(color_layers())
            .image_extent(vk::Extent3D {
                width: self.width,
                height: self.height,
                depth: 1,
            });
        // SAFETY: `cmd` is recording, the buffer is large enough for the tightly packed image,
        // and the image is in TRANSFER_SRC_OPTIMAL layout.
        unsafe {
            self.core.device.raw.cmd_copy_image_to_buffer(
                cmd,
                self.core.raw,
                vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                buffer.raw,
                &[region],
            )
        };
    }
}

/// A linear, clamp-to-edge sampler with normalized coordinates and no mipmaps.
pub struct Sampler {
    device: Arc<Device>,
    pub(crate) raw: vk::Sampler,
}

impl Sampler {
    /// The linear clamp-to-edge sampler, named "linear clamp sampler".
    pub(crate) fn linear_clamp(device: &Arc<Device>) -> Result<Self> {
        Self::linear_clamp_named(device, "linear clamp sampler")
    }

    /// The linear clamp-to-edge sampler, named `name`.
    pub(crate) fn linear_clamp_named(device: &Arc<Device>, name: &str) -> Result<Self> {
        Self::clamp_to_edge(device, name, vk::Filter::LINEAR)
    }

    /// A clamp-to-edge sampler filtering with `filter`, no mipmaps, named `name`.
    fn clamp_to_edge(device: &Arc<Device>, name: &str, filter: vk::Filter) -> Result<Self> {
        let info = vk::SamplerCreateInfo::default()
            .mag_filter(filter)
            .min_filter(filter)
            .mipmap_mode(vk::SamplerMipmapMode::NEAREST)
            .address_mode_u(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_v(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .address_mode_w(vk::SamplerAddressMode::CLAMP_TO_EDGE)
            .max_lod(0.0);
        // SAFETY: valid create info; destroyed in Drop.
        let raw = unsafe { device.raw.create_sampler(&info, None) }
            .context(|| format!("creating sampler {name}"))?;
        device.set_name(raw, name);
        Ok(Self {
            device: device.clone(),
            raw,
        })
    }
}

impl Sampler {
    /// A nearest, clamp-to-edge sampler named `name` (for `texelFetch` of formats that
    /// need not support linear filtering, such as depth).
    pub(crate) fn nearest_clamp_named(device: &Arc<Device>, name: &str) -> Result<Self> {
        Self::clamp_to_edge(device, name, vk::Filter::NEAREST)
    }
}

impl Drop for Sampler {
    fn drop(&mut self) {
        // SAFETY: owners wait for GPU work before dropping.
        unsafe { self.device.raw.destroy_sampler(self.raw, None) };
    }
}
