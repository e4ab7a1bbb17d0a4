//! The kernels a renderer runs: the ray-cast variants (one pipeline per combination of
//! specialization constants, built on first use), the min/max range kernels, and the one
//! table of the ray-cast descriptor set's bindings that `render` and `record` both fill.

pub(crate) mod ids;
pub(crate) mod layout;

use std::collections::HashMap;
use std::sync::Arc;

use ash::vk;

use crate::error::Result;
use crate::render::kernels::ids::{
    ranges as ranges_spec, raycast as spec, raycast_binding, values,
};
use crate::render::kernels::layout::RangesPush;
use crate::render::settings::{Filter, Method, Normals, RangeTest, RenderSettings};
use crate::render::skip::DistanceKernels;
use crate::shaders;
use crate::vk::buffer::Buffer;
use crate::vk::device::Device;
use crate::vk::pipeline::{Binding, ComputePipeline, DescriptorSet, PipelineLayout, Resource};
use crate::vk::timer::GpuTimer;

/// The ray-cast descriptor set's binding types, by binding number (kernel_ids.rs).
const RAYCAST_LAYOUT: [(u32, Binding); 13] = [
    (raycast_binding::PARAMS, Binding::Uniform),
    (raycast_binding::VOLUME, Binding::SampledImage),
    (raycast_binding::COLOR, Binding::StorageImage),
    (raycast_binding::DEPTH, Binding::StorageImage),
    (raycast_binding::COUNTERS, Binding::Storage),
    (raycast_binding::CELL_DISTANCE, Binding::TexelWords),
    (raycast_binding::NORMAL, Binding::StorageImage),
    (raycast_binding::TILES, Binding::Storage),
    (raycast_binding::SKIP_BLOCKS, Binding::TexelWords),
    (raycast_binding::SURFACE_DEPTHS, Binding::Storage),
    (raycast_binding::RAY_LIMIT, Binding::StorageImage),
    (raycast_binding::PICK, Binding::Storage),
    (raycast_binding::PREMULTIPLIED, Binding::StorageImage),
];

const RANGES_LAYOUT: [Binding; 2] = [Binding::SampledImage, Binding::Storage];

/// What the ray-cast kernel reads and writes: one field per binding.
pub(crate) struct RaycastResources<'a> {
    pub params: &'a Buffer,
    pub volume: (vk::ImageView, vk::Sampler),
    pub color: vk::ImageView,
    pub depth: vk::ImageView,
    pub counters: &'a Buffer,
    pub cell_distance: &'a Buffer,
    pub normal: vk::ImageView,
    pub tiles: &'a Buffer,
    pub skip_blocks: &'a Buffer,
    pub surface_depths: &'a Buffer,
    /// r32f; read only by a `with_ray_limit` variant (any r32f storage view otherwise).
    pub ray_limit: vk::ImageView,
    /// Written only by a pick variant.
    pub pick: &'a Buffer,
    /// rgba32f; written only by a `WRITE_PREMULTIPLIED` variant.
    pub premultiplied: vk::ImageView,
}

impl RaycastResources<'_> {
    /// Points every binding of `set` at these resources.
    pub fn write(&self, set: &DescriptorSet) {
        set.write(&[
            (raycast_binding::PARAMS, Resource::Buffer(self.params)),
            (
                raycast_binding::VOLUME,
                Resource::SampledImage(self.volume.0, self.volume.1),
            ),
            (raycast_binding::COLOR, Resource::StorageImage(self.color)),
            (raycast_binding::DEPTH, Resource::StorageImage(self.depth)),
            (raycast_binding::COUNTERS, Resource::Buffer(self.counters)),
            (
                raycast_binding::CELL_DISTANCE,
                Resource::TexelWords(self.cell_distance),
            ),
            (raycast_binding::NORMAL, Resource::StorageImage(self.normal)),
            (raycast_binding::TILES, Resource::Buffer(self.tiles)),
            (
                raycast_binding::SKIP_BLOCKS,
                Resource::TexelWords(self.skip_blocks),
            ),
            (
                raycast_binding::SURFACE_DEPTHS,
                Resource::Buffer(self.surface_depths),
            ),
            (
                raycast_binding::RAY_LIMIT,
                Resource::StorageImage(self.ray_limit),
            ),
            (raycast_binding::PICK, Resource::Buffer(self.pick)),
            (
                raycast_binding::PREMULTIPLIED,
                Resource::StorageImage(self.premultiplied),
            ),
        ]);
    }
}

/// One ray-cast pipeline's specialization.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) struct Variant {
    method: Method,
    normals: Normals,
    range_test: RangeTest,
    skipping: bool,
    counters: bool,
    secant: bool,
    normals_out: bool,
    distance_cells: bool,
    tiled: bool,
    workgroup: [u32; 2],
    composite: bool,
    surface_depths: bool,
    ray_limit: bool,
    pick: bool,
    /// The volume is bricked (bricks.rs): the kernel built with BRICKED_VOLUME.
    bricked: bool,
    software_filter: bool,
    /// The volume is one part of a split volume (parts.rs).
    part: bool,
    premultiplied_out: bool,
    /// Skipping without the per-cell map reads the cells' near distances.
    near_cells: bool,
}

impl Variant {
    /// The variant that renders `settings`; `distance_cells` whether the volume has a
    /// per-cell distance map, `tiled` whether the dispatch lists its blocks, `composite`
    /// whether it composites several surfaces (or a transparent one).
    pub fn new(
        settings: &RenderSettings,
        distance_cells: bool,
        tiled: bool,
        composite: bool,
    ) -> Self {
        Self {
            method: settings.method,
            normals: settings.normals,
            range_test: settings.range_test,
            skipping: settings.skipping,
            counters: settings.counters,
            secant: settings.secant_finish,
            normals_out: settings.output_normals,
            distance_cells,
            tiled,
            workgroup: settings.workgroup,
            composite,
            surface_depths: composite && settings.output_surface_depths,
            ray_limit: false,
            pick: false,
            bricked: false,
            software_filter: settings.filter == Filter::Software,
            part: false,
            premultiplied_out: settings.output_premultiplied,
            near_cells: false,
        }
    }

    /// This variant with the cells' near distances where it skips without the per-cell
    /// map and the volume has them (`available`).
    pub fn with_near_cells(self, available: bool) -> Self {
        Self {
            near_cells: available && self.skipping && !self.distance_cells,
            ..self
        }
    }

    /// This variant for a bricked volume or one 3D image (bricks filter in software).
    pub fn with_bricks(self, bricked: bool) -> Self {
        Self {
            bricked,
            software_filter: self.software_filter || bricked,
            ..self
        }
    }

    /// This variant for a part of a split volume or a whole one.
    pub fn with_part(self, part: bool) -> Self {
        Self { part, ..self }
    }

    /// Whether the kernel writes each surface's first crossing (else the host fills
    /// them from the depth image).
    pub fn writes_surface_depths(&self) -> bool {
        self.surface_depths
    }

    /// This variant, with rays ending at the host's ray-length image or not.
    pub fn with_ray_limit(self, ray_limit: bool) -> Self {
        Self { ray_limit, ..self }
    }

    /// This variant for one pixel's pick: the dispatch is that pixel's workgroup (no block
    /// list), and the kernel writes the pick record.
    pub fn for_pick(self) -> Self {
        Self {
            pick: true,
            tiled: false,
            ..self
        }
    }

    fn constants(&self) -> [(u32, u32); 19] {
        [
            (spec::METHOD, method_value(self.method)),
            (spec::NORMALS, normals_value(self.normals)),
            (spec::RANGE_TEST, range_test_value(self.range_test)),
            (spec::SKIPPING, u32::from(self.skipping)),
            (spec::COUNTERS, u32::from(self.counters)),
            (spec::SECANT_FINISH, u32::from(self.secant)),
            (spec::WRITE_NORMALS, u32::from(self.normals_out)),
            (spec::DISTANCE_CELLS, u32::from(self.distance_cells)),
            (spec::TILED, u32::from(self.tiled)),
            (spec::WORKGROUP_X, self.workgroup[0]),
            (spec::WORKGROUP_Y, self.workgroup[1]),
            (spec::COMPOSITE, u32::from(self.composite)),
            (spec::WRITE_SURFACE_DEPTHS, u32::from(self.surface_depths)),
            (spec::RAY_LIMIT, u32::from(self.ray_limit)),
            (spec::PICK, u32::from(self.pick)),
            (spec::SOFTWARE_FILTER, u32::from(self.software_filter)),
            (spec::PART, u32::from(self.part)),
            (spec::WRITE_PREMULTIPLIED, u32::from(self.premultiplied_out)),
            (spec::NEAR_CELLS, u32::from(self.near_cells)),
        ]
    }
}

fn method_value(method: Method) -> u32 {
    match method {
        Method::Midpoint => values::METHOD_MIDPOINT,
        Method::Neubauer => values::METHOD_NEUBAUER,
        Method::NeubauerSoft => values::METHOD_NEUBAUER_SOFT,
        Method::Parker => values::METHOD_PARKER,
    }
}

fn normals_value(normals: Normals) -> u32 {
    match normals {
        Normals::Central2 => values::NORMALS_CENTRAL2,
        Normals::Central4 => values::NORMALS_CENTRAL4,
        Normals::Gradient => values::NORMALS_GRADIENT,
    }
}

fn range_test_value(test: RangeTest) -> u32 {
    match test {
        RangeTest::Corners => values::RANGE_CORNERS,
        RangeTest::EntryExit => values::RANGE_ENTRY_EXIT,
    }
}

/// One min/max pipeline (glsl/ranges.comp): what its specialization and shader depend on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(crate) struct RangesVariant {
    /// Samples are 16-bit unorm: entries pack min | max << 16.
    pub packed16: bool,
    /// The per-cell level (4 cells along x per invocation), else a coarse level.
    pub cell_level: bool,
    /// The volume is in storage bricks (the shader compiled with BRICKED_VOLUME).
    pub bricked: bool,
}

/// The pipeline cache and layouts of every kernel the renderer runs.
pub(crate) struct Kernels {
    raycast_layout: PipelineLayout,
    raycast: HashMap<Variant, ComputePipeline>,
    ranges_layout: PipelineLayout,
    ranges: HashMap<RangesVariant, ComputePipeline>,
    /// The skipping distance build.
    pub distance: DistanceKernels,
    device: Arc<Device>,
}

impl Kernels {
    pub fn new(device: &Arc<Device>) -> Result<Self> {
        let raycast_layout = PipelineLayout::new(device, &ordered(&RAYCAST_LAYOUT), 0)?;
        let ranges_layout = PipelineLayout::new(
            device,
            &RANGES_LAYOUT,
            std::mem::size_of::<RangesPush>() as u32,
        )?;
        Ok(Self {
            raycast_layout,
            raycast: HashMap::new(),
            ranges_layout,
            ranges: HashMap::new(),
            distance: DistanceKernels::new(device)?,
            device: device.clone(),
        })
    }

    /// A descriptor set for the ray-cast kernel.
    pub fn raycast_set(&self) -> Result<DescriptorSet> {
        DescriptorSet::new(&self.device, &self.raycast_layout)
    }

    /// A descriptor set for the range kernels.
    pub fn ranges_set(&self) -> Result<DescriptorSet> {
        DescriptorSet::new(&self.device, &self.ranges_layout)
    }

    /// Builds the pipeline of `variant` unless it is cached.
    pub fn ensure_raycast(&mut self, variant: Variant) -> Result<()> {
        if !self.raycast.contains_key(&variant) {
            let pipeline = ComputePipeline::new(
                &self.device,
                &self.raycast_layout,
                "raycast",
                if variant.bricked {
                    shaders::RAYCAST_BRICKED
                } else {
                    shaders::RAYCAST
                },
                &variant.constants(),
            )?;
            self.raycast.insert(variant, pipeline);
        }
        Ok(())
    }

    /// Records the ray-cast dispatch of `groups` workgroups, between the timer's
    /// timestamps when one is given: the timed scope of both `render` and `record` is
    /// this dispatch and nothing else. `variant` must have been ensured.
    pub fn record_raycast(
        &self,
        cmd: vk::CommandBuffer,
        set: &DescriptorSet,
        timer: Option<&GpuTimer>,
        variant: &Variant,
        groups: [u32; 3],
    ) {
        if let Some(timer) = timer {
            timer.record_start(cmd);
        }
        if groups[0] > 0 && groups[1] > 0 {
            self.raycast[variant].record_dispatch(cmd, &self.raycast_layout, set, &[], groups);
        }
        if let Some(timer) = timer {
            timer.record_end(cmd);
        }
    }

    /// Builds the min/max pipelines (both levels) for a volume's sample format unless
    /// they are cached.
    pub fn ensure_ranges(&mut self, packed16: bool, bricked: bool) -> Result<()> {
        for cell_level in [false, true] {
            let key = RangesVariant {
                packed16,
                cell_level,
                bricked,
            };
            if !self.ranges.contains_key(&key) {
                let pipeline = ComputePipeline::new(
                    &self.device,
                    &self.ranges_layout,
                    "ranges",
                    if bricked {
                        shaders::RANGES_BRICKED
                    } else {
                        shaders::RANGES
                    },
                    &[
                        (ranges_spec::PACKED16, u32::from(packed16)),
                        (ranges_spec::CELL_LEVEL, u32::from(cell_level)),
                    ],
                )?;
                self.ranges.insert(key, pipeline);
            }
        }
        Ok(())
    }

    /// Records one level of the min/max build (ranges.comp); `ensure_ranges` made its
    /// pipeline.
    pub fn record_ranges(
        &self,
        cmd: vk::CommandBuffer,
        set: &DescriptorSet,
        key: RangesVariant,
        push: &RangesPush,
        groups: [u32; 3],
    ) {
        self.ranges[&key].record_dispatch(
            cmd,
            &self.ranges_layout,
            set,
            bytemuck::bytes_of(push),
            groups,
        );
    }
}

/// The binding types in binding order, checking that the table is dense from 0.
fn ordered<const N: usize>(table: &[(u32, Binding); N]) -> [Binding; N] {
    let mut out = [Binding::Uniform; N];
    let mut seen = [false; N];
    for &(binding, kind) in table {
        let i = binding as usize;
        assert!(
            i < N && !seen[i],
            "binding {binding} out of range or repeated"
        );
        seen[i] = true;
        out[i] = kind;
    }
    out
}

#[cfg(test)]
mod tests {
    use crate::render::kernels::ids::{self as kernel_ids, TABLES};

    /// Every table's ids are dense from 0 and unique, and the header names each once.
    #[test]
    fn kernel_ids_are_dense_and_the_header_names_each() {
        for table in TABLES {
            let mut ids: Vec<u32> = table.constants.iter().map(|c| c.1).collect();
            ids.sort();
            assert_eq!(
                ids,
                (0..ids.len() as u32).collect::<Vec<_>>(),
                "{}",
                table.kernel
            );
        }
        let header = kernel_ids::glsl_header();
        assert!(header.contains("#define SPEC_RAYCAST_TILED 8\n"));
        assert!(header.contains("#define METHOD_PARKER 3\n"));
        assert!(header.contains("#define RAYCAST_BINDING_SKIP_BLOCKS 8\n"));
    }

    /// The token after `key =` on each line of `source` that has one.
    fn values_after<'a>(source: &'a str, key: &'a str) -> impl Iterator<Item = &'a str> {
        source.lines().filter_map(move |line| {
            let rest = line.split(key).nth(1)?;
            rest.trim_start_matches([' ', '='])
                .split([')', ',', ' '])
                .next()
        })
    }

    /// Kernels declare constants and the ray-cast bindings by the generated names only.
    #[test]
    fn kernels_use_the_generated_names() {
        for source in [
            include_str!("../../../glsl/raycast_interface.glsl"),
            include_str!("../../../glsl/raycast.comp"),
            include_str!("../../../glsl/ranges.comp"),
            include_str!("../../../glsl/distance.comp"),
        ] {
            for id in
                values_after(source, "constant_id =").chain(values_after(source, "_size_x_id ="))
            {
                assert!(id.starts_with("SPEC_"), "bare constant id {id}");
            }
        }
        let interface = include_str!("../../../glsl/raycast_interface.glsl");
        let bindings: Vec<_> = values_after(interface, "binding =").collect();
        assert_eq!(bindings.len(), kernel_ids::RAYCAST_BINDINGS.len());
        for binding in bindings {
            assert!(
                binding.starts_with("RAYCAST_BINDING_"),
                "bare binding {binding}"
            );
        }
    }
}
