//! A timeline semaphore: the counter a host's submissions signal, so that isocast knows,
//! instead of assuming, when a frame it recorded has completed.

use std::sync::Arc;
use std::time::Duration;

use ash::vk;

use super::device::Device;
use crate::error::{Error, Result, VkContext};

pub(crate) struct Timeline {
    device: Arc<Device>,
    semaphore: vk::Semaphore,
}

impl Timeline {
    /// A timeline semaphore at 0 (the device must have `timelineSemaphore` enabled).
    pub fn new(device: &Arc<Device>, name: &str) -> Result<Self> {
        let mut kind = vk::SemaphoreTypeCreateInfo::default()
            .semaphore_type(vk::SemaphoreType::TIMELINE)
            .initial_value(0);
        let info = vk::SemaphoreCreateInfo::default().push_next(&mut kind);
        // SAFETY: valid create info on a device with timeline semaphores; destroyed in Drop.
        let semaphore = unsafe { device.raw.create_semaphore(&info, None) }
            .context(|| format!("creating the {name} timeline semaphore"))?;
        device.set_name(semaphore, name);
        Ok(Self {
            device: device.clone(),
            semaphore,
        })
    }

    pub fn handle(&self) -> vk::Semaphore {
        self.semaphore
    }

    /// Waits until the counter reaches `value`, as [`wait_value`].
    pub fn wait(&self, value: u64, timeout: Duration) -> Result<()> {
        wait_value(&self.device, self.semaphore, value, timeout)
    }
}

/// Waits until the timeline semaphore `semaphore` of `device` reaches `value` (at once
/// when it has, or for 0); `Error::Timeout` when it does not within `timeout`, e.g.
/// because the submission that was to signal it was never made.
fn wait_value(
    device: &Device,
    semaphore: vk::Semaphore,
    value: u64,
    timeout: Duration,
) -> Result<()> {
    if value == 0 {
        return Ok(());
    }
    let semaphores = [semaphore];
    let values = [value];
    let info = vk::SemaphoreWaitInfo::default()
        .semaphores(&semaphores)
        .values(&values);
    let nanos = u64::try_from(timeout.as_nanos()).unwrap_or(u64::MAX);
    // SAFETY: the caller names a timeline semaphore of this device that is alive.
    match unsafe { device.raw.wait_semaphores(&info, nanos) } {
        Ok(()) => Ok(()),
        Err(vk::Result::TIMEOUT) => Err(Error::Timeout(timeout)),
        Err(result) => Err(Error::Vulkan {
            context: format!("waiting for timeline value {value}"),
            result,
        }),
    }
}

impl Drop for Timeline {
    fn drop(&mut self) {
        // SAFETY: the owners that signal or wait on it are waited for before this drops
        // (the renderer waits for its last recorded frame).
        unsafe { self.device.raw.destroy_semaphore(self.semaphore, None) };
    }
}
