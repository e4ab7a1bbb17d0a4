//! SPIR-V compiled from glsl/ by build.rs, embedded in the binary.

pub(crate) const RAYCAST: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/raycast.spv"));
pub(crate) const MINMAX: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/minmax.spv"));
