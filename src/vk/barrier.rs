//! Named synchronization scopes and the barrier recorders everything above the ash layer
//! uses. A scope is a (pipeline stage, access) pair; the names say which work they cover,
//! so a barrier reads as "from what, to what" instead of four flag literals.

use ash::vk;

use super::buffer::Buffer;
use super::device::Device;

/// One side of a barrier: the stages that ran (or will run) and the memory access they make.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Scope {
    /// Pipeline stages.
    pub stage: vk::PipelineStageFlags,
    /// Memory accesses of those stages.
    pub access: vk::AccessFlags,
}

impl Scope {
    /// A scope of `access` by `stage`; prefer a named constant below.
    pub const fn new(stage: vk::PipelineStageFlags, access: vk::AccessFlags) -> Self {
        Self { stage, access }
    }

    /// Both scopes at once (stages and accesses joined).
    pub const fn and(self, other: Scope) -> Scope {
        Scope::new(
            vk::PipelineStageFlags::from_raw(self.stage.as_raw() | other.stage.as_raw()),
            vk::AccessFlags::from_raw(self.access.as_raw() | other.access.as_raw()),
        )
    }
}

/// Nothing before: a layout transition of an image whose contents are discarded.
pub const NOTHING: Scope = Scope::new(
    vk::PipelineStageFlags::TOP_OF_PIPE,
    vk::AccessFlags::empty(),
);
/// Compute-shader writes.
pub const COMPUTE_WRITE: Scope = Scope::new(
    vk::PipelineStageFlags::COMPUTE_SHADER,
    vk::AccessFlags::SHADER_WRITE,
);
/// Compute-shader reads.
pub const COMPUTE_READ: Scope = Scope::new(
    vk::PipelineStageFlags::COMPUTE_SHADER,
    vk::AccessFlags::SHADER_READ,
);
/// Compute-shader reads and writes (atomics, read-modify-write passes).
pub const COMPUTE_READ_WRITE: Scope = COMPUTE_READ.and(COMPUTE_WRITE);
/// Transfer writes (copies, clears, fills).
pub const TRANSFER_WRITE: Scope = Scope::new(
    vk::PipelineStageFlags::TRANSFER,
    vk::AccessFlags::TRANSFER_WRITE,
);
/// Transfer reads (the source of a copy).
pub const TRANSFER_READ: Scope = Scope::new(
    vk::PipelineStageFlags::TRANSFER,
    vk::AccessFlags::TRANSFER_READ,
);
/// Transfer work with no memory access to order: only an execution dependency (a copy
/// that read an image before the image is overwritten).
pub const TRANSFER_EXECUTION: Scope =
    Scope::new(vk::PipelineStageFlags::TRANSFER, vk::AccessFlags::empty());
/// Host reads of mapped memory after the fence.
pub const HOST_READ: Scope = Scope::new(vk::PipelineStageFlags::HOST, vk::AccessFlags::HOST_READ);

/// Records a memory barrier over the whole buffer.
pub(crate) fn buffer(
    device: &Device,
    cmd: vk::CommandBuffer,
    buffer: &Buffer,
    src: Scope,
    dst: Scope,
) {
    let barrier = vk::BufferMemoryBarrier::default()
        .src_access_mask(src.access)
        .dst_access_mask(dst.access)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .buffer(buffer.raw)
        .offset(0)
        .size(vk::WHOLE_SIZE);
    // SAFETY: `cmd` is recording and the buffer belongs to this device.
    unsafe {
        device.raw.cmd_pipeline_barrier(
            cmd,
            src.stage,
            dst.stage,
            vk::DependencyFlags::empty(),
            &[],
            &[barrier],
            &[],
        )
    };
}

/// A layout transition of a whole colour image (one mip level, one layer).
#[derive(Clone, Copy, Debug)]
pub struct Layouts {
    /// The layout before (`UNDEFINED` discards the contents).
    pub old: vk::ImageLayout,
    /// The layout after.
    pub new: vk::ImageLayout,
}

/// Records an image memory barrier (with a layout transition when `layouts` differ).
pub(crate) fn image(
    device: &Device,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    layouts: Layouts,
    src: Scope,
    dst: Scope,
) {
    let barrier = vk::ImageMemoryBarrier::default()
        .old_layout(layouts.old)
        .new_layout(layouts.new)
        .src_access_mask(src.access)
        .dst_access_mask(dst.access)
        .src_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .dst_queue_family_index(vk::QUEUE_FAMILY_IGNORED)
        .image(image)
        .subresource_range(
            vk::ImageSubresourceRange::default()
                .aspect_mask(vk::ImageAspectFlags::COLOR)
                .level_count(1)
                .layer_count(1),
        );
    // SAFETY: `cmd` is recording and `image` belongs to this device.
    unsafe {
        device.raw.cmd_pipeline_barrier(
            cmd,
            src.stage,
            dst.stage,
            vk::DependencyFlags::empty(),
            &[],
            &[],
            &[barrier],
        )
    };
}

/// `UNDEFINED` → `GENERAL`: a storage image whose old contents are discarded.
pub const DISCARD_TO_GENERAL: Layouts = Layouts {
    old: vk::ImageLayout::UNDEFINED,
    new: vk::ImageLayout::GENERAL,
};
/// `GENERAL` stays `GENERAL`: a memory dependency only.
pub const GENERAL: Layouts = Layouts {
    old: vk::ImageLayout::GENERAL,
    new: vk::ImageLayout::GENERAL,
};
/// `GENERAL` → `TRANSFER_SRC_OPTIMAL`: a storage image about to be copied out.
pub const GENERAL_TO_TRANSFER_SRC: Layouts = Layouts {
    old: vk::ImageLayout::GENERAL,
    new: vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
};
/// `UNDEFINED` → `TRANSFER_DST_OPTIMAL`: an image about to be filled by copies, old
/// contents discarded.
pub const DISCARD_TO_TRANSFER_DST: Layouts = Layouts {
    old: vk::ImageLayout::UNDEFINED,
    new: vk::ImageLayout::TRANSFER_DST_OPTIMAL,
};
/// `TRANSFER_DST_OPTIMAL` stays: a memory dependency between copies into one image.
pub const TRANSFER_DST: Layouts = Layouts {
    old: vk::ImageLayout::TRANSFER_DST_OPTIMAL,
    new: vk::ImageLayout::TRANSFER_DST_OPTIMAL,
};
/// `TRANSFER_DST_OPTIMAL` → `SHADER_READ_ONLY_OPTIMAL`: a filled image about to be sampled.
pub const TRANSFER_DST_TO_SHADER_READ: Layouts = Layouts {
    old: vk::ImageLayout::TRANSFER_DST_OPTIMAL,
    new: vk::ImageLayout::SHADER_READ_ONLY_OPTIMAL,
};
