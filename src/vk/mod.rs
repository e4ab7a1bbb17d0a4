//! The hand-written ash layer: one Vulkan concept per module. Everything `unsafe` in
//! isocast lives here; the types above it are safe to use.
//!
//! - `instance`: the loader and isocast's instance (layers, extensions, teardown)
//! - [`debug`]: the validation messenger, its counts, object names
//! - [`adapter`]: physical devices, [`DeviceInfo`], picking one
//! - [`device`]: the shared device (queue, limits, allocator) and [`Context`]
//! - [`conv`]: pure mappings of Vulkan enums
//! - [`barrier`]: named synchronization scopes and the barrier recorders
//! - [`buffer`], [`image`], `pipeline`, `commands`, `timer`: the resources

pub mod adapter;
pub mod barrier;
pub mod buffer;
pub(crate) mod commands;
pub mod context;
pub mod conv;
pub mod debug;
pub mod device;
pub mod image;
pub(crate) mod instance;
pub(crate) mod pipeline;
pub(crate) mod timer;

pub use adapter::{list_devices, DeviceInfo};
pub use commands::DEFAULT_TIMEOUT;
pub use debug::ValidationReport;
pub use device::{Context, ContextOptions, HostFeatures};
pub use image::STAGING_BYTES;
