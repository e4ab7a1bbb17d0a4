//! What each frame in flight owns: its command buffer, fence and "image acquired"
//! semaphore (for the viewer's life), and its size-dependent images (recreated with the
//! swapchain): the depth attachment, isocast's colour and depth, the ray limit, isocast's
//! depth as host NDC depth, one framebuffer per swapchain image, and the composite's
//! descriptor set.

use std::time::Duration;

use anyhow::{Context as _, Result};
use ash::vk;

use super::gpu::{
    image_barrier, record_barrier, HostDevice, HostImage, Owned, COLOR_RANGE, DEPTH_RANGE,
};
use super::scene::{Scene, DEPTH_FORMAT};
use super::swapchain::Swapchain;
use crate::render::{Camera, RenderSettings};

/// Frames the viewer records ahead of the GPU (at most `isocast::render::RECORD_SLOTS`).
pub const FRAMES_IN_FLIGHT: usize = 2;
// A frame records once its slot's previous frame completed: at most FRAMES_IN_FLIGHT - 1
// earlier ones are pending, within what the renderer's record slots allow.
const _: () = assert!(FRAMES_IN_FLIGHT <= crate::render::RECORD_SLOTS);

/// What one frame draws.
pub struct FrameInput {
    pub camera: Camera,
    pub settings: RenderSettings,
    pub guides: bool,
    /// Copy this frame's image to the screenshot buffer.
    pub screenshot: bool,
}

/// What a drawn frame reports.
pub struct FrameOutput {
    /// GPU time of the ray cast of an earlier frame, now complete, with that frame's index
    /// among the frames this viewer recorded (from 0).
    pub gpu_time: Option<(Duration, u64)>,
}

/// One frame slot's synchronization and command buffer.
pub struct FrameSync {
    /// The frame's commands in three buffers: before the ray cast, the ray cast alone (so
    /// that its timestamps bracket it on lavapipe too, whose timestamps otherwise wait for
    /// the draws recorded before them), after it.
    pub cmds: [vk::CommandBuffer; 3],
    /// Signalled when the slot's last submission completed (created signalled).
    pub fence: Owned<vk::Fence>,
    pub acquired: Owned<vk::Semaphore>,
    /// The index among all `record` calls of the ray cast this slot last submitted.
    pub record: Option<u64>,
}

impl FrameSync {
    pub fn new(device: &HostDevice, pool: vk::CommandPool) -> Result<Vec<Self>> {
        let raw = &device.raw;
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(pool)
            .command_buffer_count(3 * FRAMES_IN_FLIGHT as u32);
        // SAFETY: the pool belongs to this device; the buffers are freed with the pool.
        let cmds = unsafe { raw.allocate_command_buffers(&alloc) }?;
        cmds.chunks_exact(3)
            .map(|cmds| {
                let signalled =
                    vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED);
                // SAFETY: valid create infos; destroyed by the owners.
                let fence = unsafe { raw.create_fence(&signalled, None) }?;
                let fence = Owned::new(raw, fence, ash::Device::destroy_fence);
                // SAFETY: as above.
                let semaphore =
                    unsafe { raw.create_semaphore(&vk::SemaphoreCreateInfo::default(), None) }?;
                Ok(Self {
                    cmds: [cmds[0], cmds[1], cmds[2]],
                    fence,
                    acquired: Owned::new(raw, semaphore, ash::Device::destroy_semaphore),
                    record: None,
                })
            })
            .collect()
    }
}

/// One frame slot's images at the swapchain's size.
pub struct FrameImages {
    /// Indexed by swapchain image.
    pub framebuffers: Vec<Owned<vk::Framebuffer>>,
    pub depth: HostImage,
    pub iso_color: HostImage,
    /// isocast's colour premultiplied by its opacity, before the background: what the
    /// composite pass blends over the host's pixel.
    pub iso_premultiplied: HostImage,
    pub iso_depth: HostImage,
    pub ray_limit: HostImage,
    pub iso_host_depth: HostImage,
    /// The host's colour as drawn before the ray cast (copied from the swapchain image),
    /// what isocast's premultiplied colour composites over.
    pub host_color: HostImage,
    pub composite_set: vk::DescriptorSet,
}

impl FrameImages {
    /// isocast's five storage images, for the frame's barriers.
    pub fn storage_images(&self) -> [vk::Image; 5] {
        [
            &self.iso_color,
            &self.iso_premultiplied,
            &self.iso_depth,
            &self.ray_limit,
            &self.iso_host_depth,
        ]
        .map(|i| i.image)
    }
}

impl FrameImages {
    /// Records `host_color` made readable by the composite, holding a copy of the
    /// swapchain image as drawn so far when `copy` (frames with transparent surfaces).
    /// The swapchain image is `COLOR_ATTACHMENT_OPTIMAL` before and after.
    pub fn record_host_color(
        &self,
        d: &ash::Device,
        cmd: vk::CommandBuffer,
        swap_image: vk::Image,
        extent: vk::Extent2D,
        copy: bool,
    ) {
        use vk::AccessFlags as A;
        use vk::ImageLayout as L;
        use vk::PipelineStageFlags as S;
        let host_color = self.host_color.image;
        if !copy {
            // Bound to the composite, never read: only its layout matters.
            record_barrier(
                d,
                cmd,
                (S::FRAGMENT_SHADER, S::FRAGMENT_SHADER),
                &[image_barrier(
                    host_color,
                    COLOR_RANGE,
                    (L::UNDEFINED, L::GENERAL),
                    (A::empty(), A::SHADER_READ),
                )],
                &[],
            );
            return;
        }
        record_barrier(
            d,
            cmd,
            (S::COLOR_ATTACHMENT_OUTPUT | S::FRAGMENT_SHADER, S::TRANSFER),
            &[
                image_barrier(
                    swap_image,
                    COLOR_RANGE,
                    (L::COLOR_ATTACHMENT_OPTIMAL, L::TRANSFER_SRC_OPTIMAL),
                    (A::COLOR_ATTACHMENT_WRITE, A::TRANSFER_READ),
                ),
                image_barrier(
                    host_color,
                    COLOR_RANGE,
                    (L::UNDEFINED, L::TRANSFER_DST_OPTIMAL),
                    (A::empty(), A::TRANSFER_WRITE),
                ),
            ],
            &[],
        );
        let layers = vk::ImageSubresourceLayers::default()
            .aspect_mask(vk::ImageAspectFlags::COLOR)
            .layer_count(1);
        let whole = vk::ImageCopy::default()
            .src_subresource(layers)
            .dst_subresource(layers)
            .extent(extent.into());
        // SAFETY: both images are this device's, of size-compatible 32-bit formats, in the
        // layouts named, with TRANSFER_SRC / TRANSFER_DST usage; the region is both whole.
        unsafe {
            d.cmd_copy_image(
                cmd,
                swap_image,
                L::TRANSFER_SRC_OPTIMAL,
                host_color,
                L::TRANSFER_DST_OPTIMAL,
                &[whole],
            )
        };
        let color_rw = A::COLOR_ATTACHMENT_READ | A::COLOR_ATTACHMENT_WRITE;
        record_barrier(
            d,
            cmd,
            (S::TRANSFER, S::COLOR_ATTACHMENT_OUTPUT | S::FRAGMENT_SHADER),
            &[
                image_barrier(
                    swap_image,
                    COLOR_RANGE,
                    (L::TRANSFER_SRC_OPTIMAL, L::COLOR_ATTACHMENT_OPTIMAL),
                    (A::TRANSFER_READ, color_rw),
                ),
                image_barrier(
                    host_color,
                    COLOR_RANGE,
                    (L::TRANSFER_DST_OPTIMAL, L::GENERAL),
                    (A::TRANSFER_WRITE, A::SHADER_READ),
                ),
            ],
            &[],
        );
    }
}

/// Every slot's images, and the pool their descriptor sets come from.
pub struct SizedFrames {
    pub frames: Vec<FrameImages>,
    _pool: Owned<vk::DescriptorPool>,
}

impl SizedFrames {
    pub fn new(device: &HostDevice, scene: &Scene, swapchain: &Swapchain) -> Result<Self> {
        let raw = &device.raw;
        let sizes = [vk::DescriptorPoolSize::default()
            .ty(vk::DescriptorType::STORAGE_IMAGE)
            .descriptor_count(4 * FRAMES_IN_FLIGHT as u32)];
        let info = vk::DescriptorPoolCreateInfo::default()
            .max_sets(FRAMES_IN_FLIGHT as u32)
            .pool_sizes(&sizes);
        // SAFETY: valid create info; destroyed by the owner (freeing its sets).
        let pool = unsafe { raw.create_descriptor_pool(&info, None) }?;
        let pool = Owned::new(raw, pool, ash::Device::destroy_descriptor_pool);
        let extent = swapchain.extent;
        let storage = |format| {
            HostImage::new(
                device,
                format,
                extent,
                vk::ImageUsageFlags::STORAGE,
                COLOR_RANGE,
            )
        };
        let mut frames = Vec::new();
        for _ in 0..FRAMES_IN_FLIGHT {
            let depth = HostImage::new(
                device,
                DEPTH_FORMAT,
                extent,
                vk::ImageUsageFlags::DEPTH_STENCIL_ATTACHMENT | vk::ImageUsageFlags::SAMPLED,
                DEPTH_RANGE,
            )?;
            let framebuffers = swapchain
                .views
                .iter()
                .map(|view| {
                    let attachments = [view.handle, depth.view];
                    let info = vk::FramebufferCreateInfo::default()
                        .render_pass(scene.before.handle)
                        .attachments(&attachments)
                        .width(extent.width)
                        .height(extent.height)
                        .layers(1);
                    // SAFETY: the views match the render pass's attachments; destroyed by the owner.
                    let fb = unsafe { raw.create_framebuffer(&info, None) }
                        .context("creating a framebuffer")?;
                    Ok(Owned::new(raw, fb, ash::Device::destroy_framebuffer))
                })
                .collect::<Result<Vec<_>>>()?;
            let layouts = [scene.composite_set_layout.handle];
            let alloc = vk::DescriptorSetAllocateInfo::default()
                .descriptor_pool(pool.handle)
                .set_layouts(&layouts);
            // SAFETY: the pool has room for one set per slot.
            let composite_set = unsafe { raw.allocate_descriptor_sets(&alloc) }?[0];
            let frame = FrameImages {
                framebuffers,
                depth,
                iso_color: storage(vk::Format::R8G8B8A8_UNORM)?,
                iso_premultiplied: storage(vk::Format::R32G32B32A32_SFLOAT)?,
                iso_depth: storage(vk::Format::R32_SFLOAT)?,
                ray_limit: storage(vk::Format::R32_SFLOAT)?,
                iso_host_depth: storage(vk::Format::R32_SFLOAT)?,
                host_color: HostImage::new(
                    device,
                    vk::Format::R8G8B8A8_UNORM,
                    extent,
                    vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_DST,
                    COLOR_RANGE,
                )?,
                composite_set,
            };
            let infos = [
                &frame.iso_premultiplied,
                &frame.iso_host_depth,
                &frame.host_color,
                &frame.iso_color,
            ]
            .map(|image| {
                [vk::DescriptorImageInfo::default()
                    .image_view(image.view)
                    .image_layout(vk::ImageLayout::GENERAL)]
            });
            let writes = [0, 1, 2, 3].map(|b| {
                vk::WriteDescriptorSet::default()
                    .dst_set(composite_set)
                    .dst_binding(b as u32)
                    .descriptor_type(vk::DescriptorType::STORAGE_IMAGE)
                    .image_info(&infos[b])
            });
            // SAFETY: the set is new, so no pending work uses it; the writes match its layout.
            unsafe { raw.update_descriptor_sets(&writes, &[]) };
            frames.push(frame);
        }
        Ok(Self {
            frames,
            _pool: pool,
        })
    }
}
