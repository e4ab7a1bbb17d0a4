//! isocast: isosurfaces of 3D volumes by ray casting in Vulkan compute shaders, with
//! the GPU cost of each numerical method measured by timestamps.
//!
//! ```no_run
//! use isocast::{Builtin, Camera, Context, ContextOptions, Renderer, RenderSettings};
//! # fn main() -> anyhow::Result<()> {
//! let ctx = Context::new(&ContextOptions::from_env())?;
//! let mut renderer = Renderer::new(&ctx)?;
//! let volume = Builtin::Sphere.volume();
//! renderer.set_volume(&volume)?;
//! let settings = RenderSettings { iso: 0.0, ..Default::default() };
//! let frame = renderer.render(&Camera::framing(volume.extent()), &settings)?;
//! frame.save_png(std::path::Path::new("sphere.png"))?;
//! # Ok(()) }
//! ```
//!
//! # Features
//!
//! | feature | brings | on by default |
//! |---------|--------|---------------|
//! | `cli`   | the `isocast` binary and `isocast::cli` (clap, anyhow, ctrlc, env_logger, indicatif); implies `bench` | yes |
//! | `bench` | `isocast::bench`: the GPU timing sweep, its records and plots (serde_json, plotters); implies `serde` | with `cli` |
//! | `view`  | `isocast view` and `isocast::view`: the windowed viewer (winit, ash-window, raw-window-handle); implies `cli` | yes |
//! | `serde` | `Serialize`/`Deserialize` on the settings enums, frame counters and volume summaries | with `bench` |
//! | `capi`  | `isocast::capi`: the C API behind `include/isocast.h` (cbindgen at build time); implies `dicom` | no |
//! | `mpi`   | `isocast render --distributed`: sort-last rendering over MPI (rsmpi; needs an MPI such as Open MPI and libclang); implies `cli` | no |
//!
//! With `default-features = false` the library needs only what rendering and loading
//! need: ash, gpu-allocator, glam, image, thiserror, log, bytemuck, flate2 (and rayon).

#![warn(missing_docs)]
#![warn(unsafe_op_in_unsafe_fn)]

#[cfg(feature = "bench")]
pub mod bench;
#[cfg(feature = "capi")]
pub mod capi;
#[cfg(feature = "cli")]
pub mod cli;
pub mod error;
pub mod reference;
pub mod render;
mod shaders;
pub mod vk;
pub mod volume;

// The crates whose types the public API takes, so that a host names the same versions.
pub use ash;
pub use glam;

#[cfg(feature = "view")]
pub use cli::view;
pub use error::{Error, Result};
pub use render::{
    Camera, CapFace, Clip, ClipFace, ClipPlane, CropBox, DepthCompositor, Filter, Frame,
    FrameCounters, FrameTicket, HostProjection, HostTarget, Light, Method, Normals, Pick, PickHit,
    RangeTest, RenderSettings, Renderer, SeriesPlayer, StepChange, StepLevels, Surface, Surfaces,
    VolumeOptions, VolumePart, VolumeStats, RECORD_SLOTS,
};
pub use vk::{Context, ContextOptions, DeviceInfo, HostFeatures, HostHandles};
pub use volume::builtin::Builtin;
pub use volume::{GpuEncoding, TimeSeries, Volume, VoxelData, VoxelType};
