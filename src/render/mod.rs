//! Rendering: camera, settings, the renderer and its frames.
//!
//! `Renderer` (renderer.rs) composes one owner per concern, each a room of its own:
//! - gpu_volume/: the volume on the GPU (upload policy, storage bricks, ranges, options,
//!   the parts of a split volume);
//! - skip/: empty-space skipping for a set of iso values (the skip-block and macrocell
//!   levels, the per-cell distance map, their CPU oracles);
//! - frame/: one frame (the `Frame` read back, its plan, block culling, output targets);
//! - kernels/: the pipelines and their cache, the ids shared with GLSL, the GPU layouts;
//! - host/: the embedding path (record slots for frames in flight, depth compositing);
//! - submit.rs: the renderer's own queue work; sort_last.rs: compositing parts' frames.
//!
//! Plain values (no Vulkan objects): settings, camera, clip, surfaces, world, pick.

pub mod camera;
pub mod clip;
pub mod frame;
pub mod gpu_volume;
pub mod host;
pub(crate) mod kernels;
pub mod pick;
#[doc(hidden)]
pub mod probe;
pub mod renderer;
pub mod series;
pub mod settings;
pub(crate) mod skip;
pub mod sort_last;
pub(crate) mod submit;
pub mod surfaces;
pub mod world;

pub use camera::{Camera, CameraBasis};
pub use clip::{Clip, ClipFace, ClipPlane, CropBox, MAX_CLIP_PLANES};
pub use frame::{Frame, FrameCounters};
pub use gpu_volume::part::{eye_index, view_order, VolumePart};
pub use gpu_volume::{
    macrocell_cells_for, VolumeOptions, VolumeStats, MACROCELL_CELLS, OCTANT_MAP_BUDGET,
};
pub use host::{DepthCompositor, FrameTicket, HostProjection, HostTarget, RECORD_SLOTS};
pub use pick::{CapFace, Pick, PickHit};
pub use renderer::Renderer;
pub use series::{SeriesPlayer, StepChange, StepLevels};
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
