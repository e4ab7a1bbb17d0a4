//! Empty-space skipping: the iso value as range tests see it, the distance maps the
//! traversal leaps by (built on the GPU), and the host's exact transforms they are
//! checked against.

pub(crate) mod bricks;
pub(crate) mod cell_masks;
pub(crate) mod distance;
pub(crate) mod oracle;
pub(crate) mod range;
pub(crate) mod schedule;

pub(crate) use cell_masks::BrickCellRanges;
pub(crate) use distance::{DistanceKernels, DistanceMap, OCTANTS};
pub(crate) use range::GpuIsos;

#[cfg(test)]
mod gpu_tests;
