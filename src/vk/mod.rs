//! The hand-written ash layer: one Vulkan concept per module. Everything `unsafe` in
//! isocast lives here; the types above it are safe to use.
//!
//! - `instance`: the loader and isocast's instance (layers, extensions, teardown)
//! - `debug`: the validation messenger, its counts ([`ValidationReport`]), object names
//! - `adapter`: physical devices, [`DeviceInfo`], picking one
//! - `device`: the shared device (queue, limits, allocator) and [`Context`]
//! - `conv`: pure mappings of Vulkan enums
//! - `barrier`: named synchronization scopes and the barrier recorders
//! - `buffer`, `image`, `pipeline`, `commands`, `timer`: the resources
//! - `timeline`: the timeline semaphore a host's submissions of recorded frames signal
//!
//! Only what an application holds is public: the context and its options, the handles
//! and features of a host's own device, device descriptions and validation counts. The
//! resources are isocast's own (nothing outside can make one).

pub(crate) mod adapter;
pub(crate) mod barrier;
pub(crate) mod buffer;
pub(crate) mod commands;
pub(crate) mod conv;
pub(crate) mod debug;
pub(crate) mod device;
pub(crate) mod image;
pub(crate) mod instance;
pub(crate) mod pipeline;
pub(crate) mod timeline;
pub(crate) mod timer;

pub use adapter::{list_devices, DeviceInfo};
pub use commands::DEFAULT_TIMEOUT;
pub use debug::ValidationReport;
pub use device::{Context, ContextOptions, HostFeatures, HostHandles};
pub use image::STAGING_BYTES;
