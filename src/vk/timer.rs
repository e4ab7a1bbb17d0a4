//! GPU timestamps around a dispatch, converted with `timestampPeriod` and masked to
//! `timestampValidBits`.

use std::sync::Arc;
use std::time::Duration;

use ash::vk;

use super::device::Device;
use crate::error::{Error, Result, VkContext};

pub(crate) struct GpuTimer {
    device: Arc<Device>,
    pool: vk::QueryPool,
    period_ns: f64,
    mask: u64,
}

impl GpuTimer {
    /// Creates a two-query timestamp pool; an error if the queue family has no timestamp bits.
    pub fn new(device: &Arc<Device>) -> Result<Self> {
        let bits = device.info.timestamp_valid_bits;
        if bits == 0 {
            return Err(Error::NoTimestamps {
                device: device.info.name.clone(),
                family: device.queue_family,
            });
        }
        let info = vk::QueryPoolCreateInfo::default()
            .query_type(vk::QueryType::TIMESTAMP)
            .query_count(2);
        // SAFETY: valid create info; destroyed in Drop.
        let pool = unsafe { device.raw.create_query_pool(&info, None) }
            .context(|| "creating a timestamp query pool".into())?;
        device.set_name(pool, "isocast timestamps");
        let mask = if bits >= 64 {
            u64::MAX
        } else {
            (1u64 << bits) - 1
        };
        Ok(Self {
            device: device.clone(),
            pool,
            period_ns: f64::from(device.info.timestamp_period_ns),
            mask,
        })
    }

    /// Records the pool reset and the start timestamp.
    pub fn record_start(&self, cmd: vk::CommandBuffer) {
        // SAFETY: `cmd` is recording; the queries are in range.
        unsafe { self.device.raw.cmd_reset_query_pool(cmd, self.pool, 0, 2) };
        // SAFETY: as above; query 0 was just reset.
        unsafe {
            self.device.raw.cmd_write_timestamp(
                cmd,
                vk::PipelineStageFlags::TOP_OF_PIPE,
                self.pool,
                0,
            )
        };
    }

    /// Records the end timestamp.
    pub fn record_end(&self, cmd: vk::CommandBuffer) {
        // SAFETY: `cmd` is recording; query 1 was reset by `record_start`.
        unsafe {
            self.device.raw.cmd_write_timestamp(
                cmd,
                vk::PipelineStageFlags::BOTTOM_OF_PIPE,
                self.pool,
                1,
            )
        };
    }

    /// Reads both timestamps (after the submission's fence) and returns the elapsed time.
    pub fn read(&self) -> Result<Duration> {
        let mut ticks = [0u64; 2];
        // SAFETY: the two queries were written by a submission whose fence has signalled.
        unsafe {
            self.device.raw.get_query_pool_results(
                self.pool,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .context(|| "reading timestamps".into())?;
        let elapsed = ticks[1].wrapping_sub(ticks[0]) & self.mask;
        Ok(Duration::from_nanos(
            (elapsed as f64 * self.period_ns).round() as u64,
        ))
    }
}

impl Drop for GpuTimer {
    fn drop(&mut self) {
        // SAFETY: no pending submission uses the pool (owners wait before dropping).
        unsafe { self.device.raw.destroy_query_pool(self.pool, None) };
    }
}
