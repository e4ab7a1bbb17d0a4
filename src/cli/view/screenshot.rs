//! The last frame of a scripted run as the window presents it: the swapchain image copied
//! to a host buffer before it is presented, read back as RGBA.

use ash::vk;

use super::gpu::{image_barrier, record_barrier, HostBuffer, COLOR_RANGE};

/// A screenshot: tightly packed RGBA8 rows, top row first.
pub struct Screenshot {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

impl Screenshot {
    /// The image `record_present` copied into `buffer`, its channels in RGBA order.
    pub fn read(buffer: &HostBuffer, format: vk::Format, extent: vk::Extent2D) -> Self {
        let mut rgba = buffer.read();
        if format == vk::Format::B8G8R8A8_UNORM {
            for px in rgba.chunks_exact_mut(4) {
                px.swap(0, 2);
            }
        }
        Self {
            width: extent.width,
            height: extent.height,
            rgba,
        }
    }
}

/// Records the swapchain image made presentable (from `COLOR_ATTACHMENT_OPTIMAL`), first
/// copied into `screenshot` when given (tightly packed, made visible to host reads).
pub fn record_present(
    d: &ash::Device,
    cmd: vk::CommandBuffer,
    swap_image: vk::Image,
    extent: vk::Extent2D,
    screenshot: Option<&HostBuffer>,
) {
    use vk::AccessFlags as A;
    use vk::ImageLayout as L;
    use vk::PipelineStageFlags as S;
    let Some(readback) = screenshot else {
        record_barrier(
            d,
            cmd,
            (S::COLOR_ATTACHMENT_OUTPUT, S::BOTTOM_OF_PIPE),
            &[image_barrier(
                swap_image,
                COLOR_RANGE,
                (L::COLOR_ATTACHMENT_OPTIMAL, L::PRESENT_SRC_KHR),
                (A::COLOR_ATTACHMENT_WRITE, A::empty()),
            )],
            &[],
        );
        return;
    };
    record_barrier(
        d,
        cmd,
        (S::COLOR_ATTACHMENT_OUTPUT, S::TRANSFER),
        &[image_barrier(
            swap_image,
            COLOR_RANGE,
            (L::COLOR_ATTACHMENT_OPTIMAL, L::TRANSFER_SRC_OPTIMAL),
            (A::COLOR_ATTACHMENT_WRITE, A::TRANSFER_READ),
        )],
        &[],
    );
    let region = vk::BufferImageCopy::default()
        .image_subresource(
            vk::ImageSubresourceLayers::default()
                .aspect_mask(vk::ImageAspectFlags::COLOR)
                .layer_count(1),
        )
        .image_extent(extent.into());
    // SAFETY: the image is TRANSFER_SRC_OPTIMAL with TRANSFER_SRC usage; the buffer holds
    // the whole image, tightly packed.
    unsafe {
        d.cmd_copy_image_to_buffer(
            cmd,
            swap_image,
            L::TRANSFER_SRC_OPTIMAL,
            readback.buffer,
            &[region],
        )
    };
    let to_host = vk::BufferMemoryBarrier::default()
        .src_access_mask(A::TRANSFER_WRITE)
        .dst_access_mask(A::HOST_READ)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .buffer(readback.buffer)
        .size(vk::WHOLE_SIZE);
    record_barrier(
        d,
        cmd,
        (S::TRANSFER, S::BOTTOM_OF_PIPE | S::HOST),
        &[image_barrier(
            swap_image,
            COLOR_RANGE,
            (L::TRANSFER_SRC_OPTIMAL, L::PRESENT_SRC_KHR),
            (A::empty(), A::empty()),
        )],
        &[to_host],
    );
}
