//! SPIR-V compiled from glsl/ by build.rs, embedded in the binary.

pub(crate) const RAYCAST: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/raycast.spv"));
pub(crate) const PROBE: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/probe.spv"));
pub(crate) const CUBIC_PROBE: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/cubic_probe.spv"));
pub(crate) const RANGES: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/ranges.spv"));
pub(crate) const DISTANCE: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/distance.spv"));
pub(crate) const HOST_DEPTH_LIMIT: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/host_depth_limit.spv"));
pub(crate) const HOST_DEPTH_OUT: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/host_depth_out.spv"));
pub(crate) const HOST_OVER: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/host_over.spv"));
pub(crate) const RAYCAST_BRICKED: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/raycast_bricked.spv"));
pub(crate) const RANGES_BRICKED: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/ranges_bricked.spv"));
