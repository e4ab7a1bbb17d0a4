//! The viewer's own geometry and how it draws it: the volume's bounding box and axes as
//! lines, optional demonstration quads, the two render passes of a frame (before isocast:
//! clear and draw what stops the rays; after: composite isocast's image by depth and draw
//! what depth-tests against it) and their pipelines.

use std::ffi::CStr;

use anyhow::{Context as _, Result};
use ash::vk;
use glam::{Mat4, Vec3};

use super::gpu::{HostBuffer, HostDevice, Owned};

/// The depth attachment's format (sampled by isocast's ray-limit pass).
pub const DEPTH_FORMAT: vk::Format = vk::Format::D32_SFLOAT;

/// A vertex of the host geometry: world position and colour.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
struct Vertex {
    position: [f32; 3],
    color: [f32; 3],
}

/// A flat-coloured quad: corner, two edge vectors, colour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quad {
    /// One corner (world units).
    pub corner: Vec3,
    /// The edge from `corner` to the next corner.
    pub edge_u: Vec3,
    /// The edge from `corner` to the previous corner.
    pub edge_v: Vec3,
    /// Its flat colour, r, g, b in 0..=1.
    pub color: [f32; 3],
}

impl Quad {
    /// Its four corners in order around it.
    pub fn corners(&self) -> [Vec3; 4] {
        let c = self.corner;
        [
            c,
            c + self.edge_u,
            c + self.edge_u + self.edge_v,
            c + self.edge_v,
        ]
    }

    /// Where the ray `origin + t·dir` meets the quad (t > 0), if it does.
    pub fn intersect(&self, origin: Vec3, dir: Vec3) -> Option<f32> {
        let normal = self.edge_u.cross(self.edge_v);
        let denom = normal.dot(dir);
        if denom.abs() < 1e-12 {
            return None;
        }
        let t = normal.dot(self.corner - origin) / denom;
        let p = origin + dir * t - self.corner;
        let u = p.dot(self.edge_u) / self.edge_u.length_squared();
        let v = p.dot(self.edge_v) / self.edge_v.length_squared();
        (t > 0.0 && (0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v)).then_some(t)
    }

    fn triangles(&self) -> [Vertex; 6] {
        let [a, b, c, d] = self.corners();
        [a, b, c, a, c, d].map(|p| Vertex {
            position: p.to_array(),
            color: self.color,
        })
    }
}

/// The box edges' colour.
pub const BOX_COLOR: [f32; 3] = [0.62, 0.64, 0.7];

/// The 12 edges of the box `[0, extent]` and the three axes from its origin corner (x red,
/// y green, z blue, 1.25 × the box along each), as segments.
pub fn guide_lines(extent: [f32; 3]) -> Vec<(Vec3, Vec3, [f32; 3])> {
    let e = Vec3::from(extent);
    let corner = |n: usize| {
        Vec3::new(
            if n & 1 == 1 { e.x } else { 0.0 },
            if n & 2 == 2 { e.y } else { 0.0 },
            if n & 4 == 4 { e.z } else { 0.0 },
        )
    };
    let mut lines = Vec::new();
    for a in 0..8usize {
        for bit in [1, 2, 4] {
            if a & bit == 0 {
                lines.push((corner(a), corner(a | bit), BOX_COLOR));
            }
        }
    }
    let colors = [[0.95, 0.2, 0.2], [0.2, 0.85, 0.25], [0.25, 0.4, 1.0]];
    for (axis, color) in colors.into_iter().enumerate() {
        let mut end = Vec3::ZERO;
        end[axis] = e[axis] * 1.25;
        lines.push((Vec3::ZERO, end, color));
    }
    lines
}

/// The demonstration quads (`--quads`) for a volume of `extent`, two half-planes through
/// its centre meeting along the vertical line there: the first (orange, in the plane x =
/// centre, on the −y side) drawn before the ray cast, so rays stop at it; the second (blue,
/// in the plane y = centre, on the +x side) drawn after it, depth-tested against isocast's
/// depth. Each spans 0.9 of the box in z and 0.45 of it sideways.
pub fn demo_quads(extent: [f32; 3]) -> [Quad; 2] {
    let e = Vec3::from(extent);
    let c = e * 0.5;
    let h = e * 0.45;
    [
        Quad {
            corner: Vec3::new(c.x, c.y - h.y, c.z - h.z),
            edge_u: Vec3::new(0.0, h.y, 0.0),
            edge_v: Vec3::new(0.0, 0.0, 2.0 * h.z),
            color: [1.0, 0.45, 0.1],
        },
        Quad {
            corner: Vec3::new(c.x, c.y, c.z - h.z),
            edge_u: Vec3::new(h.x, 0.0, 0.0),
            edge_v: Vec3::new(0.0, 0.0, 2.0 * h.z),
            color: [0.1, 0.55, 1.0],
        },
    ]
}

/// What a frame draws, and where in its vertex buffer.
#[derive(Clone, Copy, Debug, Default)]
struct Ranges {
    lines: (u32, u32),
    before: (u32, u32),
    after: (u32, u32),
}

/// The geometry's vertex buffer, render passes and pipelines.
pub(crate) struct Scene {
    lines: Owned<vk::Pipeline>,
    triangles: Owned<vk::Pipeline>,
    composite: Owned<vk::Pipeline>,
    composite_layout: Owned<vk::PipelineLayout>,
    geometry_layout: Owned<vk::PipelineLayout>,
    pub composite_set_layout: Owned<vk::DescriptorSetLayout>,
    /// Clears and draws the geometry that stops rays.
    pub before: Owned<vk::RenderPass>,
    /// Loads, composites isocast, draws the geometry that depth-tests against it.
    pub after: Owned<vk::RenderPass>,
    vertices: HostBuffer,
    ranges: Ranges,
    /// Half the volume's diagonal (world units): the host's near and far planes follow it.
    pub radius: f32,
    device: ash::Device,
}

fn spirv(bytes: &[u8]) -> Result<Vec<u32>> {
    ash::util::read_spv(&mut std::io::Cursor::new(bytes)).context("reading the viewer's SPIR-V")
}

const GEOMETRY_VERT: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/view_geometry.vert.spv"));
const GEOMETRY_FRAG: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/view_geometry.frag.spv"));
const COMPOSITE_VERT: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/view_composite.vert.spv"));
const COMPOSITE_FRAG: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/view_composite.frag.spv"));

impl Scene {
    /// Geometry for a volume of `extent` (with the demonstration quads when `quads`), drawn
    /// into `color_format` images.
    pub fn new(
        device: &HostDevice,
        color_format: vk::Format,
        extent: [f32; 3],
        quads: bool,
    ) -> Result<Self> {
        let raw = &device.raw;
        let mut vertices = Vec::new();
        for (a, b, color) in guide_lines(extent) {
            vertices.push(Vertex {
                position: a.to_array(),
                color,
            });
            vertices.push(Vertex {
                position: b.to_array(),
                color,
            });
        }
        let lines = (0, vertices.len() as u32);
        let [first, second] = demo_quads(extent);
        let mut push_quad = |q: Option<Quad>| {
            let start = vertices.len() as u32;
            if let Some(q) = q {
                vertices.extend(q.triangles());
            }
            (start, vertices.len() as u32 - start)
        };
        let before = push_quad(quads.then_some(first));
        let after = push_quad(quads.then_some(second));
        let bytes: &[u8] = bytemuck::cast_slice(&vertices);
        let mut buffer = HostBuffer::new(
            device,
            bytes.len() as u64,
            vk::BufferUsageFlags::VERTEX_BUFFER,
        )?;
        buffer.write(bytes);

        let before_pass = render_pass(raw, color_format, vk::AttachmentLoadOp::CLEAR)?;
        let after_pass = render_pass(raw, color_format, vk::AttachmentLoadOp::LOAD)?;
        let push_range = |size: usize, stage| {
            [vk::PushConstantRange::default()
                .stage_flags(stage)
                .size(size as u32)]
        };
        let geometry_push = push_range(64, vk::ShaderStageFlags::VERTEX);
        let info = vk::PipelineLayoutCreateInfo::default().push_constant_ranges(&geometry_push);
        // SAFETY: valid create info; destroyed by the owner.
        let geometry_layout = unsafe { raw.create_pipeline_layout(&info, None) }?;
        let geometry_layout =
            Owned::new(raw, geometry_layout, ash::Device::destroy_pipeline_layout);
        // isocast's premultiplied colour, its host depth, the host's colour before it,
        // isocast's colour.
        let bindings = [0, 1, 2, 3].map(|b| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(b)
                .descriptor_type(vk::DescriptorType::STORAGE_IMAGE)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::FRAGMENT)
        });
        let info = vk::DescriptorSetLayoutCreateInfo::default().bindings(&bindings);
        // SAFETY: valid create info; destroyed by the owner.
        let set_layout = unsafe { raw.create_descriptor_set_layout(&info, None) }?;
        let composite_set_layout =
            Owned::new(raw, set_layout, ash::Device::destroy_descriptor_set_layout);
        let composite_push = push_range(12, vk::ShaderStageFlags::FRAGMENT);
        let set_layouts = [composite_set_layout.handle];
        let info = vk::PipelineLayoutCreateInfo::default()
            .set_layouts(&set_layouts)
            .push_constant_ranges(&composite_push);
        // SAFETY: valid create info; destroyed by the owner.
        let composite_layout = unsafe { raw.create_pipeline_layout(&info, None) }?;
        let composite_layout =
            Owned::new(raw, composite_layout, ash::Device::destroy_pipeline_layout);

        let make = |shaders: (&[u8], &[u8]), layout, desc: PipelineDesc| {
            graphics_pipeline(raw, before_pass.handle, layout, shaders, desc)
        };
        let geometry = (GEOMETRY_VERT, GEOMETRY_FRAG);
        Ok(Self {
            lines: make(
                geometry,
                geometry_layout.handle,
                PipelineDesc::geometry(
                    vk::PrimitiveTopology::LINE_LIST,
                    vk::CompareOp::LESS_OR_EQUAL,
                ),
            )?,
            triangles: make(
                geometry,
                geometry_layout.handle,
                PipelineDesc::geometry(vk::PrimitiveTopology::TRIANGLE_LIST, vk::CompareOp::LESS),
            )?,
            // isocast's rays already stopped at the host's geometry: its hits always win.
            composite: make(
                (COMPOSITE_VERT, COMPOSITE_FRAG),
                composite_layout.handle,
                PipelineDesc::COMPOSITE,
            )?,
            composite_set_layout,
            composite_layout,
            geometry_layout,
            before: before_pass,
            after: after_pass,
            vertices: buffer,
            ranges: Ranges {
                lines,
                before,
                after,
            },
            radius: (Vec3::from(extent) * 0.5).length().max(1e-3),
            device: raw.clone(),
        })
    }

    fn bind_geometry(&self, cmd: vk::CommandBuffer, clip_from_world: &Mat4) {
        let d = &self.device;
        // SAFETY: `cmd` is recording inside a render pass compatible with the pipelines; the
        // buffer and layout belong to this device and outlive the submission.
        unsafe {
            d.cmd_bind_vertex_buffers(cmd, 0, &[self.vertices.buffer], &[0]);
            d.cmd_push_constants(
                cmd,
                self.geometry_layout.handle,
                vk::ShaderStageFlags::VERTEX,
                0,
                bytemuck::bytes_of(&clip_from_world.to_cols_array()),
            );
        }
    }

    fn draw(&self, cmd: vk::CommandBuffer, pipeline: vk::Pipeline, (first, count): (u32, u32)) {
        if count == 0 {
            return;
        }
        // SAFETY: as in `bind_geometry`; the range lies inside the vertex buffer.
        unsafe {
            self.device
                .cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, pipeline);
            self.device.cmd_draw(cmd, count, 1, first, 0);
        }
    }

    /// Inside `before`: the guides (when `guides`) and the first quad.
    pub fn record_before(&self, cmd: vk::CommandBuffer, clip_from_world: &Mat4, guides: bool) {
        self.bind_geometry(cmd, clip_from_world);
        if guides {
            self.draw(cmd, self.lines.handle, self.ranges.lines);
        }
        self.draw(cmd, self.triangles.handle, self.ranges.before);
    }

    /// Inside `after`: isocast's composite (`set` holds its colour and host depth), then
    /// the second quad.
    pub fn record_after(
        &self,
        cmd: vk::CommandBuffer,
        clip_from_world: &Mat4,
        set: vk::DescriptorSet,
        cleared_depth: f32,
        (host_bgra, over): (bool, bool),
    ) {
        let d = &self.device;
        let push = [
            cleared_depth.to_bits(),
            u32::from(host_bgra),
            u32::from(over),
        ];
        // SAFETY: `cmd` is recording inside `after`; the set matches the composite layout and
        // its images are GENERAL with their writes made visible to fragment-shader reads.
        unsafe {
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::GRAPHICS, self.composite.handle);
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::GRAPHICS,
                self.composite_layout.handle,
                0,
                &[set],
                &[],
            );
            d.cmd_push_constants(
                cmd,
                self.composite_layout.handle,
                vk::ShaderStageFlags::FRAGMENT,
                0,
                bytemuck::cast_slice(&push),
            );
            d.cmd_draw(cmd, 3, 1, 0, 0);
        }
        self.bind_geometry(cmd, clip_from_world);
        self.draw(cmd, self.triangles.handle, self.ranges.after);
    }
}

/// A render pass with one colour attachment (kept `COLOR_ATTACHMENT_OPTIMAL`) and the depth
/// attachment (kept `DEPTH_STENCIL_ATTACHMENT_OPTIMAL`): the frame's barriers change layouts
/// and order access outside the passes, so the passes make no transitions of their own.
fn render_pass(
    device: &ash::Device,
    color: vk::Format,
    load: vk::AttachmentLoadOp,
) -> Result<Owned<vk::RenderPass>> {
    let attachments = [
        vk::AttachmentDescription::default()
            .format(color)
            .samples(vk::SampleCountFlags::TYPE_1)
            .load_op(load)
            .store_op(vk::AttachmentStoreOp::STORE)
            .initial_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
            .final_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL),
        vk::AttachmentDescription::default()
            .format(DEPTH_FORMAT)
            .samples(vk::SampleCountFlags::TYPE_1)
            .load_op(load)
            .store_op(vk::AttachmentStoreOp::STORE)
            .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
            .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
            .initial_layout(vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL)
            .final_layout(vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL),
    ];
    let color_ref = [vk::AttachmentReference::default()
        .attachment(0)
        .layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)];
    let depth_ref = vk::AttachmentReference::default()
        .attachment(1)
        .layout(vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL);
    let subpasses = [vk::SubpassDescription::default()
        .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
        .color_attachments(&color_ref)
        .depth_stencil_attachment(&depth_ref)];
    let info = vk::RenderPassCreateInfo::default()
        .attachments(&attachments)
        .subpasses(&subpasses);
    // SAFETY: valid create info; destroyed by the owner.
    let pass =
        unsafe { device.create_render_pass(&info, None) }.context("creating a render pass")?;
    Ok(Owned::new(device, pass, ash::Device::destroy_render_pass))
}

/// What differs between the viewer's pipelines.
#[derive(Clone, Copy, Debug)]
struct PipelineDesc {
    topology: vk::PrimitiveTopology,
    depth_compare: vk::CompareOp,
    /// Reads the vertex buffer (the composite's full-screen triangle has none).
    vertex_input: bool,
}

impl PipelineDesc {
    /// The host's own geometry: vertices, opaque.
    const fn geometry(topology: vk::PrimitiveTopology, depth_compare: vk::CompareOp) -> Self {
        Self {
            topology,
            depth_compare,
            vertex_input: true,
        }
    }

    /// isocast's frame over the host's pixels.
    const COMPOSITE: Self = Self {
        topology: vk::PrimitiveTopology::TRIANGLE_LIST,
        depth_compare: vk::CompareOp::ALWAYS,
        vertex_input: false,
    };
}

fn graphics_pipeline(
    device: &ash::Device,
    pass: vk::RenderPass,
    layout: vk::PipelineLayout,
    (vert, frag): (&[u8], &[u8]),
    desc: PipelineDesc,
) -> Result<Owned<vk::Pipeline>> {
    let PipelineDesc {
        topology,
        depth_compare,
        vertex_input,
    } = desc;
    let module = |bytes: &[u8]| -> Result<Owned<vk::ShaderModule>> {
        let code = spirv(bytes)?;
        let info = vk::ShaderModuleCreateInfo::default().code(&code);
        // SAFETY: SPIR-V compiled by build.rs; destroyed by the owner after pipeline creation.
        let m = unsafe { device.create_shader_module(&info, None) }?;
        Ok(Owned::new(device, m, ash::Device::destroy_shader_module))
    };
    let (vert, frag) = (module(vert)?, module(frag)?);
    let main: &CStr = c"main";
    let stages = [
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::VERTEX)
            .module(vert.handle)
            .name(main),
        vk::PipelineShaderStageCreateInfo::default()
            .stage(vk::ShaderStageFlags::FRAGMENT)
            .module(frag.handle)
            .name(main),
    ];
    let bindings = [vk::VertexInputBindingDescription::default()
        .binding(0)
        .stride(std::mem::size_of::<Vertex>() as u32)
        .input_rate(vk::VertexInputRate::VERTEX)];
    let attributes = [
        vk::VertexInputAttributeDescription::default()
            .location(0)
            .format(vk::Format::R32G32B32_SFLOAT)
            .offset(0),
        vk::VertexInputAttributeDescription::default()
            .location(1)
            .format(vk::Format::R32G32B32_SFLOAT)
            .offset(12),
    ];
    let mut input = vk::PipelineVertexInputStateCreateInfo::default();
    if vertex_input {
        input = input
            .vertex_binding_descriptions(&bindings)
            .vertex_attribute_descriptions(&attributes);
    }
    let assembly = vk::PipelineInputAssemblyStateCreateInfo::default().topology(topology);
    let viewport = vk::PipelineViewportStateCreateInfo::default()
        .viewport_count(1)
        .scissor_count(1);
    let raster = vk::PipelineRasterizationStateCreateInfo::default()
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(vk::CullModeFlags::NONE)
        .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
        .line_width(1.0);
    let multisample = vk::PipelineMultisampleStateCreateInfo::default()
        .rasterization_samples(vk::SampleCountFlags::TYPE_1);
    let depth = vk::PipelineDepthStencilStateCreateInfo::default()
        .depth_test_enable(true)
        .depth_write_enable(true)
        .depth_compare_op(depth_compare);
    let blend = [vk::PipelineColorBlendAttachmentState::default()
        .color_write_mask(vk::ColorComponentFlags::RGBA)];
    let blending = vk::PipelineColorBlendStateCreateInfo::default().attachments(&blend);
    let dynamic_states = [vk::DynamicState::VIEWPORT, vk::DynamicState::SCISSOR];
    let dynamic = vk::PipelineDynamicStateCreateInfo::default().dynamic_states(&dynamic_states);
    let info = [vk::GraphicsPipelineCreateInfo::default()
        .stages(&stages)
        .vertex_input_state(&input)
        .input_assembly_state(&assembly)
        .viewport_state(&viewport)
        .rasterization_state(&raster)
        .multisample_state(&multisample)
        .depth_stencil_state(&depth)
        .color_blend_state(&blending)
        .dynamic_state(&dynamic)
        .layout(layout)
        .render_pass(pass)
        .subpass(0)];
    // SAFETY: the create info and everything it points to are alive for the call.
    let pipeline =
        unsafe { device.create_graphics_pipelines(vk::PipelineCache::null(), &info, None) }
            .map_err(|(_, e)| e)
            .context("creating a graphics pipeline")?[0];
    Ok(Owned::new(device, pipeline, ash::Device::destroy_pipeline))
}
