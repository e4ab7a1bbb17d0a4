//! One command buffer with its pool and fence: record, submit, wait with a timeout.

use std::sync::Arc;
use std::time::Duration;

use ash::vk;

use super::device::Device;
use crate::error::{Error, Result, VkContext};

/// How long a submission may run before its wait becomes [`Error::Timeout`].
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(60);

pub(crate) struct Commands {
    device: Arc<Device>,
    pool: vk::CommandPool,
    /// The command buffer.
    pub raw: vk::CommandBuffer,
    fence: vk::Fence,
    /// True from submit until the fence was seen signalled.
    pending: bool,
}

impl Commands {
    /// Creates a resettable command pool with one primary command buffer and a fence,
    /// named "isocast commands".
    pub fn new(device: &Arc<Device>) -> Result<Self> {
        Self::named(device, "isocast commands")
    }

    /// As [`new`](Self::new), with the objects named "`name` pool", "`name`" and "`name` fence".
    pub fn named(device: &Arc<Device>, name: &str) -> Result<Self> {
        let pool_info = vk::CommandPoolCreateInfo::default()
            .queue_family_index(device.queue_family)
            .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER);
        // SAFETY: valid create info; the pool is destroyed in Drop.
        let pool = unsafe { device.raw.create_command_pool(&pool_info, None) }
            .context(|| format!("creating the command pool of {name}"))?;
        device.set_name(pool, &format!("{name} pool"));
        let mut commands = Self {
            device: device.clone(),
            pool,
            raw: vk::CommandBuffer::null(),
            fence: vk::Fence::null(),
            pending: false,
        };
        let alloc = vk::CommandBufferAllocateInfo::default()
            .command_pool(pool)
            .level(vk::CommandBufferLevel::PRIMARY)
            .command_buffer_count(1);
        // SAFETY: the pool belongs to this device.
        commands.raw = unsafe { device.raw.allocate_command_buffers(&alloc) }
            .context(|| format!("allocating command buffer {name}"))?[0];
        device.set_name(commands.raw, name);
        // SAFETY: valid create info; the fence is destroyed in Drop.
        commands.fence = unsafe {
            device
                .raw
                .create_fence(&vk::FenceCreateInfo::default(), None)
        }
        .context(|| format!("creating the fence of {name}"))?;
        device.set_name(commands.fence, &format!("{name} fence"));
        Ok(commands)
    }

    /// Resets and begins recording. Waits for a previous submission first.
    pub fn begin(&mut self) -> Result<vk::CommandBuffer> {
        self.wait(DEFAULT_TIMEOUT)?;
        let begin = vk::CommandBufferBeginInfo::default()
            .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        // SAFETY: the buffer is not pending (waited above) and belongs to a resettable pool.
        unsafe {
            self.device
                .raw
                .reset_command_buffer(self.raw, vk::CommandBufferResetFlags::empty())
        }
        .context(|| "resetting a command buffer".into())?;
        // SAFETY: the buffer is in the initial state.
        unsafe { self.device.raw.begin_command_buffer(self.raw, &begin) }
            .context(|| "beginning a command buffer".into())?;
        Ok(self.raw)
    }

    /// Ends recording, submits, and waits up to `timeout`.
    pub fn submit_and_wait(&mut self, timeout: Duration) -> Result<()> {
        // SAFETY: the buffer is recording (begun by `begin`).
        unsafe { self.device.raw.end_command_buffer(self.raw) }
            .context(|| "ending a command buffer".into())?;
        let buffers = [self.raw];
        let submit = [vk::SubmitInfo::default().command_buffers(&buffers)];
        {
            let queue = self.device.queue();
            // SAFETY: the queue is externally synchronised by the mutex guard; the fence is
            // unsignalled (reset after each wait) and the buffer is executable.
            unsafe { self.device.raw.queue_submit(*queue, &submit, self.fence) }
                .context(|| "submitting to the compute queue".into())?;
        }
        self.pending = true;
        self.wait(timeout)
    }

    /// Waits for the last submission; a timeout leaves it pending and returns an error.
    pub fn wait(&mut self, timeout: Duration) -> Result<()> {
        if !self.pending {
            return Ok(());
        }
        let nanos = u64::try_from(timeout.as_nanos()).unwrap_or(u64::MAX);
        // SAFETY: the fence belongs to this device.
        match unsafe { self.device.raw.wait_for_fences(&[self.fence], true, nanos) } {
            Ok(()) => {}
            Err(vk::Result::TIMEOUT) => return Err(Error::Timeout(timeout)),
            Err(result) => {
                return Err(Error::Vulkan {
                    context: "waiting for the GPU".into(),
                    result,
                })
            }
        }
        self.pending = false;
        // SAFETY: the fence is signalled and no longer in use by a submission.
        unsafe { self.device.raw.reset_fences(&[self.fence]) }
            .context(|| "resetting a fence".into())
    }
}

impl Drop for Commands {
    fn drop(&mut self) {
        if self.pending {
            // Work in flight still uses this buffer and its resources: wait for it however long.
            // SAFETY: the fence belongs to this device.
            let _ = unsafe {
                self.device
                    .raw
                    .wait_for_fences(&[self.fence], true, u64::MAX)
            };
        }
        // SAFETY: nothing is pending (waited above), so the fence is unused.
        unsafe { self.device.raw.destroy_fence(self.fence, None) };
        // SAFETY: as above; destroying the pool frees its command buffer.
        unsafe { self.device.raw.destroy_command_pool(self.pool, None) };
    }
}
