//! The hand-written ash layer: one Vulkan concept per module. Everything `unsafe` in
//! isocast lives here; the types above it are safe to use.

pub mod barrier;
pub mod buffer;
pub(crate) mod commands;
pub mod context;
pub mod image;
pub(crate) mod pipeline;
pub(crate) mod timer;

pub use commands::DEFAULT_TIMEOUT;
pub use context::{list_devices, Context, ContextOptions, DeviceInfo, ValidationReport};
pub use image::STAGING_BYTES;
