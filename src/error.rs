//! The library's error type: one variant for each failure a caller may want to tell apart.

use ash::vk;

/// Everything that can go wrong in isocast.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The Vulkan loader could not be loaded.
    #[error("no Vulkan loader found ({0}); install one, e.g. `apt-get install libvulkan1 mesa-vulkan-drivers`")]
    NoLoader(String),
    /// No physical device matches (or none exists).
    #[error("no usable Vulkan device: {0}")]
    NoDevice(String),
    /// Validation was required but the Khronos layer is not installed.
    #[error(
        "the Khronos validation layer is not installed; `apt-get install vulkan-validationlayers`"
    )]
    NoValidationLayer,
    /// The device lacks a feature isocast needs.
    #[error("the device {device} lacks {what}")]
    MissingFeature {
        /// Name of the device.
        device: String,
        /// What the device lacks.
        what: String,
    },
    /// The queue family cannot write timestamps.
    #[error("queue family {family} of {device} cannot write timestamps (timestampValidBits = 0)")]
    NoTimestamps {
        /// Name of the device.
        device: String,
        /// Index of the queue family.
        family: u32,
    },
    /// Bad volume data or header.
    #[error("bad volume: {0}")]
    BadVolume(String),
    /// Bad render settings or camera.
    #[error("invalid {what}: {why}")]
    InvalidInput {
        /// Which input was rejected, e.g. "camera" or "settings".
        what: &'static str,
        /// Why it was rejected.
        why: String,
    },
    /// A size over a device limit.
    #[error("{what} is {value}, over the device limit of {limit}")]
    OverLimit {
        /// The quantity that was too large.
        what: String,
        /// Its requested value.
        value: u64,
        /// The device's limit for it.
        limit: u64,
    },
    /// A frame recorded into a host's command buffer did not signal its
    /// [`FrameTicket`](crate::render::FrameTicket) value in time: its submission was never
    /// made, or did not signal the ticket's timeline semaphore.
    #[error("the frame recorded with ticket {value} has not signalled it within {timeout:?}: submit each frame's commands signalling its FrameTicket (FrameTicket::signal_info)")]
    FrameNotSignalled {
        /// The ticket's timeline value.
        value: u64,
        /// How long isocast waited.
        timeout: std::time::Duration,
    },
    /// A fence wait exceeded its timeout.
    #[error("GPU work did not finish within {0:?}")]
    Timeout(std::time::Duration),
    /// A Vulkan call failed.
    #[error("{context}: {result}")]
    Vulkan {
        /// What was being done.
        context: String,
        /// The result code the call returned.
        result: vk::Result,
    },
    /// A memory allocation failed.
    #[error("{context}: {source}")]
    Allocation {
        /// What was being done.
        context: String,
        /// The allocator's error.
        #[source]
        source: gpu_allocator::AllocationError,
    },
    /// An I/O operation failed, e.g. reading or writing a file.
    #[error("{context}: {source}")]
    Io {
        /// What was being done.
        context: String,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// `std::result::Result` with isocast's `Error` as the default error type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Adds "what was being done" to a raw `vk::Result`.
pub(crate) trait VkContext<T> {
    fn context(self, what: impl FnOnce() -> String) -> Result<T>;
}

impl<T> VkContext<T> for std::result::Result<T, vk::Result> {
    fn context(self, what: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|result| Error::Vulkan {
            context: what(),
            result,
        })
    }
}

pub(crate) fn invalid(what: &'static str, why: impl Into<String>) -> Error {
    Error::InvalidInput {
        what,
        why: why.into(),
    }
}
