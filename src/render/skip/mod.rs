//! Empty-space skipping: the iso value as range tests see it, the distance maps the
//! traversal leaps by (built on the GPU), and the host's exact transforms they are
//! checked against.

pub(crate) mod bricks;
mod candidates;
pub(crate) mod cell_masks;
pub(crate) mod distance;
mod distance_kernels;
mod host_job;
mod host_map;
pub(crate) mod levels;
pub(crate) mod map_layout;
pub(crate) mod oracle;
pub(crate) mod range;
pub(crate) mod schedule;

pub(crate) use cell_masks::BrickCellRanges;
pub(crate) use distance::DistanceMap;
pub(crate) use distance_kernels::DistanceKernels;
pub(crate) use host_job::MapInputs;
pub(crate) use levels::LevelStaging;
pub(crate) use range::GpuIsos;

#[cfg(test)]
pub(crate) mod gpu_tests;

/// Octant maps: one section per octant of ray directions (bit a set: negative along a).
pub(crate) const OCTANTS: u32 = 8;
/// The cap R of the per-cell transforms, in cells: leaps reach at least this far from
/// candidates where the macrocell bound is smaller.
pub(crate) const CELL_CAP: u32 = 8;
/// Distances are stored in bytes; larger ones are clamped (still a lower bound).
pub(crate) const MAX_DISTANCE: u32 = 255;
