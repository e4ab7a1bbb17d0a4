//! Buffers with gpu-allocator memory: device-local, or host-visible for upload and readback.

use std::sync::Arc;

use ash::vk;
use gpu_allocator::vulkan::Allocation;
use gpu_allocator::MemoryLocation;

use super::conv;
use super::device::Device;
use crate::error::{Result, VkContext};

/// A Vulkan buffer with its gpu-allocator memory, freed on drop.
pub struct Buffer {
    device: Arc<Device>,
    pub(crate) raw: vk::Buffer,
    allocation: Option<Allocation>,
    size: u64,
    usage: vk::BufferUsageFlags,
    /// With `UNIFORM_TEXEL_BUFFER` usage: a view of the whole buffer as `R32_UINT` words.
    words: vk::BufferView,
}

impl Buffer {
    /// A buffer of `size` bytes; `location` decides whether the host can map it.
    pub(crate) fn new(
        device: &Arc<Device>,
        name: &str,
        size: u64,
        usage: vk::BufferUsageFlags,
        location: MemoryLocation,
    ) -> Result<Self> {
        let size = size.max(4);
        let info = vk::BufferCreateInfo::default()
            .size(size)
            .usage(usage)
            .sharing_mode(vk::SharingMode::EXCLUSIVE);
        // SAFETY: the create info is valid; the buffer is destroyed in Drop.
        let raw = unsafe { device.raw.create_buffer(&info, None) }
            .context(|| format!("creating buffer {name} ({size} bytes)"))?;
        device.set_name(raw, name);
        let mut buffer = Self {
            device: device.clone(),
            raw,
            allocation: None,
            size,
            usage,
            words: vk::BufferView::null(),
        };
        // SAFETY: `raw` is a buffer of this device.
        let requirements = unsafe { device.raw.get_buffer_memory_requirements(raw) };
        let allocation =
            device.allocate(&format!("buffer {name}"), requirements, location, true)?;
        // SAFETY: the allocation satisfies the buffer's requirements and is unbound.
        unsafe {
            device
                .raw
                .bind_buffer_memory(raw, allocation.memory(), allocation.offset())
        }
        .context(|| format!("binding memory of buffer {name}"))?;
        buffer.allocation = Some(allocation);
        if usage.contains(vk::BufferUsageFlags::UNIFORM_TEXEL_BUFFER) {
            let view = vk::BufferViewCreateInfo::default()
                .buffer(raw)
                .format(vk::Format::R32_UINT)
                .offset(0)
                .range(vk::WHOLE_SIZE);
            // SAFETY: the buffer is bound and has the usage; R32_UINT texel buffers are
            // required of every device; the view is destroyed in Drop before the buffer.
            buffer.words = unsafe { device.raw.create_buffer_view(&view, None) }
                .context(|| format!("creating the word view of buffer {name}"))?;
        }
        Ok(buffer)
    }

    /// The `R32_UINT` view of a buffer made with `UNIFORM_TEXEL_BUFFER` usage: the kernels
    /// read per-lane words through it (on llvmpipe a texel fetch is a gather, where a
    /// storage-buffer load with a per-lane address is a scalar loop over the lanes).
    pub(crate) fn words_view(&self) -> vk::BufferView {
        debug_assert!(self.words != vk::BufferView::null());
        self.words
    }

    /// The descriptor type the buffer binds as: uniform if it has that usage, else storage.
    pub(crate) fn descriptor_type(&self) -> vk::DescriptorType {
        conv::buffer_descriptor_type(self.usage)
    }

    /// Size of the buffer in bytes.
    pub fn size(&self) -> u64 {
        self.size
    }

    /// The buffer's device address (it was made with `SHADER_DEVICE_ADDRESS` usage on a
    /// device with `bufferDeviceAddress` enabled).
    pub(crate) fn device_address(&self) -> u64 {
        debug_assert!(self
            .usage
            .contains(vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS));
        let info = vk::BufferDeviceAddressInfo::default().buffer(self.raw);
        // SAFETY: the buffer is alive, of this device, and has the usage (debug-checked).
        unsafe { self.device.raw.get_buffer_device_address(&info) }
    }

    /// The mapped bytes of a host-visible buffer.
    pub(crate) fn mapped(&self) -> &[u8] {
        self.allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .expect("buffer is host-visible")
    }

    pub(crate) fn mapped_mut(&mut self) -> &mut [u8] {
        self.allocation
            .as_mut()
            .and_then(|a| a.mapped_slice_mut())
            .expect("buffer is host-visible")
    }

    /// Copies `bytes` to the start of a host-visible buffer.
    pub(crate) fn write(&mut self, bytes: &[u8]) {
        self.mapped_mut()[..bytes.len()].copy_from_slice(bytes);
    }

    pub(crate) fn descriptor(&self) -> vk::DescriptorBufferInfo {
        vk::DescriptorBufferInfo::default()
            .buffer(self.raw)
            .offset(0)
            .range(vk::WHOLE_SIZE)
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        if self.words != vk::BufferView::null() {
            // SAFETY: no pending GPU work uses the view (as for the buffer, below).
            unsafe { self.device.raw.destroy_buffer_view(self.words, None) };
        }
        if let Some(allocation) = self.allocation.take() {
            if let Err(e) = self.device.allocator().free(allocation) {
                log::error!("freeing buffer memory: {e}");
            }
        }
        // SAFETY: the owner guarantees no pending GPU work uses this buffer (submissions
        // are waited for before their resources drop).
        unsafe { self.device.raw.destroy_buffer(self.raw, None) };
    }
}

/// Records a zero fill of the whole buffer (it needs TRANSFER_DST usage).
pub(crate) fn record_fill_zero(device: &Device, cmd: vk::CommandBuffer, buffer: &Buffer) {
    record_fill(device, cmd, buffer, 0);
}

/// Records a fill of the whole buffer with the 32-bit `word` (it needs TRANSFER_DST usage).
pub(crate) fn record_fill(device: &Device, cmd: vk::CommandBuffer, buffer: &Buffer, word: u32) {
    // SAFETY: `cmd` is recording; the size is a multiple of 4 (buffers are made so).
    unsafe {
        device
            .raw
            .cmd_fill_buffer(cmd, buffer.raw, 0, vk::WHOLE_SIZE, word)
    };
}

/// Records a copy of the first `size` bytes of `src` into `dst`.
pub(crate) fn record_copy(
    device: &Device,
    cmd: vk::CommandBuffer,
    src: &Buffer,
    dst: &Buffer,
    size: u64,
) {
    record_copy_range(device, cmd, src, 0, dst, size);
}

/// Records a copy of `size` bytes from `src` at `src_offset` to `dst` at `dst_offset`.
pub(crate) fn record_copy_to(
    device: &Device,
    cmd: vk::CommandBuffer,
    src: &Buffer,
    src_offset: u64,
    dst: &Buffer,
    dst_offset: u64,
    size: u64,
) {
    let region = vk::BufferCopy::default()
        .src_offset(src_offset)
        .dst_offset(dst_offset)
        .size(size);
    // SAFETY: `cmd` is recording; the ranges lie inside both buffers, which have the
    // TRANSFER_SRC / TRANSFER_DST usages.
    unsafe { device.raw.cmd_copy_buffer(cmd, src.raw, dst.raw, &[region]) };
}

/// Records a copy of `size` bytes from `src` at `src_offset` to the start of `dst`.
pub(crate) fn record_copy_range(
    device: &Device,
    cmd: vk::CommandBuffer,
    src: &Buffer,
    src_offset: u64,
    dst: &Buffer,
    size: u64,
) {
    record_copy_to(device, cmd, src, src_offset, dst, 0, size);
}
