//! Rendering: camera, settings, the renderer and its frames.
//!
//! `Renderer` (renderer.rs) composes one owner per concern: the volume on the GPU with its
//! skipping structures (gpu_volume.rs, skip/), the kernels and their pipeline cache
//! (kernels.rs, with the ids shared with GLSL in kernel_ids.rs and the uniform layouts in
//! gpu_layout.rs), each frame's plan (plan.rs, cull.rs), its own output images
//! (targets.rs), the host-recording path (host.rs, with depth compositing in
//! host_depth.rs) and its queue work (submit.rs); a frame's several surfaces and their
//! compositing order are in surfaces.rs.

pub mod bricks;
pub mod camera;
pub mod clip;
pub(crate) mod cull;
pub mod frame;
pub(crate) mod gpu_layout;
pub mod gpu_volume;
pub mod host;
pub mod host_depth;
pub(crate) mod kernel_ids;
pub(crate) mod kernels;
pub mod parts;
pub mod pick;
pub(crate) mod plan;
#[doc(hidden)]
pub mod probe;
pub mod renderer;
pub mod settings;
pub(crate) mod skip;
pub(crate) mod submit;
pub mod surfaces;
pub(crate) mod targets;
mod volume_options;
pub mod world;

pub use camera::{Camera, CameraBasis};
pub use clip::{Clip, ClipFace, ClipPlane, CropBox, MAX_CLIP_PLANES};
pub use frame::{Frame, FrameCounters};
pub use gpu_volume::{
    macrocell_cells_for, VolumeOptions, VolumeStats, MACROCELL_CELLS, OCTANT_MAP_BUDGET,
};
pub use host::{HostTarget, RECORD_SLOTS};
pub use host_depth::{DepthCompositor, HostProjection};
pub use parts::{
    composite_behind, composite_in_view_order, composite_nearest, eye_index, keep_nearest,
    keep_nearest_depth, over_background, view_order, VolumePart,
};
pub use pick::{CapFace, Pick, PickHit};
pub use renderer::Renderer;
pub use settings::{Filter, Light, Method, Normals, RangeTest, RenderSettings, MAX_BISECTIONS};
pub use surfaces::{Surface, Surfaces, ALPHA_STOP, MAX_SURFACES};
pub use world::VolumeFrame;

#[cfg(feature = "serde")]
pub(crate) fn serialize_ms<S: serde::Serializer>(
    d: &Option<std::time::Duration>,
    s: S,
) -> Result<S::Ok, S::Error> {
    match d {
        Some(d) => s.serialize_f64(d.as_secs_f64() * 1e3),
        None => s.serialize_none(),
    }
}

#[cfg(feature = "serde")]
pub(crate) fn serialize_ms_plain<S: serde::Serializer>(
    d: &std::time::Duration,
    s: S,
) -> Result<S::Ok, S::Error> {
    s.serialize_f64(d.as_secs_f64() * 1e3)
}
