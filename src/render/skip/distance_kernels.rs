//! The per-cell distance build's kernels (glsl/distance.comp): its layout and, per
//! variant (where candidates come from), a pipeline for each of its four stages.

use std::collections::HashMap;
use std::sync::Arc;

use crate::error::Result;
use crate::render::kernels::ids::distance as spec;
use crate::render::kernels::layout::DistancePush;
use crate::shaders;
use crate::vk::device::Device;
use crate::vk::pipeline::{Binding, ComputePipeline, PipelineLayout};

/// By binding number: volume, ranges, macrocell distances, source map, destination map.
const BINDINGS: [Binding; 5] = [
    Binding::SampledImage,
    Binding::Storage,
    Binding::Storage,
    Binding::Storage,
    Binding::Storage,
];
/// One variant of the distance build: where candidates come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct DistanceVariant {
    /// The ranges are packed 16-bit words (else pairs of f32).
    pub packed16: bool,
    /// Candidates come from the per-cell ranges (else from the cells' corners).
    pub cell_ranges: bool,
}

/// The build kernel's layout and its variants, each the four stages.
pub(crate) struct DistanceKernels {
    pub(super) layout: PipelineLayout,
    pub(super) pipelines: HashMap<DistanceVariant, [ComputePipeline; 4]>,
}

impl DistanceKernels {
    pub fn new(device: &Arc<Device>) -> Result<Self> {
        Ok(Self {
            layout: PipelineLayout::new(
                device,
                &BINDINGS,
                std::mem::size_of::<DistancePush>() as u32,
            )?,
            pipelines: HashMap::new(),
        })
    }

    pub(super) fn ensure(&mut self, device: &Arc<Device>, variant: DistanceVariant) -> Result<()> {
        let DistanceVariant {
            packed16,
            cell_ranges,
        } = variant;
        if !self.pipelines.contains_key(&variant) {
            let stage = |stage: u32| {
                ComputePipeline::new(
                    device,
                    &self.layout,
                    "distance",
                    shaders::DISTANCE,
                    &[
                        (spec::PACKED16, u32::from(packed16)),
                        (spec::CELL_RANGES, u32::from(cell_ranges)),
                        (spec::STAGE, stage),
                    ],
                )
            };
            let stages = [stage(0)?, stage(1)?, stage(2)?, stage(3)?];
            self.pipelines.insert(variant, stages);
        }
        Ok(())
    }
}
