//! Rendering: camera, settings, the renderer and its frames.

pub mod camera;
pub(crate) mod cull;
pub(crate) mod distance;
pub mod frame;
pub(crate) mod params;
pub mod probe;
pub mod renderer;
pub mod settings;

pub use camera::{Camera, CameraBasis};
pub use frame::{Frame, FrameCounters};
pub use renderer::{
    macrocell_cells_for, HostTarget, Renderer, VolumeStats, MACROCELL_CELLS, OCTANT_MAP_BUDGET,
};
pub use settings::{Light, Method, Normals, RangeTest, RenderSettings, MAX_BISECTIONS};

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
